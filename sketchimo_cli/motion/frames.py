"""Frame selections like `0-99,120` (0-based, inclusive ranges), and the runs of frames
where a mask holds."""

from __future__ import annotations

import re

import numpy as np

_FRAME = re.compile(r"\s*[0-9]{1,9}\s*")  # ASCII digits only (int() takes others too)


def parse_frame_spec(spec: str | None, num_frames: int) -> np.ndarray:
    """Frame indices named by `spec` (all frames when None); ValueError says what is wrong."""
    if spec is None or spec.strip() == "":
        return np.arange(num_frames)
    out: list[int] = []
    for part in spec.split(","):
        part = part.strip()
        first, sep, last = part.partition("-")
        if not _FRAME.fullmatch(first) or (sep and not _FRAME.fullmatch(last)):
            raise ValueError(f"'{part[:40]}' is not a frame or a range like 0-99")
        lo = int(first)
        hi = int(last) if sep else lo
        if lo > hi:
            raise ValueError(f"range '{part}' runs backwards")
        if num_frames == 0:
            raise ValueError("the clip has no frames")
        if lo < 0 or hi >= num_frames:
            raise ValueError(f"frame range '{part}' is outside 0-{num_frames - 1}")
        out.extend(range(lo, hi + 1))
    return np.array(out, dtype=int)


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The maximal runs of True in `mask`, as inclusive (first, last) index pairs, in order."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool).ravel(), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]
