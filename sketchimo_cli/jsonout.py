"""Strict JSON out: `NaN` and `Infinity` never appear in what sketchimo prints or writes."""

from __future__ import annotations

import json
import math

from .errors import InputError


def strict_json(obj, **kwargs) -> str:
    """`json.dumps` refusing non-finite numbers: the error names the first such field (the
    inputs that make one are refused earlier; this is the last guard)."""
    try:
        return json.dumps(obj, allow_nan=False, **kwargs)
    except ValueError:
        path = _first_non_finite(obj, "")
        if path is None:
            raise
        where, value = path
        raise InputError("output", f"{where or 'value'}: would be {value}, not a finite "
                         "number (an input value is out of any usable range)") from None


def _first_non_finite(obj, where: str):
    """(JSON path, value) of the first NaN/Infinity in obj, iteratively; None when none."""
    stack = [(where, obj)]
    while stack:
        where, item = stack.pop()
        if isinstance(item, float) and not math.isfinite(item):
            return where, item
        if isinstance(item, dict):
            stack.extend((f"{where}.{k}" if where else str(k), v)
                         for k, v in reversed(list(item.items())))
        elif isinstance(item, (list, tuple)):
            stack.extend((f"{where}[{i}]", v) for i, v in reversed(list(enumerate(item))))
    return None
