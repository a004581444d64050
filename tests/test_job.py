"""`sketchimo edit` and a `sketchimo batch` job run through the one job runner: the same job
gives byte-identical reports (timings aside), the same files and the same exit class, for an
ok edit, a golden regression, a residual failure and --strict."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from sketchimo_cli.batch import load_manifest, run_batch
from sketchimo_cli.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "stroke_specs" / "examples"
SAMPLES = ROOT / "sample_motions"

# exit code of `sketchimo edit` for each job status
EXIT_OF = {"ok": 0, "regression": 1, "residual_over_limit": 3, "solver_failed": 3, "pin_missed": 3,
           "warned": 4}

CASES = {
    # name: (spec, edit options, manifest keys)
    "ok": ("wave_hand_path.yaml", [], {}),
    "regression": ("wave_hand_path.yaml", ["--check", "../wave.bvh", "--tol", "0.01"],
                   {"golden": "../wave.bvh", "tol": 0.01}),
    "residual": ("walk_arm_swing.yaml", ["--max-residual-px", "0.0001"],
                 {"max_residual_px": 0.0001}),
    "strict": ("walk_arm_swing.yaml", ["--max-residual-px", "0.0001", "--strict"],
               {"max_residual_px": 0.0001, "strict": "true"}),
}


@pytest.fixture()
def work(tmp_path: Path) -> Path:
    for clip in SAMPLES.glob("*.bvh"):
        shutil.copy(clip, tmp_path / clip.name)
    for spec in {c[0] for c in CASES.values()}:
        shutil.copy(EXAMPLES / spec, tmp_path / spec)
    for side in ("edit", "batch"):
        (tmp_path / side).mkdir()
        (tmp_path / side / "svg").mkdir()
    return tmp_path


def _without_timings(path: Path) -> dict:
    report = json.loads(path.read_text())
    report.pop("timings")
    return report


@pytest.mark.parametrize("case", sorted(CASES))
def test_edit_and_batch_give_the_same_job(case, work: Path, monkeypatch):
    spec, options, keys = CASES[case]
    clip = f"{spec.split('_')[0]}.bvh"
    monkeypatch.chdir(work / "edit")   # the edit runs where the batch's manifest lies
    edit = CliRunner().invoke(main, ["edit", f"../{clip}", f"../{spec}", "-o", "out.bvh",
                                     "--report", "out.json", "--html", "out.html",
                                     "--svg-dir", "svg", *options, "-q"],
                              catch_exceptions=False)
    fields = {"clip": f"../{clip}", "spec": f"../{spec}", "output": "out.bvh",
              "report": "out.json", "html": "out.html", "svg_dir": "svg", **keys}
    line = ", ".join(f"{k}: {v}" for k, v in fields.items())
    manifest = work / "batch" / "manifest.yaml"
    manifest.write_text(f"sketchimo_batch: 1\njobs:\n  - {{{line}}}\n")
    (result,) = run_batch(load_manifest(manifest)).jobs

    assert edit.exit_code == EXIT_OF[result.status], (edit.output, result.message)
    expected = {"ok": "ok", "regression": "regression", "residual": "residual_over_limit",
                "strict": "residual_over_limit"}[case]
    assert result.status == expected
    edit_report = _without_timings(work / "edit" / "out.json")
    batch_report = _without_timings(work / "batch" / "out.json")
    assert edit_report["inputs"]["clip"] == f"../{clip}"
    assert json.dumps(edit_report, sort_keys=True) == json.dumps(batch_report, sort_keys=True)
    assert batch_report["status"] == expected
    assert ("check" in batch_report) == (case == "regression")
    written_edit = sorted(p.relative_to(work / "edit") for p in (work / "edit").rglob("*.*"))
    written_batch = sorted(p.relative_to(work / "batch") for p in (work / "batch").rglob("*.*")
                           if p.name != "manifest.yaml")
    assert written_edit == written_batch
    assert (Path("out.bvh") in written_batch) == (case != "strict")
    assert Path("svg/edit-0.svg") in written_batch and Path("out.html") in written_batch
    for svg in (work / "edit" / "svg").iterdir():
        assert svg.read_bytes() == (work / "batch" / "svg" / svg.name).read_bytes()
    if case != "strict":
        assert (work / "edit" / "out.bvh").read_bytes() == \
            (work / "batch" / "out.bvh").read_bytes()


def test_batch_refuses_a_shared_svg_folder(work: Path):
    job = "{clip: wave.bvh, spec: wave_hand_path.yaml, output: edit/%s.bvh, svg_dir: edit/svg}"
    manifest = work / "manifest.yaml"
    manifest.write_text("sketchimo_batch: 1\njobs:\n  - " + job % "a" + "\n  - " + job % "b"
                        + "\n")
    from sketchimo_cli.batch import ManifestError

    with pytest.raises(ManifestError, match=r"jobs\[1\]\.svg_dir: 'edit/svg' is also the SVG "
                                            r"folder of jobs\[0\]\.svg_dir"):
        load_manifest(manifest)
