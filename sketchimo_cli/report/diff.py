"""Regression comparison of two clips of the same skeleton, by world positions.

`compare_motions` checks that the skeletons match (joint names, count, parents, End Sites) and
the frame counts agree, then measures, frame by frame, the world-position distance of every
joint (and of every End Site, so a changed rotation of a leaf joint shows too). Channel layouts
may differ: only world positions are compared. The result is a deterministic, JSON-able dict;
`format_diff` turns it into a short human summary. Exit codes for a CLI: `exit_code(result)` is
0 within tolerance and 1 over it; NotComparable is an InputError (exit 2).
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..errors import InputError
from ..motion.bvh import read_bvh
from ..motion.kinematics import forward_kinematics
from ..motion.motion import Motion

FRAMES_OVER_LIMIT = 1000  # frame indices listed in `frames_over`; the count and ranges are full
TOP_JOINTS = 10  # rows of the human table when no joint is over tolerance
FRAME_TIME_RTOL = 1e-4  # 0.0166667 and 0.016667 are the same rate; 30 and 29.97 fps are not
HEIGHT_RTOL = 0.01


class NotComparable(InputError):
    """The two clips cannot be compared frame by frame: other joints or another frame count.

    `kind` is one of "joint_names", "joint_count", "parents", "end_sites", "frames";
    `reason` is the one-line detail naming both clips.
    """

    def __init__(self, a_name: str, b_name: str, kind: str, reason: str):
        self.a_name = str(a_name)
        self.b_name = str(b_name)
        self.kind = kind
        self.reason = reason
        super().__init__(self.b_name, f"not comparable with {self.a_name}: {reason}")

    def as_dict(self) -> dict:
        """The JSON form of a failed comparison (for `--json` output with exit code 2)."""
        return {"comparable": False, "a": self.a_name, "b": self.b_name, "kind": self.kind,
                "reason": self.reason}


def diff_files(a_path: str | os.PathLike, b_path: str | os.PathLike, tol: float,
               lenient: bool = False, end_sites: bool = True) -> dict:
    """Read both BVH files (BVHError propagates as is) and compare them."""
    a = read_bvh(a_path, lenient=lenient)
    b = read_bvh(b_path, lenient=lenient)
    return compare_motions(a, b, tol, str(a_path), str(b_path), end_sites=end_sites)


def exit_code(result: dict) -> int:
    """0 within tolerance, 1 over it (a NotComparable comparison exits 2 as an InputError)."""
    return 0 if result["within_tolerance"] else 1


def compare_motions(a: Motion, b: Motion, tol: float, a_name: str = "A", b_name: str = "B",
                    end_sites: bool = True) -> dict:
    """Per-joint world-position differences of two clips of the same skeleton.

    A distance counts as over tolerance only when it is strictly greater than `tol` (a
    distance of exactly `tol` is within). Joints are listed in file order, each followed by
    its End Sites (named "Joint (End Site)", a second one "Joint (End Site 2)") unless
    `end_sites` is False. `worst` is the largest distance; on ties the earliest frame, then
    the first point in file order. Raises NotComparable when the clips do not match.
    """
    tol = _check_tol(tol)
    check_comparable(a, b, a_name, b_name, end_sites)
    names, is_end = _point_names(a, end_sites)
    pa = _world_points(a, end_sites)
    pb = _world_points(b, end_sites)
    frames, points = pa.shape[0], pa.shape[1]

    dist = np.sqrt(np.sum((pa - pb) ** 2, axis=2))  # F x P
    over = dist > tol
    if frames:
        per_max = dist.max(axis=0)
        per_max_frame = dist.argmax(axis=0)
        per_rms = np.sqrt(np.mean(dist**2, axis=0))
        total_rms = float(np.sqrt(np.mean(dist**2)))
        wf, wp = np.unravel_index(int(np.argmax(dist)), dist.shape)
        worst = {"joint": names[wp], "frame": int(wf), "distance": float(dist[wf, wp])}
    else:
        per_max = per_rms = np.zeros(points)
        per_max_frame = np.zeros(points, dtype=int)
        total_rms = 0.0
        worst = None
    per_count = over.sum(axis=0)
    per_first = over.argmax(axis=0) if frames else np.zeros(points, dtype=int)
    frames_over = np.flatnonzero(over.any(axis=1))

    joints = []
    for p in range(points):
        count = int(per_count[p])
        joints.append({
            "name": names[p],
            "end_site": is_end[p],
            "max": float(per_max[p]),
            "max_frame": int(per_max_frame[p]) if frames else None,
            "rms": float(per_rms[p]),
            "frames_over": count,
            "first_over": int(per_first[p]) if count else None,
        })
    return {
        "comparable": True,
        "a": str(a_name),
        "b": str(b_name),
        "tol": tol,
        "within_tolerance": not bool(frames_over.size),
        "max": float(per_max.max(initial=0.0)),
        "rms": total_rms,
        "worst": worst,
        "frames": frames,
        "joints": joints,
        "joints_over": int(np.count_nonzero(per_count)),
        "frames_over": [int(f) for f in frames_over[:FRAMES_OVER_LIMIT]],
        "frames_over_count": int(frames_over.size),
        "frames_over_ranges": frame_ranges(frames_over),
        "height": a.skeleton.height(),
        "warnings": _warnings(a, b, a_name, b_name),
    }


def check_comparable(a: Motion, b: Motion, a_name: str = "A", b_name: str = "B",
                     end_sites: bool = True) -> None:
    """Raise NotComparable naming the first difference of skeleton or frame count."""
    sa, sb = a.skeleton, b.skeleton
    for i, (na, nb) in enumerate(zip(sa.names, sb.names)):
        if na != nb:
            raise NotComparable(a_name, b_name, "joint_names",
                                f"joint {i} is '{na}' in {a_name}, '{nb}' in {b_name}")
    if len(sa) != len(sb):
        longer, name = (sa, a_name) if len(sa) > len(sb) else (sb, b_name)
        first = min(len(sa), len(sb))
        raise NotComparable(a_name, b_name, "joint_count",
                            f"{a_name} has {len(sa)} joints, {b_name} has {len(sb)} (first "
                            f"extra joint in {name}: '{longer.names[first]}', index {first})")
    differ = np.flatnonzero(sa.parents != sb.parents)
    if differ.size:
        i = int(differ[0])
        raise NotComparable(a_name, b_name, "parents",
                            f"joint '{sa.names[i]}' (index {i}) has parent "
                            f"{_parent_name(sa, i)} in {a_name}, {_parent_name(sb, i)} in "
                            f"{b_name}")
    if end_sites:
        for i, (ja, jb) in enumerate(zip(sa.joints, sb.joints)):
            if len(ja.end_sites) != len(jb.end_sites):
                raise NotComparable(a_name, b_name, "end_sites",
                                    f"joint '{ja.name}' (index {i}) has {len(ja.end_sites)} "
                                    f"End Site(s) in {a_name}, {len(jb.end_sites)} in "
                                    f"{b_name}")
    if a.num_frames != b.num_frames:
        raise NotComparable(a_name, b_name, "frames",
                            f"{a_name} has {a.num_frames} frames, {b_name} has "
                            f"{b.num_frames}")


def frame_ranges(frames) -> str:
    """Sorted frame indices as a compact selection like '0-12,40' (what --frames reads)."""
    # a sorted set, not np.unique: numpy 2.x's loads numpy.ma (10-30 ms; see quantiles.py)
    f = np.array(sorted(set(np.asarray(frames, dtype=int).ravel().tolist())), dtype=int)
    if not f.size:
        return ""
    breaks = np.flatnonzero(np.diff(f) != 1)
    starts = np.concatenate([f[:1], f[breaks + 1]])
    ends = np.concatenate([f[breaks], f[-1:]])
    return ",".join(str(s) if s == e else f"{s}-{e}" for s, e in zip(starts, ends))


def format_diff(result: dict, max_ranges_chars: int = 200) -> str:
    """A human summary: one verdict line, warnings, then a table of joints.

    The table lists the joints over tolerance (largest first), or, when none is, the top
    TOP_JOINTS by max among those that differ at all.
    """
    tol = f"{result['tol']:.6g}"
    worst = result["worst"]
    verdict = "within tolerance" if result["within_tolerance"] else "OVER tolerance"
    head = f"{verdict} {tol}: max {_num(result['max'])}"
    if worst is not None and result["max"] > 0:
        head += f" at {worst['joint']} frame {worst['frame']}, rms {_num(result['rms'])}"
    lines = [head]
    if result["frames_over_count"]:
        ranges = result["frames_over_ranges"]
        if len(ranges) > max_ranges_chars:
            ranges = ranges[:ranges.rfind(",", 0, max_ranges_chars)] + ",..."
        lines.append(f"{result['frames_over_count']} of {result['frames']} frames over, "
                     f"{result['joints_over']} of {len(result['joints'])} joints: {ranges}")
    lines.extend(f"warning: {w}" for w in result["warnings"])

    ranked = sorted(result["joints"], key=lambda j: -j["max"])  # stable: file order on ties
    over = [j for j in ranked if j["frames_over"]]
    if over:
        rows, title = over, f"joints over tolerance ({len(over)}):"
    else:
        rows = [j for j in ranked if j["max"] > 0][:TOP_JOINTS]
        title = f"top {len(rows)} joints by max:"
    if not rows:
        lines.append(f"identical world positions ({len(result['joints'])} joints, "
                     f"{result['frames']} frames)")
        return "\n".join(lines) + "\n"
    lines.append(title)
    table = [("joint", "max", "at frame", "rms", "frames over", "first over")]
    for j in rows:
        table.append((j["name"], _num(j["max"]), str(j["max_frame"]), _num(j["rms"]),
                      str(j["frames_over"]),
                      "-" if j["first_over"] is None else str(j["first_over"])))
    widths = [max(len(row[c]) for row in table) for c in range(len(table[0]))]
    for row in table:
        cells = [row[0].ljust(widths[0])] + [cell.rjust(w) for cell, w in
                                             zip(row[1:], widths[1:])]
        lines.append("  " + "  ".join(cells))
    return "\n".join(lines) + "\n"


def _check_tol(tol) -> float:
    try:
        value = float(tol)
    except (TypeError, ValueError):
        raise InputError("--tol", f"'{tol}' is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise InputError("--tol", f"must be a finite distance >= 0, found {tol}")
    return value


def _parent_name(skeleton, i: int) -> str:
    p = int(skeleton.parents[i])
    return "none (a ROOT)" if p < 0 else f"'{skeleton.names[p]}'"


def _point_names(motion: Motion, end_sites: bool) -> tuple[list[str], list[bool]]:
    names: list[str] = []
    is_end: list[bool] = []
    for joint in motion.skeleton.joints:
        names.append(joint.name)
        is_end.append(False)
        if end_sites:
            for k in range(len(joint.end_sites)):
                names.append(f"{joint.name} (End Site{'' if k == 0 else f' {k + 1}'})")
                is_end.append(True)
    return names, is_end


def _world_points(motion: Motion, end_sites: bool) -> np.ndarray:
    """World positions F x P of the joints, each followed by its End Sites (file order)."""
    skeleton = motion.skeleton
    pos, rot = forward_kinematics(skeleton, motion.values)
    if not end_sites:
        return pos
    owners = [j for j, joint in enumerate(skeleton.joints) for _ in joint.end_sites]
    if not owners:
        return pos
    offsets = np.array([np.asarray(off, dtype=float) for joint in skeleton.joints
                        for off, _ in joint.end_sites]).reshape(-1, 3)
    owners_arr = np.array(owners, dtype=int)
    ends = pos[:, owners_arr] + np.einsum("feab,eb->fea", rot[:, owners_arr], offsets)
    # Joint j goes to slot j + (End Sites of joints before it, j's own included for its ends).
    counts = np.array([len(joint.end_sites) for joint in skeleton.joints], dtype=int)
    before = np.concatenate([[0], np.cumsum(counts)[:-1]])
    joint_slots = np.arange(len(skeleton)) + before
    end_slots = (joint_slots[owners_arr] + 1
                 + np.arange(len(owners)) - before[owners_arr])
    out = np.empty((pos.shape[0], len(skeleton) + len(owners), 3))
    out[:, joint_slots] = pos
    out[:, end_slots] = ends
    return out


def _warnings(a: Motion, b: Motion, a_name: str, b_name: str) -> list[str]:
    out: list[str] = []
    if not math.isclose(a.frame_time, b.frame_time, rel_tol=FRAME_TIME_RTOL):
        out.append(f"frame time differs: {a_name} {a.frame_time:.7g} s ({a.fps:.4g} fps), "
                   f"{b_name} {b.frame_time:.7g} s ({b.fps:.4g} fps); frames compared by "
                   "index")
    ha, hb = a.skeleton.height(), b.skeleton.height()
    if not math.isclose(ha, hb, rel_tol=HEIGHT_RTOL):
        out.append(f"skeleton sizes differ: {a_name} {ha:.6g}, {b_name} {hb:.6g} file units "
                   "(other OFFSETs, or other units?)")
    layout = [i for i, (ja, jb) in enumerate(zip(a.skeleton.joints, b.skeleton.joints))
              if ja.channels != jb.channels]
    if layout:
        i = layout[0]
        ja, jb = a.skeleton.joints[i], b.skeleton.joints[i]
        out.append(f"channel layouts differ on {len(layout)} joint(s), first '{ja.name}': "
                   f"{a_name} [{' '.join(ja.channels)}], {b_name} [{' '.join(jb.channels)}]; "
                   "world positions compared")
    return out


def _num(x: float) -> str:
    """A short number for humans: 4 significant digits, no exponent for large values."""
    if x == 0:
        return "0"
    return f"{x:.4g}" if abs(x) < 1e4 else f"{x:.1f}"
