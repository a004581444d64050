"""The typed per-edit figures (solve.result.EditFigures) and their one JSON form
(report.report.figures_json): the fields are the schema's keys, optional ones are left out
while None, nullable ones are kept as null, and a real run's figures are typed all the way
down, the brush's own block included (its report entry is that block's JSON)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from sketchimo_cli import api
from sketchimo_cli.brushes import BRUSHES
from sketchimo_cli.report.report import figures_json, report_schema
from sketchimo_cli.solve.result import (
    EditFigures,
    MeanMax,
    PinError,
    PinFigure,
    SolverFigures,
)

ROOT = Path(__file__).resolve().parents[1]
HEADER = {"edit", "frame", "camera", "space", "status", "gate", "brush"}


def _json_fields(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls) if f.metadata.get("json", True)}


def test_figure_fields_are_the_schema_keys_of_an_edit():
    edit = report_schema()["$defs"]["edit"]
    assert _json_fields(EditFigures) | HEADER == set(edit["properties"])
    optional = {f.name for f in dataclasses.fields(EditFigures) if f.metadata.get("optional")}
    assert set(edit["required"]) == set(edit["properties"]) - optional


def test_optional_fields_are_left_out_while_none_and_nullable_ones_kept():
    pin = PinFigure(joint="Hand", frames=[3, 9], at=None, orientation=False, weight=10.0,
                    error=PinError(0.1, 0.001, 4), met=True)
    assert figures_json(pin) == {"joint": "Hand", "frames": [3, 9], "at": None,
                                 "orientation": False, "weight": 10.0,
                                 "error": {"max": 0.1, "of_height": 0.001, "worst_frame": 4},
                                 "met": True}
    solver = SolverFigures("resampled", True, 0, 0)
    assert figures_json(solver) == {"status": "resampled", "success": True, "iterations": 0,
                                    "levels": 0}
    assert figures_json((MeanMax(1.0, 2.0),)) == [{"mean": 1.0, "max": 2.0}]


def _untyped(value, where: str) -> list[str]:
    """Paths of plain dicts inside typed figures."""
    if isinstance(value, dict):
        return [where]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _untyped(v, f"{where}[{i}]")]
    if dataclasses.is_dataclass(value):
        return [p for f in dataclasses.fields(value)
                for p in _untyped(getattr(value, f.name), f"{where}.{f.name}")]
    return []


def test_a_run_carries_typed_figures_and_the_report_is_their_json():
    examples = ROOT / "stroke_specs" / "examples"
    for name, clip in (("wave_pinned_hand", "wave"), ("walk_time_stretch", "walk"),
                       ("wave_forearm_twist", "wave"), ("wave_hand_smooth", "wave")):
        outcome = api.edit_clip(ROOT / "sample_motions" / f"{clip}.bvh",
                                examples / f"{name}.yaml")
        (figures,) = outcome.run.figures
        assert isinstance(figures, EditFigures)
        assert _untyped(figures, name) == []
        (entry,) = outcome.report["edits"]
        summary = outcome.summary.edits[0]
        assert summary.figures is figures
        for key, value in figures_json(figures).items():
            assert entry[key] == value, (name, key)
        assert isinstance(summary.brush, BRUSHES[entry["brush"]["kind"]].figures_type)
        assert entry["brush"] == figures_json(summary.brush)
        if name == "walk_time_stretch":
            assert entry["brush"]["stretch"] == figures_json(figures.stretch)
            assert summary.brush.stretch is figures.stretch and summary.brush.keep_length is False
            assert figures.brush.stretch is None   # the solve's block; the report merges it
            assert figures.solver.paths is None and "paths" not in entry["solver"]
        if name == "wave_pinned_hand":
            assert figures.pins and all(isinstance(p, PinFigure) for p in figures.pins)
        if name == "wave_forearm_twist":
            assert figures.twist is not None and entry["twist"]["joint"] == figures.twist.joint
