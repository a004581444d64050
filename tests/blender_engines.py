"""The Blenders the headless tests run in: `blender` on PATH (Debian's 3.4 here) and the
Python interpreters with PyPI's bpy module listed in SKETCHIMO_BPY_PYTHONS (colon-separated,
`make blender-compat` makes them: Blender 4.2 LTS, 4.3+ Grease Pencil v3, 4.5 LTS, 5.0).

Each engine runs a test script the same way: `blender -b --factory-startup [SCENE.blend]
--python-exit-code 1 -P SCRIPT -- ARGS`, or `PYTHON tests/blender/bpy_run.py [--open
SCENE.blend] SCRIPT -- ARGS`; an engine that is not there is a skipped param saying why.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest

BPY_PYTHONS_VAR = "SKETCHIMO_BPY_PYTHONS"
BPY_RUN = Path(__file__).resolve().parent / "blender" / "bpy_run.py"


@dataclass(frozen=True)
class Engine:
    """A way to run bpy headless: the Blender executable, or a Python with the bpy module."""

    exe: str
    module: bool

    def command(self, script, args, blend=None) -> list[str]:
        """The command line running `script` with `args` (after `--`), `blend` opened first."""
        tail = ["--", *map(str, args)]
        if self.module:
            opened = ["--open", str(blend)] if blend is not None else []
            return [self.exe, str(BPY_RUN), *opened, str(script), *tail]
        opened = [str(blend)] if blend is not None else []
        return [self.exe, "-b", "--factory-startup", *opened, "--python-exit-code", "1", "-P",
                str(script), *tail]


def bpy_pythons() -> list[str]:
    """The interpreters SKETCHIMO_BPY_PYTHONS names, in its order."""
    return [p for p in os.environ.get(BPY_PYTHONS_VAR, "").split(os.pathsep) if p.strip()]


def _bpy_id(path: str) -> str:
    parts = Path(path).parts
    return "bpy-" + (parts[-3] if len(parts) >= 3 and parts[-2] == "bin" else Path(path).name)


def engine_params() -> list:
    """pytest params: the blender executable, then each bpy Python (skipped when absent)."""
    blender = shutil.which("blender")
    params = [pytest.param(Engine(blender, False), id="blender") if blender else
              pytest.param(None, id="blender", marks=pytest.mark.skip(
                  reason="blender is not on PATH (apt-get install blender)"))]
    pythons = bpy_pythons()
    if not pythons:
        params.append(pytest.param(None, id="bpy", marks=pytest.mark.skip(
            reason=f"{BPY_PYTHONS_VAR} is unset: no bpy-module Python to run Blender 4.x in "
                   "(make blender-compat creates them and runs these tests)")))
    for path in pythons:
        if os.path.isfile(path) and os.access(path, os.X_OK):
            params.append(pytest.param(Engine(path, True), id=_bpy_id(path)))
        else:
            params.append(pytest.param(None, id=_bpy_id(path), marks=pytest.mark.skip(
                reason=f"{BPY_PYTHONS_VAR} names {path}, which is not an executable "
                       "(make blender-compat creates it)")))
    return params
