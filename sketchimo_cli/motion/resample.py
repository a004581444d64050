"""Resampling a range of a clip at new (fractional) frame times: the clip's length changes by
the range's, rotations are interpolated by slerp and position channels by not-a-knot cubic
splines (what scipy's Slerp and CubicSpline give, to rounding, in numpy: a time stretch loads
no scipy); the frames before the range keep their source text, those after it move up or
down by the change in length and keep theirs too."""

from __future__ import annotations

import numpy as np

from ..sketch.curves import spline_at
from .kinematics import local_rotations
from .motion import Motion, SourceText
from .rotations import matrix_from_quat, quat_from_matrix, quat_slerp


def resample_range(motion: Motion, first: int, last: int, times: np.ndarray) -> Motion:
    """A copy of `motion` whose frames first..last are replaced by the motion at the old
    (fractional, increasing, within [first, last]) frame `times`, one per new frame.

    A new frame at a whole old frame is that frame's values exactly; a channel group that is
    the same on both frames around a new frame keeps that value exactly.
    """
    times = np.asarray(times, dtype=float)
    if len(times) == 0 or times[0] < first or times[-1] > last or np.any(np.diff(times) < 0):
        raise ValueError("resample times must increase within the range")
    sk = motion.skeleton
    old = motion.values[first:last + 1]
    frames = np.arange(first, last + 1, dtype=float)
    lo = np.clip(np.floor(times).astype(int), first, last)
    hi = np.clip(lo + 1, first, last)
    frac = times - lo
    key = np.searchsorted(frames, times) - 1   # Slerp's keys: (key, key + 1] holds a time
    key[times == frames[0]] = 0
    key_frac = times - frames[key]
    # Channel values linearly interpolated first: the Euler reference for continuity, and the
    # value of channels that are neither a 3-axis rotation nor a position.
    block = (1 - frac)[:, None] * motion.values[lo] + frac[:, None] * motion.values[hi]
    rotations = local_rotations(sk, old) if len(old) > 1 else None
    n_new = len(times)
    values = np.concatenate([motion.values[:first], block, motion.values[last + 1:]])
    out = Motion(sk, values, motion.frame_time,
                 _spliced_source(motion.source, first, last, block), list(motion.warnings))
    new_frames = np.arange(first, first + n_new)
    for j, joint in enumerate(sk.joints):
        cols = sk.position_columns(j)
        if cols and len(old) >= 2:
            idx = [cols[a] for a in sorted(cols)]
            if len(old) >= 4:
                values[first:first + n_new, idx] = spline_at(old[:, idx], times - first)
        if len(joint.rotation_order) == 3 and rotations is not None:
            keys = quat_from_matrix(rotations[:, j])
            out.set_rotations(j, new_frames, matrix_from_quat(
                quat_slerp(keys[key], keys[key + 1], key_frac)))
    # Exact where nothing is interpolated: whole frames, and channels equal on both sides.
    same = motion.values[lo] == motion.values[hi]
    whole = frac == 0
    exact = same | whole[:, None]
    block_now = values[first:first + n_new]
    block_now[exact] = motion.values[lo][exact]
    if out.source is not None:
        out.source.values[first:first + n_new] = values[first:first + n_new]
        out.source.lines[first:first + n_new] = _format_lines(
            values[first:first + n_new], out.source.lines[first - 1] if first > 0 else
            (out.source.lines[0] if out.source.lines else ""))
    return out


def _format_lines(rows: np.ndarray, like: str) -> list[str]:
    """Data lines for new rows, with the separator of an existing line."""
    from .bvh import _separator, format_value

    sep = _separator(like) if like else " "
    return [sep.join(format_value(v) for v in row) for row in rows]


def _spliced_source(src: SourceText | None, first: int, last: int, block: np.ndarray
                    ) -> SourceText | None:
    """The source text with the range's data lines replaced by placeholders for `block`'s rows
    (filled in once the block's values are final); lines around them kept verbatim."""
    if src is None:
        return None
    n_new = len(block)
    delta = n_new - (last - first + 1)
    lines = src.lines[:first] + [""] * n_new + src.lines[last + 1:]
    values = np.concatenate([src.values[:first], block, src.values[last + 1:]])
    body, index = list(src.body), list(src.data_index)
    if len(index) == len(src.lines) and index:
        start, stop = index[first], index[last]
        body = body[:start] + [""] * n_new + body[stop + 1:]
        index = index[:first] + list(range(start, start + n_new)) + \
            [k + delta - (stop - start - (last - first)) for k in index[last + 1:]]
    return SourceText(values=values, lines=lines, frame_time_text=src.frame_time_text,
                      newline=src.newline, header=list(src.header),
                      frames_index=src.frames_index, body=body, data_index=index,
                      skeleton_key=src.skeleton_key)
