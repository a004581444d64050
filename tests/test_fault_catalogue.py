"""A catalogue of hostile inputs and faults (issue 11), run through the CLI in-process.

Every case asserts what a pipeline relies on: the exit code, exactly one `sketchimo: error:`
line on stderr for a failure (never a traceback, never a numpy/casadi warning), no output and
no temporary file left behind by a failed run, inputs unchanged, and strict JSON (no NaN or
Infinity) in everything written or printed.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import stat
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from click.testing import CliRunner

from sketchimo_cli.cli import main

from .conftest import ROOT, SAMPLES

WAVE = (SAMPLES / "wave.bvh").read_bytes()
SPEC = (ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml").read_text()
SMOOTH_SPEC = (ROOT / "stroke_specs" / "examples" / "wave_hand_smooth.yaml").read_text()

TINY = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 90 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 20 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 10 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
1 90 0 5 0 0 10 0 0
2 90 0 10 0 0 20 0 0
"""


def tiny(**changes: str) -> str:
    """TINY with whole-line or token replacements (old=new pairs as keyword values)."""
    text = TINY
    for old, new in changes.values():
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def zero_frames(text: str = TINY) -> str:
    head = text[:text.index("Frames:")]
    return head + "Frames: 0\nFrame Time: 0.0333333\n"


def deep_chain(depth: int, frames: int = 2) -> str:
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0",
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for k in range(1, depth):
        lines += [f"JOINT J{k}", "{", "OFFSET 0 0.1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "OFFSET 0 0.1 0", "}"] + ["}"] * depth
    width = 6 + 3 * (depth - 1)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.04"]
    lines += [" ".join(["0"] * width) for _ in range(frames)]
    return "\n".join(lines) + "\n"


def spec(**changes: tuple[str, str]) -> str:
    text = SPEC
    for old, new in changes.values():
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def strict_loads(text: str):
    def refuse(name):
        raise ValueError(f"non-strict JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


@dataclass
class Case:
    """One CLI run: files to create (under in/), argv with {i}/{o} for the in/out folders,
    the exit codes allowed, and what the error line must contain."""

    args: list[str]
    files: dict[str, str | bytes] = field(default_factory=dict)
    codes: tuple[int, ...] = (2,)
    expect: str | None = None
    stdin: bytes | None = None


def run_case(tmp_path: Path, case: Case):
    inp, out = tmp_path / "in", tmp_path / "out"
    inp.mkdir()
    out.mkdir()
    for name, content in case.files.items():
        data = content.encode("utf-8", "surrogateescape") if isinstance(content, str) else content
        (inp / name).write_bytes(data)
    args = [a.format(i=inp, o=out) for a in case.args]
    before = _hashes(inp)
    result = CliRunner().invoke(main, args, input=case.stdin)
    assert result.exit_code in case.codes, (result.exit_code, result.stderr, result.stdout[:500])
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        repr(result.exception)
    stderr = result.stderr.splitlines()
    assert "Traceback" not in result.stderr and "Warning" not in result.stderr, result.stderr
    assert not any("CasADi" in line for line in stderr), result.stderr
    assert _hashes(inp) == before  # inputs never touched
    leftovers = [p.name for p in tmp_path.rglob("*") if ".sketchimo-" in p.name
                 or p.name.endswith(".tmp")]
    assert not leftovers
    if result.exit_code == 2:
        assert len(stderr) == 1, stderr
        assert stderr[0].startswith("sketchimo: error: ")
        if case.expect:
            assert re.search(case.expect, stderr[0]), stderr[0]
        assert not list(out.iterdir())  # a failed run writes nothing
    elif result.exit_code == 3:  # the edit ran and missed: warnings, then the status line
        assert all(line.startswith("sketchimo: ") for line in stderr), stderr
    else:
        assert all(line.startswith("sketchimo: warning: ") for line in stderr), stderr
    for path in out.rglob("*.json"):
        strict_loads(path.read_text())
    if result.stdout.lstrip().startswith(("{", "[")):
        strict_loads(result.stdout)
    return result


def _hashes(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _edit(clip: str = "c.bvh", spec_name: str = "s.yaml", *extra: str) -> list[str]:
    return ["edit", f"{{i}}/{clip}", f"{{i}}/{spec_name}", "-o", "{o}/e.bvh", "--report",
            "{o}/r.json", "-q", *extra]


# ------------------------------------------------------------------ BVH reader: every command

BAD_BVH = {
    "superscript_channel_count": (tiny(a=("CHANNELS 3 Z", "CHANNELS ³ Z")), "count"),
    "superscript_frames": (tiny(a=("Frames: 3", "Frames: ²")), "whole number"),
    "arabic_indic_frames": (tiny(a=("Frames: 3", "Frames: ٣")), "whole number"),
    "fullwidth_channel_count": (tiny(a=("CHANNELS 6", "CHANNELS ６")), "count"),
    "frames_400_digits": (tiny(a=("Frames: 3", "Frames: " + "9" * 400)), "whole number"),
    "frames_5000_digits": (tiny(a=("Frames: 3", "Frames: " + "1" * 5000)), "whole number"),
    "channel_count_huge": (tiny(a=("CHANNELS 3 Z", "CHANNELS " + "9" * 500 + " Z")), "count"),
    "negative_frames": (tiny(a=("Frames: 3", "Frames: -3")), "whole number"),
    "nul_in_header": (tiny(a=("ROOT Hips", "ROOT Hi\x00ps")), "binary"),
    "nul_after_64k": (TINY + "\n" * 70000 + "\x00", "binary"),
    "arabic_digit_value": (tiny(a=("1 90 0 5", "١ 90 0 5")), "not a number"),
    "underscore_value": (tiny(a=("1 90 0 5", "1_0 90 0 5")), "not a number"),
    "hex_value": (tiny(a=("1 90 0 5", "0x1 90 0 5")), "not a number"),
    "nan_value": (tiny(a=("1 90 0 5", "nan 90 0 5")), "finite"),
    "infinity_offset": (tiny(a=("OFFSET 0 20 0", "OFFSET 0 Infinity 0")), "finite"),
    "offset_near_max_double": (tiny(a=("OFFSET 0 20 0", "OFFSET 0 1.7e308 0")), "beyond"),
    "offset_1e300": (tiny(a=("OFFSET 0 90 0", "OFFSET 1e300 90 0")), "beyond"),
    "value_1e300": (tiny(a=("2 90 0 10", "2 1e300 0 10")), "beyond"),
    "value_overflowing_float": (tiny(a=("2 90 0 10", "2 1e400 0 10")), "beyond"),
    "frame_time_zero": (tiny(a=("Frame Time: 0.0333333", "Frame Time: 0")), "Frame Time"),
    "frame_time_negative": (tiny(a=("Frame Time: 0.0333333", "Frame Time: -0.03")),
                            "Frame Time"),
    "frame_time_1e-300": (tiny(a=("Frame Time: 0.0333333", "Frame Time: 1e-300")),
                          "Frame Time"),
    "frame_time_1e-320": (tiny(a=("Frame Time: 0.0333333", "Frame Time: 1e-320")),
                          "Frame Time"),
    "frame_time_huge": (tiny(a=("Frame Time: 0.0333333", "Frame Time: 1e300")), "Frame Time"),
    "frame_time_nan": (tiny(a=("Frame Time: 0.0333333", "Frame Time: nan")), "Frame Time"),
    "frame_time_word": (tiny(a=("Frame Time: 0.0333333", "Frame Time: fast")), "Frame Time"),
    "truncated_in_hierarchy": (TINY[:TINY.index("End Site")], "truncated|never closed"),
    "truncated_mid_row": (TINY[:-8], "values"),
    "empty": ("", "empty"),
    "only_whitespace": ("  \n\t\n", "empty"),
    "binary_junk": (b"\x89PNG\r\n\x1a\n\x00\x00", "binary"),
    "utf16_bom": (TINY.encode("utf-16"), "UTF-16 or UTF-32 text"),
}

BVH_COMMANDS = {
    "info": ["info", "{i}/c.bvh"],
    "info_json": ["info", "--json", "{i}/c.bvh"],
    "positions": ["positions", "{i}/c.bvh", "-o", "{o}/p.json"],
    "edit": _edit(),
    "diff": ["diff", "{i}/c.bvh", "{i}/c.bvh"],
}


@pytest.mark.parametrize("command", list(BVH_COMMANDS))
@pytest.mark.parametrize("name", list(BAD_BVH))
def test_bad_bvh_is_one_line_in_every_command(tmp_path, name, command):
    text, expect = BAD_BVH[name]
    run_case(tmp_path, Case(BVH_COMMANDS[command], {"c.bvh": text, "s.yaml": SPEC},
                            expect=expect))


GOOD_ODD_BVH = {
    "latin1_joint_name": tiny(a=("JOINT Chest", "JOINT Ch\udce9st")),
    "crlf": TINY.replace("\n", "\r\n"),
    "exponent_values": tiny(a=("1 90 0 5", "1e0 9.0E1 0 5")),
    "frame_time_1e-6": tiny(a=("Frame Time: 0.0333333", "Frame Time: 0.000001")),
    "offsets_1e9": tiny(a=("OFFSET 0 20 0", "OFFSET 0 1e9 0")),
    "deep_chain_1500": deep_chain(1500),
    # Blender reads the header words in any case, with any white space between them
    "header_words_any_case_and_space": tiny(a=("Frames: 3", "FRAMES:\t3"),
                                            b=("Frame Time: 0.0333333",
                                               "frame\ttime:   0.0333333")),
}


@pytest.mark.parametrize("command", ["info", "info_json", "positions", "diff"])
@pytest.mark.parametrize("name", list(GOOD_ODD_BVH))
def test_odd_but_valid_bvh_works(tmp_path, name, command):
    run_case(tmp_path, Case(BVH_COMMANDS[command], {"c.bvh": GOOD_ODD_BVH[name]}, codes=(0,)))


def test_deep_chain_round_trips_through_the_writer(tmp_path):
    from sketchimo_cli.motion.bvh import format_bvh, parse_bvh

    motion = parse_bvh(deep_chain(3000), "deep")
    motion.source = None  # force the hierarchy writer (no source text to copy)
    again = parse_bvh(format_bvh(motion), "again")
    assert len(again.skeleton) == 3000


# --------------------------------------------------------------------------- 0-frame clips

ZERO = zero_frames()
ZERO_NO_ROTATION = zero_frames(TINY.replace(
    "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    "CHANNELS 3 Xposition Yposition Zposition").replace(
    "CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 0"))

ZERO_FRAME_RUNS = {
    "info": (["info", "{i}/c.bvh"], (0,)),
    "info_json": (["info", "--json", "{i}/c.bvh"], (0,)),
    "positions": (["positions", "{i}/c.bvh", "-o", "{o}/p.json"], (0,)),
    "positions_csv": (["positions", "{i}/c.bvh", "-o", "{o}/p.csv"], (0,)),
    "positions_frame_0": (["positions", "{i}/c.bvh", "--frames", "0"], (2,)),
    "diff_self": (["diff", "{i}/c.bvh", "{i}/c.bvh"], (0, 2)),
    "diff_json": (["diff", "--json", "{i}/c.bvh", "{i}/c.bvh"], (0, 2)),
    "diff_against_tiny": (["diff", "{i}/c.bvh", "{i}/t.bvh"], (2,)),
    "validate": (["validate", "{i}/s.yaml", "--motion", "{i}/c.bvh"], (2,)),
    "space": (["space", "{i}/c.bvh", "{i}/s.yaml", "-o", "{o}/sp.json"], (2,)),
    "edit": (_edit(), (2,)),
    "edit_dry_run": (["edit", "{i}/c.bvh", "{i}/s.yaml", "--dry-run", "-q"], (2,)),
}


@pytest.mark.parametrize("clip", ["zero", "zero_no_rotation"])
@pytest.mark.parametrize("name", list(ZERO_FRAME_RUNS))
def test_zero_frame_clip_in_every_command(tmp_path, name, clip):
    args, codes = ZERO_FRAME_RUNS[name]
    text = ZERO if clip == "zero" else ZERO_NO_ROTATION
    run_case(tmp_path, Case(args, {"c.bvh": text, "t.bvh": TINY, "s.yaml": SPEC},
                            codes=codes))


# ------------------------------------------------------ specs: degenerate cameras, absurd values

BAD_SPECS = {
    # int() refuses over 4300 digits: a ValueError, an internal error, exit 1
    "int_of_100000_digits": spec(a=("fov_y: 40.0", "fov_y: " + "9" * 100_000)),
    "fov_1e-300": spec(a=("fov_y: 40.0", "fov_y: 1.0e-300")),
    "fov_tiny": spec(a=("fov_y: 40.0", "fov_y: 1.0e-9")),
    "fov_almost_180": spec(a=("fov_y: 40.0", "fov_y: 179.9999999")),
    "fov_zero": spec(a=("fov_y: 40.0", "fov_y: 0")),
    "fov_huge_int": spec(a=("fov_y: 40.0", "fov_y: " + "9" * 400)),
    "camera_at_look_at": spec(a=("look_at: [-0.245, 97.256, 5.417]",
                                 "look_at: [-0.245, 97.256, 397.017]")),
    "up_along_view": spec(a=("up: [0.0, 1.0, 0.0]", "up: [0.0, 0.0, 1.0]")),
    "up_zero": spec(a=("up: [0.0, 1.0, 0.0]", "up: [0.0, 0.0, 0.0]")),
    "camera_far_away": spec(a=("position: [-0.245, 97.256, 397.017]",
                               "position: [-0.245, 97.256, 1.0e+300]")),
    "camera_1e308": spec(a=("position: [-0.245, 97.256, 397.017]",
                            "position: [1.0e+308, 1.0e+308, 1.0e+308]")),
    "resolution_1x1": spec(a=("resolution: [1920, 1080]", "resolution: [1, 1]")),
    "resolution_huge": spec(a=("resolution: [1920, 1080]", "resolution: [1000000000000, 1]")),
    "resolution_400_digits": spec(a=("resolution: [1920, 1080]",
                                     "resolution: [" + "9" * 400 + ", 1080]")),
    "stroke_point_1e300": spec(a=("- [708.9, 221.2]", "- [1.0e+300, 221.2]")),
    "stroke_point_minus_1e300": spec(a=("- [712.2, 222.3]", "- [-1.0e+300, -1.0e+300]")),
    "stroke_point_huge_int": spec(a=("- [708.9, 221.2]", "- [" + "7" * 400 + ", 221.2]")),
    "stroke_point_nan": spec(a=("- [708.9, 221.2]", "- [.nan, 221.2]")),
    "stroke_point_inf": spec(a=("- [708.9, 221.2]", "- [.inf, 221.2]")),
    "dynamic_1e300": spec(a=("space: {dynamic: 1.5}", "space: {dynamic: 1.0e+300}")),
    "frame_huge": spec(a=("frame: 120", "frame: " + "9" * 30)),
    "range_huge": spec(a=("range: [96, 144]", "range: [96, " + "9" * 30 + "]")),
    "weights_1e300": spec(a=("edits:", "settings: {weights: {sketch: 1.0e+300}}\nedits:")),
    "pose_weight_1e300": spec(a=("edits:", "settings: {weights: {pose: 1.0e+300}}\nedits:")),
    "nul_in_joint_name": spec(a=("joint_path: RightHand", "joint_path: \"Right\\0Hand\"")),
    "non_utf8_spec": spec(a=("front", "fr\udcffnt")),
    "profile_missing": spec(a=("edits:", "settings: {profile: /nonexistent/p.yaml}\nedits:")),
    "deep_yaml_nesting": SPEC + "x: " + "[" * 5000 + "]" * 5000 + "\n",
    "yaml_alias_bomb": SPEC + "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
                       "b: &b [*a, *a, *a, *a, *a, *a]\nc: &c [*b, *b, *b, *b, *b, *b]\n"
                       "d: &d [*c, *c, *c, *c, *c, *c]\ne: [*d, *d, *d, *d, *d, *d, *d, *d, *d]\n",
    "stroke_1e12": spec(a=("- [708.9, 221.2]", "- [1.0e+12, 221.2]")),
    "dynamic_1e11": spec(a=("space: {dynamic: 1.5}", "space: {dynamic: 1.0e+11}")),
    "sketch_weight_1e11": spec(a=("edits:", "settings: {weights: {sketch: 1.0e+11}}\nedits:")),
}


@pytest.mark.parametrize("name", list(BAD_SPECS))
def test_degenerate_specs_are_one_line_or_work(tmp_path, name):
    run_case(tmp_path, Case(_edit(), {"c.bvh": WAVE, "s.yaml": BAD_SPECS[name]},
                            codes=(0, 2, 3)))


@pytest.mark.parametrize("name", ["fov_1e-300", "fov_tiny", "fov_zero", "fov_huge_int",
                                  "camera_at_look_at", "up_along_view", "up_zero",
                                  "camera_far_away", "camera_1e308", "resolution_huge",
                                  "resolution_400_digits", "stroke_point_1e300",
                                  "stroke_point_minus_1e300", "stroke_point_huge_int",
                                  "stroke_point_nan", "stroke_point_inf", "dynamic_1e300",
                                  "frame_huge", "range_huge", "weights_1e300",
                                  "pose_weight_1e300", "non_utf8_spec", "nul_in_joint_name",
                                  "deep_yaml_nesting", "yaml_alias_bomb",
                                  "int_of_100000_digits"])
def test_degenerate_specs_refused_up_front(tmp_path, name):
    run_case(tmp_path, Case(_edit(), {"c.bvh": WAVE, "s.yaml": BAD_SPECS[name]}))


@pytest.mark.parametrize("command", ["edit", "validate"])
def test_a_missing_profile_is_named_at_its_spec_line_by_edit_and_validate(tmp_path, command):
    """`validate SPEC CLIP` said valid while `edit` failed on it, and the edit's line named
    the profile path alone ('/nonexistent/p.yaml: no such profile file ...')."""
    args = _edit() if command == "edit" else ["validate", "{i}/s.yaml", "{i}/c.bvh"]
    files = {"c.bvh": WAVE, "s.yaml": BAD_SPECS["profile_missing"]}
    result = run_case(tmp_path, Case(args, files, expect=r"s\.yaml:11: settings\.profile: "
                                     r"'/nonexistent/p\.yaml': no such profile file"))
    assert result.exit_code == 2


def test_control_characters_in_a_message_are_escaped(tmp_path):
    """A NUL byte or an escape sequence quoted from a hostile spec reached the terminal raw
    (a NUL inside the error line; ESC would drive the terminal)."""
    hostile = spec(a=("joint_path: RightHand", 'joint_path: "Right\\0\\e[2JHand"'))
    result = run_case(tmp_path, Case(_edit(), {"c.bvh": WAVE, "s.yaml": hostile},
                                     expect=r"'Right\\x00\\x1b\[2JHand' is not one of"))
    assert "\0" not in result.stderr and "\x1b" not in result.stderr


def test_numbers_with_an_exponent_and_no_dot_are_numbers(tmp_path):
    """YAML 1.2 and JSON numbers such as 1e-4 (the README's own example for weights.depth,
    json.dumps's 1e-05) were read as strings by PyYAML's YAML 1.1 rules: 'expected a number,
    got the string '1e-4''."""
    text = spec(a=("edits:", "settings: {weights: {depth: 1e-4, pose: 1E-2}}\nedits:"),
                b=("fov_y: 40.0", "fov_y: 4e1"))
    result = run_case(tmp_path, Case(["validate", "{i}/s.yaml", "{i}/c.bvh"],
                                     {"c.bvh": WAVE, "s.yaml": text}, codes=(0,)))
    assert "valid" in result.stdout
    manifest = _manifest(JOB, "max_residual_px: 3e0\n").format(i=tmp_path / "m", o="o")
    from sketchimo_cli.spec.manifest import parse_manifest

    (tmp_path / "m").mkdir()
    for name in ("c.bvh", "s.yaml"):
        (tmp_path / "m" / name).write_text("x")
    (tmp_path / "m" / "o").mkdir()
    assert parse_manifest(manifest, "m.yaml", tmp_path / "m").max_residual_px == 3.0


SMOOTH_CASES = {
    "weight_1e300": ("weight: 3.0", "weight: 1.0e+300"),
    "radius_1e300": ("radius_px: 8", "radius_px: 1.0e+300"),
    "weight_tiny": ("weight: 3.0", "weight: 1.0e-300"),
    "radius_tiny": ("radius_px: 8", "radius_px: 1.0e-300"),
    "weight_1e12": ("weight: 3.0", "weight: 1.0e+12"),
    "radius_1e12": ("radius_px: 8", "radius_px: 1.0e+12"),
}


@pytest.mark.parametrize("name", list(SMOOTH_CASES))
def test_absurd_brush_values_are_one_line_or_work(tmp_path, name):
    old, new = SMOOTH_CASES[name]
    run_case(tmp_path, Case(_edit(), {"c.bvh": WAVE, "s.yaml": SMOOTH_SPEC.replace(old, new)},
                            codes=(0, 2, 3)))


PROFILE_OK = """profile: 1
name: test
joints:
- name: RightForeArm
  dof: hinge
  axis: [1, 0, 0]
"""

BAD_PROFILES = {
    "non_utf8": PROFILE_OK.encode() + b"# caf\xe9\n",
    "huge_integer": PROFILE_OK.replace("axis: [1, 0, 0]", "axis: [" + "1" * 400 + ", 0, 0]"),
    "huge_limit": PROFILE_OK + "  limits: {x: [0, " + "9" * 400 + "]}\n",
    "nul_byte": PROFILE_OK + "# \x00\n",
    "not_a_mapping": "- 1\n- 2\n",
    "yaml_bomb": "a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a]\n"
                 "c: &c [*b, *b, *b, *b, *b, *b, *b, *b]\nd: [*c, *c, *c, *c, *c, *c, *c]\n",
}


@pytest.mark.parametrize("name", list(BAD_PROFILES))
def test_bad_profile_files_are_one_line(tmp_path, name):
    text = spec(a=("edits:", "settings: {profile: '{i}/p.yaml'}\nedits:".replace(
        "{i}", str(tmp_path / "in"))))
    run_case(tmp_path, Case(_edit(), {"c.bvh": WAVE, "s.yaml": text, "p.yaml": BAD_PROFILES[name]},
                            codes=(2,)))


# --------------------------------------------------------------------------- output failures

LONG_OK = "n" * 250 + ".bvh"   # 254 bytes: legal
LONG_BAD = "n" * 252 + ".bvh"  # 256 bytes: over NAME_MAX

OUTPUT_CASES = {
    "edit_long_legal_name": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "{o}/" + LONG_OK,
                              "--report", "{o}/" + "r" * 250 + ".json"], (0,)),
    "edit_name_too_long": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "{o}/" + LONG_BAD],
                           (2,)),
    "edit_report_name_too_long": (_edit()[:-2] + ["--report", "{o}/" + LONG_BAD, "-q"], (2,)),
    "edit_html_name_too_long": (_edit() + ["--html", "{o}/" + LONG_BAD], (2,)),
    "edit_missing_folder": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "{o}/no/e.bvh"],
                            (2,)),
    "edit_report_missing_folder": (_edit()[:-2] + ["--report", "{o}/no/r.json", "-q"], (2,)),
    "edit_output_is_folder": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "{o}"], (2,)),
    "edit_output_over_input": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "{i}/c.bvh"],
                               (2,)),
    "edit_two_stdouts": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "-", "--report", "-"],
                         (2,)),
    "edit_stdout_bvh": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "-"], (0,)),
    "edit_stdout_html": (_edit() + ["--html", "-"], (0,)),
    "edit_dev_full": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "/dev/full",
                       "--report", "{o}/r.json"], (2,)),
    "edit_report_dev_full": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "{o}/e.bvh",
                              "--report", "/dev/full"], (2,)),
    "edit_dev_null": (["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "/dev/null",
                       "--report", "/dev/null"], (2,)),
    "positions_name_too_long": (["positions", "{i}/c.bvh", "-o", "{o}/" + LONG_BAD], (2,)),
    "positions_long_legal_name": (["positions", "{i}/c.bvh", "-o", "{o}/" + LONG_OK[:-4]
                                   + ".csv"], (0,)),
    "positions_dev_full": (["positions", "{i}/c.bvh", "-o", "/dev/full"], (2,)),
    "positions_missing_folder": (["positions", "{i}/c.bvh", "-o", "{o}/x/p.json"], (2,)),
    "space_name_too_long": (["space", "{i}/c.bvh", "{i}/s.yaml", "-o", "{o}/" + LONG_BAD],
                            (2,)),
    "space_svg_name_too_long": (["space", "{i}/c.bvh", "{i}/s.yaml", "-o", "{o}/sp.json",
                                 "--svg", "{o}/" + LONG_BAD], (2,)),
    "space_dev_full": (["space", "{i}/c.bvh", "{i}/s.yaml", "-o", "/dev/full"], (2,)),
}


@pytest.mark.parametrize("name", list(OUTPUT_CASES))
def test_output_failures_are_one_line_and_leave_nothing(tmp_path, name):
    args, codes = OUTPUT_CASES[name]
    result = run_case(tmp_path, Case(args, {"c.bvh": WAVE, "s.yaml": SPEC}, codes=codes))
    if name == "edit_stdout_bvh":
        assert result.stdout.startswith("HIERARCHY")
        assert not list((tmp_path / "out").iterdir())
        assert not Path("-").exists()
    if name == "edit_dev_null":  # same device twice
        assert "same file" in result.stderr
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_dev_null_outputs_are_written_in_place(tmp_path):
    run_case(tmp_path, Case(["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "/dev/null",
                             "--report", "{o}/r.json"], {"c.bvh": WAVE, "s.yaml": SPEC},
                            codes=(0,)))
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    strict_loads((tmp_path / "out" / "r.json").read_text())


def _tmpfs(tmp_path: Path, options: str, what: str):
    """A 64 KiB tmpfs mounted at tmp_path/out with `options` (skipped without mount rights)."""
    mnt = tmp_path / "out"
    mnt.mkdir()
    if os.system(f"mount -t tmpfs -o size=64k{options} tmpfs {mnt} 2>/dev/null") != 0:
        pytest.skip(f"cannot mount a {what} tmpfs here (needs root)")
    yield mnt
    os.system(f"umount {mnt}")


@pytest.fixture
def small_tmpfs(tmp_path):
    yield from _tmpfs(tmp_path, "", "small")


@pytest.fixture
def roomy_tmpfs(tmp_path):
    yield from _tmpfs(tmp_path, ",size=1m", "1 MiB")


@pytest.fixture
def readonly_tmpfs(tmp_path):
    yield from _tmpfs(tmp_path, ",ro", "read-only")


def _run_in_existing_out(tmp_path: Path, case: Case):
    """run_case with tmp_path/out already made (a mount point)."""
    out = tmp_path / "out"
    inp = tmp_path / "in"
    inp.mkdir()
    for name, content in case.files.items():
        (inp / name).write_bytes(content if isinstance(content, bytes) else content.encode())
    before = _hashes(inp)
    args = [a.format(i=inp, o=out) for a in case.args]
    result = CliRunner().invoke(main, args)
    assert result.exit_code in case.codes, result.stderr
    assert _hashes(inp) == before
    return result


DISK_FULL_RUNS = {
    "edit_bvh_too_big": _edit(),
    "edit_html_too_big": ["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "/dev/null",
                          "--report", "{o}/r.json", "--html", "{o}/r.html"],
    "positions": ["positions", "{i}/c.bvh", "-o", "{o}/p.json"],
    "space": ["space", "{i}/c.bvh", "{i}/s.yaml", "-o", "{o}/sp.json", "--svg", "{o}/sp.svg"],
}


@pytest.mark.parametrize("name", list(DISK_FULL_RUNS))
def test_disk_full_is_one_line_and_nothing_is_left(tmp_path, small_tmpfs, name):
    (small_tmpfs / "kept.txt").write_text("kept")
    files = {"c.bvh": WAVE, "s.yaml": SPEC}
    (small_tmpfs / "filler").write_bytes(b"x" * 40_000)  # the small outputs may still fit
    result = _run_in_existing_out(tmp_path, Case(DISK_FULL_RUNS[name], files))
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and "no space left" in lines[0], lines
    assert sorted(p.name for p in small_tmpfs.iterdir()) == ["filler", "kept.txt"]


@pytest.mark.parametrize("name", ["edit", "positions", "space"])
def test_read_only_folder_is_one_line(tmp_path, readonly_tmpfs, name):
    args = {"edit": _edit(), "positions": ["positions", "{i}/c.bvh", "-o", "{o}/p.json"],
            "space": ["space", "{i}/c.bvh", "{i}/s.yaml", "-o", "{o}/sp.json"]}[name]
    result = _run_in_existing_out(tmp_path, Case(args, {"c.bvh": WAVE, "s.yaml": SPEC}))
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("sketchimo: error: "), lines
    assert not list(readonly_tmpfs.iterdir())


@pytest.mark.parametrize("code", ["EACCES", "EIO", "EDQUOT"])
def test_injected_write_error_on_the_report_keeps_the_bvh_out_too(tmp_path, monkeypatch, code):
    """The BVH's temp file is complete when the report's write fails: neither appears."""
    import errno

    from sketchimo_cli import fileio

    real_open = os.open
    calls = {"n": 0}

    class FaultyOS:
        def __getattr__(self, attr):
            if attr != "open":
                return getattr(os, attr)

            def faulty(path, *args, **kwargs):
                calls["n"] += 1
                if calls["n"] == 2:
                    number = getattr(errno, code)
                    raise OSError(number, os.strerror(number), path)
                return real_open(path, *args, **kwargs)
            return faulty

    monkeypatch.setattr(fileio, "os", FaultyOS())
    result = run_case(tmp_path, Case(_edit(), {"c.bvh": WAVE, "s.yaml": SPEC}))
    assert "r.json: cannot write" in result.stderr


# --------------------------------------------------------------------------- special inputs

SPECIAL_INPUTS = {
    "clip_dev_zero": (["info", "/dev/zero"], (2,), "binary"),
    "clip_dev_null": (["info", "/dev/null"], (2,), "empty"),
    "spec_dev_zero": (["validate", "/dev/zero"], (2,), "binary"),
    "clip_folder": (["info", "{i}"], (2,), "directory"),
    "clip_missing": (["info", "{i}/none.bvh"], (2,), "no such file"),
    "clip_stdin": (["info", "-"], (0,), None),
    "clip_stdin_edit": (["edit", "-", "{i}/s.yaml", "-q", "-o", "{o}/e.bvh"], (0,), None),
    "spec_stdin": (["validate", "-", "--motion", "{i}/c.bvh"], (0,), None),
    "both_stdin": (["edit", "-", "-", "-q", "-o", "{o}/e.bvh"], (2,), "stdin"),
}


@pytest.mark.parametrize("name", list(SPECIAL_INPUTS))
def test_special_inputs(tmp_path, name):
    args, codes, expect = SPECIAL_INPUTS[name]
    stdin = None
    if "stdin" in name:
        stdin = SPEC.encode() if name == "spec_stdin" else WAVE
    run_case(tmp_path, Case(args, {"c.bvh": WAVE, "s.yaml": SPEC}, codes=codes, expect=expect,
                            stdin=stdin))


@pytest.mark.parametrize("stdin_is", ["spec", "clip"])
def test_space_template_reads_stdin_once(tmp_path, stdin_is):
    """`space --svg` with an input on stdin: the drawing template needs the clip's sha256 and
    the spec's fields again, from the bytes read once ("stdin is already read" before)."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    files = {"c.bvh": WAVE, "s.yaml": SPEC}
    by_file = run_case(tmp_path / "a", Case(["space", "{i}/c.bvh", "{i}/s.yaml", "-o",
                                             "{o}/s.json", "--svg", "{o}/s.svg"], files, (0,)))
    args = ["space", "{i}/c.bvh", "-"] if stdin_is == "spec" else ["space", "-", "{i}/s.yaml"]
    by_stdin = run_case(tmp_path / "b", Case(args + ["-o", "{o}/s.json", "--svg", "{o}/s.svg"],
                                             files, (0,), stdin=SPEC.encode() if stdin_is ==
                                             "spec" else WAVE))
    assert by_file.stderr == by_stdin.stderr
    for name in ("s.json", "s.svg"):
        assert (tmp_path / "b" / "out" / name).read_bytes() == \
            (tmp_path / "a" / "out" / name).read_bytes()


def test_clip_from_a_fifo_is_read(tmp_path):
    fifo = tmp_path / "clip.fifo"
    os.mkfifo(fifo)
    writer = threading.Thread(target=lambda: fifo.write_text(TINY))
    writer.start()
    result = CliRunner().invoke(main, ["info", "--json", str(fifo)])
    writer.join(5)
    assert result.exit_code == 0, result.stderr
    assert strict_loads(result.stdout)["frames"] == 3


def test_output_fifo_is_streamed_not_replaced(tmp_path):
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    result = CliRunner().invoke(main, ["positions", str(SAMPLES / "wave.bvh"), "-o", str(fifo),
                                       "--frames", "0-2"])
    reader.join(10)
    assert result.exit_code == 0, result.stderr
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert strict_loads(got[0].decode())["frames"] == [0, 1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.fifo"]


# --------------------------------------------------------------------------- usage errors

USAGE = {
    "jobs_zero": ["batch", "m.yaml", "--jobs", "0"],
    "jobs_word": ["batch", "m.yaml", "--jobs", "many"],
    "jobs_huge": ["batch", "m.yaml", "--jobs", "9" * 400],
    "unknown_option": ["edit", "--frobnicate"],
    "unknown_command": ["frobnicate"],
    "missing_argument": ["info"],
    "missing_spec": ["edit", "a.bvh"],
    "max_residual_nan": ["edit", "a.bvh", "b.yaml", "-o", "x.bvh", "--max-residual-px", "nan"],
    "max_residual_inf": ["edit", "a.bvh", "b.yaml", "-o", "x.bvh", "--max-residual-px", "inf"],
    "max_residual_negative": ["edit", "a.bvh", "b.yaml", "-o", "x.bvh",
                              "--max-residual-px", "-1"],
    # one rule with a manifest's max_residual_px (> 0): 0 px fails every edit
    "max_residual_zero": ["edit", "a.bvh", "b.yaml", "-o", "x.bvh", "--max-residual-px", "0"],
    "tol_word": ["edit", "a.bvh", "b.yaml", "-o", "x.bvh", "--tol", "abc"],
    "tol_nan": ["diff", "a.bvh", "b.bvh", "--tol", "nan"],
    "tol_negative": ["diff", "a.bvh", "b.bvh", "--tol", "-1"],
    "edit_index_word": ["space", "a.bvh", "b.yaml", "-o", "x.json", "--edit", "one"],
    "edit_index_huge": ["space", "a.bvh", "b.yaml", "-o", "x.json", "--edit", "9" * 5000],
    "option_missing_value": ["edit", "a.bvh", "b.yaml", "-o"],
    "frames_superscript": ["positions", str(SAMPLES / "wave.bvh"), "--frames", "²"],
    "frames_arabic": ["positions", str(SAMPLES / "wave.bvh"), "--frames", "١-٣"],
    "frames_underscore": ["positions", str(SAMPLES / "wave.bvh"), "--frames", "1_0"],
    "frames_huge": ["positions", str(SAMPLES / "wave.bvh"), "--frames", "9" * 5000],
    "frames_backwards": ["positions", str(SAMPLES / "wave.bvh"), "--frames", "9-3"],
    "joints_unknown": ["positions", str(SAMPLES / "wave.bvh"), "--joints", "Nope"],
    "nul_in_path": ["info", "a\x00b.bvh"],
}


@pytest.mark.parametrize("name", list(USAGE))
def test_usage_errors_are_one_line_exit_2(tmp_path, name, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, USAGE[name])
    lines = result.stderr.splitlines()
    assert result.exit_code == 2, (result.exit_code, result.stderr)
    assert len(lines) == 1 and lines[0].startswith("sketchimo: error: "), lines
    assert not list(tmp_path.iterdir())


def test_stream_input_over_the_size_bound_is_one_line(tmp_path, monkeypatch):
    from sketchimo_cli import fileio

    monkeypatch.setattr(fileio, "MAX_STREAM_INPUT", 1 << 20)
    fifo = tmp_path / "big.fifo"
    os.mkfifo(fifo)

    def feed():
        with contextlib.suppress(BrokenPipeError), open(fifo, "wb") as fh:
            for _ in range(64):
                fh.write(b"0 " * 32768)

    writer = threading.Thread(target=feed)
    writer.start()
    result = CliRunner().invoke(main, ["info", str(fifo)])
    writer.join(10)
    lines = result.stderr.splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and "more than 1 MiB" in lines[0], lines


def test_socket_output_is_written_in_place(socket_sink):
    path, finish = socket_sink
    result = CliRunner().invoke(main, ["positions", str(SAMPLES / "wave.bvh"), "-o", path,
                                       "--frames", "0"])
    got = finish()
    assert result.exit_code == 0, result.stderr
    assert strict_loads(got[0].decode())["frames"] == [0]
    assert stat.S_ISSOCK(os.stat(path).st_mode)


# --------------------------------------------------------------------------- batch manifests

def _manifest(jobs: str, top: str = "") -> str:
    return f"sketchimo_batch: 1\n{top}jobs:\n{jobs}"


JOB = "  - {{clip: '{i}/c.bvh', spec: '{i}/s.yaml', output: '{o}/e.bvh', report: '{o}/r.json'}}\n"

BAD_MANIFESTS = {
    "output_is_a_dash": _manifest(JOB.replace("output: '{o}/e.bvh'", "output: '-'")),
    "nul_in_clip_path": _manifest(JOB.replace("c.bvh", "c\\0.bvh").replace("'{i}/c", '"{i}/c')
                                  .replace(".bvh', spec", '.bvh", spec')),
    "nul_in_output": _manifest(JOB.replace("output: '{o}/e.bvh'", 'output: "{o}/e\\0.bvh"')),
    "nul_in_html_dir": _manifest(JOB, 'html_dir: "{o}/h\\0"\n'),
    "non_utf8": _manifest(JOB) + "# caf\udce9\n",
    "huge_max_residual": _manifest(JOB, "max_residual_px: " + "9" * 400 + "\n"),
    "nan_max_residual": _manifest(JOB, "max_residual_px: .nan\n"),
    "huge_version": _manifest(JOB).replace("sketchimo_batch: 1", "sketchimo_batch: " + "1" * 400),
    "output_name_too_long": _manifest(JOB.replace("e.bvh", LONG_BAD)),
    "output_missing_folder": _manifest(JOB.replace("'{o}/e.bvh'", "'{o}/none/e.bvh'")),
    "output_is_input": _manifest(JOB.replace("'{o}/e.bvh'", "'{i}/c.bvh'")),
    "zero_frame_clip": _manifest(JOB.replace("c.bvh", "z.bvh")),
    "clip_is_dev_zero": _manifest(JOB.replace("'{i}/c.bvh'", "/dev/zero")),
    "empty": "",
    "jobs_not_a_list": "sketchimo_batch: 1\njobs: 3\n",
}
# a NUL byte in a path is named with its line and key (it was 'a file name cannot hold a NUL
# byte' alone, from the CLI's last-resort handler)
MANIFEST_ERRORS = {
    "nul_in_clip_path": r"m\.yaml:3: jobs\[0\]\.clip: a file name cannot hold a NUL byte$",
    "nul_in_output": r"m\.yaml:3: jobs\[0\]\.output: a file name cannot hold a NUL byte$",
    "nul_in_html_dir": r"m\.yaml:2: html_dir: a file name cannot hold a NUL byte$",
}


@pytest.mark.parametrize("name", list(BAD_MANIFESTS))
def test_bad_manifests_run_nothing(tmp_path, name):
    inp = tmp_path / "in"
    text = BAD_MANIFESTS[name].format(i=inp, o=tmp_path / "out")
    # a job that is bad only when run (0-frame clip) fails alone: exit 1, nothing written
    codes = (1,) if name in ("zero_frame_clip", "clip_is_dev_zero") else (2,)
    result = run_case(tmp_path, Case(["batch", "{i}/m.yaml", "-q"],
                                     {"m.yaml": text, "c.bvh": WAVE, "s.yaml": SPEC,
                                      "z.bvh": ZERO}, codes=codes,
                                     expect=MANIFEST_ERRORS.get(name)))
    if codes == (1,):
        summary = strict_loads(result.stdout)
        assert [j["status"] for j in summary["jobs"]] == ["error"]
        assert not list((tmp_path / "out").iterdir())


def test_a_manifest_read_through_dev_stdin_writes_where_its_paths_say(tmp_path):
    """`batch /dev/stdin < m.yaml` took /dev for the manifest's folder and wrote the jobs'
    outputs into /dev; a piped manifest (`cat m.yaml | batch /dev/stdin`, `<(...)`) reads its
    relative paths from the working folder, as `batch -` does."""
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "c.bvh").write_bytes(WAVE)
    (sub / "s.yaml").write_text(SPEC)
    manifest = sub / "m.yaml"
    manifest.write_text("sketchimo_batch: 1\njobs:\n"
                        "  - {clip: c.bvh, spec: s.yaml, output: o.bvh}\n")
    with open(manifest, "rb") as stdin:  # a file: its own folder, wherever the run is
        proc = subprocess.run([str(SCRIPT), "batch", "/dev/stdin", "-q"], stdin=stdin,
                              capture_output=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert (sub / "o.bvh").exists() and not os.path.exists("/dev/o.bvh")
    (sub / "o.bvh").unlink()
    proc = subprocess.run([str(SCRIPT), "batch", "/dev/stdin", "-q"], capture_output=True,
                          input=manifest.read_bytes(), cwd=sub, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert (sub / "o.bvh").exists()


def test_batch_job_on_a_full_disk_fails_alone(tmp_path, small_tmpfs):
    (small_tmpfs / "filler").write_bytes(b"x" * 40_000)
    inp = tmp_path / "in"
    inp.mkdir()
    (inp / "c.bvh").write_bytes(WAVE)
    (inp / "s.yaml").write_text(SPEC)
    jobs = (JOB.format(i=inp, o=small_tmpfs)
            + JOB.format(i=inp, o=tmp_path).replace("e.bvh", "e2.bvh").replace("r.json",
                                                                              "r2.json"))
    (inp / "m.yaml").write_text(_manifest(jobs))
    result = CliRunner().invoke(main, ["batch", str(inp / "m.yaml"), "-q", "--keep-going"])
    assert result.exit_code == 1, result.stderr
    summary = strict_loads(result.stdout)
    assert [j["status"] for j in summary["jobs"]] == ["error", "ok"]
    assert "no space left" in summary["jobs"][0]["message"]
    assert sorted(p.name for p in small_tmpfs.iterdir()) == ["filler"]
    assert (tmp_path / "e2.bvh").is_file() and (tmp_path / "r2.json").is_file()


def test_deep_chain_through_edit(tmp_path):
    """1,100 joints in one chain (past Python's recursion limit): edited and written."""
    import math

    depth, frames = 1100, 12
    text = deep_chain(depth, frames)
    width = 6 + 3 * (depth - 1)
    rows = [" ".join(["0"] * 6 + [f"{0.05 * math.sin(f / 3):.4f}"] * (width - 6))
            for f in range(frames)]
    text = text[:text.index("Frame Time: 0.04\n") + 17] + "\n".join(rows) + "\n"
    leaf = f"J{depth - 1}"
    deep_spec = f"""sketchimo: 1
cameras:
  front: {{position: [0, 55, 400], look_at: [0, 55, 0], fov_y: 40, resolution: [1920, 1080]}}
edits:
- camera: front
  frame: 6
  select: [J{depth - 3}, {leaf}]
  target: {{joint_path: {leaf}}}
  range: [2, 10]
  stroke: [[960, 300], [965, 305], [970, 310], [975, 315]]
"""
    files = {"c.bvh": text, "s.yaml": deep_spec}
    run_case(tmp_path, Case(["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "{o}/e.bvh",
                             "--report", "{o}/r.json"], files, codes=(0, 3)))
    from sketchimo_cli.motion.bvh import read_bvh
    assert len(read_bvh(tmp_path / "out" / "e.bvh").skeleton) == depth


# ------------------------------------------------------------- strict JSON, quiet means quiet

JSON_RUNS = {
    "info": ["info", "--json", "{i}/c.bvh"],
    "positions": ["positions", "{i}/c.bvh", "--frames", "0-3"],
    "space": ["space", "{i}/c.bvh", "{i}/s.yaml", "-o", "-"],
    "edit_report": ["edit", "{i}/c.bvh", "{i}/s.yaml", "-q", "-o", "{o}/e.bvh", "--report", "-"],
    "diff": ["diff", "--json", "{i}/c.bvh", "{i}/c.bvh"],
    "validate": ["validate", "--json", "{i}/s.yaml", "--motion", "{i}/c.bvh"],
    "batch": ["batch", "-q", "{i}/m.yaml"],
}


@pytest.mark.parametrize("name", list(JSON_RUNS))
def test_every_json_output_is_strict_and_quiet_is_quiet(tmp_path, name):
    """Every JSON a command prints parses with a strict parser; -q (or a JSON-only command)
    leaves stderr empty on a clean run."""
    manifest = _manifest(JOB).format(i=tmp_path / "in", o=tmp_path / "out")
    result = run_case(tmp_path, Case(JSON_RUNS[name], {"c.bvh": WAVE, "s.yaml": SPEC,
                                                        "m.yaml": manifest}, codes=(0,)))
    strict_loads(result.stdout)
    assert result.stderr == ""


# ------------------------------------------- standard streams closed, full or closing early

SCRIPT = Path(sys.executable).with_name("sketchimo")
WAVE_PATH = SAMPLES / "wave.bvh"
STREAM_CASES = {  # shell redirection -> (exit code, the one line on stderr or None: none)
    "stdout_closed": (f"info --json {WAVE_PATH} >&-", 2,
                      "sketchimo: error: stdout: cannot write: Bad file descriptor"),
    # text through click: the interpreter's own flush at exit said 'Exception ignored', 120
    "stdout_closed_text": (f"info {WAVE_PATH} >&-", 2,
                           "sketchimo: error: stdout: cannot write: Bad file descriptor"),
    "stdout_full": (f"info --json {WAVE_PATH} >/dev/full", 2,
                    "sketchimo: error: stdout: cannot write: no space left on the device"),
    "version_stdout_full": ("--version >/dev/full", 2,
                            "sketchimo: error: stdout: cannot write: no space left on the device"),
    "stdin_closed": ("info - <&-", 2, "sketchimo: error: -: cannot read stdin: "),
    "stderr_closed": ("info no-such.bvh 2>&-", 2, None),
    "stderr_full": ("info no-such.bvh 2>/dev/full", 2, None),
}


@pytest.mark.parametrize("name", list(STREAM_CASES))
def test_closed_or_full_standard_streams(tmp_path, name):
    """A closed (`>&-`) or full standard stream: the documented exit code and at most one
    line, never a traceback (a closed stdout was an AttributeError traceback, exit 1; a closed
    stdin an internal error; a full or closed stderr turned exit 2 into 1)."""
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    command, code, line = STREAM_CASES[name]
    proc = subprocess.run(["bash", "-c", f"'{SCRIPT}' {command}"], capture_output=True,
                          text=True, cwd=tmp_path, timeout=60)
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    if line is None:
        assert proc.stderr == ""
    else:
        assert proc.stderr.splitlines() == [proc.stderr.strip()], proc.stderr
        assert proc.stderr.startswith(line), proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_stdout_pipe_closed_early_is_an_error_not_a_short_output(tmp_path):
    """A reader that leaves after the first bytes of a large output: Python's buffered
    writer returned from the write having sent 64 KiB of 320 KiB, exit 0 (a silently short
    output); now the lost rest is one line, exit 2."""
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    proc = subprocess.Popen([str(SCRIPT), "positions", str(WAVE_PATH)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=tmp_path)
    assert proc.stdout.read(1) == b"{"
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 2, err
    assert err == "sketchimo: error: stdout: cannot write: Broken pipe\n"


@pytest.mark.parametrize("args", [
    ["info", str(WAVE_PATH)], ["--help"], ["edit", "--help"], ["--version"],
    ["validate", str(ROOT / "stroke_specs/examples/wave_hand_path.yaml")]])
def test_text_to_a_closed_pipe_is_one_line_exit_2(tmp_path, args):
    """`sketchimo info CLIP | head -1`, the reader gone: click's own main made the broken
    pipe a silent exit 1 (no line), where every other write error is one line, exit 2."""
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before anything is printed
    try:
        proc = subprocess.run([str(SCRIPT), *args], stdout=write_end, stderr=subprocess.PIPE,
                              cwd=tmp_path, timeout=60)
    finally:
        os.close(write_end)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == b"sketchimo: error: stdout: cannot write: Broken pipe\n"


def test_a_full_stderr_loses_the_messages_not_the_result(tmp_path):
    """`2>/dev/full`: an edit that wrote its outputs exited 2 (its summary line could not be
    printed), and a batch lost its JSON summary on stdout with its table on stderr."""
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    spec_path = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
    with open("/dev/full", "wb") as full:
        edit = subprocess.run([str(SCRIPT), "edit", str(WAVE_PATH), str(spec_path), "-o",
                               "e.bvh", "-v"], stderr=full, cwd=tmp_path, timeout=120)
        assert edit.returncode == 0 and (tmp_path / "e.bvh").exists()
        (tmp_path / "m.yaml").write_text(f"sketchimo_batch: 1\njobs:\n  - {{clip: {WAVE_PATH}, "
                                         f"spec: {spec_path}, output: b.bvh}}\n")
        batch = subprocess.run([str(SCRIPT), "batch", "m.yaml"], stdout=subprocess.PIPE,
                               stderr=full, cwd=tmp_path, timeout=120)
    assert batch.returncode == 0
    assert [j["status"] for j in strict_loads(batch.stdout)["jobs"]] == ["ok"]


@pytest.mark.parametrize("target, expect", [
    ("{i}/c.bvh", r"output would overwrite an input \('.*c\.bvh'\)$"),
    ("{i}/s.yaml", r"output would overwrite an input \('.*s\.yaml'\)$"),
    ("{o}/e.bvh", r"--junit is also written by jobs\[0\]"),
    ("{o}/r.json", r"--junit is also written by jobs\[0\]"),
])
def test_batch_junit_replaces_no_input_and_no_job_output(tmp_path, target, expect):
    """--junit over a job's clip or spec replaced it with XML (only the manifest was
    checked); over a job's output it replaced the BVH. Nothing runs; no --overwrite hint
    (batch has no such option)."""
    manifest = _manifest(JOB).format(i=tmp_path / "in", o=tmp_path / "out")
    result = run_case(tmp_path, Case(["batch", "-q", "{i}/m.yaml", "--junit", target],
                                     {"c.bvh": WAVE, "s.yaml": SPEC, "m.yaml": manifest},
                                     expect=expect))
    assert "--overwrite" not in result.stderr


def test_batch_junit_on_a_full_disk_still_prints_the_summary(tmp_path, small_tmpfs):
    """The jobs ran and wrote their files; --junit does not fit: one line, exit 2, no temp
    file, and the JSON summary of the jobs is still on stdout (it was lost)."""
    with open(small_tmpfs / "filler", "wb") as fh, contextlib.suppress(OSError):
        fh.write(b"x" * 70_000)  # the 64 KiB tmpfs: full
    inp = tmp_path / "in"
    inp.mkdir()
    (inp / "c.bvh").write_bytes(WAVE)
    (inp / "s.yaml").write_text(SPEC)
    (inp / "m.yaml").write_text(_manifest(JOB.format(i=inp, o=tmp_path)))
    result = CliRunner().invoke(main, ["batch", str(inp / "m.yaml"), "-q", "--junit",
                                       str(small_tmpfs / "j.xml")])
    assert result.exit_code == 2, result.stderr
    assert result.stderr.splitlines() == [
        f"sketchimo: error: {small_tmpfs / 'j.xml'}: cannot write: no space left on the device"]
    assert [j["status"] for j in strict_loads(result.stdout)["jobs"]] == ["ok"]
    assert sorted(p.name for p in small_tmpfs.iterdir()) == ["filler"]
    assert (tmp_path / "e.bvh").is_file() and (tmp_path / "r.json").is_file()


# --------------------------------------------------------------------- capture svg: hostile

@pytest.fixture(scope="module")
def drawn_template(tmp_path_factory) -> str:
    """A `space --svg` drawing template with one stroke drawn on its strokes layer."""
    out = tmp_path_factory.mktemp("tpl")
    result = CliRunner().invoke(main, ["space", str(SAMPLES / "wave.bvh"),
                                       str(ROOT / "stroke_specs/examples/wave_hand_path.yaml"),
                                       "-o", str(out / "s.json"), "--svg", str(out / "t.svg")])
    assert result.exit_code == 0, result.stderr
    text = (out / "t.svg").read_text()
    layer = text.rindex('<g id="strokes"')
    end = text.index("/>", layer)
    return (text[:end] + '><path d="M 900 500 C 950 450 1000 450 1050 500" fill="none" '
            'stroke="black"/></g>' + text[end + 2:])


def _svg_hostile(text: str) -> dict[str, str]:
    head, tail = text[:text.rindex("<path")], text[text.rindex("</g>"):]
    stroke = text[text.rindex("<path"):text.rindex("</g>")]
    return {
        "nested_5000_deep": head + "<g>" * 5000 + stroke + "</g>" * 5000 + tail,
        "viewbox_of_zero": re.sub(r'viewBox="[^"]*"', 'viewBox="0 0 0 0"', text, count=1),
        "template_format_2": text.replace('{"sketchimo_template": 1', '{"sketchimo_template": 2',
                                          1),
        "template_not_an_object": text.replace('{"sketchimo_template": 1,',
                                               '[1, {"sketchimo_template": 1,', 1)
                                      .replace("}</sketchimo:template>",
                                               "}]</sketchimo:template>", 1),
    }


HOSTILE_SVG = {"nested_5000_deep": "nested too deeply",
               "viewbox_of_zero": "geometry", "template_format_2": "format 2",
               "template_not_an_object": "format None"}


@pytest.mark.parametrize("name", list(HOSTILE_SVG))
def test_hostile_drawings_are_one_line(tmp_path, drawn_template, name):
    """Deep nesting was a RecursionError, a zero viewBox a ZeroDivisionError (internal
    errors, exit 1); a template of another format version was read as if it were ours."""
    svg = _svg_hostile(drawn_template)[name]
    run_case(tmp_path, Case(["capture", "svg", "{i}/d.svg", "-o", "{o}/c.yaml"],
                            {"d.svg": svg}, expect=HOSTILE_SVG[name]))


@pytest.mark.parametrize("stdin_is", ["drawing", "base"])
def test_capture_reads_a_drawing_or_base_spec_from_stdin(tmp_path, drawn_template, stdin_is):
    """`capture svg -` and `--into -` read stdin once (the drawing was opened again for its
    sha256 and the base spec read twice: '-: No such file or directory')."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    files = {"d.svg": drawn_template, "s.yaml": SPEC}
    base = ["capture", "svg", "{i}/d.svg", "-o", "{o}/c.yaml", "--into", "{i}/s.yaml",
            "--edit", "0"]
    from_files = run_case(tmp_path / "a", Case(base, files, (0,)))
    args = [("-" if a == "{i}/d.svg" and stdin_is == "drawing" else
             "-" if a == "{i}/s.yaml" and stdin_is == "base" else a) for a in base]
    stdin = drawn_template.encode() if stdin_is == "drawing" else SPEC.encode()
    from_stdin = run_case(tmp_path / "b", Case(args, files, (0,), stdin=stdin))
    assert from_files.stderr == from_stdin.stderr == ""

    def body(folder):  # the capture block names the inputs: '-' or the path
        text = (folder / "out" / "c.yaml").read_text()
        return text[text.index("cameras:"):]
    assert body(tmp_path / "b") == body(tmp_path / "a")


def test_a_time_stretch_updates_a_frames_line_in_any_case(tmp_path):
    """'FRAMES:' (as Blender reads it) was refused; the count a time stretch changes must be
    rewritten in the line as the file spells it, its white space kept."""
    walk = (SAMPLES / "walk.bvh").read_text()
    odd = walk.replace("Frames: ", "FRAMES:\t", 1).replace("Frame Time: ", "frame\ttime:  ", 1)
    stretch = (ROOT / "stroke_specs" / "examples" / "walk_time_stretch.yaml").read_text()
    args = ["edit", "{i}/c.bvh", "{i}/s.yaml", "-o", "{o}/e.bvh", "-q"]
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    run_case(tmp_path / "a", Case(args, {"c.bvh": walk, "s.yaml": stretch}, (0,)))
    run_case(tmp_path / "b", Case(args, {"c.bvh": odd, "s.yaml": stretch}, (0,)))
    plain = (tmp_path / "a" / "out" / "e.bvh").read_text()
    assert (tmp_path / "b" / "out" / "e.bvh").read_text() == plain.replace(
        "Frames: ", "FRAMES:\t", 1).replace("Frame Time: ", "frame\ttime:  ", 1)
    assert "Frames: 340\n" in plain


@pytest.mark.parametrize("scheduler, expect", [
    ("{i}/c.bvh", "is not a Dask scheduler file"),   # Dask: an AssertionError, exit 1
    ("{i}/s.json", "is not a Dask scheduler file"),  # {"address": 5}: a TypeError
    ("local:²", "needs a whole number of workers"),  # isdigit(), then int(): a ValueError
])
def test_bad_dask_schedulers_are_one_line(tmp_path, scheduler, expect):
    manifest = _manifest(JOB).format(i=tmp_path / "in", o=tmp_path / "out")
    run_case(tmp_path, Case(["batch", "-q", "{i}/m.yaml", "--scheduler", scheduler],
                            {"c.bvh": WAVE, "s.yaml": SPEC, "m.yaml": manifest,
                             "s.json": '{"address": 5}'}, expect=expect))


def test_a_local_cluster_has_no_more_workers_than_jobs(monkeypatch):
    """local:10^50 tried to start 10^50 worker processes (a hang); like the pool, the
    cluster gets no more workers than there are jobs."""
    pytest.importorskip("distributed", reason="Dask is not installed (sketchimo-cli[dask])")
    from sketchimo_cli.backends import dask as dask_backend

    asked = []

    def cluster(workers):
        asked.append(workers)
        raise OSError("not started in this test")

    monkeypatch.setattr(dask_backend, "local_cluster", cluster)
    with pytest.raises(Exception, match="cannot reach the Dask scheduler"):
        with dask_backend.connect("local:" + "9" * 50, 3):
            pass
    assert asked == [3]


def test_output_through_a_symlink_keeps_the_link(tmp_path):
    """`-o /dev/stdout > file`: /dev/stdout is a link to /proc/self/fd/1; the rename replaced
    the link itself with a regular file (as root, the machine's /dev/stdout) and the file
    stayed empty. A link is written through: here one of our own to /proc/self/fd/1."""
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    link = tmp_path / "stdout-link"
    link.symlink_to("/proc/self/fd/1")
    with open(tmp_path / "redirected.json", "wb") as fh:
        proc = subprocess.run([str(SCRIPT), "positions", str(WAVE_PATH), "--frames", "0-1",
                               "-o", str(link)], stdout=fh, stderr=subprocess.PIPE, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert link.is_symlink() and os.readlink(link) == "/proc/self/fd/1"
    assert strict_loads((tmp_path / "redirected.json").read_text())["frames"] == [0, 1]
    other = tmp_path / "other.json"  # a link to a file: that file is replaced, the link kept
    (tmp_path / "alias.json").symlink_to(other)
    result = CliRunner().invoke(main, ["positions", str(WAVE_PATH), "--frames", "2", "-o",
                                       str(tmp_path / "alias.json")])
    assert result.exit_code == 0, result.stderr
    assert (tmp_path / "alias.json").is_symlink()
    assert strict_loads(other.read_text())["frames"] == [2]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".sketchimo-")]


@pytest.mark.parametrize("fill", ["full", "index_only"])
def test_batch_html_dir_on_a_full_disk_still_prints_the_summary(tmp_path, roomy_tmpfs,
                                                                monkeypatch, fill):
    """--html-dir on a full disk: the jobs ran (each job's files whole or absent), index.html
    does not fit: one line naming it, exit 2, no temp file, and the JSON summary of the jobs
    still on stdout (it was lost: the index's error ended the command first)."""
    from sketchimo_cli import batch as batch_mod

    inp = tmp_path / "in"
    inp.mkdir()
    (inp / "c.bvh").write_bytes(WAVE)
    (inp / "s.yaml").write_text(SPEC)
    (inp / "m.yaml").write_text(_manifest(JOB.format(i=inp, o=tmp_path)))
    if fill == "full":
        with open(roomy_tmpfs / "filler", "wb") as fh, contextlib.suppress(OSError):
            fh.write(b"x" * 1_100_000)  # the 1 MiB tmpfs: full
        statuses = ["error"]  # the job's own page does not fit either: it fails alone
    else:  # the job's page fits; the disk is full when the index is written
        real = batch_mod.atomic_write_text

        def full(path, text):
            with open(roomy_tmpfs / "filler", "wb") as fh, contextlib.suppress(OSError):
                fh.write(b"x" * 1_100_000)
            real(path, text)
        monkeypatch.setattr(batch_mod, "atomic_write_text", full)
        statuses = ["ok"]
    result = CliRunner().invoke(main, ["batch", str(inp / "m.yaml"), "-q", "--html-dir",
                                       str(roomy_tmpfs)])
    assert result.exit_code == 2, result.stderr
    assert result.stderr.splitlines() == [
        f"sketchimo: error: {roomy_tmpfs / 'index.html'}: cannot write: no space left on the "
        "device"]
    summary = strict_loads(result.stdout)
    assert [j["status"] for j in summary["jobs"]] == statuses
    left = sorted(p.name for p in roomy_tmpfs.iterdir())
    if fill == "full":
        assert left == ["filler"]
        assert not (tmp_path / "e.bvh").exists() and not (tmp_path / "r.json").exists()
    else:
        assert left == ["filler", "job-000-e.html"]
        assert (tmp_path / "e.bvh").is_file() and (tmp_path / "r.json").is_file()


def test_batch_pool_under_a_tiny_open_file_limit_is_one_line(tmp_path):
    """`ulimit -n 16` and `batch --jobs 2`: the workers' pipes do not fit. The early start
    (before the CLI loads) raised EMFILE out of the console script: a 20-line traceback,
    exit 1 (faults2 probe). Now the batch's own start fails the same way: one line, exit 2,
    nothing written."""
    import resource

    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    (tmp_path / "out").mkdir()
    jobs = "".join(f"  - {{clip: {WAVE_PATH}, spec: {ROOT}/stroke_specs/examples/"
                   f"wave_hand_path.yaml, output: out/e{k}.bvh}}\n" for k in range(2))
    (tmp_path / "m.yaml").write_text(f"sketchimo_batch: 1\njobs:\n{jobs}")

    def few_files():
        resource.setrlimit(resource.RLIMIT_NOFILE, (16, 16))

    proc = subprocess.run([str(SCRIPT), "batch", "m.yaml", "--jobs", "2", "-q"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=60,
                          preexec_fn=few_files)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == "sketchimo: error: Too many open files\n"
    assert list((tmp_path / "out").iterdir()) == []
