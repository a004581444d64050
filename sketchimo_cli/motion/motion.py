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
        chosen = nearest_equivalent_euler(raw, current, proper)
        if len(frames) > 1 and np.all(np.diff(frames) == 1):
            chosen = self._without_new_steps(chosen, raw, current, proper, frames, cols)
        self.values[np.ix_(frames, cols)] = chosen

    def _without_new_steps(self, chosen: np.ndarray, raw: np.ndarray, current: np.ndarray,
                           proper: bool, frames: np.ndarray, cols: list[int]) -> np.ndarray:
        """`chosen` (one triple per frame of a run of frames, each nearest its own input),
        unless that makes a step over 180 degrees the input does not have (between the run's
        frames or with the frames either side): near gimbal lock (the middle angle at +-90
        degrees) a small change of rotation slides the other two angles far along the
        degenerate direction, and the triples nearest each frame's input can land on
        opposite branches. Then each frame takes, of its two branches (each nearest its
        input), the one that makes no such step, nearest the inputs overall (Viterbi)."""
        before = self.values[frames[0] - 1, cols] if frames[0] > 0 else None
        after = self.values[frames[-1] + 1, cols] if frames[-1] + 1 < self.num_frames else None
        ref = np.vstack([r for r in (before, current, after) if r is not None])
        out = np.vstack([r for r in (before, chosen, after) if r is not None])
        had = np.abs(np.diff(ref, axis=0)) > 180.0
        if not np.any((np.abs(np.diff(out, axis=0)) > 180.0) & ~had):
            return chosen
        second = np.stack([raw[:, 0] + 180.0, (-raw[:, 1] if proper else 180.0 - raw[:, 1]),
                           raw[:, 2] + 180.0], axis=1)
        options = np.stack([_wrapped_near(raw, current), _wrapped_near(second, current)],
                           axis=1)   # n x 2 branches x 3
        if before is not None:
            options = np.concatenate([np.repeat(before[None, None], 2, axis=1), options])
        if after is not None:
            options = np.concatenate([options, np.repeat(after[None, None], 2, axis=1)])
        unary = np.sum((options - ref[:, None, :]) ** 2, axis=2)
        if before is not None:
            unary[0, 1] = np.inf
        if after is not None:
            unary[-1, 1] = np.inf
        # each step's penalty, prev branch x this branch, for all steps at once; the
        # two-state recursion itself in plain floats (the same sums and first-minimum
        # choices as numpy's argmin)
        steps = np.abs(options[1:, None, :, :] - options[:-1, :, None, :]) > 180.0
        bad = np.any(steps & ~had[:, None, None, :], axis=3)         # step x prev x this
        penalty = np.where(bad, 1e12, 0.0).tolist()
        unary_rows = unary.tolist()
        c0, c1 = unary_rows[0]
        back = []
        for ((p00, p01), (p10, p11)), (u0, u1) in zip(penalty, unary_rows[1:]):
            t00, t10, t01, t11 = c0 + p00, c1 + p10, c0 + p01, c1 + p11
            b0, b1 = (0 if t00 <= t10 else 1), (0 if t01 <= t11 else 1)
            back.append((b0, b1))
            c0 = (t00 if b0 == 0 else t10) + u0
            c1 = (t01 if b1 == 0 else t11) + u1
        pick = [0 if c0 <= c1 else 1]
        for b in reversed(back):
            pick.append(b[pick[-1]])
        pick = pick[::-1]
        path = options[np.arange(len(options)), pick]
        lo = 1 if before is not None else 0
        return path[lo:lo + len(chosen)]



def _wrapped_near(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Each angle shifted by whole turns to be nearest the reference."""
    return angles + 360.0 * np.round((reference - angles) / 360.0)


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
