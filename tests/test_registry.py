"""Brushes and target kinds are registered kinds: the schemas name exactly the registry's
keys, and a brush defined only in a test (its class plus one registry entry) edits a clip
end to end with no change anywhere else."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sketchimo_cli import api
from sketchimo_cli.brushes import BRUSHES, brush
from sketchimo_cli.brushes.base import PathBrush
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
    reported = set(defs["brush_report"]["properties"]["kind"]["enum"])
    assert reported | {defs["line_brush"]["properties"]["kind"]["const"]} == set(BRUSHES)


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


class LiftBrush(PathBrush):
    """A test-only brush: lifts the brushed frames of a path by `weight` pixels upwards
    on the screen (moved in the sketch space at the path's own depth)."""

    name = "test_lift"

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
