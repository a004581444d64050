"""Sketch spaces (paper Sec. 5): global, local with respect to a frame joint, dynamic warp.

A point of joint j at frame t as shown in the space is
    M_k(t_c) s_{j->k}(t) + alpha w(t)                       (Eq. 5-8, 16)
where M_k(t_c) is the world transform of k's parent frozen at t_c (k's own channels and the
chain below it animate) and w(t) = -((s_0(t) - s_0(t_c)) . n) n + (t - t_c) x_camera.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..motion.skeleton import Skeleton
from ..spec.camera import Camera


@dataclass
class SketchSpace:
    """A space fixed for one edit: frozen parent transform, warp vectors per frame."""

    camera: Camera
    t_c: int
    frame_joint: int | None      # k; None means the global space
    parent_joint: int | None     # k's parent, whose world transform is frozen (None: global)
    alpha: float
    frozen_rotation: np.ndarray  # R of M_k(t_c) (identity in the global space)
    frozen_position: np.ndarray  # p of M_k(t_c)
    warp: np.ndarray             # F x 3: alpha w(t) for every frame of the clip

    def to_shown(self, points: np.ndarray, frames: np.ndarray, parent_rot: np.ndarray | None,
                 parent_pos: np.ndarray | None) -> np.ndarray:
        """Map world points (n x 3) at frames (n) into the space, given the frame joint's
        parent world transform at those frames (n x 3 x 3, n x 3; None when global)."""
        pts = np.asarray(points, dtype=float)
        if parent_rot is not None:
            rel = np.einsum("nba,nb->na", parent_rot, pts - parent_pos)
            pts = rel @ self.frozen_rotation.T + self.frozen_position
        return pts + self.warp[frames]

    def shown_joint(self, positions: np.ndarray, rotations: np.ndarray, joint: int,
                    frames: np.ndarray) -> np.ndarray:
        """Points of one joint at frames (n x 3) as shown in the space, from world FK."""
        frames = np.asarray(frames, dtype=int)
        p = self.parent_joint
        if p is None:
            return self.to_shown(positions[frames, joint], frames, None, None)
        return self.to_shown(positions[frames, joint], frames, rotations[frames, p],
                             positions[frames, p])


def build_space(skeleton: Skeleton, positions: np.ndarray, rotations: np.ndarray,
                camera: Camera, t_c: int, frame_joint: int | None, alpha: float) -> SketchSpace:
    """Fix the space of one edit from the world FK of the motion the edit receives."""
    parent = None
    if frame_joint is not None and skeleton.parents[frame_joint] >= 0:
        parent = int(skeleton.parents[frame_joint])
    if parent is None:
        frozen_r, frozen_p = np.eye(3), np.zeros(3)
    else:
        frozen_r, frozen_p = rotations[t_c, parent].copy(), positions[t_c, parent].copy()
    warp = np.zeros((positions.shape[0], 3))
    if alpha:
        root = skeleton.roots()[0]
        n = camera.view_direction
        rel = positions[:, root] - positions[t_c, root]
        steps = np.arange(positions.shape[0]) - t_c
        warp = alpha * (-(rel @ n)[:, None] * n + steps[:, None] * camera.x_axis)
    return SketchSpace(camera, t_c, frame_joint, parent, alpha, frozen_r, frozen_p, warp)
