"""Joint path (paper Sec. 4.2): one joint's trajectory over the range."""

from __future__ import annotations

import numpy as np

from ..sketch.selection import drawn_joints, selection_joints
from .base import TargetDefinition, TargetKind


class JointPath(TargetKind):
    name = "joint_path"
    is_path = True
    selections = ("chain", "single")

    def offers(self, skeleton, selection):
        if selection.kind == "chain":
            return [TargetDefinition(self.name, (j,))
                    for j in drawn_joints(skeleton, selection)]
        if selection.kind == "single":
            return [TargetDefinition(self.name, (selection_joints(skeleton, selection)[0],))]
        return []

    def place(self, space, positions, rotations, joints, frames):
        return space.shown_joint(positions, rotations, joints[0], frames), frames

    def vertex_targets(self, problem, t):
        k = t - problem.first
        goals = problem.goals
        return np.zeros((1, 3)), goals.px[k:k + 1], goals.depth[k:k + 1]
