"""Average path (paper Sec. 4.3, Eq. 20): the mean trajectory of a joint set."""

from __future__ import annotations

import numpy as np

from ..sketch.selection import selection_joints
from .base import TargetDefinition, TargetKind


class AveragePath(TargetKind):
    name = "average_path"
    is_path = True
    selections = ("average",)

    def offers(self, skeleton, selection):
        if selection.kind != "average":
            return []
        return [TargetDefinition(self.name, tuple(selection_joints(skeleton, selection)))]

    def place(self, space, positions, rotations, joints, frames):
        pts = np.mean([space.shown_joint(positions, rotations, j, frames) for j in joints],
                      axis=0)
        return pts, frames

    def vertex_targets(self, problem, t):
        """Each joint keeps its offset to the mean; all go where the mean's goal is."""
        k = t - problem.first
        n = len(problem.vertex_joints)
        offsets = np.zeros((n, 3))
        for i, j in enumerate(problem.vertex_joints):
            offsets[i] = problem.plan.target.points[k] - problem.original_shown[j][k]
        goals = problem.goals
        return offsets, np.repeat(goals.px[k:k + 1], n, 0), np.repeat(goals.depth[k:k + 1], n)
