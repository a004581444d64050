"""What a sketch target kind is (paper Sec. 4): which selections offer it, how its vertices
are placed in a sketch space, and what each vertex asks of the solve at a frame.

A target kind is one module with one `TargetKind` subclass, listed in `targets/__init__.py`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..motion.skeleton import Skeleton
    from ..sketch.spaces import SketchSpace
    from ..solve.problem import EditProblem
    from ..spec.model import Selection


@dataclass(frozen=True)
class TargetDefinition:
    """A candidate target before it is placed in a sketch space.

    `joints` is, for a body line, the chain from the first selected joint to the second; for a
    joint path, the one joint; for an average path or relational line, the set in given order.
    """

    kind: str
    joints: tuple[int, ...]


class TargetKind:
    """One kind of sketch target, looked up by name (`targets.target_kind(name)`)."""

    name: str = ""
    is_path: bool = False
    """One vertex per frame of the range (a path over time), else one per joint at t_c."""
    static: bool = False
    """A pose at t_c only: solved at t_c and the stroke met as drawn (no easing)."""
    rigid: bool = False
    """A chain of bones of fixed lengths: the stroke is met by the line's own length about
    its top joint (targets.body_line.fit_own_length), not at arc-length fractions."""
    selections: tuple[str, ...] = ()
    """The selection kinds (`chain`, `single`, `average`, `relational`) that offer it."""

    def cornered(self, joints: tuple[int, ...]) -> bool:
        """Whether the target is a polyline of straight stretches meeting at corners at its
        joints, so its stroke is smoothed no wider than keeps them (a body line:
        sketch.conditioning.line_sigma_caps)."""
        return self.rigid

    def offers(self, skeleton: Skeleton, selection: Selection) -> list[TargetDefinition]:
        """The candidates of this kind a selection offers, in a fixed order."""
        raise NotImplementedError

    def place(self, space: SketchSpace, positions: np.ndarray, rotations: np.ndarray,
              joints: tuple[int, ...], frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The vertices as shown in the space (n x 3) and the frame of each."""
        raise NotImplementedError

    def plan_notes(self, skeleton: Skeleton, joints: tuple[int, ...], moving: list[int],
                   top: int) -> list[str]:
        """Lines the plan warns with for this target (the joints the edit turns: `moving`;
        its top joint, which keeps its world position: `top`)."""
        return []

    def stroke_goals(self, line_px: np.ndarray, stroke: np.ndarray, params: np.ndarray,
                     points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each vertex's parameter along the stroke (drawn in the target's direction) and its
        stroke point c_i, given the correspondence's (`params`, `points`); a kind that reads
        a stroke by its shape overrides this."""
        return params, points

    def vertex_targets(self, problem: EditProblem, t: int
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per vertex joint at frame t: shown-space offset, pixel goal c, depth goal d."""
        raise NotImplementedError


def shown_at_tc(space: SketchSpace, positions: np.ndarray, rotations: np.ndarray,
                joints: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """A line's vertices: each joint as shown at t_c."""
    t_c = space.t_c
    pts = np.array([space.shown_joint(positions, rotations, j, [t_c])[0] for j in joints])
    return pts, np.full(len(joints), t_c)
