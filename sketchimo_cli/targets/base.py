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

    def offers(self, skeleton: Skeleton, selection: Selection) -> list[TargetDefinition]:
        """The candidates of this kind a selection offers, in a fixed order."""
        raise NotImplementedError

    def place(self, space: SketchSpace, positions: np.ndarray, rotations: np.ndarray,
              joints: tuple[int, ...], frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The vertices as shown in the space (n x 3) and the frame of each."""
        raise NotImplementedError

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
