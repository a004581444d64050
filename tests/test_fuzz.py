"""Property-based fuzzing (hypothesis) of every reader of user input: the BVH reader, the spec
and manifest loaders, joint profiles and --frames. Any exception other than the project's
InputError (or ValueError for the --frames parser, which the CLI turns into one) is a bug.

Fixed seed (derandomized) and a small example count in `make test`; `make fuzz` runs the same
properties with SKETCHIMO_FUZZ_EXAMPLES (default there: 2000).
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="hypothesis is a dev dependency: "
                                 "pip install -e '.[dev]'")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from sketchimo_cli.batch import parse_manifest  # noqa: E402
from sketchimo_cli.errors import InputError  # noqa: E402
from sketchimo_cli.jsonout import strict_json  # noqa: E402
from sketchimo_cli.motion.bvh import format_bvh, parse_bvh  # noqa: E402
from sketchimo_cli.motion.frames import parse_frame_spec  # noqa: E402
from sketchimo_cli.motion.kinematics import joint_positions  # noqa: E402
from sketchimo_cli.motion.profiles import load_profile  # noqa: E402
from sketchimo_cli.spec.schema import check_spec_against_motion, parse_spec  # noqa: E402

from .conftest import ROOT, SAMPLES  # noqa: E402

EXAMPLES = int(os.environ.get("SKETCHIMO_FUZZ_EXAMPLES", "25"))
settings.register_profile("sketchimo", derandomize=True, max_examples=EXAMPLES, deadline=None,
                          database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.data_too_large])
settings.load_profile("sketchimo")

WAVE_TEXT = (SAMPLES / "wave.bvh").read_text()
WAVE = parse_bvh(WAVE_TEXT, "wave.bvh")
TINY = "\n".join(WAVE_TEXT.splitlines()[:WAVE_TEXT.splitlines().index("MOTION") + 6]) + "\n"
TINY = TINY.replace(TINY[TINY.index("Frames:"):TINY.index("Frame Time")], "Frames: 3\n")
SPEC_TEXT = (ROOT / "stroke_specs" / "examples" / "wave_hand_smooth.yaml").read_text()
PROFILE_TEXT = """profile: 1
name: fuzz
detect:
  all_of: [Hips, Spine]
joints:
  - name: RightForeArm
    dof: hinge
    axis: [0, 1, -0.013]
    limits: {y: [-16, 150]}
    rigidity: 1.0
  - match: "^Left(Arm|Shoulder)$"
    dof: two_dof
    axes: [[0.148, 0.602, 0.785], [-0.197, -0.76, 0.62]]
    limits: {x: [-24, 27], y: [-34, 17], z: [-36, 15]}
  - name: Spine
    dof: ball
    rigidity: 2.0
  - name: Head
    dof: fixed
"""

# Tokens that broke or could break readers: Unicode digits, huge and odd numbers, structure.
NASTY = ["³", "²", "١٢", "６", "1_0", "0x10", "1e400", "-1e308", "1.7e308", "nan", "inf",
         "-0", "9" * 400, "\x00", "\ufeff", "\r", "\u2028", "{", "}", "ROOT", "JOINT",
         "End Site", "CHANNELS 7", "OFFSET", "MOTION", "Frames:", "Frame Time:", "&a", "*a",
         "!!python/object", "[", "]", ":", "- ", "'", '"', "\t", "  ", "\n", "é", "\udcff"]


@st.composite
def mutated(draw, base: str, max_edits: int = 6) -> str:
    """`base` with a few insertions, deletions, replacements and a possible truncation."""
    text = base
    for _ in range(draw(st.integers(0, max_edits))):
        at = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["insert", "delete", "replace", "truncate"]))
        piece = draw(st.one_of(st.sampled_from(NASTY), st.text(max_size=8)))
        if op == "insert":
            text = text[:at] + piece + text[at:]
        elif op == "delete":
            text = text[:at] + text[at + draw(st.integers(1, 40)):]
        elif op == "replace":
            text = text[:at] + piece + text[at + len(piece):]
        else:
            text = text[:at]
    return text


def _bytes(text: str) -> bytes:
    return text.encode("utf-8", "surrogateescape")


# ------------------------------------------------------------------------------ BVH reader

def _read_or_refuse(data: bytes):
    try:
        motion = parse_bvh(data, "fuzz.bvh")
    except InputError as exc:
        assert "\n" not in exc.one_line()
        return None
    # what was read is usable: finite positions and strict JSON of its summary
    from sketchimo_cli.api import clip_info
    strict_json(clip_info(motion, "fuzz.bvh"))
    if motion.num_frames:
        assert np.all(np.isfinite(joint_positions(motion.skeleton, motion.values[:5])))
    return motion


@given(st.binary(max_size=400))
def test_bvh_reader_arbitrary_bytes(data):
    _read_or_refuse(data)


@given(mutated(TINY))
def test_bvh_reader_mutated_clip(text):
    _read_or_refuse(_bytes(text))


@given(mutated(TINY, 2).map(lambda t: t.replace("Frames: 3", "Frames: " + "3" * 3)))
def test_bvh_reader_mutated_counts(text):
    _read_or_refuse(_bytes(text))


CHANNEL_SETS = [[], ["Zrotation", "Xrotation", "Yrotation"], ["Xrotation"],
                ["Xposition", "Yposition", "Zposition"],
                ["Xposition", "Yposition", "Zposition", "Yrotation", "Xrotation", "Zrotation"]]


@st.composite
def skeletons(draw) -> str:
    """A random valid BVH: any tree shape (depth up to 60), channel sets, End Sites, frames."""
    count = draw(st.integers(1, 60))
    parents = [-1] + [draw(st.integers(0, j - 1)) for j in range(1, count)]
    channels = [draw(st.sampled_from(CHANNEL_SETS)) for _ in range(count)]
    number = st.floats(-1e4, 1e4, allow_nan=False).map(lambda v: f"{v:.4f}")
    children: dict[int, list[int]] = {j: [] for j in range(count)}
    for j, p in enumerate(parents[1:], 1):
        children[p].append(j)
    lines = ["HIERARCHY"]
    stack = [("open", 0, 0)]
    while stack:  # written iteratively: chains may be deep
        action, j, depth = stack.pop()
        pad = "  " * depth
        if action == "close":
            if not children[j]:
                lines += [pad + "  End Site", pad + "  {", pad + "    OFFSET 0 1 0", pad + "  }"]
            lines.append(pad + "}")
            continue
        lines += [f"{pad}{'ROOT' if j == 0 else 'JOINT'} J{j}", pad + "{",
                  f"{pad}  OFFSET {draw(number)} {draw(number)} {draw(number)}",
                  f"{pad}  CHANNELS {len(channels[j])} {' '.join(channels[j])}".rstrip()]
        stack.append(("close", j, depth))
        stack.extend(("open", c, depth + 1) for c in reversed(children[j]))
    width = sum(len(c) for c in channels)
    frames = draw(st.integers(0, 4)) if width else 0  # a row of no values is no line at all
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    lines += [" ".join(draw(number) for _ in range(width)) for _ in range(frames)]
    return "\n".join(lines) + "\n"


@given(skeletons())
def test_bvh_reader_reads_every_valid_skeleton_and_round_trips(text):
    motion = _read_or_refuse(_bytes(text))
    assert motion is not None
    again = parse_bvh(format_bvh(motion), "again")
    assert again.skeleton.names == motion.skeleton.names
    assert np.array_equal(again.values, motion.values)
    motion.source = None  # the hierarchy writer itself (no source text to copy)
    rebuilt = parse_bvh(format_bvh(motion), "rebuilt")
    assert rebuilt.skeleton.names == motion.skeleton.names


# ------------------------------------------------------------------------------ spec loader

@given(mutated(SPEC_TEXT))
def test_spec_loader_mutated_spec(text):
    try:
        spec = parse_spec(_bytes(text), "fuzz.yaml")
        check_spec_against_motion(spec, WAVE.skeleton, WAVE.num_frames)
    except InputError as exc:
        assert "\n" not in exc.one_line()


@given(st.binary(max_size=300))
def test_spec_loader_arbitrary_bytes(data):
    try:
        parse_spec(data, "fuzz.yaml")
    except InputError:
        pass


# --------------------------------------------------------------------------- manifest loader

MANIFEST_TEXT = f"""sketchimo_batch: 1
max_residual_px: 3
jobs:
  - clip: {SAMPLES / 'wave.bvh'}
    spec: {ROOT / 'stroke_specs' / 'examples' / 'wave_hand_path.yaml'}
    output: out/a.bvh
    report: out/a.json
  - clip: {SAMPLES / 'walk.bvh'}
    spec: {ROOT / 'stroke_specs' / 'examples' / 'walk_arm_swing.yaml'}
    output: out/b.bvh
    tol: 0.5
    golden: {SAMPLES / 'walk.bvh'}
"""


@given(mutated(MANIFEST_TEXT))
def test_manifest_loader_mutated_manifest(text):
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "out").mkdir()
        try:
            parse_manifest(_bytes(text), "fuzz.yaml", folder)
        except InputError as exc:
            assert "\n" not in exc.one_line()
        assert os.listdir(Path(folder) / "out") == []  # loading writes nothing


# ------------------------------------------------------------------------------- profiles

@given(mutated(PROFILE_TEXT, 4))
def test_profile_loader_mutated_profile(text):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p.yaml"
        path.write_bytes(_bytes(text))
        try:
            load_profile(str(path), WAVE.skeleton)
        except InputError as exc:
            assert "\n" not in exc.one_line()


@given(st.binary(max_size=200))
def test_profile_loader_arbitrary_bytes(data):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p.yaml"
        path.write_bytes(data)
        try:
            load_profile(str(path), WAVE.skeleton)
        except InputError:
            pass


# --------------------------------------------------------------------------------- --frames

FRAME_PIECES = st.one_of(st.integers(-5, 400).map(str), st.sampled_from(NASTY),
                         st.text(max_size=4))


@given(st.lists(st.tuples(FRAME_PIECES, st.sampled_from(["", "-"]), FRAME_PIECES),
                max_size=5).map(lambda parts: ",".join(a + s + b for a, s, b in parts)),
       st.integers(0, 300))
def test_frames_parser(text, frames):
    try:
        picked = parse_frame_spec(text, frames)
    except ValueError as exc:  # the CLI shows it as one --frames line
        assert "\n" not in InputError("--frames", str(exc)).one_line()
        return
    assert picked.dtype.kind == "i"
    assert np.all((picked >= 0) & (picked < max(frames, 1)))
    if text.strip():
        for part in text.split(","):
            assert part.strip().replace("-", "").isascii()
    json.dumps(picked.tolist())


# ------------------------------------------------------------- planner on absurd spec numbers

ABSURD = ["0", "-0.0", "1.0e-300", "1.0e300", "-1.0e300", "1.0e-9", "179.9999", "9.0e15",
          "-1", "0.5", "1.0e+20", "2147483648", "-2147483649"]
_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?(?![\w.])")
PLAN_SPEC = (ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml").read_text()
PLAN_NUMBERS = list(_NUMBER.finditer(PLAN_SPEC))


@given(st.lists(st.tuples(st.integers(0, len(PLAN_NUMBERS) - 1), st.sampled_from(ABSURD)),
                min_size=1, max_size=4, unique_by=lambda t: t[0]))
def test_planner_on_absurd_numbers(changes):
    """Cameras, frames, ranges, strokes and space factors set to absurd values: the spec is
    refused in one line or its sketch spaces are built, with finite JSON."""
    from sketchimo_cli import api

    text = PLAN_SPEC
    for index, value in sorted(changes, reverse=True):
        m = PLAN_NUMBERS[index]
        text = text[:m.start()] + value + text[m.end():]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.yaml"
        path.write_text(text)
        try:
            spaces, _ = api.dry_run(str(SAMPLES / "wave.bvh"), str(path))
        except InputError as exc:
            assert "\n" not in exc.one_line()
            return
    strict_json(spaces)


# ------------------------------------------------- through the CLI: exit 0, or one line exit 2

CLI_NASTY = NASTY + ["1" + "0" * 400, "1e308", "\r\n", "0", "-1", "&x [1, 2]", "*x",
                     "<<: {a: 1}", "\udce9", "\u00a0", "CHANNELS 0", "Frames: 0",
                     "Frame Time: 0", "End Site\n{\nOFFSET 0 1 0\n}\n"]


@st.composite
def cli_mutated(draw, base: str) -> str:
    """`base` with up to four pieces of CLI_NASTY (or short text) put in, or a stretch cut."""
    text = base
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(text)))
        piece = draw(st.one_of(st.sampled_from(CLI_NASTY), st.text(max_size=6)))
        if draw(st.booleans()):
            text = text[:at] + piece + text[at:]
        else:
            text = text[:at] + text[at + draw(st.integers(1, 60)):]
    return text


def _cli_verdict(args: list[str]) -> None:
    from click.testing import CliRunner

    from sketchimo_cli.cli import main

    result = CliRunner().invoke(main, args)
    lines = result.stderr.splitlines()
    assert result.exit_code in (0, 2), (result.exit_code, result.stderr)
    assert result.exception is None or isinstance(result.exception, SystemExit)
    if result.exit_code == 2:
        assert len(lines) == 1 and lines[0].startswith("sketchimo: error: "), lines
    else:
        assert all(line.startswith("sketchimo: warning: ") for line in lines), lines
        if result.stdout.startswith("{"):
            json.loads(result.stdout, parse_constant=lambda name: 1 / 0)  # no NaN/Infinity


@given(cli_mutated(TINY))
def test_cli_info_on_a_mutated_clip_is_a_summary_or_one_line(text):
    with tempfile.TemporaryDirectory() as folder:
        clip = Path(folder) / "c.bvh"
        clip.write_bytes(_bytes(text))
        _cli_verdict(["info", "--json", str(clip)])


@given(cli_mutated(SPEC_TEXT))
def test_cli_dry_run_on_a_mutated_spec_is_valid_or_one_line(text):
    with tempfile.TemporaryDirectory() as folder:
        spec = Path(folder) / "s.yaml"
        spec.write_bytes(_bytes(text))
        _cli_verdict(["edit", str(SAMPLES / "wave.bvh"), str(spec), "--dry-run", "-q"])
