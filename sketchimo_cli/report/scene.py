"""The character for the report's pictures: every joint of the input and edited motion over an
edit's range plus a margin, projected into the edit's camera and into one orthographic side
view, with the ground, the contacts that touch the range and the joints worth a label.

The result is a plain JSON-like dict (`figure`), so the pictures need no solver or numpy.
"""

from __future__ import annotations

import numpy as np

from ..motion.contacts import default_effectors, estimate_up
from ..spec.camera import Camera

GROUND_SAMPLES = 24  # points along the ground line (a perspective line bends off-screen)


def window(first: int, last: int, num_frames: int) -> tuple[int, int]:
    """The frames a figure shows: the range plus a margin of a fifth of its length (at least
    5 frames) each side, inside the clip."""
    margin = max(5, round(0.2 * (last - first + 1)))
    return max(0, first - margin), min(num_frames - 1, last + margin)


def side_axes(camera: Camera, up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The side view's horizontal axis (the camera's viewing direction laid flat, so depth
    changes show left-right) and its up axis."""
    flat = camera.view_direction - (camera.view_direction @ up) * up
    if np.linalg.norm(flat) < 1e-6:  # a camera looking straight down: use its x axis
        flat = camera.x_axis - (camera.x_axis @ up) * up
    return flat / np.linalg.norm(flat), up


def _camera_px(camera: Camera, pts: np.ndarray) -> list:
    """Pixel points (nested like `pts`), None where a point lies behind the camera."""
    px, depth = camera.project(pts)
    px = np.round(px, 3)
    if getattr(camera, "orthographic", False):
        return px.tolist()
    return np.where(depth[..., None] > 0, px, np.nan).tolist()


def _side(pts: np.ndarray, axes: tuple[np.ndarray, np.ndarray]) -> list:
    h, up = axes
    return np.round(np.stack([pts @ h, -(pts @ up)], axis=-1), 4).tolist()


def _nan_to_none(value):
    if isinstance(value, list):
        if len(value) == 2 and all(isinstance(v, float) for v in value):
            return None if any(v != v for v in value) else value
        return [_nan_to_none(v) for v in value]
    return value


def edit_figure(skeleton, before: np.ndarray, after: np.ndarray, camera: Camera,
                t_c: int, frame_range: tuple[int, int], target_joints: list[int],
                contacts: list[dict], selected: list[str], moving: list[str],
                translated: str | None, fps: float) -> dict:
    """The figure of one edit from world positions (frames x joints x 3) before and after it.

    `contacts` are the clip's contact runs as dicts (joint, first, last, held); only those
    overlapping the range are kept. `target_joints` are the target's joints (their mean path
    in the world is drawn beside the path as shown in the sketch space)."""
    n = min(len(before), len(after))  # a time stretch changes the edited clip's length
    frame_range = (min(frame_range[0], n - 1), min(frame_range[1], n - 1))
    t_c = min(t_c, n - 1)
    first, last = window(frame_range[0], frame_range[1], n)
    frames = np.arange(first, last + 1)
    effectors = default_effectors(skeleton)
    up = estimate_up(before, effectors)
    axes = side_axes(camera, up)
    rng = np.arange(frame_range[0], frame_range[1] + 1)
    feet = effectors or list(range(len(skeleton)))
    ground = float(min((before[rng][:, feet] @ up).min(), (after[rng][:, feet] @ up).min()))
    centre = before[t_c].mean(axis=0)
    centre = centre - (centre @ up - ground) * up
    across = np.cross(up, axes[0])
    span = skeleton.height() * 1.5
    line = centre + np.linspace(-span, span, GROUND_SAMPLES)[:, None] * across
    target = list(target_joints)
    world_before = before[rng][:, target].mean(axis=1)
    world_after = after[rng][:, target].mean(axis=1)
    kept = [dict(c) for c in contacts
            if c["first"] <= frame_range[1] and c["last"] >= frame_range[0]]
    return {
        "joints": list(skeleton.names),
        "parents": [int(p) for p in skeleton.parents],
        "frames": [int(first), int(last)],
        "t_c": int(t_c),
        "range": [int(frame_range[0]), int(frame_range[1])],
        "fps": float(fps),
        "camera": {"name": camera.name, "resolution": [camera.width, camera.height],
                   "input": _nan_to_none(_camera_px(camera, before[frames])),
                   "edited": _nan_to_none(_camera_px(camera, after[frames])),
                   "ground": _nan_to_none(_camera_px(camera, line)),
                   "world_input": _nan_to_none(_camera_px(camera, world_before)),
                   "world_edited": _nan_to_none(_camera_px(camera, world_after))},
        "side": {"input": _side(before[frames], axes), "edited": _side(after[frames], axes),
                 "ground": -ground,
                 "path_input": _side(world_before, axes),
                 "path_edited": _side(world_after, axes),
                 "camera": _side(camera.position[None], axes)[0],
                 "axis": _axis_name(axes[0])},
        "contacts": kept,
        "selected": list(selected),
        "moving": list(moving),
        "translated": translated,
        "height": float(skeleton.height()),
    }


def _axis_name(h: np.ndarray) -> str:
    """The side view's horizontal axis in words ("depth along -Z")."""
    k = int(np.argmax(np.abs(h)))
    return f"camera depth, mostly along {'+' if h[k] >= 0 else '-'}{'XYZ'[k]}"


def result_figure(skeleton, before: np.ndarray, after: np.ndarray, camera: Camera,
                  frame_range: tuple[int, int], t_c: int, contacts: list[dict],
                  fps: float) -> dict:
    """The whole run's figure: the input clip against the final result over the union of
    the edits' ranges, in the first edit's camera."""
    return edit_figure(skeleton, before, after, camera, t_c, frame_range, [0], contacts,
                       [], [], None, fps)
