"""A motion clip: channel values per frame over a skeleton, plus what the writer needs to
reproduce untouched values exactly as they were read."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .rotations import euler_from_matrix
from .skeleton import Skeleton


@dataclass
class SourceText:
    """The text a clip was read from: values as parsed, data lines, and header tokens.

    The writer emits a value's original token wherever the value still equals `values`, and
    the lines up to Frame Time (`header`) and between the data lines (`body`, data lines at
    `data_index`) verbatim while the skeleton still matches `skeleton_key`.
    """

    values: np.ndarray
    lines: list[str]
    frame_time_text: str
    newline: str = "\n"
    header: list[str] = field(default_factory=list)
    frames_index: int = 0
    body: list[str] = field(default_factory=list)
    data_index: list[int] = field(default_factory=list)
    skeleton_key: tuple = ()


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

    def set_rotations(self, joint: int, frames: np.ndarray, rotations) -> None:
        """Write rotations (n x 3 x 3 matrices, or anything with `as_matrix()` such as a
        scipy Rotation) for some frames into the joint's own Euler channels.

        Each frame gets the Euler triple, among all equivalent ones, nearest to the frame's
        own current values (the input's, for an edit), so a wrap the input has stays on its
        frame and an edit (a smooth change of rotation) adds no Euler step over 180 degrees
        that the input did not have, inside the frames or at their first and last. (Picking
        the triple nearest the previous frame instead would carry a wrap of the input along
        to the end of the frames set, where it meets the untouched frame as a new step.)
        """
        cols = self.skeleton.rotation_columns(joint)
        order = self.skeleton.joints[joint].rotation_order
        if len(order) != 3:
            raise ValueError(f"joint {self.skeleton.names[joint]} has {len(order)} rotation "
                             "channels; only full 3-axis rotations can be set")
        frames = np.asarray(frames, dtype=int)
        matrices = rotations.as_matrix() if hasattr(rotations, "as_matrix") else rotations
        raw = np.degrees(euler_from_matrix(matrices, order))
        proper = order[0] == order[2]
        current = self.values[np.ix_(frames, cols)]
        self.values[np.ix_(frames, cols)] = nearest_equivalent_euler(raw, current, proper)



def nearest_equivalent_euler(angles: np.ndarray, reference: np.ndarray,
                             proper: bool = False) -> np.ndarray:
    """The Euler triples (degrees, n x 3 or 3) equal as rotations to `angles` and nearest to
    `reference`.

    Tries both solution branches ((a, b, c) and (a+180, 180-b, c+180) for Tait-Bryan orders,
    (a+180, -b, c+180) for proper ones like ZXZ), each angle shifted by whole turns.
    """
    angles = np.asarray(angles, dtype=float)
    reference = np.asarray(reference, dtype=float)
    single = angles.ndim == 1
    a = np.atleast_2d(angles)
    ref = np.atleast_2d(reference)
    second = np.stack([a[:, 0] + 180.0, (-a[:, 1] if proper else 180.0 - a[:, 1]),
                       a[:, 2] + 180.0], axis=1)
    best, best_cost = None, None
    for cand in (a, second):
        shifted = cand + 360.0 * np.round((ref - cand) / 360.0)
        cost = np.sum((shifted - ref) ** 2, axis=1)
        if best is None:
            best, best_cost = shifted, cost
        else:
            better = cost < best_cost
            best = np.where(better[:, None], shifted, best)
            best_cost = np.where(better, cost, best_cost)
    return best[0] if single else best
