"""A motion clip: channel values per frame over a skeleton, plus what the writer needs to
reproduce untouched values exactly as they were read."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .skeleton import Skeleton


@dataclass
class SourceText:
    """The text a clip was read from: values as parsed, data lines, and header tokens.

    The writer emits a value's original token wherever the value still equals `values`.
    """

    values: np.ndarray
    lines: list[str]
    frame_time_text: str
    newline: str = "\n"


@dataclass
class Motion:
    """Frames x channels of channel values (degrees, file units) and the frame time (seconds)."""

    skeleton: Skeleton
    values: np.ndarray
    frame_time: float
    source: SourceText | None = None
    warnings: list[str] = field(default_factory=list)

    @property
    def num_frames(self) -> int:
        return int(self.values.shape[0])

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time if self.frame_time > 0 else 0.0

    def copy(self) -> Motion:
        """An independent copy that still writes unchanged values as their source text."""
        return Motion(self.skeleton, self.values.copy(), self.frame_time, self.source,
                      list(self.warnings))

    def euler_degrees(self, joint: int) -> np.ndarray:
        """The joint's rotation channel values (F x k), in its own channel order."""
        return self.values[:, self.skeleton.rotation_columns(joint)]

    def set_rotations(self, joint: int, frames: np.ndarray, rotations: Rotation) -> None:
        """Write rotations for some frames into the joint's own Euler channels.

        Each frame gets the Euler triple, among all equivalent ones, nearest to the previous
        frame's values, so angles stay continuous (no 360-degree flips).
        """
        cols = self.skeleton.rotation_columns(joint)
        order = self.skeleton.joints[joint].rotation_order
        if len(order) != 3:
            raise ValueError(f"joint {self.skeleton.names[joint]} has {len(order)} rotation "
                             "channels; only full 3-axis rotations can be set")
        frames = np.asarray(frames, dtype=int)
        raw = rotations.as_euler(order, degrees=True)
        proper = order[0] == order[2]
        for k, f in enumerate(frames):
            ref = self.values[f - 1, cols] if f > 0 else self.values[f, cols]
            self.values[f, cols] = nearest_equivalent_euler(raw[k], ref, proper)


def nearest_equivalent_euler(angles: np.ndarray, reference: np.ndarray,
                             proper: bool = False) -> np.ndarray:
    """The Euler triple (degrees) equal as a rotation to `angles` and nearest to `reference`.

    Tries both solution branches ((a, b, c) and (a+180, 180-b, c+180) for Tait-Bryan orders,
    (a+180, -b, c+180) for proper ones like ZXZ), each angle shifted by whole turns.
    """
    a, b, c = angles
    second = np.array([a + 180.0, (-b if proper else 180.0 - b), c + 180.0])
    best, best_cost = angles, np.inf
    for cand in (np.asarray(angles, dtype=float), second):
        shifted = cand + 360.0 * np.round((reference - cand) / 360.0)
        cost = float(np.sum((shifted - reference) ** 2))
        if cost < best_cost:
            best, best_cost = shifted, cost
    return best
