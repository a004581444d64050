"""The sketch target kinds, looked up by name: one module per kind, one line each below.

Adding a target kind: its module (a `base.TargetKind` subclass), a line in `_BUILT_IN`, its
name in spec_v1.schema.json's target enum and report_v1.schema.json's target kinds, and a
section in stroke_specs/README.md. The order below is the order candidates are offered in
(ties in Eq. 11 are broken by depth, then by this order).
"""

from __future__ import annotations

from .average_path import AveragePath
from .base import TargetDefinition, TargetKind
from .body_line import BodyLine
from .joint_path import JointPath
from .relational_line import RelationalLine

_BUILT_IN: tuple[TargetKind, ...] = (BodyLine(), JointPath(), AveragePath(), RelationalLine())

TARGET_KINDS: dict[str, TargetKind] = {k.name: k for k in _BUILT_IN}

__all__ = ["TARGET_KINDS", "TargetDefinition", "TargetKind", "offered_targets", "target_kind"]


def target_kind(name: str) -> TargetKind:
    """The target kind registered under a name."""
    try:
        return TARGET_KINDS[name]
    except KeyError:
        raise ValueError(f"unknown target kind '{name}' (known: {', '.join(TARGET_KINDS)})"
                         ) from None


def offered_targets(skeleton, selection) -> list[TargetDefinition]:
    """The targets a selection offers, in a fixed order (ties in Eq. 11 are broken by depth)."""
    return [d for kind in TARGET_KINDS.values() for d in kind.offers(skeleton, selection)]
