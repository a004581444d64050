"""The edit report's JSON Schema (sketchimo_cli/report/report_v1.schema.json): real reports of
the example runs validate, the schema is itself valid and documents every property, and a
report is deterministic once `timings` is dropped."""

from __future__ import annotations

import copy
import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml
from jsonschema import Draft202012Validator

from sketchimo_cli import api
from sketchimo_cli.report.report import report_json

from .conftest import ROOT, SAMPLES

SCHEMA_PATH = ROOT / "sketchimo_cli" / "report" / "report_v1.schema.json"
LINK = ROOT / "stroke_specs" / "report_v1.schema.json"
EXAMPLES = ROOT / "stroke_specs" / "examples"

RUNS = {  # spec -> clip: a line brush on each target kind, and each other brush
    "wave_hand_path": "wave",
    "walk_hand_retime": "walk",
    "wave_hand_smooth": "wave",
    "wave_hand_linearize": "wave",
    "walk_hips_path": "walk",
    "jump_body_line": "jump",
    "jump_hands_average": "jump",
}


def schema() -> dict:
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


def validator() -> Draft202012Validator:
    return Draft202012Validator(schema())


def errors(report: dict) -> list[str]:
    return [f"{'/'.join(str(p) for p in e.absolute_path)}: {e.message[:300]}"
            for e in validator().iter_errors(report)]


def paths(name: str) -> tuple[Path, Path]:
    return SAMPLES / f"{RUNS[name]}.bvh", EXAMPLES / f"{name}.yaml"


@cache
def _cached_report(name: str) -> dict:
    clip, spec = paths(name)
    return api.edit_clip(clip, spec).report


def report_of(name: str) -> dict:
    """The report of one example run (solved once per session; each caller gets a copy)."""
    return copy.deepcopy(_cached_report(name))


def fresh_report(name: str, **kwargs) -> dict:
    clip, spec = paths(name)
    return api.edit_clip(clip, spec, **kwargs).report


def test_schema_is_valid_draft_2020_12():
    s = schema()
    Draft202012Validator.check_schema(s)
    assert s["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert s["$id"] == "https://sketchimo.invalid/stroke_specs/report_v1.schema.json"
    assert s["properties"]["schema_version"]["const"] == 1


def test_stroke_specs_link_is_the_package_schema():
    assert LINK.is_symlink(), f"{LINK} should be a link to the package's schema"
    assert LINK.resolve() == SCHEMA_PATH.resolve()


def _resolve(node: dict, root: dict) -> dict:
    """The subschema a `$ref` points to (a JSON pointer into the schema), else {}."""
    ref = node.get("$ref", "")
    if not ref.startswith("#/"):
        return {}
    for part in ref.removeprefix("#/").split("/"):
        root = root[part]
    return root


def _walk(node, where: str):
    """Every (location, subschema) below node, except `if` conditions (they test a shape,
    they do not describe one)."""
    if isinstance(node, dict):
        yield where, node
        for key, value in node.items():
            if key != "if":
                yield from _walk(value, f"{where}/{key}")
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _walk(value, f"{where}/{i}")


def test_every_property_has_a_title_and_description():
    root = schema()
    missing = []
    for where, node in _walk(root, "#"):
        props = node.get("properties")
        if not isinstance(props, dict) or where.endswith("/properties"):
            continue
        for name, sub in props.items():
            target = sub if "description" in sub else _resolve(sub, root)
            for key in ("title", "description"):
                if not str(sub.get(key) or target.get(key) or "").strip():
                    missing.append(f"{where}/properties/{name}: no {key}")
    for name, sub in root["$defs"].items():
        if not str(sub.get("description", "")).strip():
            missing.append(f"#/$defs/{name}: no description")
    assert not missing, "\n".join(missing)


def test_fixed_shapes_are_closed():
    """Every object with listed properties refuses unknown keys, so a report key the schema
    does not document fails validation."""
    open_objects = [where for where, node in _walk(schema(), "#")
                    if isinstance(node.get("properties"), dict)
                    and not where.endswith("/properties")
                    and node.get("additionalProperties") is not False]
    assert not open_objects


@pytest.mark.parametrize("name", list(RUNS))
def test_example_report_validates(name):
    report = report_of(name)
    assert not errors(report), "\n".join(errors(report))
    assert report["status"] == "ok"
    assert len(report["timings"]["edits"]) == len(report["edits"]) == 1


def test_reports_cover_each_brush_and_target_kind():
    kinds = {report_of(n)["edits"][0]["target"]["kind"] for n in RUNS}
    brushes = {report_of(n)["edits"][0]["brush"]["kind"]
               for n in RUNS}
    assert kinds == {"joint_path", "body_line", "average_path"}
    assert brushes == {"line", "retime", "linearize", "smooth"}


def test_status_residual_over_limit_validates():
    report = fresh_report("wave_hand_path", max_residual_px=1e-6)
    assert report["status"] == "residual_over_limit"
    assert report["edits"][0]["status"] == "residual_over_limit"
    assert not errors(report), "\n".join(errors(report))


def test_empty_and_two_edit_specs_validate(tmp_path):
    """No edits at all; and a body line followed by a relational line (edit index 1, two
    per-edit timings)."""
    empty = tmp_path / "empty.yaml"
    empty.write_text("sketchimo: 1\ncameras: {}\nedits: []\n")
    report = api.edit_clip(SAMPLES / "jump.bvh", empty).report
    assert report["edits"] == [] and report["timings"]["edits"] == []
    assert not errors(report), "\n".join(errors(report))

    spec = yaml.safe_load((EXAMPLES / "jump_body_line.yaml").read_text())
    spec["edits"].append({"camera": spec["edits"][0]["camera"], "frame": 100,
                          "select": {"relational": ["LeftHand", "Head", "RightHand"]},
                          "range": [85, 115], "stroke": [[0.0, 0.0], [10.0, 10.0]]})
    two = tmp_path / "two.yaml"
    two.write_text(yaml.safe_dump(spec))
    space = api.sketch_spaces(SAMPLES / "jump.bvh", two, edit=1)[0][0]
    line = space["candidates"][space["chosen"]]["points_px"]
    spec["edits"][1]["stroke"] = (np.asarray(line) + [0.0, -3.0]).round(1).tolist()
    two.write_text(yaml.safe_dump(spec))
    report = api.edit_clip(SAMPLES / "jump.bvh", two).report
    assert [e["edit"] for e in report["edits"]] == [0, 1]
    assert report["edits"][1]["target"]["kind"] == "relational_line"
    assert len(report["timings"]["edits"]) == 2
    assert not errors(report), "\n".join(errors(report))


def test_schema_rejects_what_it_does_not_document():
    report = report_of("wave_hand_path")
    report["edits"][0]["residual_px"]["after"]["p95"] = 0.1
    assert errors(report)
    report = report_of("wave_hand_path")
    del report["timings"]
    assert errors(report)
    report = report_of("wave_hand_path")
    report["status"] = "diverged"
    assert errors(report)
    report = report_of("wave_hand_smooth")
    del report["edits"][0]["brush"]["energy"]
    assert errors(report), "a smooth brush's energy is required"


@pytest.mark.parametrize("name", ["wave_hand_path", "walk_hand_retime"])
def test_report_without_timings_is_deterministic(name):
    first, second = fresh_report(name), fresh_report(name)
    assert first["timings"]["total_s"] > 0
    for report in (first, second):
        report["timings"] = {"total_s": 0.0, "edits": []}
    assert report_json(first) == report_json(second)


def test_every_report_written_in_the_suite_is_checked_against_the_schema():
    """conftest sets SKETCHIMO_CHECK_REPORTS: report_json refuses a report the schema does
    not accept, so every report a test writes has been validated."""
    import os

    assert os.environ.get("SKETCHIMO_CHECK_REPORTS") == "1"
    report = copy.deepcopy(report_of("wave_hand_path"))
    assert report_json(report)
    report["status"] = "fine"
    with pytest.raises(ValueError, match="does not match report_v1.schema.json: status"):
        report_json(report)
