"""Body line (paper Sec. 4.1): the chain between two selected joints, as posed at t_c."""

from __future__ import annotations

import numpy as np

from ..sketch.selection import chain_between, selection_joints
from .base import TargetDefinition, TargetKind, shown_at_tc


class BodyLine(TargetKind):
    name = "body_line"
    static = True
    selections = ("chain",)

    def offers(self, skeleton, selection):
        if selection.kind != "chain":
            return []
        a, b = selection_joints(skeleton, selection)
        return [TargetDefinition(self.name, tuple(chain_between(skeleton, a, b)))]

    def place(self, space, positions, rotations, joints, frames):
        return shown_at_tc(space, positions, rotations, joints)

    def vertex_targets(self, problem, t):
        goals = problem.goals
        return np.zeros((len(problem.vertex_joints), 3)), goals.px, goals.depth
