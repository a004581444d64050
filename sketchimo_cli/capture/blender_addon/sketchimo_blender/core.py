"""What the add-on does, apart from its user interface (pure bpy; runs headless too).

Coordinates: Blender's BVH importer bakes its global_scale s and its axis conversion G (from
axis_forward/axis_up) into the armature's rest pose and keys, so a clip point p (file axes and
units) is the world point M_arm @ G @ (s p), with M_arm whatever object transform the armature
got later. A recorded camera is written as (M_arm G S)^-1 @ camera, in the clip's own axes and
units; its intrinsics come from Blender's own view frame (sensor fit, lens shift,
resolution percentage and pixel aspect included). Spec frame t = scene frame - frame_start
(the importer keys BVH frame f, 0-based, on scene frame frame_start + f; 1 by default).
"""

import hashlib
import json
import os

import bpy
from bpy_extras.io_utils import axis_conversion
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Matrix, Vector

from . import brushes

RECORDS_TEXT = "sketchimo_edits.json"
AXES = ("X", "Y", "Z", "-X", "-Y", "-Z")
ROTATE_MODES = ("QUATERNION", "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
MAX_NAME_BYTES = 63


class CaptureError(Exception):
    """A problem the user can fix, said in one line."""


# ------------------------------------------------------------------ armature and its import

def import_options(arm) -> dict:
    """The import settings recorded on an armature (the add-on's property group)."""
    imp = arm.sketchimo_import
    return {"axis_forward": imp.axis_forward, "axis_up": imp.axis_up,
            "global_scale": float(f"{imp.global_scale:.7g}"),  # a float32 property
            "frame_start": int(imp.frame_start),
            "filepath": bpy.path.abspath(imp.filepath) if imp.filepath else ""}


def clip_from_world(arm, opts: dict) -> Matrix:
    """World (Blender) to clip (file axes and units) for an armature imported with `opts`:
    (M_arm G S)^-1; refuses a sheared or non-uniformly scaled armature (the clip would not
    be rigid)."""
    conversion = axis_conversion(from_forward=opts["axis_forward"], from_up=opts["axis_up"])
    m = arm.matrix_world @ conversion.to_4x4() @ Matrix.Scale(opts["global_scale"], 4)
    rs = m.to_3x3()
    lengths = [rs.col[i].length for i in range(3)]
    dots = [abs(rs.col[i].dot(rs.col[j])) for i, j in ((0, 1), (0, 2), (1, 2))]
    if max(lengths) - min(lengths) > 1e-6 * max(lengths) or max(dots) > 1e-6 * max(lengths) ** 2:
        raise CaptureError(f"armature '{arm.name}' is scaled unevenly or sheared: apply its "
                           "scale or give it a uniform one")
    return m.inverted()


def blender_name(name: str) -> str:
    """The bone name Blender's importer gives a BVH joint (spaces joined, 63-byte cap)."""
    joined = "_".join(name.split())
    return joined.encode("utf-8")[:MAX_NAME_BYTES].decode("utf-8", errors="ignore")


def bvh_joint_names(path: str) -> list:
    names = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            words = line.split(None, 1)
            if len(words) == 2 and words[0].upper() in ("ROOT", "JOINT"):
                names.append(words[1].strip())
            elif words and words[0].upper() == "MOTION":
                break
    return names


def joint_names(arm, bvh_path: str) -> dict:
    """Bone name -> BVH joint name (the file's names when the BVH file is known)."""
    out = {b.name: b.name for b in arm.data.bones}
    if bvh_path and os.path.isfile(bvh_path):
        for joint in bvh_joint_names(bvh_path):
            if blender_name(joint) in out:
                out[blender_name(joint)] = joint
    return out


def file_sha256(path: str) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# ------------------------------------------------------------------ camera

def render_size(scene) -> tuple:
    r = scene.render
    return (int(r.resolution_x * r.resolution_percentage / 100),
            int(r.resolution_y * r.resolution_percentage / 100))


def camera_spec(scene, cam_obj, clip_from: Matrix) -> dict:
    """The scene camera in the spec's matrix form, in the clip's axes and units."""
    if cam_obj is None or cam_obj.type != "CAMERA":
        raise CaptureError("the scene has no active camera (set one in Scene properties)")
    data = cam_obj.data
    if data.type not in ("PERSP", "ORTHO"):
        raise CaptureError(f"camera '{cam_obj.name}' is {data.type}: only perspective and "
                           "orthographic cameras can be recorded")
    ortho = data.type == "ORTHO"
    w, h = render_size(scene)
    frame = data.view_frame(scene=scene)
    xs, ys = [v.x for v in frame], [v.y for v in frame]
    xmin, xmax, ymin, ymax = min(xs), max(xs), min(ys), max(ys)
    depth = 1.0 if ortho else -frame[0].z
    fx, fy = w * depth / (xmax - xmin), h * depth / (ymax - ymin)
    cx, cy = -w * xmin / (xmax - xmin), h * ymax / (ymax - ymin)
    m = clip_from @ cam_obj.matrix_world.normalized()
    sigma = m.to_3x3().col[0].length  # clip units per Blender unit
    rot = m.to_3x3() * (1.0 / sigma)
    rows = [[rot[i][0], rot[i][1], rot[i][2], m[i][3]] for i in range(3)] + [[0.0, 0.0, 0.0, 1.0]]
    out = {"world_from_camera": [float(v) for row in rows for v in row],
           "intrinsics": {"fx": fx / sigma if ortho else fx, "fy": fy / sigma if ortho else fy,
                          "cx": cx, "cy": cy},
           "resolution": [w, h]}
    if ortho:
        out["projection"] = "orthographic"
    return out


def to_pixels(scene, cam_obj, world_points) -> list:
    """Blender's own projection of world points into the render's pixels (top-left origin)."""
    w, h = render_size(scene)
    out = []
    for p in world_points:
        v = world_to_camera_view(scene, cam_obj, p)
        if cam_obj.data.type == "PERSP" and v.z <= 0:
            raise CaptureError(f"the stroke passes behind camera '{cam_obj.name}'")
        out.append([float(v.x * w), float((1.0 - v.y) * h)])
    return out


# ------------------------------------------------------------------ strokes

def _frame_at(layer, scene_frame: int):
    frames = [f for f in layer.frames if f.frame_number <= scene_frame]
    return max(frames, key=lambda f: f.frame_number) if frames else None


def _layer_name(layer) -> str:
    return getattr(layer, "info", None) or getattr(layer, "name", "?")


def _last_stroke(layer, scene_frame: int, what: str):
    """The last stroke of the layer's frame shown at scene_frame (legacy Grease Pencil and
    annotations: frame.strokes; Grease Pencil v3 of Blender 4.3+: frame.drawing.strokes)."""
    if layer is None:
        raise CaptureError(f"the {what} has no active layer")
    frame = _frame_at(layer, scene_frame)
    holder = getattr(frame, "drawing", frame) if frame is not None else None
    strokes = getattr(holder, "strokes", None)
    if strokes is None or not len(strokes):
        raise CaptureError(f"no {what} stroke on layer '{_layer_name(layer)}' at frame "
                           f"{scene_frame}: draw one first")
    return strokes[len(strokes) - 1]


def scene_annotations(scene):
    """The scene's annotation data (scene.annotation in Blender 5.0, grease_pencil before)."""
    if hasattr(scene, "annotation"):
        return scene.annotation
    return scene.grease_pencil


def _active_annotation_layer(gpd):
    """The active annotation layer (Blender 4.3+ has no layers.active, only its index)."""
    layers = gpd.layers
    active = getattr(layers, "active", None)
    if active is None and 0 <= getattr(layers, "active_index", -1) < len(layers):
        active = layers[layers.active_index]
    return active


def grease_pencil_object(context):
    obj = context.active_object
    if obj is not None and obj.type in ("GPENCIL", "GREASEPENCIL"):
        return obj
    found = [o for o in context.scene.objects if o.type in ("GPENCIL", "GREASEPENCIL")]
    if len(found) != 1:
        raise CaptureError("make the Grease Pencil object you drew in the active object "
                           f"({len(found)} in the scene)")
    return found[0]


def stroke_world_points(context, source: str) -> list:
    """World points of the last stroke drawn (in drawing order) on the active layer at the
    current frame: of the Grease Pencil object, or of the scene's annotations."""
    scene = context.scene
    f = scene.frame_current
    if source == "ANNOTATION":
        gpd = scene_annotations(scene)
        if gpd is None:
            raise CaptureError("the scene has no annotations: draw one with the Annotate tool")
        stroke = _last_stroke(_active_annotation_layer(gpd), f, "annotation")
        # Blender 4.3+ no longer shows a stroke's display_mode: the tool's placement stands in
        mode = getattr(stroke, "display_mode", None)
        placement = getattr(scene.tool_settings, "annotation_stroke_placement_view3d", "")
        if mode not in (None, "3DSPACE") or (mode is None and placement == "VIEW"):
            raise CaptureError("this annotation was drawn in view space: set the Annotate "
                               "tool's placement to 3D Cursor or Surface and draw again")
        return [p.co.copy() for p in stroke.points]
    obj = grease_pencil_object(context)
    layer = obj.data.layers.active
    if layer is not None and getattr(layer, "parent", None) is not None:
        raise CaptureError(f"layer '{_layer_name(layer)}' is parented to an object: "
                           "unparent it")
    if obj.type == "GREASEPENCIL":  # Blender 4.3+: Grease Pencil v3 (layer space positions)
        stroke = _last_stroke(layer, f, "Grease Pencil")
        try:
            to_world = obj.matrix_world @ layer.matrix_local
            return [to_world @ Vector(p.position) for p in stroke.points]
        except AttributeError as exc:
            raise CaptureError(f"this Blender's Grease Pencil API is not supported ({exc}): "
                               "draw an annotation instead") from None
    stroke = _last_stroke(layer, f, "Grease Pencil")
    to_world = obj.matrix_world @ layer.matrix_layer
    return [to_world @ p.co for p in stroke.points]


# ------------------------------------------------------------------ records

def bone_selected(arm, bone) -> bool:
    """Whether a bone is selected (Blender 5.0 keeps selection on the pose bone)."""
    if hasattr(bone, "select"):
        return bool(bone.select)
    pose_bone = arm.pose.bones.get(bone.name)
    return bool(pose_bone is not None and pose_bone.select)


def selected_joints(arm, names: dict) -> list:
    """Selected bones as joint names, shallowest first (file order among equals)."""
    bones = list(arm.data.bones)
    chosen = [b for b in bones if bone_selected(arm, b)]
    if not chosen:
        raise CaptureError(f"select the bones to edit on armature '{arm.name}' (pose mode)")
    order = {b.name: i for i, b in enumerate(bones)}
    chosen.sort(key=lambda b: (len(b.parent_recursive), order[b.name]))
    return [names[b.name] for b in chosen]


def edit_fields(st, joints: list, frame_start: int, names: dict) -> dict:
    """The spec fields of the panel's choices."""
    if st.selection == "CHAIN":
        if len(joints) > 2:
            raise CaptureError(f"{len(joints)} bones selected: a chain takes 1 or 2 (its ends); "
                               "use Average or Relational for a set")
        select = joints
    else:
        if len(joints) < 2:
            raise CaptureError("an average or relational selection takes 2 or more bones")
        select = {st.selection.lower(): joints}
    space = {}
    if st.space == "LOCAL":
        if st.local_joint not in names:
            raise CaptureError(f"pick the local space's frame bone (got '{st.local_joint}')")
        space["local"] = names[st.local_joint]
    if st.dynamic > 0:
        space["dynamic"] = float(st.dynamic)
    fields = {"select": select, "space": space or "global"}
    if st.target == "JOINT_PATH":
        joint = names.get(st.target_joint) if st.target_joint else joints[-1]
        if joint is None:
            raise CaptureError(f"no bone '{st.target_joint}' for the joint path")
        fields["target"] = {"joint_path": joint}
    else:
        fields["target"] = st.target.lower()
    if st.range_mode == "FRAMES":
        first, last = st.range_first - frame_start, st.range_last - frame_start
        if first < 0 or last <= first:
            raise CaptureError(f"range {st.range_first}-{st.range_last} (scene frames) must "
                               f"start at or after frame {frame_start} and end after it starts")
        fields["range"] = [first, last]
    else:
        fields["range"] = "auto"
    options = {"level": int(st.level), "weight": float(st.weight),
               "radius_px": float(st.radius_px), "sigma_s": float(st.sigma_s)}
    if st.radius_px <= 0:  # 0: the brush's default radius
        del options["radius_px"]
    fields["brush"] = {st.brush.lower(): {o: options[o] for o in brush_options(st.brush)
                                          if o in options}}
    return fields


def brush_options(brush: str) -> tuple:
    """The options the panel sets for a brush (its enum identifier), as brushes.py lists."""
    for name, _, options in brushes.BRUSHES:
        if name.upper() == brush:
            return options
    raise CaptureError(f"brush '{brush}' is not one this add-on knows (re-install it)")


def armature_of(context):
    arm = context.scene.sketchimo.armature
    if arm is None and context.active_object is not None \
            and context.active_object.type == "ARMATURE":
        arm = context.active_object
    if arm is None or arm.type != "ARMATURE":
        raise CaptureError("pick the BVH armature in the sketchimo panel")
    return arm


def read_records(create: bool = False) -> list:
    text = bpy.data.texts.get(RECORDS_TEXT)
    if text is None:
        return []
    body = text.as_string().strip()
    if not body:
        return []
    try:
        records = json.loads(body)
    except json.JSONDecodeError as exc:
        raise CaptureError(f"text '{RECORDS_TEXT}' is not valid JSON ({exc})") from None
    if not isinstance(records, list):
        raise CaptureError(f"text '{RECORDS_TEXT}' must hold a JSON list of edits")
    return records


def write_records(records: list) -> None:
    text = bpy.data.texts.get(RECORDS_TEXT) or bpy.data.texts.new(RECORDS_TEXT)
    text.from_string(json.dumps(records, indent=1) + "\n")


def record_edit(context) -> dict:
    """Record one edit from the scene: camera, t_c, selection, options and the last stroke;
    stored (appended) in the .blend's text RECORDS_TEXT. Returns the record."""
    scene = context.scene
    st = scene.sketchimo
    arm = armature_of(context)
    opts = import_options(arm)
    frame_start = opts["frame_start"]
    t_c = scene.frame_current - frame_start
    if t_c < 0:
        raise CaptureError(f"scene frame {scene.frame_current} is before the clip's first "
                           f"frame {frame_start}")
    names = joint_names(arm, opts["filepath"])
    joints = selected_joints(arm, names)
    cam = scene.camera
    clip_from = clip_from_world(arm, opts)
    camera = camera_spec(scene, cam, clip_from)
    world = stroke_world_points(context, st.stroke_source)
    if len(world) < 2:
        raise CaptureError("the stroke has fewer than 2 points")
    stroke = to_pixels(scene, cam, world)
    edit = {"camera": cam.name, "frame": t_c, **edit_fields(st, joints, frame_start, names),
            "stroke": stroke}
    record = {"armature": arm.name, "scene_frame": scene.frame_current, "camera": camera,
              "import": opts, "edit": edit}
    records = read_records()
    records.append(record)
    write_records(records)
    return record


def _camera_name(cameras: dict, name: str, camera: dict, scene_frame: int) -> str:
    """The record's camera name, made unique when the same camera moved between records."""
    for candidate in (name, f"{name}_f{scene_frame}"):
        if cameras.get(candidate) in (None, camera):
            return candidate
    i = 2
    while f"{name}_{i}" in cameras and cameras[f"{name}_{i}"] != camera:
        i += 1
    return f"{name}_{i}"


def spec_document(records: list, armature: str = "") -> dict:
    """The stroke spec (as a dict) of the recorded edits of one armature."""
    if armature:
        records = [r for r in records if r["armature"] == armature]
        if not records:
            raise CaptureError(f"no edits recorded on armature '{armature}'")
    if not records:
        raise CaptureError("no edits recorded: press Record edit first")
    arms = sorted({r["armature"] for r in records})
    if len(arms) > 1:
        raise CaptureError(f"edits are recorded on {len(arms)} armatures ({', '.join(arms)}): "
                           "export one (--armature NAME)")
    opts = records[0]["import"]
    cameras, edits = {}, []
    for r in records:
        name = _camera_name(cameras, r["edit"]["camera"], r["camera"], r["scene_frame"])
        cameras[name] = r["camera"]
        edits.append({**r["edit"], "camera": name})
    capture = {"tool": "blender", "version": bpy.app.version_string,
               "source": bpy.data.filepath or "(unsaved)", "armature": arms[0]}
    if opts.get("filepath"):
        capture["clip"] = opts["filepath"]
        if os.path.isfile(opts["filepath"]):
            capture["clip_sha256"] = file_sha256(opts["filepath"])
    capture["import"] = {k: opts[k] for k in ("axis_forward", "axis_up", "global_scale")}
    capture["frame_offset"] = opts["frame_start"]
    return {"sketchimo": 1, "capture": capture, "cameras": cameras, "edits": edits}


# ------------------------------------------------------------------ apply an edited clip

def rotate_mode_of(arm) -> str:
    """The importer's rotate_mode that gives the armature's pose bones their rotation mode."""
    modes = {pb.rotation_mode for pb in arm.pose.bones}
    if len(modes) == 1 and next(iter(modes)) in ROTATE_MODES:
        return next(iter(modes))
    return "NATIVE"


def apply_edited_clip(context, arm, filepath: str):
    """Import an edited BVH with the armature's import settings and give its motion to the
    armature as a new action (the previous one is kept, with a fake user). Returns it."""
    opts = import_options(arm)
    before = set(bpy.data.objects)
    before_arm = set(bpy.data.armatures)
    result = bpy.ops.import_anim.bvh(
        filepath=filepath, target="ARMATURE", global_scale=opts["global_scale"],
        frame_start=opts["frame_start"], axis_forward=opts["axis_forward"],
        axis_up=opts["axis_up"], rotate_mode=rotate_mode_of(arm), use_fps_scale=False,
        update_scene_fps=False, update_scene_duration=False)
    if result != {"FINISHED"}:
        raise CaptureError(f"Blender's BVH importer failed on {filepath}")
    new_objects = [o for o in bpy.data.objects if o not in before]
    temp = next((o for o in new_objects if o.type == "ARMATURE"), None)
    try:
        if temp is None or temp.animation_data is None or temp.animation_data.action is None:
            raise CaptureError(f"{filepath} gave no animated armature")
        ours = {b.name for b in arm.data.bones}
        theirs = {b.name for b in temp.data.bones}
        if ours != theirs:
            missing = sorted(ours ^ theirs)[:3]
            raise CaptureError(f"{os.path.basename(filepath)} has other joints than armature "
                               f"'{arm.name}' (e.g. {', '.join(missing)})")
        action = temp.animation_data.action
        temp.animation_data.action = None
        action.name = f"{arm.name}_edited"
        action.use_fake_user = True
        if arm.animation_data is None:
            arm.animation_data_create()
        old = arm.animation_data.action
        if old is not None:
            old.use_fake_user = True
            if "sketchimo_original_action" not in arm:
                arm["sketchimo_original_action"] = old.name
        assign_action(arm, action)
        arm["sketchimo_edited_action"] = action.name
        return action
    finally:
        for obj in new_objects:
            bpy.data.objects.remove(obj, do_unlink=True)
        for data in [a for a in bpy.data.armatures if a not in before_arm]:
            if data.users == 0:
                bpy.data.armatures.remove(data)


def assign_action(obj, action) -> None:
    """Make the object play the action. Blender 4.4+ actions have slots: an action imported
    onto another object keeps its slot unassigned here, so the first suitable one is given."""
    adt = obj.animation_data
    adt.action = action
    if getattr(action, "slots", None) is not None and adt.action_slot is None:
        suitable = list(adt.action_suitable_slots) or list(action.slots)
        if not suitable:
            raise CaptureError(f"action '{action.name}' has no slot to animate '{obj.name}'")
        adt.action_slot = suitable[0]


def toggle_action(arm) -> str:
    """Swap the armature between its original and its edited action; returns the one shown."""
    names = [arm.get("sketchimo_original_action"), arm.get("sketchimo_edited_action")]
    actions = [bpy.data.actions.get(n) if n else None for n in names]
    if None in actions:
        raise CaptureError("apply an edited clip first")
    current = arm.animation_data.action if arm.animation_data else None
    shown = actions[0] if current == actions[1] else actions[1]
    assign_action(arm, shown)
    return shown.name
