"""`sketchimo validate`: every problem of a spec is one line (not only the first), --json
gives them all with file and line, --strict makes a warning a failure (exit 4)."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from sketchimo_cli import api
from sketchimo_cli.cli import main

from .conftest import ROOT, SAMPLES

CAMERA = "cameras:\n  front: {position: [0, 100, 400], look_at: [0, 100, 0]}\n"
EDIT = ("  - camera: front\n    frame: {frame}\n    select: [RightShoulder, {joint}]\n"
        "    {key}: {stroke}\n")


def _spec(tmp_path: Path, edits: list[dict], camera: str = CAMERA) -> Path:
    text = "sketchimo: 1\n" + camera + "edits:\n"
    for e in edits:
        text += EDIT.format(**{"frame": 10, "joint": "RightHand", "key": "stroke",
                               "stroke": "[[900, 400], [950, 380]]", **e})
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


def _errors(result) -> list[str]:
    return [line for line in result.output.splitlines() if line.startswith("sketchimo: error:")]


def test_three_schema_mistakes_are_three_lines(tmp_path):
    spec = _spec(tmp_path, [{"key": "strok"}, {"stroke": "[[900, 400]]"}, {"frame": -3}])
    result = CliRunner().invoke(main, ["validate", str(spec)])
    assert result.exit_code == 2
    lines = _errors(result)
    assert len(lines) == 3, result.output
    assert ":8: edits[0].strok: unknown key" in lines[0]
    assert ":12: edits[1].stroke: needs at least 2 points" in lines[1]
    assert ":14: edits[2].frame: " in lines[2]
    assert "Traceback" not in result.output


def test_mistakes_of_every_stage_are_one_line_each(tmp_path):
    """A camera that cannot be built, an edit naming an unknown camera (found while
    building the spec), a joint and a frame the clip does not have (against the clip)."""
    camera = CAMERA + "  side: {position: [0, 100, 400], look_at: [0, 100, 400]}\n"
    spec = _spec(tmp_path, [{"joint": "RightHnd"}, {}, {"frame": 9999}], camera)
    text = spec.read_text().replace("camera: front\n    frame: 10\n    select: [RightShoulder, "
                                    "RightHand]", "camera: fornt\n    frame: 10\n    select: "
                                    "[RightShoulder, RightHand]", 1)
    spec.write_text(text)
    result = CliRunner().invoke(main, ["validate", str(spec), "--motion",
                                       str(SAMPLES / "wave.bvh")])
    assert result.exit_code == 2
    lines = _errors(result)
    assert [line.split(": ")[3] for line in lines] == [
        "cameras.side.look_at", "edits[0].select[1]", "edits[1].camera", "edits[2].frame"]
    assert "did you mean 'RightHand'" in lines[1] and "9999 is outside the clip" in lines[3]


def test_json_lists_every_error_with_file_and_line(tmp_path):
    spec = _spec(tmp_path, [{"key": "strok"}, {"stroke": "[[900, 400]]"}, {"frame": -3}])
    result = CliRunner().invoke(main, ["validate", str(spec), "--json"])
    assert result.exit_code == 2
    data = json.loads(result.stdout)
    assert data["valid"] is False
    assert [(e["file"], e["line"]) for e in data["errors"]] == [(str(spec), 8), (str(spec), 12),
                                                                (str(spec), 14)]
    assert all(e["text"] == f"{e['file']}:{e['line']}: {e['message']}" for e in data["errors"])


def test_valid_spec_json_and_text(tmp_path):
    spec = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
    result = CliRunner().invoke(main, ["validate", str(spec), "--motion",
                                       str(SAMPLES / "wave.bvh"), "--json"])
    assert result.exit_code == 0
    data = json.loads(result.stdout)
    assert data["valid"] and data["errors"] == [] and data["edits"] == 1
    text = CliRunner().invoke(main, ["validate", str(spec)])
    assert text.exit_code == 0 and text.output.strip().endswith("1 edits)")
    assert api.validation_report(spec)["valid"]


def test_strict_makes_a_warning_a_failure(tmp_path):
    spec = _spec(tmp_path, [{"stroke": "[[5000, 5000], [5100, 5050]]"}])
    clip = str(SAMPLES / "wave.bvh")
    lenient = CliRunner().invoke(main, ["validate", str(spec), "--motion", clip])
    assert lenient.exit_code == 0
    assert "sketchimo: warning:" in lenient.output and "outside the image" in lenient.output
    strict = CliRunner().invoke(main, ["validate", str(spec), "--motion", clip, "--strict"])
    assert strict.exit_code == 4
    assert "a failure under --strict" in _errors(strict)[-1]


def test_quiet_prints_only_what_fails_the_check(tmp_path):
    """-q: a valid spec prints nothing (not its 'valid' line, nor a warning that does not
    fail it); under --strict the warnings are the failure and stay, as errors always do."""
    spec = _spec(tmp_path, [{"stroke": "[[5000, 5000], [5100, 5050]]"}])
    clip = str(SAMPLES / "wave.bvh")
    quiet = CliRunner().invoke(main, ["validate", str(spec), "--motion", clip, "-q"])
    assert quiet.exit_code == 0 and quiet.stdout == "" and quiet.stderr == ""
    strict = CliRunner().invoke(main, ["validate", str(spec), "--motion", clip, "-q",
                                       "--strict"])
    assert strict.exit_code == 4
    assert "outside the image" in strict.stderr and "a failure under --strict" in strict.stderr
    bad = _spec(tmp_path, [{"frame": 9999}])
    broken = CliRunner().invoke(main, ["validate", str(bad), "--motion", clip, "-q"])
    assert broken.exit_code == 2 and "9999 is outside the clip" in broken.stderr


def test_an_unreadable_spec_or_clip_is_one_line_each(tmp_path):
    result = CliRunner().invoke(main, ["validate", str(tmp_path / "none.yaml"), "--motion",
                                       str(tmp_path / "none.bvh")])
    assert result.exit_code == 2
    assert len(_errors(result)) == 2 and all("no such file" in e for e in _errors(result))
