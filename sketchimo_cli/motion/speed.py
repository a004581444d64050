"""Joint speed along a clip: the one speed of the editor (the speed-based range, Eq. 24, the
brushes' speed figures, the time stretch, the candidates' speeds and the contact detector's
smoothed speed)."""

from __future__ import annotations

import numpy as np


def joint_speed(positions: np.ndarray, frame_time: float, smooth_s: float = 0.0) -> np.ndarray:
    """Per-frame speed |p'(t)| of points moving along axis 0 (`positions`: F x 3, or
    F x J x 3), in units per second (frame_time 1: per frame): the speeds' shape without
    the last axis.

    Central differences (p(t+1) - p(t-1)) / 2 dt inside, one-sided at the ends (np.gradient's
    rule); zeros for fewer than two frames. `smooth_s` > 0 then averages each point's speed
    over the frames within smooth_s seconds either side (the ends repeated outwards).
    """
    pts = np.asarray(positions, dtype=float)
    if pts.ndim < 2 or pts.shape[-1] not in (2, 3):
        raise ValueError(f"points must be an (n x 3) array, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points contains NaN or infinite values")
    dt = float(frame_time)
    if not np.isfinite(dt) or dt <= 0.0:
        raise ValueError(f"frame_time must be a finite number > 0, got {frame_time!r}")
    if len(pts) < 2:
        return np.zeros(pts.shape[:-1])
    vel = np.empty_like(pts)
    vel[1:-1] = (pts[2:] - pts[:-2]) / (2.0 * dt)
    vel[0] = (pts[1] - pts[0]) / dt
    vel[-1] = (pts[-1] - pts[-2]) / dt
    speed = np.linalg.norm(vel, axis=-1)
    half = int(np.floor(smooth_s / dt + 1e-9))
    if half <= 0:
        return speed
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    columns = speed.reshape(len(speed), -1)
    padded = np.pad(columns, ((half, half), (0, 0)), mode="edge")
    smooth = np.stack([np.convolve(padded[:, c], kernel, mode="valid")
                       for c in range(columns.shape[1])], axis=1)
    return smooth.reshape(speed.shape)
