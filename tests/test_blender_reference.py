"""Joint world positions from ``sketchimo positions`` against Blender's BVH importer.

For each shared clip, ``tests/blender/blender_positions.py`` runs inside headless Blender on a
few frames spread over the clip, ``sketchimo positions`` runs on the same frames, and every joint
position must agree within 1e-4 of the skeleton height reported by ``sketchimo info --json``.
Runs in every engine of tests/blender_engines.py: `blender` on PATH and each bpy-module Python
in SKETCHIMO_BPY_PYTHONS (Blender 4.x importers, `make blender-compat`).
Skipped when an engine is absent or the shared mocap folder is absent.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from .blender_engines import engine_params

HERE = Path(__file__).resolve().parent
BLENDER_SCRIPT = HERE / "blender" / "blender_positions.py"
MOCAP = Path(__file__).resolve().parents[2] / "shared" / "mocap"
CLIPS = sorted(MOCAP.glob("*.bvh")) if MOCAP.is_dir() else []
SAMPLES = 5
REL_TOL = 1e-4
TIMEOUT = 600

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not MOCAP.is_dir(), reason=f"shared mocap folder {MOCAP} is absent"),
]


def sketchimo_cmd():
    """The venv's ``sketchimo`` entry point, else the CLI module run by this interpreter."""
    entry = Path(sys.executable).parent / "sketchimo"
    if entry.exists():
        return [str(entry)]
    return [sys.executable, "-m", "sketchimo_cli.cli"]


def frame_count(clip):
    """The 'Frames:' value from the clip's MOTION header."""
    with open(clip, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            words = line.split()
            if len(words) == 2 and words[0].lower() == "frames:":
                return int(words[1])
    raise ValueError(f"{clip}: no 'Frames:' line")


def spread_frames(count, samples=SAMPLES):
    """Up to ``samples`` distinct 0-based frames from first to last, evenly spread."""
    return sorted({int(round(x)) for x in np.linspace(0, count - 1, samples)})


def run(cmd, cwd):
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, (
        f"command failed ({proc.returncode}): {' '.join(cmd)}\n"
        f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}"
    )
    return proc


@pytest.mark.slow
@pytest.mark.parametrize("engine", engine_params())
@pytest.mark.parametrize(
    "clip", CLIPS or [pytest.param(None, id="no-clips")], ids=lambda p: getattr(p, "stem", p)
)
def test_positions_match_blender(clip, engine, tmp_path):
    if clip is None:
        pytest.skip(f"no .bvh clips in {MOCAP}")
    frames = spread_frames(frame_count(clip))
    spec = ",".join(str(f) for f in frames)

    ref_json = tmp_path / "blender.json"
    run(engine.command(BLENDER_SCRIPT, [clip, ref_json, "--frames", spec]), tmp_path)
    ref = json.loads(ref_json.read_text())

    ours_json = tmp_path / "sketchimo.json"
    run(
        sketchimo_cmd() + ["positions", str(clip), "--frames", spec, "-o", str(ours_json)], tmp_path
    )
    ours = json.loads(ours_json.read_text())

    info = json.loads(run(sketchimo_cmd() + ["info", str(clip), "--json"], tmp_path).stdout)
    height = float(info["height"])
    assert height > 0, f"sketchimo info reports height {height}"

    assert_positions_match(ours, ref, frames, height, clip.name)


def assert_positions_match(ours: dict, ref: dict, frames: list[int], height: float,
                           name: str) -> None:
    """sketchimo positions JSON equals Blender's on the same joints and frames, to REL_TOL of
    the skeleton height; the failure names the worst frame and joint."""
    assert ours["joints"] == ref["joints"], "joint names or order differ from Blender's"
    assert list(ours["frames"]) == frames == list(ref["frames"])
    a = np.asarray(ours["positions"], dtype=float)
    b = np.asarray(ref["positions"], dtype=float)
    assert a.shape == b.shape, f"positions shape {a.shape} vs Blender {b.shape}"
    per = np.abs(a - b).max(axis=2)
    worst = np.unravel_index(int(np.argmax(per)), per.shape)
    max_diff = float(per[worst])
    assert max_diff <= REL_TOL * height, (
        f"{name}: max |diff| {max_diff:.6g} > {REL_TOL:g} x height {height:.6g} "
        f"(ratio {max_diff / height:.3g}); worst at frame {frames[worst[0]]}, joint "
        f"{ref['joints'][worst[1]]!r}: sketchimo {a[worst].tolist()} vs Blender {b[worst].tolist()}"
    )
