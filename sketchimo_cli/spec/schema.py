"""Stroke spec loader: YAML with line numbers, JSON Schema validation, the typed model.

`load_spec` reads a spec file into `model.Spec`; every problem becomes one `SpecError` line
`spec.yaml:14: edits[2].stroke: needs at least 2 points`. The rooms of the loader:
yaml_lines.py (the YAML reader with line numbers, shared by every loader), schema_errors.py
(the wording of schema errors), build.py (the typed model) and clip_checks.py
(`check_spec_against_motion`: the spec against the clip it edits). The format is
`spec_v1.schema.json` beside this file; stroke_specs/README.md describes it field by field.
"""

from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path

from ..errors import SpecError
from ..fileio import read_input
from .build import build_spec
from .clip_checks import check_spec_against_motion, spec_motion_problems
from .model import Spec
from .schema_errors import explain, raise_first_error, schema_errors
from .schema_fast import Validator
from .yaml_lines import decode_text, read_yaml

__all__ = ["SCHEMA_FILE", "spec_schema", "load_spec", "parse_spec", "spec_problems",
           "check_spec_against_motion", "spec_motion_problems", "decode_text"]

SCHEMA_FILE = "spec_v1.schema.json"


@functools.lru_cache(maxsize=1)
def spec_schema() -> dict:
    """The version-1 JSON Schema (draft 2020-12) as a dict."""
    # beside this module: importlib.resources would load zipfile and its readers (2-3 ms)
    text = Path(__file__).with_name(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def load_spec(path: str | os.PathLike) -> Spec:
    """Read, validate and type a stroke spec file; raise one SpecError for the first problem."""
    source = str(path)
    return parse_spec(read_input(path, "a stroke spec", SpecError), source)


def parse_spec(data: bytes | str, source: str = "<spec>") -> Spec:
    """Parse spec text (bytes or str) as `load_spec` does, naming `source` in errors."""
    text = decode_text(data, source)
    tree, lines, root_line = read_yaml(text, source)
    _validate(tree, lines, root_line, source)
    return build_spec(tree, lines, source)


def spec_problems(data: bytes | str, source: str = "<spec>"
                  ) -> tuple[Spec | None, list[SpecError]]:
    """Every problem of spec text, in file order (not only the first, as parse_spec raises):
    all schema problems, or when there are none, every camera's and every edit's first
    problem. Returns the spec (without the cameras and edits that have a problem; None when the
    schema is not met) and the problems."""
    try:
        text = decode_text(data, source)
        tree, lines, root_line = read_yaml(text, source)
    except SpecError as exc:  # not YAML: nothing further can be read
        return None, [exc]
    problems = schema_errors(_validator(), tree, lines, root_line, source, explain)
    if problems:
        return None, problems
    collected: list[SpecError] = []
    spec = build_spec(tree, lines, source, collected)
    collected.sort(key=lambda e: e.line if e.line is not None else math.inf)
    return spec, collected


@functools.lru_cache(maxsize=1)
def _validator() -> Validator:
    return Validator(spec_schema())


def _validate(data, lines: dict[str, int], root_line: int, source: str) -> None:
    raise_first_error(_validator(), strokes_checked(data), lines, root_line, source, explain)


def strokes_checked(data):
    """The document with each well-formed stroke cut to its first two points, for the schema:
    a stroke of plain [x, y] number pairs is checked here in one pass (jsonschema would
    descend into every point); any other stroke is left whole for the schema to report."""
    if not isinstance(data, dict) or not isinstance(data.get("edits"), list):
        return data
    edits = []
    for edit in data["edits"]:
        stroke = edit.get("stroke") if isinstance(edit, dict) else None
        if isinstance(stroke, list) and len(stroke) > 2 and all(
                type(p) is list and len(p) == 2 and type(p[0]) in (int, float)
                and type(p[1]) in (int, float) for p in stroke):
            edit = dict(edit, stroke=stroke[:2])
        edits.append(edit)
    return dict(data, edits=edits)
