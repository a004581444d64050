"""Blender reference oracle: world positions of every BVH joint, computed by Blender.

Why: Blender's bundled BVH importer (io_anim_bvh) is an independent, widely used
implementation of BVH semantics (channel orders, OFFSET vs position channels, End Sites,
zero-length joints).  Evaluating its armature gives reference joint positions against which
``sketchimo positions`` is checked (see ``tests/test_blender_reference.py``).

What: run headless as

    blender -b --python-exit-code 1 -P blender_positions.py -- IN.bvh OUT.json [--frames 0,5,10]

It empties the scene, imports IN.bvh as an armature with no axis change (forward Y, up Z is
Blender's own frame, so the file's axes and units are kept) and quaternion rotations, then for
each requested 0-based BVH frame sets the scene frame and records every pose bone's head in
world space.  ``--frames`` takes comma-separated indices and inclusive ranges (``0-2,10``);
without it every frame is written.  OUT.json is

    {"joints": [joint names in BVH file order], "frames": [...],
     "positions": [[[x, y, z] for each joint] for each frame]}

Notes on Debian's Blender 3.4 importer, checked against its source:
- BVH frame i is keyed on scene frame ``frame_start + i`` (the importer's ``frame_start``
  option, 1 here); this script checks that against the imported action's frame range.
- Its reader opens the file with mode 'rU', which Python 3.11 rejects; the module's ``open`` is
  wrapped here so that 'rU' becomes 'r' (universal newlines are the default anyway).
- Bones are created in file order and named after the joints.  Blender caps names at 63 bytes
  and the importer joins a name containing spaces with underscores; the names written are the
  file's, and a bone whose name differs only that way is accepted (a warning is printed).
- Joint names are keys of a dict in the importer, so a file with repeated joint names cannot be
  represented; this script then fails rather than write a wrong mapping.
"""

import json
import sys
from pathlib import Path

import bpy
import io_anim_bvh.import_bvh as import_bvh

FRAME_START = 1
MAX_NAME_BYTES = 63


def _open_without_u(file, mode="r", *args, **kwargs):
    """``open`` for the importer module: drop the 'U' mode flag that Python 3.11 rejects."""
    return open(file, mode.replace("U", ""), *args, **kwargs)


def parse_args(argv):
    """Return (bvh path, json path, frame spec or None) from the arguments after ``--``."""
    args = argv[argv.index("--") + 1 :] if "--" in argv else []
    frames = None
    if "--frames" in args:
        i = args.index("--frames")
        if i + 1 >= len(args):
            raise SystemExit("--frames needs a value, e.g. --frames 0,5,10")
        frames = args[i + 1]
        del args[i : i + 2]
    if len(args) != 2:
        raise SystemExit("usage: ... -- IN.bvh OUT.json [--frames 0,5,10]")
    return Path(args[0]), Path(args[1]), frames


def parse_frames(spec, count):
    """Expand '0,5,10-12' into a list of 0-based frame indices, each checked against count."""
    if spec is None:
        return list(range(count))
    frames = []
    for part in spec.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            lo, hi = (int(x) for x in part.split("-", 1))
            frames.extend(range(lo, hi + 1))
        else:
            frames.append(int(part))
    for f in frames:
        if not 0 <= f < count:
            raise SystemExit(f"frame {f} out of range 0..{count - 1}")
    return frames


def bvh_joint_names(path):
    """Names of the ROOT/JOINT entries of a BVH file, in file order (End Sites excluded)."""
    names = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            words = line.split(None, 1)
            if len(words) == 2 and words[0].upper() in ("ROOT", "JOINT"):
                names.append(words[1].strip())
            elif words and words[0].upper() == "MOTION":
                break
    return names


def blender_name(name):
    """The name the importer gives a bone for a BVH joint name (spaces joined, 63-byte cap)."""
    joined = "_".join(name.split())
    raw = joined.encode("utf-8")[:MAX_NAME_BYTES]
    return raw.decode("utf-8", errors="ignore")


def clear_scene():
    """Remove every object and the data blocks they used, so the import stands alone."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for coll in (
        bpy.data.meshes,
        bpy.data.armatures,
        bpy.data.actions,
        bpy.data.cameras,
        bpy.data.lights,
    ):
        for block in list(coll):
            coll.remove(block)


def import_bvh_file(path):
    """Import the BVH as an armature (no axis change, unit scale); return the armature object."""
    import_bvh.open = _open_without_u
    result = bpy.ops.import_anim.bvh(
        filepath=str(path),
        target="ARMATURE",
        global_scale=1.0,
        frame_start=FRAME_START,
        axis_forward="Y",
        axis_up="Z",
        rotate_mode="QUATERNION",
        use_fps_scale=False,
        update_scene_fps=False,
        update_scene_duration=True,
    )
    if result != {"FINISHED"}:
        raise SystemExit(f"BVH import failed: {result}")
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    if len(arms) != 1:
        raise SystemExit(f"expected one armature after import, found {len(arms)}")
    return arms[0]


def main():
    bvh_path, out_path, frame_spec = parse_args(sys.argv)
    joints = bvh_joint_names(bvh_path)
    if len(set(joints)) != len(joints):
        raise SystemExit("repeated joint names: the Blender importer merges them")

    clear_scene()
    arm = import_bvh_file(bvh_path)
    pose_bones = list(arm.pose.bones)
    if len(pose_bones) != len(joints):
        raise SystemExit(f"{len(joints)} joints in the file but {len(pose_bones)} bones")
    for joint, bone in zip(joints, pose_bones, strict=True):
        if bone.name != joint:
            if bone.name != blender_name(joint):
                raise SystemExit(f"bone {bone.name!r} does not match joint {joint!r}")
            print(f"warning: joint {joint!r} is bone {bone.name!r} in Blender")

    action = arm.animation_data.action
    first_key, last_key = action.frame_range
    count = int(round(last_key - first_key)) + 1
    if int(round(first_key)) != FRAME_START:
        raise SystemExit(f"first key on scene frame {first_key}, expected {FRAME_START}")
    frames = parse_frames(frame_spec, count)

    scene = bpy.context.scene
    world = arm.matrix_world
    positions = []
    for f in frames:
        scene.frame_set(FRAME_START + f)
        positions.append([list(world @ pb.head) for pb in pose_bones])

    out_path.parent.mkdir(parents=True, exist_ok=True)
    with open(out_path, "w", encoding="utf-8") as fh:
        json.dump({"joints": joints, "frames": frames, "positions": positions}, fh)
    print(f"wrote {out_path}: {len(joints)} joints x {len(frames)} frames")


if __name__ == "__main__":
    main()
