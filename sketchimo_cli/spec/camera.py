"""Pinhole cameras: look-at or matrix form, pixel projection with depth.

Pixels: origin at the image's top-left corner, x right, y down. The camera looks down its -Z
with +Y up; a camera-space point (X, Y, Z) has depth d = -Z and projects to
x = cx + fx * X / d, y = cy - fy * Y / d.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Camera:
    """A camera: world_from_camera (4x4 rigid), intrinsics in pixels, resolution (w, h)."""

    name: str
    world_from_camera: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def look_at(cls, name: str, position, look_at, up=(0.0, 1.0, 0.0), fov_y: float = 40.0,
                resolution=(1920, 1080)) -> Camera:
        """Camera at `position` looking at `look_at`; fx = fy = (h/2) / tan(fov_y/2).

        Raises ValueError when the view direction is undefined or parallel to `up`.
        """
        position = np.asarray(position, dtype=float)
        forward = np.asarray(look_at, dtype=float) - position
        if np.linalg.norm(forward) < 1e-12:
            raise ValueError("look_at equals position: the view direction is undefined")
        if not 0.0 < fov_y < 180.0:
            raise ValueError(f"fov_y {fov_y} is outside (0, 180) degrees")
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, np.asarray(up, dtype=float))
        if np.linalg.norm(right) < 1e-9:
            raise ValueError("up is parallel to the view direction")
        right /= np.linalg.norm(right)
        true_up = np.cross(right, forward)
        world_from_camera = np.eye(4)
        world_from_camera[:3, 0] = right
        world_from_camera[:3, 1] = true_up
        world_from_camera[:3, 2] = -forward
        world_from_camera[:3, 3] = position
        w, h = int(resolution[0]), int(resolution[1])
        f = (h / 2.0) / np.tan(np.radians(fov_y) / 2.0)
        return cls(name, world_from_camera, f, f, w / 2.0, h / 2.0, w, h)

    @property
    def position(self) -> np.ndarray:
        return self.world_from_camera[:3, 3]

    @property
    def view_direction(self) -> np.ndarray:
        """Unit viewing direction n (the camera's -Z axis in world coordinates)."""
        return -self.world_from_camera[:3, 2]

    @property
    def x_axis(self) -> np.ndarray:
        """The camera's unit x axis in world coordinates (screen right)."""
        return self.world_from_camera[:3, 0]

    @property
    def camera_from_world(self) -> np.ndarray:
        rot = self.world_from_camera[:3, :3]
        out = np.eye(4)
        out[:3, :3] = rot.T
        out[:3, 3] = -rot.T @ self.world_from_camera[:3, 3]
        return out

    def depth(self, points: np.ndarray) -> np.ndarray:
        """Depth d = -Z in camera space of world points (... x 3)."""
        rel = np.asarray(points, dtype=float) - self.position
        return rel @ self.view_direction

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (... x 2) and depths (...) of world points (... x 3)."""
        pts = np.asarray(points, dtype=float)
        cam = (pts - self.position) @ self.world_from_camera[:3, :3]
        depth = -cam[..., 2]
        safe = np.where(np.abs(depth) < 1e-12, 1e-12, depth)
        x = self.cx + self.fx * cam[..., 0] / safe
        y = self.cy - self.fy * cam[..., 1] / safe
        return np.stack([x, y], axis=-1), depth

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "world_from_camera": self.world_from_camera.tolist(),
            "intrinsics": {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy},
            "resolution": [self.width, self.height],
        }
