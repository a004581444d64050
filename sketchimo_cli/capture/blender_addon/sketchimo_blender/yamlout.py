"""A small YAML writer for stroke specs (Blender's Python need not have PyYAML).

Mappings become block mappings, lists of numbers or of short scalars flow lists, strings
double-quoted (JSON escapes, which YAML reads the same), numbers in repr form.
"""

import json
import math
import re

_PLAIN_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_SPECIAL = {"y", "n", "yes", "no", "on", "off", "true", "false", "null"}


def _scalar(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"not a finite number: {value}")
        return repr(value)
    return json.dumps(str(value), ensure_ascii=False)


def _key(key) -> str:
    text = str(key)
    plain = _PLAIN_KEY.match(text) and text.lower() not in _SPECIAL
    return text if plain else _scalar(text)


def _is_flat(value) -> bool:
    return isinstance(value, list) and all(not isinstance(v, (list, dict)) for v in value)


def _flow(value) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)}: {_flow(v)}" for k, v in value.items()) + "}"
    return _scalar(value)


def _lines(value, indent: int) -> list:
    pad = " " * indent
    out = []
    if isinstance(value, dict):
        for key, item in value.items():
            head = f"{pad}{_key(key)}:"
            if isinstance(item, dict) and item:
                out.append(head)
                out += _lines(item, indent + 2)
            elif isinstance(item, list) and item and not _is_flat(item):
                out.append(head)
                out += _lines(item, indent)
            else:
                out.append(f"{head} {_flow(item)}")
        return out
    for item in value:  # a list of lists or mappings
        if isinstance(item, dict) and item:
            inner = _lines(item, indent + 2)
            out.append(f"{pad}- {inner[0].lstrip()}")
            out += inner[1:]
        else:
            out.append(f"{pad}- {_flow(item)}")
    return out


def dump(doc: dict, header: str = "") -> str:
    """YAML text of a document of dicts, lists, strings, numbers, booleans and None."""
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    return "\n".join(lines + _lines(doc, 0)) + "\n"
