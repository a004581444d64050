"""Brushes and target kinds are registered kinds: the schemas name exactly the registry's
keys, and a brush defined only in a test (its class plus one registry entry) edits a clip
end to end with no change anywhere else."""

from __future__ import annotations

import json
import types
import typing
import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from sketchimo_cli import api
from sketchimo_cli.brushes import BRUSHES, brush
from sketchimo_cli.brushes.base import PathBrush, PathFigures, path_figures
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.report.edit_picture import EditPicture, edit_svg, plots_speed
from sketchimo_cli.report.report import ReportContext, run_report
from sketchimo_cli.sketch.plan import plan_to_dict
from sketchimo_cli.targets import TARGET_KINDS, target_kind

ROOT = Path(__file__).resolve().parents[1]
SPEC_SCHEMA = ROOT / "sketchimo_cli" / "spec" / "spec_v1.schema.json"
REPORT_SCHEMA = ROOT / "sketchimo_cli" / "report" / "report_v1.schema.json"
EXAMPLES = ROOT / "stroke_specs" / "examples"
SAMPLES = ROOT / "sample_motions"


def test_spec_schema_brushes_are_the_registry():
    defs = json.loads(SPEC_SCHEMA.read_text())["$defs"]
    assert set(defs["brush_mapping"]["properties"]) == set(BRUSHES)
    assert set(defs["brush"]["then"]["enum"]) <= set(BRUSHES)


def test_spec_schema_targets_are_the_registry():
    defs = json.loads(SPEC_SCHEMA.read_text())["$defs"]
    words = set(defs["target"]["then"]["enum"]) - {"auto"}
    mapped = set(defs["joint_path_target"]["properties"])
    assert words | mapped == set(TARGET_KINDS)


def test_report_schema_kinds_are_the_registry():
    defs = json.loads(REPORT_SCHEMA.read_text())["$defs"]
    assert set(defs["target_kind"]["enum"]) == set(TARGET_KINDS)
    forms = [f["$ref"] for f in defs["edit"]["properties"]["brush"]["oneOf"]]
    assert sorted(forms) == sorted(f"#/$defs/{name}_brush" for name in BRUSHES)
    for name in BRUSHES:
        assert defs[f"{name}_brush"]["properties"]["kind"]["const"] == name


def _resolve(schema: dict, defs: dict) -> dict:
    """A schema with its `$ref` (into `$defs`, as deep as it points) followed."""
    while "$ref" in schema:
        node: object = {"$defs": defs}
        for part in schema["$ref"].removeprefix("#/").split("/"):
            node = node[part]
        schema = node
    return schema


def _block(schema: dict, defs: dict) -> tuple[set[str], set[str]]:
    """An object schema's properties and required keys."""
    schema = _resolve(schema, defs)
    return set(schema.get("properties", {})), set(schema.get("required", []))


def _dataclass_of(hint: object) -> type | None:
    """The dataclass a field's type names (optional or not), else None."""
    args = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
    return next((a for a in args if is_dataclass(a)), None)


def _check_matches(cls: type, schema: dict, defs: dict, where: str) -> None:
    """A figures dataclass has exactly its schema block's properties, its optional fields
    exactly the block's non-required ones; the same for its dataclass-typed fields."""
    props, required = _block(schema, defs)
    json_fields = [f for f in fields(cls) if f.metadata.get("json", True)]
    assert {f.name for f in json_fields} == props, where
    assert {f.name for f in json_fields if not f.metadata.get("optional")} == required, where
    hints = typing.get_type_hints(cls)
    for f in json_fields:
        nested = _dataclass_of(hints[f.name])
        if nested is not None:
            prop = _resolve(_resolve(schema, defs)["properties"][f.name], defs)
            _check_matches(nested, prop, defs, f"{where}.{f.name}")


@pytest.mark.parametrize("name", sorted(BRUSHES))
def test_each_brush_figures_are_its_report_schema_block(name):
    defs = json.loads(REPORT_SCHEMA.read_text())["$defs"]
    _check_matches(BRUSHES[name].figures_type, defs[f"{name}_brush"], defs, f"{name}_brush")


def test_a_brush_reads_its_own_options_without_a_model_field():
    from sketchimo_cli.spec.schema import parse_spec

    text = (EXAMPLES / "walk_hand_retime.yaml").read_text()
    spec = parse_spec(text, "walk_hand_retime.yaml")
    brush_spec = spec.edits[0].brush
    assert brush_spec.option("weight") == brush_spec.weight
    assert brush_spec.option("not_an_option", 7) == 7


def test_unknown_names_are_one_clear_error():
    with pytest.raises(ValueError, match="unknown brush 'paint'"):
        brush("paint")
    with pytest.raises(ValueError, match="unknown target kind 'blob'"):
        target_kind("blob")


@dataclass(kw_only=True)
class LiftFigures(PathFigures):
    """The test-only brush's report block: a path brush's and the lift asked for."""

    weight: float
    lift_px: float


class LiftBrush(PathBrush):
    """A test-only brush: lifts the brushed frames of a path by `weight` pixels upwards
    on the screen (moved in the sketch space at the path's own depth)."""

    name = "test_lift"
    figures_type = LiftFigures

    def moved_points(self, points, brushed, spec):
        moved = points.copy()
        moved[brushed] += spec.weight * self.up_per_px
        return moved

    def goals(self, plan, fps):
        cam = plan.camera
        depth = float(np.mean(plan.target.depths))
        # one pixel up on screen is depth / fy along the camera's up axis (image y runs down)
        self.up_per_px = cam.world_from_camera[:3, 1] * depth / cam.fy
        return super().goals(plan, fps)

    def figures(self, plan, goals, after_points, frame_time):
        return path_figures(plan, after_points, frame_time, LiftFigures,
                            lift_px=plan.edit.brush.weight)


def test_a_brush_registered_in_a_test_edits_end_to_end(monkeypatch):
    monkeypatch.setitem(BRUSHES, LiftBrush.name, LiftBrush())
    clip = SAMPLES / "walk.bvh"
    spec_path = EXAMPLES / "walk_hand_retime.yaml"
    if not clip.exists() or not spec_path.exists():
        pytest.fail(f"missing committed sample {clip} or {spec_path}")
    motion = api.load_motion(clip)
    spec = api.load_spec(spec_path)
    edit = spec.edits[0]
    edit.brush = replace(edit.brush, kind="test_lift", weight=8.0)
    run = run_spec(motion, spec)
    summary = run_report(run, motion.skeleton, ReportContext(str(clip), str(spec_path)), 0.0)
    report = summary.to_json()
    entry = report["edits"][0]
    assert entry["brush"]["kind"] == "test_lift"
    assert isinstance(summary.edits[0].brush, LiftFigures)
    assert list(entry["brush"])[-2:] == ["max_distance_from_path", "lift_px"]
    assert entry["brush"]["lift_px"] == entry["brush"]["weight"] == 8.0
    brushed = entry["brush"]["brushed_frames"]
    assert brushed, "the lift stroke brushed no frame"
    plan = run.plans[0]
    first = plan.frame_range[0]
    before = plan.target.px
    after = np.asarray(entry["edited_px"])
    rows = [f - first for f in brushed]
    lift = before[rows, 1] - after[rows, 1]          # screen y grows downwards
    assert np.median(lift) == pytest.approx(8.0, abs=1.5)
    outside = [k for k in range(len(before)) if k + first not in brushed]
    assert outside, "the whole range was brushed"
    assert entry["residual_px"]["after"]["mean"] < 1.5
    # the edit picture plots its speed, as for every registered path brush (no list to edit)
    picture = EditPicture(plan_to_dict(plan, motion.skeleton, motion.frame_time),
                          summary.edits[0])
    speed = [g for g in ET.fromstring(edit_svg(picture)).iter("{http://www.w3.org/2000/svg}g")
             if "speed" in (g.get("class") or "")]
    assert speed and not plots_speed("line") and not plots_speed("paint")


def test_api_all_is_what_the_readme_lists():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Python API", 1)[1].split("\n## ", 1)[0]
    listed = [line.split("`")[1] for line in section.splitlines() if line.startswith("| `")]
    assert listed == list(api.__all__)
    assert all(hasattr(api, name) for name in api.__all__)
