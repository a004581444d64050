"""Headless Blender, test side of the add-on (tests/test_capture_blender.py).

    blender -b --factory-startup --python-exit-code 1 -P capture_scene.py -- \
        record ADDON.zip CLIP.bvh OUT.blend OUT.json
    blender -b --factory-startup SCENE.blend --python-exit-code 1 -P capture_scene.py -- \
        apply ADDON.zip EDITED.bvh OUT.json FRAMES

record: installs and enables the add-on zip (into BLENDER_USER_SCRIPTS), imports the clip with
its Import BVH operator (forward -Z, up Y, scale 0.01: Blender's default axes, cm to m), makes
a perspective camera (lens shift, 1.3 pixel aspect, 80% resolution) and an orthographic one,
moves and turns the armature object with its cameras,
draws one Grease Pencil stroke per camera (legacy Grease Pencil before Blender 4.3, v3 from
4.3 on, with a layer transform) over a wrist's path displaced upwards by
DISPLACE_OF_HEIGHT x height (sin^2 over the range), records both edits with the add-on's
operator and saves the .blend. OUT.json: the displaced points in clip space and the strokes.
apply: runs the add-on's Apply edited clip (and Original / edited there and back) and writes
the armature's joint world positions in clip space on FRAMES, in blender_positions.py's JSON
form.

Debian's Blender 3.4 BVH importer opens files with mode 'rU', which Python 3.11 rejects; here
(tests only) its module's `open` drops the 'U'.
"""

import json
import math
import os
import sys

import bpy
import io_anim_bvh.import_bvh as import_bvh
from bpy_extras.object_utils import world_to_camera_view
from bpy_extras.view3d_utils import location_3d_to_region_2d
from mathutils import Euler, Matrix, Vector

# (camera, selected chain, t_c, range): scene frames (BVH frame f is scene frame f + 1)
EDITS = (("Persp", ("LeftShoulder", "LeftWrist"), 346, (331, 361)),
         ("Ortho", ("RightShoulder", "RightWrist"), 376, (361, 391)))
DISPLACE_OF_HEIGHT = 0.04
# Grease Pencil objects: v3 in Blender 4.3+ (bpy.data.grease_pencils_v3 in 4.3-4.5, renamed
# grease_pencils in 5.0 with annotations apart); annotations stay legacy data.
GP_V3 = bpy.app.version >= (4, 3, 0)
GP_DATA = getattr(bpy.data, "grease_pencils_v3", bpy.data.grease_pencils) if GP_V3 \
    else bpy.data.grease_pencils
ANNOTATIONS = bpy.data.annotations if hasattr(bpy.data, "annotations") \
    else bpy.data.grease_pencils
SCALE = 0.01


def _open_without_u(file, mode="r", *args, **kwargs):
    return open(file, mode.replace("U", ""), *args, **kwargs)


import_bvh.open = _open_without_u


def draw_stroke(gp, layer, frame, world) -> None:
    """A stroke through the world points on the layer's frame (legacy or v3 Grease Pencil)."""
    if GP_V3:
        frame.drawing.add_strokes([len(world)])
        stroke = frame.drawing.strokes[len(frame.drawing.strokes) - 1]
        local = (gp.matrix_world @ layer.matrix_local).inverted()
        for point, p in zip(stroke.points, world):
            point.position = local @ p
        return
    stroke = frame.strokes.new()
    stroke.points.add(len(world))
    local = gp.matrix_world.inverted()
    for point, p in zip(stroke.points, world):
        point.co = local @ p


def draw_annotation(scene, layer, world) -> bool:
    """The world points as an annotation stroke on the layer at the current frame. Before
    Blender 4.3 the points are set exactly (True); 4.3+ has no Python API for annotation
    strokes, so Blender's Annotate tool draws them in the 3D view (3D Cursor placement: the
    points land on the view plane through the cursor; False)."""
    frame = layer.frames.new(scene.frame_current)
    if hasattr(frame.strokes, "new"):
        note = frame.strokes.new()
        note.display_mode = "3DSPACE"
        note.points.add(len(world))
        for point, p in zip(note.points, world):
            point.co = p
        return True
    screen = bpy.data.screens["Layout"]
    area = next(a for a in screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    rv3d = area.spaces.active.region_3d
    scene.tool_settings.annotation_stroke_placement_view3d = "CURSOR"
    scene.cursor.location = world[len(world) // 2]
    mouse = [location_3d_to_region_2d(region, rv3d, p) for p in world]
    assert all(m is not None for m in mouse), "the stroke is behind the 3D view"
    keys = set(bpy.types.OperatorStrokeElement.bl_rna.properties.keys())  # 4.3: pen_flip
    stroke = [{k: v for k, v in {
        "name": "", "mouse": tuple(m), "mouse_event": tuple(m), "location": (0, 0, 0),
        "pressure": 1.0, "size": 0, "pen_flip": False, "x_tilt": 0, "y_tilt": 0,
        "time": 0.01 * i, "is_start": i == 0}.items() if k in keys}
        for i, m in enumerate(mouse)]
    with bpy.context.temp_override(screen=screen, area=area, region=region,
                                   space_data=area.spaces.active):
        result = bpy.ops.gpencil.annotate(mode="DRAW", stroke=stroke, wait_for_input=False)
    assert result == {"FINISHED"}, result
    return False


def enable_addon(zip_path):
    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module="sketchimo_blender")
    import sketchimo_blender.core as core
    return core


def clear_scene():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)


def look_at(obj, target):
    direction = Vector(target) - obj.location
    obj.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()


def joint_world(arm, name, frame):
    bpy.context.scene.frame_set(frame)
    return arm.matrix_world @ arm.pose.bones[name].head


def record(zip_path, clip, out_blend, out_json):
    core = enable_addon(zip_path)
    clear_scene()
    scene = bpy.context.scene
    result = bpy.ops.sketchimo.import_bvh(filepath=clip, axis_forward="-Z", axis_up="Y",
                                          global_scale=SCALE, frame_start=1)
    assert result == {"FINISHED"}, result
    arm = scene.sketchimo.armature
    scene.render.resolution_x, scene.render.resolution_y = 1600, 900
    scene.render.resolution_percentage = 80
    scene.render.pixel_aspect_x, scene.render.pixel_aspect_y = 1.3, 1.0
    hips = joint_world(arm, "Hips", EDITS[0][2])
    height = 167.26 * SCALE

    persp = bpy.data.objects.new("Persp", bpy.data.cameras.new("Persp"))
    persp.data.lens, persp.data.shift_x, persp.data.shift_y = 35.0, 0.08, -0.04
    persp.location = hips + Vector((2.2, -3.0, 0.4))
    look_at(persp, hips)
    ortho = bpy.data.objects.new("Ortho", bpy.data.cameras.new("Ortho"))
    ortho.data.type, ortho.data.ortho_scale = "ORTHO", 2.6
    ortho.data.shift_x = -0.05
    ortho.location = hips + Vector((-4.0, 0.3, 0.2))
    look_at(ortho, hips)
    for cam in (persp, ortho):
        scene.collection.objects.link(cam)
    # The artist then moved and turned the armature and its cameras together: the views (and
    # so the strokes) stay the same, the cameras must still come out in clip space.
    bpy.context.view_layer.update()
    moved = Matrix.Translation((0.4, -0.25, 0.05)) @ Matrix.Rotation(0.35, 4, "Z")
    for obj in (arm, persp, ortho):
        obj.matrix_world = moved @ obj.matrix_world
    bpy.context.view_layer.update()

    gp_data = GP_DATA.new("Sketch")
    gp = bpy.data.objects.new("Sketch", gp_data)
    gp.location, gp.rotation_euler = Vector((0.3, -0.2, 0.1)), Euler((0.1, 0.2, -0.3))
    scene.collection.objects.link(gp)
    layer = gp_data.layers.new("strokes", set_active=True)
    if GP_V3:  # a layer transform too (Grease Pencil v3: through the layer's matrix_local)
        layer.translation, layer.rotation = (0.05, -0.1, 0.02), (0.2, -0.1, 0.3)
        layer.scale = (1.2, 1.2, 1.2)
    bpy.context.view_layer.objects.active = gp
    bpy.context.view_layer.update()

    st = scene.sketchimo
    st.selection, st.target, st.target_joint = "CHAIN", "JOINT_PATH", ""
    st.range_mode, st.brush, st.stroke_source = "FRAMES", "LINE", "GPENCIL"
    clip_from = core.clip_from_world(arm, core.import_options(arm))
    out = {"edits": []}
    for cam_name, chain, t_c, (first, last) in EDITS:
        cam = bpy.data.objects[cam_name]
        gp_frame = layer.frames.new(t_c)
        st.range_first, st.range_last = first, last
        frames = range(first, last + 1)
        bump = [math.sin(math.pi * (f - first) / (last - first)) ** 2 for f in frames]
        world = [joint_world(arm, chain[1], f) + Vector((0, 0, DISPLACE_OF_HEIGHT * height * b))
                 for f, b in zip(frames, bump)]
        scene.frame_set(t_c)
        draw_stroke(gp, layer, gp_frame, world)
        scene.camera = cam
        for bone in arm.data.bones:  # Blender 5.0: selection is the pose bone's
            owner = bone if hasattr(bone, "select") else arm.pose.bones[bone.name]
            owner.select = bone.name in chain
        result = bpy.ops.sketchimo.record_edit()
        assert result == {"FINISHED"}, result
        rec = core.read_records()[-1]
        out["edits"].append({"camera": cam.name, "target": chain[1],
                             "displaced_clip": [list(clip_from @ p) for p in world],
                             "stroke": rec["edit"]["stroke"]})
    # The same last stroke as an annotation (world space) records the same pixels; Remove
    # last forgets it again.
    scene.frame_set(EDITS[1][2])
    notes = ANNOTATIONS.new("Annotations")
    setattr(scene, "annotation" if hasattr(scene, "annotation") else "grease_pencil", notes)
    layer = notes.layers.new("Note", set_active=True)
    exact = draw_annotation(scene, layer, world)
    st.stroke_source = "ANNOTATION"
    assert bpy.ops.sketchimo.record_edit() == {"FINISHED"}
    out["annotation_stroke"] = core.read_records()[-1]["edit"]["stroke"]
    out["annotation_exact"] = exact
    # Blender's own projection of the annotation's points (read back here) into the camera
    stroke = layer.frames[len(layer.frames) - 1].strokes[-1]
    w, h = core.render_size(scene)
    views = [world_to_camera_view(scene, scene.camera, p.co) for p in stroke.points]
    out["annotation_blender_px"] = [[v.x * w, (1.0 - v.y) * h] for v in views]
    assert bpy.ops.sketchimo.remove_last_edit() == {"FINISHED"}
    assert len(core.read_records()) == len(EDITS)
    st.stroke_source = "GPENCIL"
    # every brush the add-on lists (generated from the registry) records its own form
    from sketchimo_blender import brushes
    out["brush_forms"] = {}
    for name, _, _ in brushes.BRUSHES:
        st.brush = name.upper()
        assert bpy.ops.sketchimo.record_edit() == {"FINISHED"}
        out["brush_forms"][name] = core.read_records()[-1]["edit"]["brush"]
        assert bpy.ops.sketchimo.remove_last_edit() == {"FINISHED"}
    st.brush = "LINE"
    bpy.ops.wm.save_as_mainfile(filepath=out_blend)
    # Export spec from inside Blender (the add-on's own YAML writer)
    exported = os.path.join(os.path.dirname(out_json), "exported_in_blender.yaml")
    assert bpy.ops.sketchimo.export_spec(filepath=exported) == {"FINISHED"}
    with open(out_json, "w", encoding="utf-8") as fh:
        json.dump(out, fh)


def apply(zip_path, edited, out_json, frames):
    core = enable_addon(zip_path)
    scene = bpy.context.scene
    arm = scene.sketchimo.armature
    objects = sorted(o.name for o in bpy.data.objects)
    result = bpy.ops.sketchimo.apply_edited_clip(filepath=edited)
    assert result == {"FINISHED"}, result
    assert sorted(o.name for o in bpy.data.objects) == objects, "the import left objects"
    # Original / edited swaps the actions (4.4+: each with a slot that animates the armature)
    edited_action = arm.animation_data.action
    for shown in (arm["sketchimo_original_action"], edited_action.name):
        assert bpy.ops.sketchimo.toggle_action() == {"FINISHED"}
        assert arm.animation_data.action.name == shown, arm.animation_data.action.name
        assert getattr(arm.animation_data, "action_slot", True) is not None, shown
    clip_from = core.clip_from_world(arm, core.import_options(arm))
    names = core.bvh_joint_names(edited)
    frame_list = [int(f) for f in frames.split(",")]
    positions = []
    for f in frame_list:
        scene.frame_set(f + core.import_options(arm)["frame_start"])
        positions.append([list(clip_from @ (arm.matrix_world @ arm.pose.bones[n].head))
                          for n in names])
    with open(out_json, "w", encoding="utf-8") as fh:
        json.dump({"joints": names, "frames": frame_list, "positions": positions,
                   "action": arm.animation_data.action.name,
                   "original": arm.get("sketchimo_original_action")}, fh)


def main():
    args = sys.argv[sys.argv.index("--") + 1:]
    if args[0] == "record":
        record(*args[1:5])
    elif args[0] == "apply":
        apply(*args[1:5])
    else:
        raise SystemExit(f"unknown mode {args[0]}")
    sys.stdout.flush()
    os._exit(0)


main()
