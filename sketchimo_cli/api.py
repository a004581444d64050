"""The importable Python API: everything the CLI does, callable from a TD's script."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np

from .errors import InputError
from .fileio import atomic_write_text
from .motion.bvh import read_bvh, write_bvh
from .motion.frames import parse_frame_spec
from .motion.kinematics import joint_positions
from .motion.motion import Motion

__all__ = ["load_motion", "save_motion", "clip_info", "positions", "format_positions",
           "check_output_path"]


def load_motion(path: str | os.PathLike, lenient: bool = False) -> Motion:
    """Read a BVH clip (see motion.bvh for what is accepted)."""
    return read_bvh(path, lenient=lenient)


def check_output_path(output: str | os.PathLike, inputs: list[str | os.PathLike],
                      overwrite: bool = False) -> None:
    """Refuse to write over an input (unless asked) or into a folder that does not exist."""
    out = Path(output)
    for src in inputs:
        if not overwrite and out.exists() and Path(src).exists() and out.samefile(src):
            raise InputError(str(output), "output would overwrite an input (use --overwrite "
                             "to allow it)")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(str(output), f"output folder '{parent}' does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(str(output), f"output folder '{parent}' is not writable")


def save_motion(motion: Motion, path: str | os.PathLike) -> None:
    """Write a clip atomically; unchanged values keep their original text."""
    write_bvh(motion, path)


def clip_info(motion: Motion, source: str = "") -> dict:
    """A summary of a clip: joint tree, channels and orders, frame count, fps, size, units."""
    sk = motion.skeleton
    joints = []
    for j, joint in enumerate(sk.joints):
        joints.append({
            "name": joint.name,
            "parent": sk.names[joint.parent] if joint.parent >= 0 else None,
            "channels": list(joint.channels),
            "rotation_order": joint.rotation_order,
            "offset": [float(v) for v in joint.offset],
            "end_sites": len(joint.end_sites),
            "depth": len(sk.ancestors(j)),
        })
    return {
        "file": source,
        "joints": joints,
        "num_joints": len(sk),
        "num_channels": sk.num_channels,
        "frames": motion.num_frames,
        "frame_time": motion.frame_time,
        "fps": motion.fps,
        "height": sk.height(),
        "units_guess": sk.units_guess(),
        "warnings": list(motion.warnings),
    }


def positions(motion: Motion, frames: str | None = None,
              joints: list[str] | None = None) -> dict:
    """World positions of joints on frames, in the file's own axes and units.

    `frames` is a spec like "0-99,120" (0-based); `joints` a list of names (all when None).
    """
    sk = motion.skeleton
    try:
        frame_idx = parse_frame_spec(frames, motion.num_frames)
    except ValueError as exc:
        raise InputError("--frames", str(exc)) from None
    names = joints if joints else list(sk.names)
    for name in names:
        if name not in sk.index:
            raise InputError("--joints", f"no joint named '{name}'")
    idx = [sk.index[n] for n in names]
    pos = joint_positions(sk, motion.values[frame_idx])[:, idx]
    return {
        "joints": names,
        "parents": [sk.names[p] if p >= 0 else None for p in sk.parents[idx]],
        "frames": [int(f) for f in frame_idx],
        "frame_time": motion.frame_time,
        "positions": pos.tolist(),
    }


def format_positions(result: dict, fmt: str) -> str:
    """The positions as JSON or as long-form CSV (frame, joint, x, y, z)."""
    if fmt == "json":
        return json.dumps(result) + "\n"
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["frame", "joint", "x", "y", "z"])
    pos = np.asarray(result["positions"])
    for k, frame in enumerate(result["frames"]):
        for j, name in enumerate(result["joints"]):
            writer.writerow([frame, name, *(repr(float(v)) for v in pos[k, j])])
    return buf.getvalue()


def write_text_output(text: str, output: str | os.PathLike) -> None:
    """Write a report or export atomically."""
    atomic_write_text(output, text)
