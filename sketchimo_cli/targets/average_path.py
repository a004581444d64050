"""Average path (paper Sec. 4.3, Eq. 20): the mean trajectory of a joint set.

Eq. 21 asks every member to move by the stroke's offset of the mean. A member the edit
cannot move (the selection's top joint, which keeps its world position, or a joint hanging
rigidly from it: `held_members`) would leave the mean short of the stroke by its share (the
head of a head-and-trunk-tip average: half way). So the members that can move carry the
held ones' share: each is asked for n / n_free times the mean's offset, and the mean reaches
the stroke where they can go that far. An average none of whose members can move cannot
follow the stroke at all (the plan says so: `held_note`)."""

from __future__ import annotations

import numpy as np

from ..sketch.selection import selection_joints
from .base import TargetDefinition, TargetKind


def held_members(skeleton, joints, moving) -> list[int]:
    """The members of a joint set the edit cannot move: those below none of the joints it
    turns (`moving`; a joint's own turn does not move it)."""
    return [j for j in joints if not any(skeleton.descends(j, m) and j != m for m in moving)]


def held_note(skeleton, joints, moving, top) -> str | None:
    """One line naming the members an average cannot move and what follows, or None."""
    held = list(dict.fromkeys(held_members(skeleton, joints, moving)))
    if not held:
        return None
    names = ", ".join(skeleton.names[j] for j in held)
    why = f"{skeleton.names[top]} is the selection's top joint, which keeps its world position"
    below = [skeleton.names[j] for j in held if j != top]
    if below:
        why += f", and nothing between it and {', '.join(below)} turns"
    free = sum(j not in held for j in joints)
    carry = "the other member moves" if free == 1 else f"the other {free} members move"
    if free == 0:
        return (f"no member of the average path can move ({why}), so it cannot follow the "
                "stroke; select joints below the top one")
    return (f"the average path's member{'s' if len(held) > 1 else ''} {names} cannot move "
            f"({why}): {carry} "
            f"{len(joints) / free:.3g}x the stroke's offset to carry the average")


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

    def plan_notes(self, skeleton, joints, moving, top):
        note = held_note(skeleton, joints, moving, top)
        return [note] if note else []

    def vertex_targets(self, problem, t):
        """Each joint keeps its offset to the mean and goes where the mean's goal is, moved
        from the mean's input point by the members' share (n / n_free for a member the edit
        can move, none for a held one, module docstring)."""
        k = t - problem.first
        joints = problem.vertex_joints
        n = len(joints)
        plan = problem.plan
        held = set(held_members(problem.skeleton, joints, plan.moving))
        free = n - sum(j in held for j in joints)
        offsets = np.zeros((n, 3))
        for i, j in enumerate(joints):
            offsets[i] = plan.target.points[k] - problem.original_shown[j][k]
        goals = problem.goals
        px, depth = np.repeat(goals.px[k:k + 1], n, 0), np.repeat(goals.depth[k:k + 1], n)
        if held and free:
            share = np.array([0.0 if j in held else n / free for j in joints])
            px0, depth0 = plan.target.px[k], plan.target.depths[k]
            px = px0 + share[:, None] * (goals.px[k] - px0)
            depth = depth0 + share * (goals.depth[k] - depth0)
        return offsets, px, depth
