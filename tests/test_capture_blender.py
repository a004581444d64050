"""The Blender add-on end to end (issue 12), in headless Blender with a shared clip.

tests/blender/capture_scene.py installs the add-on zip that `sketchimo blender-addon` writes,
imports the clip through it (Blender's default axes, scale 0.01), makes a perspective camera
(lens shift, pixel aspect 1.3, 80% resolution) and an orthographic one, draws a Grease Pencil
stroke per camera over a wrist path displaced upwards by 4% of the height and records both
edits with the add-on's operator. Then: `sketchimo capture blender` exports the spec headless,
`sketchimo edit` lands on both strokes (the edited path within 1 px of the stroke's shape),
and the add-on's Apply edited clip gives the armature world positions equal to `sketchimo
positions` of the edited clip to 1e-4 of the height.
Runs in every engine of tests/blender_engines.py: `blender` on PATH (Debian's 3.4: legacy
Grease Pencil) and each bpy-module Python in SKETCHIMO_BPY_PYTHONS (`make blender-compat`:
Blender 4.2 LTS, legacy Grease Pencil; 4.3+ and 4.5 LTS, Grease Pencil v3), each doing the
whole round trip with its own Blender (record, headless export, apply).
Skipped when an engine is absent or ../shared/mocap is absent.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from sketchimo_cli.capture.blender import ADDON_DIR as ADDON_SOURCE
from sketchimo_cli.cli import main
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.spec.schema import load_spec

from .blender_engines import engine_params
from .conftest import ROOT, SHARED_MOCAP
from .test_blender_reference import assert_positions_match, sketchimo_cmd
from .test_capture_svg import distance_to_polyline

SCENE_SCRIPT = ROOT / "tests" / "blender" / "capture_scene.py"
CLIP_NAME = "mocapbank_test_mocapbank.bvh"
SHAPE_PX = 1.0
REL_TOL = 1e-4
CHECK_FRAMES = "0,200,330,345,360,375,390,454"
TIMEOUT = 600


def test_addon_zip_is_installable_and_reproducible(tmp_path):
    a, b = tmp_path / "a.zip", tmp_path / "b.zip"
    for out in (a, b):
        result = CliRunner().invoke(main, ["blender-addon", "-o", str(out)])
        assert result.exit_code == 0, result.output
    assert a.read_bytes() == b.read_bytes()
    with zipfile.ZipFile(a) as zf:
        names = zf.namelist()
        init = zf.read("sketchimo_blender/__init__.py").decode()
    assert "sketchimo_blender/core.py" in names and all(n.startswith("sketchimo_blender/")
                                                        for n in names)
    assert "bl_info" in init and "def register" in init
    compile(init, "__init__.py", "exec")


def test_addon_brushes_are_the_registry(tmp_path):
    """The zip's brushes.py is generated from the brush registry (with each brush's options
    from the spec schema), so a registered brush is offered in Blender with no add-on edit."""
    from sketchimo_cli.brushes import BRUSHES
    from sketchimo_cli.capture.blender import addon_zip

    with zipfile.ZipFile(io.BytesIO(addon_zip())) as zf:
        source = zf.read("sketchimo_blender/brushes.py").decode()
    listed: dict = {}
    exec(compile(source, "brushes.py", "exec"), listed)
    rows = listed["BRUSHES"]
    assert [name for name, _, _ in rows] == list(BRUSHES)
    options = {name: opts for name, _, opts in rows}
    assert options["line"] == ("level",) and options["linearize"] == ("radius_px",)
    assert options["exaggerate"] == ("weight", "radius_px", "sigma_s")
    assert not (ADDON_SOURCE / "brushes.py").exists()  # generated, never a second copy


def test_capture_blender_without_blender_is_one_line(tmp_path):
    blend = tmp_path / "scene.blend"
    blend.write_bytes(b"BLENDER")
    result = CliRunner().invoke(main, ["capture", "blender", str(blend), "-o",
                                       str(tmp_path / "s.yaml"), "--blender",
                                       str(tmp_path / "no-blender")])
    assert result.exit_code == 2
    assert result.output.startswith("sketchimo: error: --blender: ") and "apt-get install " \
        "blender" in result.output and len(result.output.strip().splitlines()) == 1


def test_capture_blender_with_a_python_without_bpy_is_one_line(tmp_path):
    """--blender may name a Python with PyPI's bpy module; one without it says so."""
    blend = tmp_path / "scene.blend"
    blend.write_bytes(b"BLENDER")
    python = Path(sys.executable).parent / "python"
    proc = run(sketchimo_cmd() + ["capture", "blender", blend, "-o", tmp_path / "s.yaml",
                                  "--blender", python], tmp_path, code=2)
    line = proc.stderr.strip()
    assert line == (f"sketchimo: error: {blend}: {python} has no bpy module (pip install bpy, "
                    "or pass --blender the Blender executable)"), line
    assert not (tmp_path / "s.yaml").exists()


def test_export_command_runs_blender_or_a_bpy_python():
    from sketchimo_cli.capture.blender import export_command
    script = Path("/t/sketchimo_blender/headless_export.py")
    assert export_command("/opt/venv/bin/python3.11", "/s.blend", "/o.json", "", script) == \
        ["/opt/venv/bin/python3.11", str(script), "--", "/o.json", "", "/s.blend", "open"]
    assert export_command("/usr/bin/blender", "/s.blend", "/o.json", "A", script)[:4] == \
        ["/usr/bin/blender", "-b", "--factory-startup", "/s.blend"]


def run(cmd, cwd, env=None, code=0):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                          timeout=TIMEOUT, env=env)
    assert proc.returncode == code, (f"{' '.join(map(str, cmd))} -> {proc.returncode}\n"
                                     f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


@pytest.fixture(scope="module", params=engine_params())
def session(request, tmp_path_factory):
    engine = request.param
    clip = SHARED_MOCAP / CLIP_NAME
    if not clip.is_file():
        pytest.skip(f"real clip not available: {clip} is absent")
    tmp = tmp_path_factory.mktemp("blender_capture")
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(tmp / "scripts"))
    cli = sketchimo_cmd()
    addon = tmp / "sketchimo_blender.zip"
    run(cli + ["blender-addon", "-o", addon], tmp)
    blend, truth = tmp / "scene.blend", tmp / "truth.json"
    run(engine.command(SCENE_SCRIPT, ["record", addon, clip, blend, truth]), tmp, env)
    spec = tmp / "spec.yaml"
    run(cli + ["capture", "blender", blend, "-o", spec, "--blender", engine.exe], tmp)
    edited, report = tmp / "edited.bvh", tmp / "report.json"
    run(cli + ["edit", clip, spec, "-o", edited, "--report", report], tmp)
    applied = tmp / "applied.json"
    run(engine.command(SCENE_SCRIPT, ["apply", addon, edited, applied, CHECK_FRAMES], blend),
        tmp, env)
    ours = tmp / "ours.json"
    run(cli + ["positions", edited, "--frames", CHECK_FRAMES, "-o", ours], tmp)
    return {"engine": engine, "tmp": tmp, "clip": clip, "blend": blend, "spec": spec,
            "edited": edited,
            "truth": json.loads(truth.read_text()), "report": json.loads(report.read_text()),
            "applied": json.loads(applied.read_text()), "ours": json.loads(ours.read_text())}


def test_spec_records_where_it_came_from(session):
    doc = yaml.safe_load(session["spec"].read_text())
    cap = doc["capture"]
    assert cap["tool"] == "blender" and cap["version"].startswith(("3.", "4.", "5."))
    assert cap["source"] == str(session["blend"]) and cap["armature"] == "mocapbank_test_mocapbank"
    assert cap["import"] == {"axis_forward": "-Z", "axis_up": "Y", "global_scale": 0.01}
    assert cap["frame_offset"] == 1 and cap["clip"] == str(session["clip"])
    import hashlib
    assert cap["clip_sha256"] == hashlib.sha256(session["clip"].read_bytes()).hexdigest()
    edits = doc["edits"]
    assert [e["frame"] for e in edits] == [345, 375]          # scene frames 346 and 376
    assert [e["range"] for e in edits] == [[330, 360], [360, 390]]
    assert edits[0]["select"] == ["LeftShoulder", "LeftWrist"]
    assert edits[0]["target"] == {"joint_path": "LeftWrist"}


def test_export_spec_in_blender_equals_the_headless_export(session):
    inside = yaml.safe_load((session["tmp"] / "exported_in_blender.yaml").read_text())
    headless = yaml.safe_load(session["spec"].read_text())
    assert inside["cameras"] == headless["cameras"] and inside["edits"] == headless["edits"]
    assert {k: v for k, v in inside["capture"].items() if k not in ("source", "sketchimo")} \
        == {k: v for k, v in headless["capture"].items() if k not in ("source", "sketchimo")}
    load_spec(session["tmp"] / "exported_in_blender.yaml")


def test_not_a_blend_file_is_one_line(session, tmp_path):
    bogus = tmp_path / "scene.blend"
    bogus.write_bytes(b"not a blend file\n")
    proc = run(sketchimo_cmd() + ["capture", "blender", bogus, "-o", tmp_path / "x.yaml",
                                  "--blender", session["engine"].exe], tmp_path, code=2)
    line = proc.stderr.strip()
    assert line.startswith(f"sketchimo: error: {bogus}: Blender could not ") and "\n" not in line
    assert "not supported" in line or "could not open it as a .blend" in line, line


def test_cameras_are_in_the_clips_axes_and_units(session):
    """Blender's own projection of the displaced points (the recorded stroke) equals the spec
    camera's projection of the same points in clip space: shift, pixel aspect, resolution
    percentage, axis conversion and scale all undone."""
    spec = load_spec(session["spec"])
    persp, ortho = spec.cameras["Persp"], spec.cameras["Ortho"]
    assert not persp.orthographic and ortho.orthographic
    assert (persp.width, persp.height) == (1280, 720)           # 1600 x 900 at 80%
    assert persp.fy / persp.fx == pytest.approx(1.3, rel=1e-6)  # anamorphic pixels
    assert abs(persp.cx - 640) > 50 and abs(persp.cy - 360) > 10  # lens shift
    for edit, cam in zip(session["truth"]["edits"], (persp, ortho)):
        px, depth = cam.project(np.array(edit["displaced_clip"]))
        assert np.all(depth > 0)
        assert np.abs(px - np.array(edit["stroke"])).max() <= 1e-3


def test_annotation_records_its_pixels(session):
    """An annotation stroke (3D Cursor placement) records Blender's projection of its points;
    where the points could be set exactly (before Blender 4.3), the same points annotated
    record the same pixels as the Grease Pencil stroke."""
    truth = session["truth"]
    annotation = np.array(truth["annotation_stroke"])
    np.testing.assert_allclose(annotation, truth["annotation_blender_px"], atol=1e-3)
    assert len(annotation) >= 2
    if truth["annotation_exact"]:
        np.testing.assert_allclose(annotation, truth["edits"][1]["stroke"], atol=1e-3)


def test_every_registered_brush_records_a_valid_brush(session):
    """The panel offers each registered brush and records it in the spec's own brush form."""
    import jsonschema

    from sketchimo_cli.brushes import BRUSHES
    from sketchimo_cli.spec.schema import spec_schema

    forms = session["truth"]["brush_forms"]
    assert list(forms) == list(BRUSHES)
    schema = spec_schema()
    brush_schema = {"$defs": schema["$defs"], "$ref": "#/$defs/brush"}
    for name, form in forms.items():
        jsonschema.validate(form, brush_schema)
        assert list(form) == [name]
    assert forms["line"] == {"line": {"level": 3}}
    assert forms["exaggerate"] == {"exaggerate": {"weight": 2.0, "sigma_s": 0.25}}


def test_edit_lands_on_the_strokes(session):
    report = session["report"]
    assert report["status"] == "ok"
    spec = load_spec(session["spec"])
    motion, edited = read_bvh(session["clip"]), read_bvh(session["edited"])
    sk = motion.skeleton
    pos0, _ = forward_kinematics(sk, motion.values)
    pos1, _ = forward_kinematics(sk, edited.values)
    for edit in spec.edits:
        assert report["edits"][edit.index]["solver"]["success"]
        cam = spec.cameras[edit.camera]
        j = sk.index[edit.target.joint]
        frames = slice(edit.frame_range[0], edit.frame_range[1] + 1)
        stroke = np.asarray(edit.stroke)
        before, _ = cam.project(pos0[frames, j])
        after, _ = cam.project(pos1[frames, j])
        shape = max(distance_to_polyline(after, stroke).max(),
                    distance_to_polyline(stroke, after).max())
        assert shape <= SHAPE_PX, (edit.index, shape)
        assert distance_to_polyline(stroke, before).max() > 10 * SHAPE_PX


def test_apply_edited_clip_matches_sketchimo_positions(session):
    applied, ours = session["applied"], session["ours"]
    assert applied["action"] == "mocapbank_test_mocapbank_edited"
    assert applied["original"] == "mocapbank_test_mocapbank"
    height = read_bvh(session["clip"]).skeleton.height()
    frames = [int(f) for f in CHECK_FRAMES.split(",")]
    assert_positions_match(ours, applied, frames, height, "applied edited clip")
    original = read_bvh(session["clip"])
    pos0, _ = forward_kinematics(original.skeleton, original.values[frames])
    moved = np.abs(np.asarray(ours["positions"]) - pos0).max()
    assert moved > 0.02 * height  # the edit is there to be seen


def test_damaged_records_are_one_line(session, tmp_path):
    """A .blend whose record text was edited by hand into nonsense."""
    damaged = tmp_path / "damaged.blend"
    script = tmp_path / "damage.py"
    script.write_text("import bpy\n"
                      "bpy.data.texts['sketchimo_edits.json'].from_string('[{\"armature\": 1}]')\n"
                      f"bpy.ops.wm.save_as_mainfile(filepath={str(damaged)!r})\n")
    run(session["engine"].command(script, [], session["blend"]), tmp_path)
    proc = run(sketchimo_cmd() + ["capture", "blender", damaged, "-o", tmp_path / "x.yaml",
                                  "--blender", session["engine"].exe], tmp_path, code=2)
    line = proc.stderr.strip()
    assert "\n" not in line and "damaged edit record" in line, line
    assert not (tmp_path / "x.yaml").exists()


def test_headless_export_refusals(session, tmp_path):
    cli = sketchimo_cmd()
    proc = run(cli + ["capture", "blender", session["blend"], "-o", tmp_path / "x.yaml",
                      "--armature", "Nope", "--blender", session["engine"].exe], tmp_path,
               code=2)
    assert proc.stderr.strip() == (f"sketchimo: error: {session['blend']}: no edits recorded "
                                   "on armature 'Nope'")
    assert not (tmp_path / "x.yaml").exists()
