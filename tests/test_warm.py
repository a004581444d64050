"""`sketchimo warm`: the kernels a clip's edits need are compiled into the cache ahead of
time, so a fresh process editing it compiles nothing."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest
from click.testing import CliRunner

from sketchimo_cli.cli import main

from .conftest import ROOT, SAMPLES

SPEC = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
CLIP = SAMPLES / "wave.bvh"


@pytest.mark.skipif(shutil.which(os.environ.get("CC", "gcc")) is None and
                    shutil.which("cc") is None, reason="no C compiler: kernels run interpreted")
def test_warm_fills_the_kernel_cache_and_a_fresh_edit_compiles_nothing(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "SKETCHIMO_CACHE": str(cache)}
    warm = subprocess.run([sys.executable, "-c", "from sketchimo_cli.cli import main; main()",
                           "warm", str(CLIP), "--spec", str(SPEC)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert warm.returncode == 0, warm.stderr
    assert warm.stdout == ""
    kernels = set(os.listdir(cache))
    assert any(k.endswith(".so") for k in kernels) and "new kernel file(s)" in warm.stderr
    # nothing half-built (beside the kernels: the built-in profiles' file, profiles/cache.py)
    assert not [k for k in kernels if not k.endswith(".so")
                and not (k.startswith("profiles_") and k.endswith(".json"))], kernels
    edit = subprocess.run([sys.executable, "-c", "from sketchimo_cli.cli import main; main()",
                           "edit", str(CLIP), str(SPEC), "-o", str(tmp_path / "o.bvh"), "-q"],
                          env=env, capture_output=True, text=True, timeout=600)
    assert edit.returncode == 0, edit.stderr
    assert set(os.listdir(cache)) == kernels


def test_warm_needs_specs_for_its_clips(tmp_path):
    result = CliRunner().invoke(main, ["warm", str(CLIP)])
    assert result.exit_code == 2 and "--spec" in result.output
    result = CliRunner().invoke(main, ["warm"])
    assert result.exit_code == 2 and "nothing to warm" in result.output


def test_warm_a_manifest(tmp_path, monkeypatch):
    monkeypatch.setenv("SKETCHIMO_CACHE", str(tmp_path / "cache"))
    shutil.copy(CLIP, tmp_path / "wave.bvh")
    shutil.copy(SPEC, tmp_path / "s.yaml")
    manifest = tmp_path / "m.yaml"
    manifest.write_text("sketchimo_batch: 1\njobs:\n"
                        "  - {clip: wave.bvh, spec: s.yaml, output: a.bvh}\n"
                        "  - {clip: wave.bvh, spec: s.yaml, output: b.bvh}\n")
    result = CliRunner().invoke(main, ["warm", "--manifest", str(manifest)])
    assert result.exit_code == 0, result.output
    assert result.output.count("warm: ") == 1  # the same clip + spec is warmed once
    assert not (tmp_path / "a.bvh").exists() and not (tmp_path / "b.bvh").exists()
