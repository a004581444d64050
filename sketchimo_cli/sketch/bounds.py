"""View-dependent editing range (paper Sec. 5.2, Eq. 9-10) and the speed-based one (Eq. 24)."""

from __future__ import annotations

import numpy as np

from ..spec.camera import Camera


def view_dependent_range(centroids: np.ndarray, camera: Camera, t_c: int, height: float,
                         eta_px: float, frames_per_height: float,
                         max_frames: int) -> tuple[int, int]:
    """Frames around t_c while their count stays under f(depth of the centroid at t_c) and the
    accumulated screen travel of the centroid stays under eta (each side), clipped to the clip
    and to max_frames per side.

    f(d) = frames_per_height * d / height: a camera twice as far bounds twice as many frames
    (an orthographic camera: one zoomed out twice as far, see Camera.range_depth).
    """
    px, depth = camera.project(centroids)
    limit = frames_per_height * max(camera.range_depth(float(depth[t_c])), 0.0) / height
    step = np.linalg.norm(np.diff(px, axis=0), axis=1)  # step[t-1] = l(t)
    last = centroids.shape[0] - 1

    def extent(direction: int) -> int:
        count, travel, t = 0, 0.0, t_c
        while 0 <= t + direction <= last and count + 1 < limit and count < max_frames:
            travel += step[min(t, t + direction)]  # screen length from t to the next frame
            if travel >= eta_px:
                break
            count += 1
            t += direction
        return count

    return t_c - extent(-1), t_c + extent(+1)


def speed_based_range(speed: np.ndarray, t_c: int, threshold: float,
                      max_frames: int) -> tuple[int, int]:
    """From t_c outwards until the joint's speed falls below the threshold (Eq. 24); the first
    slow frame on each side is the range's end (where the displacement vanishes)."""
    last = len(speed) - 1
    first = t_c
    while first > 0 and t_c - first < max_frames and speed[first] >= threshold:
        first -= 1
    end = t_c
    while end < last and end - t_c < max_frames and speed[end] >= threshold:
        end += 1
    return first, end
