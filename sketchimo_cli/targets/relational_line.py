"""Relational line (paper Sec. 4.4): a joint set at t_c, its change carried over the range."""

from __future__ import annotations

import numpy as np

from ..sketch.selection import selection_joints
from ..solve.displacement import EASE_MAX_S, ease_in_out
from .base import TargetDefinition, TargetKind, shown_at_tc


class RelationalLine(TargetKind):
    name = "relational_line"
    selections = ("relational",)

    def offers(self, skeleton, selection):
        if selection.kind != "relational":
            return []
        return [TargetDefinition(self.name, tuple(selection_joints(skeleton, selection)))]

    def place(self, space, positions, rotations, joints, frames):
        return shown_at_tc(space, positions, rotations, joints)

    def vertex_targets(self, problem, t):
        """The stroke's (eased) screen offset at t_c, carried over the range."""
        k = t - problem.first
        goals = problem.goals
        ease = ease_in_out(np.array([t]), problem.first, problem.last,
                           longest=EASE_MAX_S * problem.motion.fps)[0]
        shift = ease * (goals.px - problem.plan.target.px)
        px = np.array([problem.original_px[j][k] for j in problem.vertex_joints]) + shift
        depth = np.array([problem.original_depth[j][k] for j in problem.vertex_joints])
        return np.zeros((len(problem.vertex_joints), 3)), px, depth
