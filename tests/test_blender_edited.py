"""An edited clip opens in Blender with the joint positions ``sketchimo positions`` gives it.

Issue: "the output opens in Blender with joint positions equal to `sketchimo positions` of it to
1e-4 of skeleton height". For a few example specs, ``sketchimo edit`` writes the edited BVH into
tmp_path; ``tests/blender/blender_positions.py`` then reads that file in headless Blender
(Blender's own BVH importer) on frames inside and outside the edit's range, ``sketchimo
positions`` reads it on the same frames, and every joint must agree within 1e-4 of the height
``sketchimo info --json`` reports. This checks what the writer produces (changed values in
fixed notation, unwrapped Euler triples, untouched tokens kept) the way a user will open it,
which `test_blender_reference.py` (unedited shared clips) does not.

Skipped when Blender is not on PATH; the shared-clip case also when ../shared/mocap is absent.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from .conftest import ROOT, SHARED_MOCAP
from .test_blender_reference import assert_positions_match

BLENDER_SCRIPT = ROOT / "tests" / "blender" / "blender_positions.py"
EXAMPLES = ROOT / "stroke_specs" / "examples"
SAMPLES = ROOT / "sample_motions"
BLENDER = shutil.which("blender")
REL_TOL = 1e-4
MOVED = 1e-3        # of height: the edit must visibly move some joint on a checked frame
TIMEOUT = 600

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(BLENDER is None, reason="blender is not on PATH (apt-get install blender)"),
]

CASES = [
    pytest.param(SAMPLES / "wave.bvh", EXAMPLES / "wave_hand_path.yaml", id="wave_hand_path"),
    pytest.param(SAMPLES / "walk.bvh", EXAMPLES / "walk_hips_path.yaml", id="walk_hips_path"),
    pytest.param(SAMPLES / "jump.bvh", EXAMPLES / "jump_body_line.yaml", id="jump_body_line"),
    pytest.param(SHARED_MOCAP / "mixamo_Walk-In-Circle.bvh",
                 ROOT / "tests" / "specs" / "mixamo_hips_path.yaml", id="mixamo_hips_path",
                 marks=pytest.mark.skipif(
                     not (SHARED_MOCAP / "mixamo_Walk-In-Circle.bvh").is_file(),
                     reason=f"real clip not available: {SHARED_MOCAP} has no "
                            "mixamo_Walk-In-Circle.bvh")),
]


def sketchimo_cmd() -> list[str]:
    """The venv's ``sketchimo`` entry point, else the CLI module run by this interpreter."""
    entry = Path(sys.executable).parent / "sketchimo"
    if entry.exists():
        return [str(entry)]
    return [sys.executable, "-m", "sketchimo_cli.cli"]


def run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, (
        f"command failed ({proc.returncode}): {' '.join(cmd)}\n"
        f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}"
    )
    return proc


def check_frames(first: int, last: int, t_c: int, count: int) -> tuple[list[int], list[int]]:
    """Frames inside the edit's range (its ends, t_c, between) and outside it (the clip's
    ends, the frames next to the range)."""
    inside = {first, last, t_c, (first + t_c) // 2, (t_c + last) // 2}
    outside = {0, first - 1, last + 1, count - 1} - set(range(first, last + 1))
    outside = {f for f in outside if 0 <= f < count}
    return sorted(inside), sorted(outside)


def blender_positions(bvh: Path, frames: str, tmp_path: Path) -> dict:
    out = tmp_path / f"{bvh.stem}.blender.json"
    run([BLENDER, "-b", "--factory-startup", "--python-exit-code", "1", "-P",
         str(BLENDER_SCRIPT), "--", str(bvh), str(out), "--frames", frames], tmp_path)
    return json.loads(out.read_text())


def sketchimo_positions(bvh: Path, frames: str, tmp_path: Path) -> dict:
    out = tmp_path / f"{bvh.stem}.sketchimo.json"
    run(sketchimo_cmd() + ["positions", str(bvh), "--frames", frames, "-o", str(out)], tmp_path)
    return json.loads(out.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("clip,spec", CASES)
def test_edited_output_matches_blender(clip, spec, tmp_path):
    edited = tmp_path / f"{clip.stem}_edited.bvh"
    report_path = tmp_path / "report.json"
    run(sketchimo_cmd() + ["edit", str(clip), str(spec), "-o", str(edited), "--report",
                           str(report_path), "-q"], tmp_path)
    report = json.loads(report_path.read_text())
    info = json.loads(run(sketchimo_cmd() + ["info", str(edited), "--json"], tmp_path).stdout)
    height = float(info["height"])
    assert height > 0, f"sketchimo info reports height {height}"

    inside: set[int] = set()
    outside: set[int] | None = None
    for edit in report["edits"]:
        first, last = edit["range"]
        ins, outs = check_frames(first, last, edit["frame"], info["frames"])
        inside |= set(ins)
        outside = set(outs) if outside is None else outside & set(outs)
    frames = sorted(inside | (outside or set()))
    assert outside, "no frame outside the edits' ranges to check"
    spec_text = ",".join(str(f) for f in frames)

    ref = blender_positions(edited, spec_text, tmp_path)
    ours = sketchimo_positions(edited, spec_text, tmp_path)
    assert_positions_match(ours, ref, frames, height, edited.name)

    # The file Blender read really is the edited one: some joint moved inside the range, and
    # nothing moved outside it (the frames there keep their original tokens).
    before = np.asarray(sketchimo_positions(clip, spec_text, tmp_path)["positions"], dtype=float)
    after = np.asarray(ours["positions"], dtype=float)
    moved = np.linalg.norm(after - before, axis=2).max(axis=1)
    in_rows = [k for k, f in enumerate(frames) if f in inside]
    out_rows = [k for k, f in enumerate(frames) if f in outside]
    assert moved[in_rows].max() > MOVED * height, "the edit moved no joint on the checked frames"
    assert moved[out_rows].max() == 0.0, "frames outside the edit's range changed"
