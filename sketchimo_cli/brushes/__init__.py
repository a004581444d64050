"""The brushes, looked up by the spec's name: one module per brush, one line each below.

Adding a brush: its module (a `base.Brush` subclass and its figures dataclass, `figures_type`),
a line in `_BUILT_IN`, its entry in spec_v1.schema.json's brush forms, its block `NAME_brush`
in report_v1.schema.json (tests/test_registry.py holds it to the dataclass) and a section in
stroke_specs/README.md.
"""

from __future__ import annotations

from .base import Brush, BrushGoals
from .exaggerate import ExaggerateBrush
from .line import LineBrush
from .linearize import LinearizeBrush
from .retime import RetimeBrush
from .smooth import SmoothBrush

_BUILT_IN: tuple[Brush, ...] = (LineBrush(), RetimeBrush(), LinearizeBrush(), SmoothBrush(),
                                ExaggerateBrush())

BRUSHES: dict[str, Brush] = {b.name: b for b in _BUILT_IN}

__all__ = ["BRUSHES", "Brush", "BrushGoals", "brush", "register"]


def brush(name: str) -> Brush:
    """The brush registered under a spec's brush name."""
    try:
        return BRUSHES[name]
    except KeyError:
        raise ValueError(f"unknown brush '{name}' (known: {', '.join(BRUSHES)})") from None


def register(new: Brush) -> Brush:
    """Add a brush under its name (a name may be registered once)."""
    if not new.name or new.name in BRUSHES:
        raise ValueError(f"brush name '{new.name}' is empty or taken")
    BRUSHES[new.name] = new
    return new
