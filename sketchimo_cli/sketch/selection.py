"""What a selection picks in the skeleton (paper Sec. 4): its joints, the chain's top-most
joint, the joints that may turn and the joint a root-path edit translates."""

from __future__ import annotations

import numpy as np

from ..motion.skeleton import Skeleton
from ..spec.model import Selection


def chain_between(skeleton: Skeleton, a: int, b: int) -> list[int]:
    """The shortest path in the skeleton tree from joint a to joint b, both included."""
    top = skeleton.common_ancestor(a, b)
    if top is None:
        raise ValueError(f"'{skeleton.names[a]}' and '{skeleton.names[b]}' are not connected")
    up = [a] + skeleton.ancestors(a)
    down = [b] + skeleton.ancestors(b)
    first = up[: up.index(top) + 1]
    second = down[: down.index(top)]
    return first + second[::-1]


def selection_joints(skeleton: Skeleton, selection: Selection) -> list[int]:
    return [skeleton.index[name] for name in selection.joints]


def chain_top(skeleton: Skeleton, selection: Selection) -> int:
    """The top-most joint of a selection (it keeps its world position during the edit)."""
    joints = selection_joints(skeleton, selection)
    top = skeleton.common_ancestor(*joints)
    if selection.kind == "single" and skeleton.parents[top] >= 0:
        return int(skeleton.parents[top])  # one non-root joint: FK control from its parent
    return int(top)


def drawn_joints(skeleton: Skeleton, selection: Selection) -> list[int]:
    """Joints whose paths can be drawn: the end joints that are not the chain's top-most."""
    joints = selection_joints(skeleton, selection)
    if selection.kind in ("average", "relational", "single"):
        return joints
    top = chain_top(skeleton, selection)
    return [j for j in dict.fromkeys(joints) if j != top]


def moving_joints(skeleton: Skeleton, selection: Selection) -> list[int]:
    """Joints whose rotations the edit may change: the chains from the top-most joint down to
    each drawn or selected joint, excluding the end joints themselves (their own rotation
    does not move their position). The top joint itself turns only when every branch below
    it leads to the selection (`top_is_free`): turning a branch point would swing the
    unselected parts hanging from it (the head on a hands edit, the other leg on a
    head-to-foot line)."""
    top = chain_top(skeleton, selection)
    ends = selection_joints(skeleton, selection)
    free = top_is_free(skeleton, selection)
    moving: dict[int, None] = {}
    for end in ends:
        for j in reversed(skeleton.ancestors(end)):
            if (j == top and free) or (j != top and skeleton.descends(j, top)):
                moving[j] = None
    return sorted(moving)


def top_is_free(skeleton: Skeleton, selection: Selection) -> bool:
    """Whether the selection's top joint may turn: always for a one-joint selection (the
    paper's FK control from its parent), otherwise when no child branch of it is free of
    selected joints."""
    if selection.kind == "single":
        return True
    top = chain_top(skeleton, selection)
    selected = set(selection_joints(skeleton, selection))
    for child in skeleton.children[top]:
        below = {child}
        stack = [child]
        while stack:
            for c in skeleton.children[stack.pop()]:
                below.add(c)
                stack.append(c)
        if not below & selected:
            return False
    return True


def translation_joint(skeleton: Skeleton, values: np.ndarray, selection: Selection) -> int | None:
    """The joint whose translation a one-joint selection edits (a root-path edit), or None.

    That is the selected joint when it has position channels and nothing above it moves in
    the clip: the root, or the first animated joint under a static dummy root (Bandai-Namco's
    joint_Root -> Hips)."""
    if selection.kind != "single":
        return None
    joint = skeleton.index[selection.joints[0]]
    if not skeleton.position_columns(joint):
        return None
    for ancestor in skeleton.ancestors(joint):
        cols = list(skeleton.channel_columns(ancestor))
        if cols and np.ptp(values[:, cols], axis=0).max() > 0:
            return None
    return joint
