"""Stroke spec loader: YAML with line numbers, JSON Schema validation, semantic checks.

`load_spec` reads a spec file into `model.Spec`; every problem becomes one `SpecError` line
`spec.yaml:14: edits[2].stroke: needs at least 2 points`. `check_spec_against_motion` then
checks the spec against the clip it edits (joint names, frames, local frame joints) and
returns the soft problems as warnings. The format is `spec_v1.schema.json` beside this file;
stroke_specs/README.md describes it field by field.
"""

from __future__ import annotations

import difflib
import functools
import json
import math
import os
from collections.abc import Callable
from importlib import resources

import jsonschema
import numpy as np
import yaml

from .. import brushes
from ..errors import SpecError
from ..fileio import read_input
from ..motion.contacts import resolve_effectors
from ..motion.skeleton import Skeleton
from ..targets import TARGET_KINDS
from .camera import Camera
from .model import (
    SPEC_VERSION,
    BrushSpec,
    EditSpec,
    PinSpec,
    Selection,
    Settings,
    SpaceSpec,
    Spec,
    TargetSpec,
    TwistSpec,
)

SCHEMA_FILE = "spec_v1.schema.json"
ROTATION_TOL = 1e-6        # world_from_camera: |R^T R - I| and |det R - 1| bounds
MAX_ALIAS_EXPANSION = 20   # walked YAML nodes per distinct node before we call it a bomb
MIN_NODES_FOR_BOMB = 200_000

_STR_TAG = "tag:yaml.org,2002:str"
_MERGE_TAG = "tag:yaml.org,2002:merge"
_WEIGHT_KEYS = {"pose": "w_pose", "sketch": "w_sketch", "depth": "w_depth",
                "constraint": "w_constraint", "root": "w_root"}
_RANGE_KEYS = {"eta_px": float, "frames_per_height": float, "max_frames": int,
               "speed_threshold": float}
# Bare words that only work as a mapping key, and how to write them.
_NEEDS_MAPPING = {
    "joint_path": "{joint_path: JointName}",
    "local": "{local: JointName}",
    "dynamic": "{dynamic: alpha}",
    "retime": "{retime: {weight: w}}",
    "smooth": "{smooth: {weight: w}}",
    "exaggerate": "{exaggerate: {weight: w}}",
    "average": "{average: [A, B]}",
    "relational": "{relational: [A, B]}",
}
# The mapping forms a string-or-mapping field also accepts, for "unknown value" messages.
_OTHER_FORMS = {
    "space": "{local: JointName}, {dynamic: alpha}",
    "target": "{joint_path: JointName}",
    "range": "[first, last]",
    "brush": "{line: {level: h}}, {retime: {...}}, {linearize: {...}}, {smooth: {...}}, "
             "{exaggerate: {...}}",
}
_TYPE_NAMES = {"object": "a mapping", "array": "a list", "string": "a string",
               "integer": "an integer", "number": "a number", "boolean": "true or false",
               "null": "null"}


# --------------------------------------------------------------------------- public API

@functools.lru_cache(maxsize=1)
def spec_schema() -> dict:
    """The version-1 JSON Schema (draft 2020-12) as a dict."""
    text = resources.files(__package__).joinpath(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def load_spec(path: str | os.PathLike) -> Spec:
    """Read, validate and type a stroke spec file; raise one SpecError for the first problem."""
    source = str(path)
    return parse_spec(read_input(path, "a stroke spec", SpecError), source)


def decode_text(data: bytes | str, source: str) -> str:
    """A YAML file's text: UTF-8 (a BOM dropped), else one SpecError naming the byte."""
    if isinstance(data, str):
        return data[1:] if data.startswith("\ufeff") else data
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise SpecError(source, f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                        f"{exc.start})", line) from None


def parse_spec(data: bytes | str, source: str = "<spec>") -> Spec:
    """Parse spec text (bytes or str) as `load_spec` does, naming `source` in errors."""
    text = decode_text(data, source)
    tree, lines, root_line = _read_yaml(text, source)
    _validate(tree, lines, root_line, source)
    return _build(tree, lines, source)


def spec_problems(data: bytes | str, source: str = "<spec>"
                  ) -> tuple[Spec | None, list[SpecError]]:
    """Every problem of spec text, in file order (not only the first, as parse_spec raises):
    all schema problems, or when there are none, every camera's and every edit's first
    problem. Returns the spec (without the cameras and edits that have a problem; None when the
    schema is not met) and the problems."""
    try:
        text = decode_text(data, source)
        tree, lines, root_line = _read_yaml(text, source)
    except SpecError as exc:  # not YAML: nothing further can be read
        return None, [exc]
    problems = schema_errors(_validator(), tree, lines, root_line, source, _explain)
    if problems:
        return None, problems
    collected: list[SpecError] = []
    spec = _build(tree, lines, source, collected)
    collected.sort(key=lambda e: e.line if e.line is not None else math.inf)
    return spec, collected


def check_spec_against_motion(spec: Spec, skeleton: Skeleton, num_frames: int) -> list[str]:
    """Check a loaded spec against the clip it edits.

    Raises SpecError (with YAML path and line) for the first hard problem in file order: an
    unknown joint name (with a did-you-mean), a frame or range outside the clip, t_c outside
    its range, a chain whose end joints are equal or unconnected, a joint path asked of the
    chain's top-most joint, a local frame joint that is not a proper ancestor of every joint
    whose path the edit can draw. Returns warnings ("edits[1].stroke: ...") for soft ones.
    """
    problems, warnings = spec_motion_problems(spec, skeleton, num_frames)
    if problems:
        raise problems[0]
    return warnings


def spec_motion_problems(spec: Spec, skeleton: Skeleton, num_frames: int
                         ) -> tuple[list[SpecError], list[str]]:
    """Every edit's, pin's and setting's first problem against the clip, in file order, and
    the warnings (check_spec_against_motion raises the first problem)."""
    problems: list[SpecError] = []
    warnings: list[str] = []
    for edit in spec.edits:
        try:
            warnings += _check_edit(spec, edit, skeleton, num_frames)
        except SpecError as exc:
            problems.append(exc)
    for pin in spec.pins:
        try:
            _check_pin(spec, pin, skeleton, num_frames)
        except SpecError as exc:
            problems.append(exc)
    try:
        for k, name in enumerate(spec.settings.contact_joints or []):
            try:  # contacts also accept a name without its "namespace:" prefix
                resolve_effectors(skeleton, [name])
            except KeyError:
                _need_joint(spec, skeleton, name, f"settings.contact_joints[{k}]")
    except SpecError as exc:
        problems.append(exc)
    problems.sort(key=lambda e: e.line if e.line is not None else math.inf)
    return problems, warnings


# --------------------------------------------------------------------------- YAML

def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _line_of(lines: dict[str, int], path: str, default: int | None = None) -> int | None:
    """Line of a YAML path or of its nearest enclosing path (as Spec.line_of)."""
    while path:
        if path in lines:
            return lines[path]
        cut = max(path.rfind("."), path.rfind("["))
        path = path[:cut] if cut > 0 else ""
    return default


def _where(path: str) -> str:
    return path or "top level"


class _LineRecorder:
    """Walks the composed YAML node tree: records the line of every path, rejects duplicate
    and non-string keys, recursive aliases and alias bombs."""

    def __init__(self, source: str):
        self.source = source
        self.lines: dict[str, int] = {}
        self.visits = 0
        self.distinct: set[int] = set()
        self.stack: set[int] = set()

    def fail(self, path: str, message: str, node: yaml.Node) -> None:
        raise SpecError(self.source, f"{_where(path)}: {message}", node.start_mark.line + 1)

    def record(self, path: str, line: int, overwrite: bool) -> None:
        if overwrite or path not in self.lines:
            self.lines[path] = line

    def walk(self, node: yaml.Node, path: str, overwrite: bool = True) -> None:
        self.visits += 1
        self.distinct.add(id(node))
        if (self.visits > MIN_NODES_FOR_BOMB
                and self.visits > MAX_ALIAS_EXPANSION * len(self.distinct)):
            self.fail(path, "too many repeated YAML aliases", node)
        if isinstance(node, yaml.ScalarNode):
            return
        if id(node) in self.stack:
            self.fail(path, "a YAML alias refers to a node that contains it", node)
        self.stack.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                for i, item in enumerate(node.value):
                    child = _join(path, i)
                    self.record(child, item.start_mark.line + 1, overwrite)
                    self.walk(item, child, overwrite)
            elif isinstance(node, yaml.MappingNode):
                self.walk_mapping(node, path, overwrite, {})
        finally:
            self.stack.discard(id(node))

    def walk_mapping(self, node: yaml.MappingNode, path: str, overwrite: bool,
                     seen: dict[str, int]) -> None:
        merges = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                merges.append(value_node)
                continue
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag != _STR_TAG:
                shown = key_node.value if isinstance(key_node, yaml.ScalarNode) else "?"
                self.fail(path, f"key {shown} is not a string (quote it)", key_node)
            key = key_node.value
            line = key_node.start_mark.line + 1
            if key in seen:
                if not overwrite:
                    continue  # a merged key that an explicit key (or earlier merge) overrides
                self.fail(path, f"duplicate key '{key}' (first on line {seen[key]})", key_node)
            seen[key] = line
            child = _join(path, key)
            self.record(child, line, overwrite)
            self.walk(value_node, child, overwrite)
        # Merged keys (<<: *anchor) never override explicit ones, nor earlier merges.
        for merged in merges:
            sources = merged.value if isinstance(merged, yaml.SequenceNode) else [merged]
            for src in sources:
                if isinstance(src, yaml.MappingNode) and id(src) not in self.stack:
                    self.stack.add(id(src))
                    try:
                        self.walk_mapping(src, path, False, seen)
                    finally:
                        self.stack.discard(id(src))


class _Loader(yaml.SafeLoader):
    """SafeLoader whose bad timestamps (2020-13-45) are marked errors, not bare ValueErrors."""

    def construct_yaml_timestamp(self, node):
        try:
            return super().construct_yaml_timestamp(node)
        except ValueError as exc:
            raise yaml.constructor.ConstructorError(
                None, None, f"invalid date '{node.value}' ({exc})", node.start_mark) from None


_Loader.add_constructor("tag:yaml.org,2002:timestamp", _Loader.construct_yaml_timestamp)


def _read_yaml(text: str, source: str) -> tuple[object, dict[str, int], int]:
    """YAML text -> (plain data, path -> line, line of the top-level node)."""
    loader = None
    try:
        loader = _Loader(text)
        node = loader.get_single_node()
        if node is None or (isinstance(node, yaml.ScalarNode) and node.value == ""
                            and node.tag == "tag:yaml.org,2002:null"):
            raise SpecError(source, "empty file (a spec needs 'sketchimo', 'cameras' and "
                            "'edits')", 1)
        recorder = _LineRecorder(source)
        recorder.walk(node, "")
        data = loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        message = f"invalid YAML: {exc.problem or exc.context}"
        if exc.context and exc.problem and exc.problem.startswith("but "):
            message = f"invalid YAML: {exc.context}, {exc.problem}"
        elif exc.context and exc.problem:
            message += f" ({exc.context}"
            if exc.context_mark is not None and mark is not None \
                    and exc.context_mark.line != mark.line:
                message += f" on line {exc.context_mark.line + 1}"
            message += ")"
        raise SpecError(source, message, mark.line + 1 if mark else None) from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        raise SpecError(source, f"invalid YAML: unacceptable character #x{exc.character:04x} "
                        "(control characters are not allowed)", line) from None
    except yaml.YAMLError as exc:
        raise SpecError(source, f"invalid YAML: {exc}") from None
    except RecursionError:
        raise SpecError(source, "invalid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()
    return data, recorder.lines, node.start_mark.line + 1


# --------------------------------------------------------------------------- schema errors

@functools.lru_cache(maxsize=1)
def _validator() -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(spec_schema())


def _resolve(schema: dict) -> dict:
    """A subschema with its local "$ref" followed (its own keys win), for titles and bounds."""
    ref = schema.get("$ref", "")
    if not ref.startswith("#/$defs/"):
        return schema
    base = _resolve(spec_schema()["$defs"][ref[len("#/$defs/"):]])
    return {**base, **{k: v for k, v in schema.items() if k != "$ref"}}


def _plural(noun: str, n: int) -> str:
    if n == 1:
        return noun
    if noun.endswith("y") and noun[-2:-1] not in "aeiou":
        return noun[:-1] + "ies"
    return noun + "s"


def _item_noun(schema: dict) -> str:
    items = schema.get("items")
    title = _resolve(items).get("title") if isinstance(items, dict) else None
    return title.lower() if title else "item"


def _number(value) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return f"{value:g}" if value.is_integer() else repr(value)
    text = str(value)
    return text if len(text) <= 20 else f"{text[:6]}...({len(text)} digits)"


def _describe_value(value) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return f"the integer {_number(value)}"
    if isinstance(value, float):
        return f"the number {_number(value)}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"the string '{shown}'"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return f"a {type(value).__name__} ({value})"


def _suggest(word: str, options) -> str | None:
    options = [str(o) for o in options]
    folded = [o for o in options if o.lower() == str(word).lower()]
    if folded:
        return folded[0]
    close = difflib.get_close_matches(str(word), options, n=1, cutoff=0.6)
    return close[0] if close else None


def _quoted(words) -> str:
    return ", ".join(f"'{w}'" for w in words)


def _and(words) -> str:
    q = [f"'{w}'" for w in words]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " and " + q[-1]


def _bounds(schema: dict) -> str:
    parts = []
    for key, op in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="),
                    ("exclusiveMaximum", "<")):
        if key in schema:
            parts.append(f"{op} {_number(schema[key])}")
    return " and ".join(parts)


def _form_hint(schema: dict) -> str:
    title = str(schema.get("title", ""))
    return f" for a {title.lower()}" if title.endswith("camera") else ""


def _explain(error: jsonschema.ValidationError) -> tuple[str, str]:
    """(YAML path to report at, plain-English message) for one jsonschema error."""
    path = ""
    for part in error.absolute_path:
        path = _join(path, part)
    kind, schema, value = error.validator, _resolve(error.schema), error.instance

    if kind == "additionalProperties" and isinstance(value, dict):
        allowed = list(schema.get("properties", {}))
        extra = next((k for k in value if k not in allowed), None)
        if extra is None:
            return path, error.message
        guess = _suggest(extra, allowed)
        hint = f"did you mean '{guess}'?" if guess else f"allowed keys: {_quoted(allowed)}"
        return _join(path, extra), f"unknown key '{extra}'{_form_hint(schema)} ({hint})"
    if kind == "required" and isinstance(value, dict):
        missing = [k for k in schema.get("required", []) if k not in value]
        noun = "key" if len(missing) == 1 else "keys"
        return path, f"missing required {noun} {_and(missing)}{_form_hint(schema)}"
    if kind == "type":
        types = error.validator_value
        types = [types] if isinstance(types, str) else list(types)
        expected = " or ".join(_TYPE_NAMES.get(t, t) for t in types)
        message = f"expected {expected}, got {_describe_value(value)}"
        if "string" in types and (value is None or isinstance(value, (bool, int, float))):
            message += " (quote it to use it as a name)"
        return path, message
    if kind in ("minItems", "maxItems") and isinstance(value, list):
        noun = _item_noun(schema)
        lo, hi = schema.get("minItems"), schema.get("maxItems")
        if lo is not None and lo == hi:
            return path, f"needs exactly {lo} {_plural(noun, lo)} (got {len(value)})"
        if kind == "minItems":
            return path, f"needs at least {lo} {_plural(noun, lo)}"
        return path, f"takes at most {hi} {_plural(noun, hi)} (got {len(value)})"
    if kind in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        return path, f"{_number(value)} is out of range: must be {_bounds(schema)}"
    if kind == "const" and path == "sketchimo":
        shown = _number(value) if isinstance(value, (int, float)) and not isinstance(
            value, bool) else _describe_value(value)
        return path, f"unsupported format version {shown}: this sketchimo reads version " \
            f"{SPEC_VERSION}"
    if kind in ("const", "enum"):
        allowed = [error.validator_value] if kind == "const" else list(error.validator_value)
        field = path.rsplit(".", 1)[-1]
        if isinstance(value, str) and value in _NEEDS_MAPPING:
            return path, f"'{value}' needs a value: write {_NEEDS_MAPPING[value]}"
        others = f", or {_OTHER_FORMS[field]}" if field in _OTHER_FORMS else ""
        shown = f"'{value}'" if isinstance(value, str) else _describe_value(value)
        message = f"unknown value {shown} (allowed: {_quoted(allowed)}{others})"
        guess = _suggest(value, allowed) if isinstance(value, str) else None
        return path, message + (f"; did you mean '{guess}'?" if guess else "")
    if kind == "minLength":
        if "propertyNames" in error.schema_path:
            return path, "a name must not be empty"
        return path, "must not be empty"
    if kind == "uniqueItems" and isinstance(value, list):
        twice = next((v for i, v in enumerate(value) if v in value[:i]), None)
        if twice is not None:
            return path, f"lists '{twice}' more than once"
    if kind in ("minProperties", "maxProperties") and isinstance(value, dict):
        allowed = list(schema.get("properties", {}))
        if schema.get("maxProperties") == 1:
            got = f" (got {_and(value)})" if value else ""
            return path, f"give exactly one of {_quoted(allowed)}{got}"
        return path, f"must not be empty: give {' and/or '.join(repr(a) for a in allowed)}"
    return path, error.message


def _validate(data, lines: dict[str, int], root_line: int, source: str) -> None:
    raise_first_error(_validator(), data, lines, root_line, source, _explain)


def raise_first_error(validator: jsonschema.Draft202012Validator, data,
                      lines: dict[str, int], root_line: int, source: str,
                      explain: Callable[[jsonschema.ValidationError], tuple[str, str]]) -> None:
    """Raise a SpecError for the first schema problem in file order, in plain words (the
    stroke-spec and batch-manifest loaders share this)."""
    errors = schema_errors(validator, data, lines, root_line, source, explain)
    if errors:
        raise errors[0]


def schema_errors(validator: jsonschema.Draft202012Validator, data,
                  lines: dict[str, int], root_line: int, source: str,
                  explain: Callable[[jsonschema.ValidationError], tuple[str, str]]
                  ) -> list[SpecError]:
    """Every schema problem as a SpecError, in file order, one per YAML path and message."""
    errors = list(validator.iter_errors(data))
    if not errors:
        return []
    # An unknown key next to a missing one is usually a typo of it: report the typo.
    typo_at = {tuple(e.absolute_path) for e in errors if e.validator == "additionalProperties"}
    kept = [e for e in errors
            if not (e.validator == "required" and tuple(e.absolute_path) in typo_at)]
    explained = list(dict.fromkeys(explain(e) for e in kept))
    # File order; ties keep jsonschema's (schema-keyword) order.
    order = sorted(range(len(explained)),
                   key=lambda i: _line_of(lines, explained[i][0], root_line))
    return [SpecError(source, f"{_where(path)}: {message}", _line_of(lines, path, root_line))
            for path, message in (explained[i] for i in order)]


# --------------------------------------------------------------------------- typed spec

class _Builder:
    """Turns schema-valid data into the model dataclasses, checking what a schema cannot."""

    def __init__(self, lines: dict[str, int], source: str):
        self.lines = lines
        self.source = source

    def fail(self, path: str, message: str) -> None:
        raise SpecError(self.source, f"{_where(path)}: {message}", _line_of(self.lines, path))

    def check_finite(self, value, path: str) -> None:
        """Every number must be finite (YAML .nan, .inf pass a JSON Schema `number`)."""
        if isinstance(value, dict):
            for k, v in value.items():
                self.check_finite(v, _join(path, k))
        elif isinstance(value, list):
            for i, v in enumerate(value):
                self.check_finite(v, _join(path, i))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                ok = math.isfinite(float(value))
            except OverflowError:
                ok = False
            if ok:
                return
            parent, _, last = path.rpartition("[")
            head = parent.rpartition("[")[0]
            if head.endswith(".stroke") and last.rstrip("]").isdigit():
                self.fail(parent, f"point has a coordinate that is not a finite number "
                                  f"({_number(value)})")
            self.fail(path, f"must be a finite number (got {_number(value)})")

    def camera(self, name: str, raw: dict) -> Camera:
        path = _join("cameras", name)
        w, h = (int(v) for v in raw.get("resolution", (1920, 1080)))
        if "world_from_camera" in raw:
            return self.matrix_camera(name, raw, path, w, h)
        position = np.asarray(raw["position"], dtype=float)
        look_at = np.asarray(raw["look_at"], dtype=float)
        up = np.asarray(raw.get("up", (0.0, 1.0, 0.0)), dtype=float)
        fov_y = float(raw.get("fov_y", 40.0))
        ortho = raw.get("orthographic")
        if ortho is not None and "fov_y" in raw:
            self.fail(_join(path, "orthographic"), "an orthographic camera has no fov_y: "
                      "give orthographic: {scale: ...} or fov_y, not both")
        forward = look_at - position
        if np.linalg.norm(forward) < 1e-12:
            self.fail(_join(path, "look_at"), "equals position: the view direction is undefined")
        if np.linalg.norm(up) == 0.0:
            self.fail(_join(path, "up"), "must not be the zero vector")
        up = up / np.linalg.norm(up)
        if np.linalg.norm(np.cross(forward / np.linalg.norm(forward), up)) < 1e-9:
            where = _join(path, "up") if "up" in raw else path
            what = "up" if "up" in raw else "the default up [0, 1, 0]"
            self.fail(where, f"{what} is parallel to the view direction (position to "
                             "look_at); give an up vector across the view")
        try:
            return Camera.look_at(name, position, look_at, up, fov_y, (w, h),
                                  raw.get("principal_point"), float(raw.get("pixel_aspect", 1.0)),
                                  None if ortho is None else float(ortho["scale"]))
        except ValueError as exc:
            self.fail(path, str(exc))
        raise AssertionError  # unreachable: fail() raises

    def matrix_camera(self, name: str, raw: dict, path: str, w: int, h: int) -> Camera:
        mpath = _join(path, "world_from_camera")
        m = np.asarray(raw["world_from_camera"], dtype=float).reshape(4, 4)  # rows or flat 16
        if np.max(np.abs(m[3] - [0.0, 0.0, 0.0, 1.0])) > ROTATION_TOL:
            flat = np.ndim(raw["world_from_camera"]) == 1
            self.fail(mpath if flat else _join(mpath, 3), "the last row must be [0, 0, 0, 1]"
                      + (" (entries 12-15 of the flat list)" if flat else ""))
        rot = m[:3, :3]
        off = float(np.max(np.abs(rot.T @ rot - np.eye(3))))
        if off > ROTATION_TOL:
            self.fail(mpath, f"the upper-left 3x3 block is not orthonormal (largest error of "
                             f"R^T R - I is {off:.3g}, allowed {ROTATION_TOL:g})")
        det = float(np.linalg.det(rot))
        if abs(det - 1.0) > ROTATION_TOL:
            self.fail(mpath, f"the upper-left 3x3 block has determinant {det:.6g}: a "
                             "reflection, not a rotation (it must be +1)")
        k = raw["intrinsics"]
        return Camera(name, m, float(k["fx"]), float(k["fy"]), float(k["cx"]), float(k["cy"]),
                      w, h, raw.get("projection") == "orthographic")

    def edit(self, i: int, raw: dict, cameras: dict[str, Camera]) -> EditSpec:
        path = f"edits[{i}]"
        cam = raw["camera"]
        if cam not in cameras:
            guess = _suggest(cam, cameras)
            known = f"defined: {_quoted(cameras)}" if cameras else "no cameras are defined"
            self.fail(_join(path, "camera"), f"unknown camera '{cam}' ({known}"
                      + (f"; did you mean '{guess}'?)" if guess else ")"))
        frame = int(raw["frame"])
        twist = self.twist(raw["twist"]) if "twist" in raw else None
        select = self.selection(raw["select"]) if "select" in raw \
            else Selection("single", (twist.joint,))
        space = self.space(raw.get("space", "global"))
        target = self.target(path, raw.get("target", "auto"), select)
        brush = self.brush(raw.get("brush", "line"))
        line_kind = "relational_line" if select.kind == "relational" else target.kind
        if (brushes.brush(brush.kind).paths_only and line_kind in TARGET_KINDS
                and not TARGET_KINDS[line_kind].is_path):
            self.fail(_join(path, "brush"), f"brush '{brush.kind}' works on a path over time, "
                      f"not on a {line_kind.replace('_', ' ')}")
        frame_range = None
        if raw.get("range", "auto") != "auto":
            first, last = (int(v) for v in raw["range"])
            if first > last:
                self.fail(_join(path, "range"), f"first frame {first} is after last frame {last}")
            if not first <= frame <= last:
                self.fail(_join(path, "range"), f"[{first}, {last}] does not contain the "
                          f"edit's frame {frame}")
            frame_range = (first, last)
        stroke = np.asarray(raw.get("stroke", []), dtype=float).reshape(-1, 2)
        if len(stroke) and np.all(stroke == stroke[0]):
            self.fail(_join(path, "stroke"), "all points are the same: the stroke has no length")
        return EditSpec(index=i, camera=cam, frame=frame, select=select, space=space,
                        target=target, frame_range=frame_range, brush=brush, stroke=stroke,
                        path=path, line=_line_of(self.lines, path),
                        pins=self.pins(raw.get("pins", []), _join(path, "pins")), twist=twist)

    def pins(self, raw: list, path: str) -> tuple[PinSpec, ...]:
        out = []
        for k, pin in enumerate(raw):
            ppath = _join(path, k)
            frames = None
            if "frames" in pin:
                first, last = (int(v) for v in pin["frames"])
                if first > last:
                    self.fail(_join(ppath, "frames"), f"first frame {first} is after last "
                              f"frame {last}")
                frames = (first, last)
            at = tuple(float(v) for v in pin["at"]) if "at" in pin else None
            out.append(PinSpec(pin["joint"], frames, at, bool(pin.get("orientation", False)),
                               float(pin.get("weight", PinSpec.weight)), ppath))
        return tuple(out)

    @staticmethod
    def twist(raw: dict) -> TwistSpec:
        degrees = float(raw["degrees"]) if "degrees" in raw else None
        return TwistSpec(raw["joint"], degrees, float(raw.get("radius", TwistSpec.radius)))

    @staticmethod
    def selection(raw) -> Selection:
        if isinstance(raw, list):
            return Selection("chain" if len(raw) == 2 else "single", tuple(raw))
        (kind, joints), = raw.items()
        return Selection(kind, tuple(joints))

    @staticmethod
    def space(raw) -> SpaceSpec:
        if raw == "global":
            return SpaceSpec()
        return SpaceSpec(local=raw.get("local"), dynamic=float(raw.get("dynamic", 0.0)))

    def target(self, path: str, raw, select: Selection) -> TargetSpec:
        tpath = _join(path, "target")
        if isinstance(raw, dict):
            joint = raw["joint_path"]
            if select.kind not in ("chain", "single"):
                self.fail(_join(tpath, "joint_path"), f"a {select.kind} selection offers no "
                          f"joint paths (use target {select.kind}_"
                          f"{'path' if select.kind == 'average' else 'line'} or auto)")
            if joint not in select.joints:
                self.fail(_join(tpath, "joint_path"), f"'{joint}' is not one of the selected "
                          f"joints ({_quoted(select.joints)})")
            return TargetSpec("joint_path", joint)
        needs = TARGET_KINDS[raw].selections if raw in TARGET_KINDS else (select.kind,)
        if select.kind not in needs:
            form = {"chain": "two end joints [A, B]", "average": "{average: [A, B, ...]}",
                    "relational": "{relational: [A, B, ...]}"}[needs[0]]
            self.fail(tpath, f"target {raw} needs a selection of {form}, not a "
                             f"{select.kind} selection")
        return TargetSpec(raw)

    @staticmethod
    def brush(raw) -> BrushSpec:
        if isinstance(raw, str):
            return BrushSpec(raw)
        (kind, opts), = raw.items()
        defaults = BrushSpec()
        return BrushSpec(kind, level=int(opts.get("level", defaults.level)),
                         weight=float(opts.get("weight", defaults.weight)),
                         radius_px=float(opts.get("radius_px", defaults.radius_px)),
                         keep_length=bool(opts.get("keep_length", defaults.keep_length)),
                         sigma_s=float(opts.get("sigma_s", defaults.sigma_s)))

    @staticmethod
    def settings(raw: dict) -> Settings:
        out: dict = {}
        for key, attr in _WEIGHT_KEYS.items():
            if key in raw.get("weights", {}):
                out[attr] = float(raw["weights"][key])
        for key, cast in _RANGE_KEYS.items():
            if key in raw.get("range", {}):
                out[key] = cast(raw["range"][key])
        if "profile" in raw:
            out["profile"] = raw["profile"]
        if "contact_joints" in raw:
            out["contact_joints"] = list(raw["contact_joints"])
        return Settings(**out)


def _build(data: dict, lines: dict[str, int], source: str,
           problems: list[SpecError] | None = None) -> Spec:
    """The typed spec; raises the first problem, or with `problems` given collects every
    camera's and every edit's first problem there and goes on."""
    b = _Builder(lines, source)
    failed: set[str] = set()  # blocks with a problem already (not built again)

    def each(block: str, make, *args):
        if problems is None:
            return make(*args)
        if block in failed:
            return None
        try:
            return make(*args)
        except SpecError as exc:
            problems.append(exc)
            failed.add(block)
            return None

    if problems is None:
        b.check_finite(data, "")
    else:  # per block, so a bad number in one edit does not hide another edit's problem
        for key, value in data.items():
            items = enumerate(value) if isinstance(value, list) else \
                value.items() if key == "cameras" and isinstance(value, dict) else [(None, value)]
            for k, v in items:
                block = key if k is None else _join(key, k)
                each(block, b.check_finite, v, block)
    cameras = {name: each(_join("cameras", name), b.camera, name, raw)
               for name, raw in data["cameras"].items()}
    edits = [each(_join("edits", i), b.edit, i, raw, cameras)
             for i, raw in enumerate(data["edits"])]
    settings = b.settings(data.get("settings", {}))
    pins = each("pins", b.pins, data.get("pins", []), "pins")
    if problems is not None:  # what could be built, for the checks against a clip
        cameras = {name: cam for name, cam in cameras.items() if cam is not None}
        edits = [e for e in edits if e is not None]
    return Spec(version=int(data["sketchimo"]), cameras=cameras, edits=edits,
                settings=settings, source=source, lines=lines, pins=pins or ())


# --------------------------------------------------------------------------- against a clip

def _spec_fail(spec: Spec, path: str, message: str) -> None:
    raise SpecError(spec.source, f"{path}: {message}", spec.line_of(path))


def _need_joint(spec: Spec, skeleton: Skeleton, name: str, path: str) -> int:
    if name in skeleton.index:
        return skeleton.index[name]
    guess = _suggest(name, skeleton.names)
    _spec_fail(spec, path, f"no joint '{name}' in the skeleton"
               + (f" (did you mean '{guess}'?)" if guess else ""))
    raise AssertionError  # unreachable


def _root_of(skeleton: Skeleton, joint: int) -> int:
    up = skeleton.ancestors(joint)
    return up[-1] if up else joint


def _lowest_common_ancestor(skeleton: Skeleton, a: int, b: int) -> int | None:
    up_b = set([b] + skeleton.ancestors(b))
    return next((j for j in [a] + skeleton.ancestors(a) if j in up_b), None)


def _check_edit(spec: Spec, edit: EditSpec, skeleton: Skeleton, num_frames: int) -> list[str]:
    p = edit.path or f"edits[{edit.index}]"
    if edit.twist is not None:  # before the selection, which a twist may leave implicit
        _check_twist(spec, edit, skeleton)
    sel = edit.select
    names = skeleton.names
    joints = []
    for k, name in enumerate(sel.joints):
        jpath = f"{p}.select[{k}]" if sel.kind in ("chain", "single") \
            else f"{p}.select.{sel.kind}[{k}]"
        joints.append(_need_joint(spec, skeleton, name, jpath))
    local = _need_joint(spec, skeleton, edit.space.local, f"{p}.space.local") \
        if edit.space.local else None
    if edit.target.joint is not None:
        _need_joint(spec, skeleton, edit.target.joint, f"{p}.target.joint_path")

    last = num_frames - 1
    clip = f"frames 0..{last}" if num_frames > 0 else "the clip has no frames"
    if not 0 <= edit.frame <= last:
        _spec_fail(spec, f"{p}.frame", f"frame {edit.frame} is outside the clip ({clip})")
    if edit.frame_range is not None:
        first, end = edit.frame_range
        if first > end:
            _spec_fail(spec, f"{p}.range", f"first frame {first} is after last frame {end}")
        if first < 0 or end > last:
            _spec_fail(spec, f"{p}.range", f"[{first}, {end}] reaches outside the clip "
                       f"({clip})")
        if not first <= edit.frame <= end:
            _spec_fail(spec, f"{p}.range", f"[{first}, {end}] does not contain the edit's "
                       f"frame {edit.frame}")

    drawn = list(joints)  # single, average, relational: every selected joint
    if sel.kind == "chain":
        a, b = joints
        if a == b:
            _spec_fail(spec, f"{p}.select", "the two end joints must be different")
        top = _lowest_common_ancestor(skeleton, a, b)
        if top is None or _root_of(skeleton, a) != _root_of(skeleton, b):
            _spec_fail(spec, f"{p}.select", f"'{names[a]}' and '{names[b]}' are not connected "
                       "(they are in different skeleton trees)")
        drawn = [j for j in joints if j != top]
        if edit.target.kind == "joint_path" and skeleton.index[edit.target.joint] == top:
            _spec_fail(spec, f"{p}.target.joint_path", f"'{names[top]}' is the chain's "
                       "top-most joint (it is held in place); a joint path is offered only "
                       f"for {_quoted(names[j] for j in drawn)}")
    if edit.target.kind == "joint_path":
        drawn = [skeleton.index[edit.target.joint]]
    if local is not None:
        for j in drawn:
            ancestors = skeleton.ancestors(j)
            if local not in ancestors:
                if ancestors:
                    near = _quoted(names[a] for a in ancestors[:5])
                    more = ", ..." if len(ancestors) > 5 else ""
                    hint = f" (its ancestors, nearest first: {near}{more})"
                else:
                    hint = f" ('{names[j]}' is a root joint: use the global space)"
                _spec_fail(spec, f"{p}.space.local",
                           f"'{names[local]}' is not an ancestor of '{names[j]}'{hint}")

    for pin in edit.pins:
        _check_pin(spec, pin, skeleton, num_frames)
    warnings = []
    camera = spec.cameras.get(edit.camera)
    if camera is not None and len(edit.stroke) and \
            _misses_image(edit.stroke, camera.width, camera.height):
        warnings.append(f"{p}.stroke: entirely outside the image of camera '{edit.camera}' "
                        f"([0, {camera.width}] x [0, {camera.height}] px)")
    return warnings


def _check_pin(spec: Spec, pin: PinSpec, skeleton: Skeleton, num_frames: int) -> None:
    _need_joint(spec, skeleton, pin.joint, f"{pin.path}.joint")
    if pin.frames is not None and (pin.frames[0] < 0 or pin.frames[1] > num_frames - 1):
        _spec_fail(spec, f"{pin.path}.frames", f"[{pin.frames[0]}, {pin.frames[1]}] reaches "
                   f"outside the clip (frames 0..{num_frames - 1})")


def _check_twist(spec: Spec, edit: EditSpec, skeleton: Skeleton) -> None:
    from ..motion.profiles import bone_direction

    path = f"{edit.path}.twist.joint"
    j = _need_joint(spec, skeleton, edit.twist.joint, path)
    if len(skeleton.joints[j].rotation_order) != 3:
        _spec_fail(spec, path, f"'{edit.twist.joint}' has {len(skeleton.joints[j].rotation_order)}"
                   " rotation channels; a twist needs three")
    if bone_direction(skeleton, j) is None:
        _spec_fail(spec, path, f"'{edit.twist.joint}' has no bone (no child offset or End "
                   "Site) to turn about")


def _misses_image(stroke: np.ndarray, width: float, height: float) -> bool:
    """True when no point or segment of the polyline touches [0, width] x [0, height]."""
    pts = np.asarray(stroke, dtype=float).reshape(-1, 2)
    inside = (pts[:, 0] >= 0) & (pts[:, 0] <= width) & (pts[:, 1] >= 0) & (pts[:, 1] <= height)
    if inside.any() or len(pts) < 2:
        return not inside.any()
    start, delta = pts[:-1], np.diff(pts, axis=0)
    t_in, t_out = np.zeros(len(start)), np.ones(len(start))
    hit = np.ones(len(start), dtype=bool)
    for axis, hi in ((0, width), (1, height)):  # Liang-Barsky clipping of each segment
        for pk, qk in ((-delta[:, axis], start[:, axis]), (delta[:, axis], hi - start[:, axis])):
            hit &= ~((pk == 0) & (qk < 0))
            with np.errstate(divide="ignore", invalid="ignore"):
                r = qk / pk
            t_in = np.where(pk < 0, np.maximum(t_in, r), t_in)
            t_out = np.where(pk > 0, np.minimum(t_out, r), t_out)
    return not np.any(hit & (t_in <= t_out))
