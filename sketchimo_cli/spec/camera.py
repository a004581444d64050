"""Cameras: perspective (pinhole) or orthographic, look-at or matrix form, pixel projection.

Pixels: origin at the image's top-left corner, x right, y down. The camera looks down its -Z
with +Y up; a camera-space point (X, Y, Z) has depth d = -Z and projects to
x = cx + fx * X / d, y = cy - fy * Y / d (perspective; fx, fy in pixels) or
x = cx + fx * X,     y = cy - fy * Y     (orthographic; fx, fy in pixels per file unit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_FOV_Y = 40.0   # degrees; also the reference view for an orthographic camera's range


@dataclass(frozen=True)
class Camera:
    """A camera: world_from_camera (4x4 rigid), intrinsics in pixels, resolution (w, h).

    For an orthographic camera fx and fy are pixels per file unit.
    """

    name: str
    world_from_camera: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    orthographic: bool = False

    @classmethod
    def look_at(cls, name: str, position, look_at, up=(0.0, 1.0, 0.0),
                fov_y: float = DEFAULT_FOV_Y, resolution=(1920, 1080),
                principal_point=None, pixel_aspect: float = 1.0,
                ortho_scale: float | None = None) -> Camera:
        """Camera at `position` looking at `look_at`.

        Perspective: fy = (h/2) / tan(fov_y/2). Orthographic (`ortho_scale` given, Blender's
        ortho_scale): the larger image side spans ortho_scale file units. fx = fy / pixel_aspect
        (pixel width over height, Blender's pixel_aspect_x / pixel_aspect_y); the principal
        point defaults to the image centre. Raises ValueError on an undefined view.
        """
        position = np.asarray(position, dtype=float)
        forward = np.asarray(look_at, dtype=float) - position
        if np.linalg.norm(forward) < 1e-12:
            raise ValueError("look_at equals position: the view direction is undefined")
        if ortho_scale is None and not 0.0 < fov_y < 180.0:
            raise ValueError(f"fov_y {fov_y} is outside (0, 180) degrees")
        if not pixel_aspect > 0.0:
            raise ValueError(f"pixel_aspect {pixel_aspect} must be > 0")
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
        if ortho_scale is not None:
            if not ortho_scale > 0.0:
                raise ValueError(f"orthographic scale {ortho_scale} must be > 0")
            fy = _ortho_fy(w, h, pixel_aspect, ortho_scale)
        else:
            fy = (h / 2.0) / np.tan(np.radians(fov_y) / 2.0)
        cx, cy = (w / 2.0, h / 2.0) if principal_point is None else map(float, principal_point)
        fy = float(fy)
        return cls(name, world_from_camera, fy / pixel_aspect, fy, cx, cy, w, h,
                   ortho_scale is not None)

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
        if self.orthographic:
            safe = np.ones_like(depth)
        else:
            safe = np.where(np.abs(depth) < 1e-12, 1e-12, depth)
        x = self.cx + self.fx * cam[..., 0] / safe
        y = self.cy - self.fy * cam[..., 1] / safe
        return np.stack([x, y], axis=-1), depth

    def pixels_per_unit(self, depth: float) -> float:
        """Horizontal pixels per file unit of length seen at `depth` (across the view)."""
        return self.fx if self.orthographic else self.fx / max(abs(depth), 1e-12)

    def range_depth(self, depth: float) -> float:
        """The depth that sizes the view-dependent editing range (Eq. 10's f(d)).

        Perspective: the centroid's depth. Orthographic: the depth at which a perspective
        camera of the same image height and the default 40-degree vertical field of view
        shows lengths at this camera's scale, so zooming out bounds more frames in both.
        """
        if not self.orthographic:
            return depth
        return (self.height / 2.0) / np.tan(np.radians(DEFAULT_FOV_Y) / 2.0) / self.fy

    def to_dict(self) -> dict:
        out = {
            "name": self.name,
            "world_from_camera": self.world_from_camera.tolist(),
            "intrinsics": {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy},
            "resolution": [self.width, self.height],
        }
        if self.orthographic:
            out["projection"] = "orthographic"
        return out


def _ortho_fy(width: int, height: int, pixel_aspect: float, scale: float) -> float:
    """Vertical pixels per unit of Blender's orthographic camera (sensor fit AUTO): the larger
    side of the image, measured in square units of the pixel aspect, spans `scale` units."""
    wide = width * pixel_aspect  # image width in units of pixel height
    return max(wide, height) / scale
