"""Reading a profile file: its YAML with lines, checked against profile_v1.schema.json, and
resolved on a skeleton (cached while the file is unchanged)."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ...errors import InputError
from .cache import builtin_entry
from .model import AXIS_NAMES, SCHEMA_FILE, JointDoF, Profile, strip_namespace


@dataclass
class _Doc:
    data: dict
    lines: dict[str, int]
    source: str


def read_profile_yaml(path: Path) -> _Doc:
    """Parse and validate a profile file (cached while the file is unchanged)."""
    try:
        stamp = path.stat()
    except OSError:
        return _parse_yaml(path, None, None)
    return _parse_yaml(path, stamp.st_mtime_ns, stamp.st_size)


@lru_cache(maxsize=1)
def profile_schema() -> dict:
    """The version-1 profile JSON Schema (profile_v1.schema.json beside this module)."""
    # beside this module: importlib.resources would load zipfile and its readers (2-3 ms)
    text = Path(__file__).with_name(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


@lru_cache(maxsize=1)
def _validator():
    from ...spec.schema_fast import Validator

    return Validator(profile_schema())


@lru_cache(maxsize=64)
def _parse_yaml(path: Path, mtime_ns: int | None, size: int | None) -> _Doc:
    source = str(path)
    cached = builtin_entry(path)  # a built-in as read and checked before (cache.py)
    if cached is not None:
        data, lines = cached
    else:
        data, lines = _read_checked(path, source)
    doc = _Doc(data=data, lines=lines, source=source)
    if data.get("joints") is None:
        data["joints"] = []
    for i, entry in enumerate(data["joints"]):
        _prepare_entry(doc, i, entry)
    return doc


def _read_checked(path: Path, source: str) -> tuple[dict, dict[str, int]]:
    from ...spec.schema_errors import raise_first_error
    from ...spec.yaml_lines import read_yaml

    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(source, f"cannot read profile: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(source, f"not UTF-8 text (byte offset {exc.start})") from None
    try:
        data, lines, root_line = read_yaml(text, source)
    except InputError as exc:
        if exc.message.startswith("empty file"):
            raise InputError(source, "empty file (a profile needs 'profile', 'name' and "
                             "'joints')", exc.line) from None
        raise
    if not isinstance(data, dict):
        raise InputError(source, "a profile must be a YAML mapping with 'profile', 'name' and "
                         "'joints'", 1)
    raise_first_error(_validator(), data, lines, root_line, source, _explain)
    return data, lines


def _explain(error) -> tuple[str, str]:
    """Schema errors worded for profiles (the spec loader's wording otherwise)."""
    from ...spec.schema_errors import explain
    from ...spec.yaml_lines import join_path

    path = ""
    for part in error.absolute_path:
        path = join_path(path, part)
    if error.validator == "const" and path == "profile":
        return path, f"must be 1 (the profile format version), got {error.instance!r}"
    if error.validator == "oneOf" and path.startswith("joints["):
        return path, ("needs exactly one of 'name' (exact joint name) or 'match' (regular "
                      "expression)")
    if error.validator in ("required", "not") and path.startswith("joints[") and \
            isinstance(error.instance, dict):
        dof = error.instance.get("dof", "ball")
        if dof == "hinge":
            return path, ("a hinge needs 'axis': [x, y, z] in the joint's local frame (and "
                          "takes no 'axes')")
        if dof == "two_dof":
            return path, ("a two_dof joint needs 'axes': [[x, y, z], [x, y, z]], the two "
                          "allowed local axes (and takes no 'axis')")
        return path, f"a {dof} joint takes no 'axis' or 'axes'"
    return explain(error)


def _line(doc: _Doc, path: tuple) -> int | None:
    """1-based line of the YAML value at `path` (keys and list indices), or of its parent."""
    from ...spec.yaml_lines import join_path, line_of

    text = ""
    for part in path:
        text = join_path(text, part)
    return line_of(doc.lines, text)


def _fail(doc: _Doc, path: tuple, message: str) -> InputError:
    where = "".join(f"[{p}]" if isinstance(p, int) else (f".{p}" if i else str(p))
                    for i, p in enumerate(path))
    return InputError(doc.source, f"{where}: {message}" if where else message, _line(doc, path))


def _number(value) -> bool:
    """A finite number (a huge YAML integer that no float holds is not)."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return bool(np.isfinite(float(value)))
    except OverflowError:
        return False


def _vector(doc: _Doc, path: tuple, value) -> np.ndarray:
    if not all(_number(v) for v in value):
        raise _fail(doc, path, f"must be 3 finite numbers [x, y, z], got {value!r}")
    vec = np.array(value, dtype=float)
    n = float(np.linalg.norm(vec))
    if n < 1e-9:
        raise _fail(doc, path, "must not be the zero vector")
    return vec / n


def _prepare_entry(doc: _Doc, i: int, entry: dict) -> None:
    """The checks a schema cannot make (regular expressions, vectors, limit order, finite
    numbers), and the entry's parsed axes and limits."""
    here = ("joints", i)
    if "match" in entry:
        try:
            entry["_regex"] = re.compile(entry["match"])
        except re.error as exc:
            raise _fail(doc, here + ("match",), f"bad regular expression: {exc}") from None
    dof = entry.get("dof", "ball")
    if dof == "hinge":
        entry["_axes"] = _vector(doc, here + ("axis",), entry["axis"])[None]
    elif dof == "two_dof":
        a = _vector(doc, here + ("axes", 0), entry["axes"][0])
        b = _vector(doc, here + ("axes", 1), entry["axes"][1])
        b = b - (b @ a) * a
        if np.linalg.norm(b) < 1e-3:
            raise _fail(doc, here + ("axes",), "the two axes are parallel")
        entry["_axes"] = np.vstack([a, b / np.linalg.norm(b)])
    else:
        entry["_axes"] = np.eye(3) if dof == "ball" else np.zeros((0, 3))
    parsed = {}
    for key, value in (entry.get("limits") or {}).items():
        if not all(_number(v) for v in value):
            raise _fail(doc, here + ("limits", key), f"must be [lo, hi] in degrees, got "
                        f"{value!r}")
        lo, hi = float(value[0]), float(value[1])
        if lo > hi:
            raise _fail(doc, here + ("limits", key), f"lo > hi ({lo:g} > {hi:g})")
        parsed[AXIS_NAMES.index(key)] = (lo, hi)
    entry["_limits"] = parsed
    if not _number(entry.get("rigidity", 1.0)):
        raise _fail(doc, here + ("rigidity",), f"must be a finite number >= 0, got "
                    f"{entry['rigidity']!r}")


def _entry_matches(entry: dict, name: str) -> bool:
    short = strip_namespace(name)
    if "name" in entry:
        return entry["name"] in (name, short)
    return entry["_regex"].search(short) is not None


def resolve(doc: _Doc, skeleton, source: str) -> Profile:
    joints: dict[int, JointDoF] = {}
    entries = doc.data["joints"]
    for j, name in enumerate(skeleton.names):
        for entry in entries:
            if _entry_matches(entry, name):
                axes = np.array(entry["_axes"], dtype=float)
                axes.setflags(write=False)
                joints[j] = JointDoF(axes=axes, limits_deg=dict(entry["_limits"]),
                                     rigidity=float(entry.get("rigidity", 1.0)),
                                     kind=entry.get("dof", "ball"))
                break
    return Profile(name=doc.data["name"], joints=joints, source=source)


@lru_cache(maxsize=64)
def detect_rule(path: Path) -> dict:
    """A built-in profile's ``detect`` block, read without the schema check and the joint
    entries' preparation that the whole profile gets when it is chosen."""
    from ...spec.yaml_lines import read_yaml

    cached = builtin_entry(path)
    if cached is not None:
        data = cached[0]
    else:
        data = read_yaml(path.read_text(encoding="utf-8"), str(path))[0]
    detect = data.get("detect") if isinstance(data, dict) else None
    return detect if isinstance(detect, dict) else {}
