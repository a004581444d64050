"""CLI conventions: -h, --version on every command, every option from the environment
(SKETCHIMO_<COMMAND>_<OPTION>, listed in --help), shell completion scripts, and no progress
output off a terminal."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from sketchimo_cli import __version__
from sketchimo_cli.cli import main

from .conftest import ROOT, SAMPLES


def _all_commands(group, path=()):
    for name, command in sorted(group.commands.items()):
        yield (*path, name), command
        if isinstance(command, click.Group):
            yield from _all_commands(command, (*path, name))


COMMANDS = [path for path, _ in _all_commands(main)]
LEAVES = [(path, c) for path, c in _all_commands(main) if not isinstance(c, click.Group)]
SCRIPT = Path(sys.executable).with_name("sketchimo")


def test_dash_h_is_help_everywhere():
    runner = CliRunner()
    assert runner.invoke(main, ["-h"]).output == runner.invoke(main, ["--help"]).output
    for path in COMMANDS:
        short = runner.invoke(main, [*path, "-h"])
        assert short.exit_code == 0, short.output
        assert short.output == runner.invoke(main, [*path, "--help"]).output
        assert short.output.startswith("Usage: ") and f" {path[-1]} " in short.output


@pytest.mark.parametrize("path", COMMANDS, ids=" ".join)
def test_version_on_every_subcommand(path):
    result = CliRunner().invoke(main, [*path, "--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"sketchimo, version {__version__}"


@pytest.mark.parametrize("path, command", LEAVES, ids=[" ".join(p) for p, _ in LEAVES])
def test_every_option_has_its_environment_variable_in_help(path, command):
    result = CliRunner().invoke(main, [*path, "--help"], terminal_width=200)
    help_text = " ".join(result.output.split())
    options = [p for p in command.params if isinstance(p, click.Option)
               and "--version" not in p.opts]
    assert options
    for param in options:
        long = max(param.opts, key=len).lstrip("-").replace("-", "_").upper()
        expected = "_".join(["SKETCHIMO", *(p.upper().replace("-", "_") for p in path), long])
        assert param.envvar == expected
        assert f"env var: {expected}" in help_text


def test_options_are_read_from_the_environment(tmp_path):
    clip = str(SAMPLES / "wave.bvh")
    result = CliRunner().invoke(main, ["info", clip], env={"SKETCHIMO_INFO_JSON": "1"})
    assert result.exit_code == 0
    assert json.loads(result.output)["frames"] == 240
    out = tmp_path / "p.csv"
    result = CliRunner().invoke(main, ["positions", clip, "--frames", "0"],
                                env={"SKETCHIMO_POSITIONS_OUTPUT": str(out),
                                     "SKETCHIMO_POSITIONS_JOINTS": "Hips"})
    assert result.exit_code == 0, result.output
    assert out.read_text().splitlines()[1].startswith("0,Hips,")
    bad = CliRunner().invoke(main, ["edit", clip, "x.yaml", "-o", str(tmp_path / "o.bvh")],
                             env={"SKETCHIMO_EDIT_MAX_RESIDUAL_PX": "nan"})
    assert bad.exit_code == 2
    assert "max-residual-px" in bad.output


def test_a_command_line_option_wins_over_its_variable():
    result = CliRunner().invoke(main, ["info", str(SAMPLES / "wave.bvh")],
                                env={"SKETCHIMO_INFO_JSON": "0"})
    assert result.exit_code == 0 and not result.output.startswith("{")


@pytest.mark.skipif(not SCRIPT.exists(), reason=f"console script not installed at {SCRIPT}")
@pytest.mark.parametrize("shell, marker", [("bash", "complete -o nosort -F"),
                                           ("zsh", "compdef"), ("fish", "complete --no-files")])
def test_completion_scripts_for_bash_zsh_fish(shell, marker):
    env = {**os.environ, "_SKETCHIMO_COMPLETE": f"{shell}_source"}
    proc = subprocess.run([str(SCRIPT)], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert marker in proc.stdout and "sketchimo" in proc.stdout


@pytest.mark.skipif(not SCRIPT.exists(), reason=f"console script not installed at {SCRIPT}")
def test_bash_completion_completes_commands_and_options():
    env = {**os.environ, "_SKETCHIMO_COMPLETE": "bash_complete", "COMP_WORDS": "sketchimo ed",
           "COMP_CWORD": "1"}
    proc = subprocess.run([str(SCRIPT)], env=env, capture_output=True, text=True, timeout=60)
    assert "plain,edit" in proc.stdout.split()
    env.update(COMP_WORDS="sketchimo batch --kee", COMP_CWORD="2")
    proc = subprocess.run([str(SCRIPT)], env=env, capture_output=True, text=True, timeout=60)
    assert "plain,--keep-going" in proc.stdout.split()


def test_batch_prints_no_progress_line_off_a_terminal(tmp_path):
    shutil.copy(SAMPLES / "wave.bvh", tmp_path / "wave.bvh")
    shutil.copy(ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml", tmp_path / "s.yaml")
    manifest = tmp_path / "m.yaml"
    manifest.write_text("sketchimo_batch: 1\njobs:\n"
                        "  - {clip: wave.bvh, spec: s.yaml, output: o.bvh}\n")
    proc = subprocess.run([sys.executable, "-m", "sketchimo_cli.cli", "batch", str(manifest),
                           "--dry-run"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert not any(line.strip().startswith("batch") for line in lines), proc.stderr
    assert lines[-1].startswith("1 job: 1 ok")


def test_quiet_edit_prints_nothing_but_keeps_its_warnings_in_the_report(tmp_path):
    """-q on an edit that succeeds with a warning (re-timing that falls short of its weight):
    nothing on stderr, exit 0, the warning in the report; without -q the warning is shown."""
    spec = ROOT / "stroke_specs" / "examples" / "walk_hand_retime.yaml"
    args = ["edit", str(SAMPLES / "walk.bvh"), str(spec), "-o", str(tmp_path / "o.bvh"),
            "--report", str(tmp_path / "r.json"), "--overwrite"]
    quiet = subprocess.run([str(SCRIPT), *args, "-q"], capture_output=True, text=True)
    assert quiet.returncode == 0 and quiet.stderr == "" and quiet.stdout == "", quiet.stderr
    warnings = json.loads((tmp_path / "r.json").read_text())["warnings"]
    assert warnings
    loud = subprocess.run([str(SCRIPT), *args], capture_output=True, text=True)
    assert loud.returncode == 0
    assert all(f"sketchimo: warning: {w}" in loud.stderr for w in warnings), loud.stderr


@pytest.mark.parametrize("failure", ["regression", "residual_over_limit"])
def test_quiet_failed_edit_still_says_why_in_one_status_line(tmp_path, failure):
    """-q keeps a failed edit's status line, whatever the failure: a regression against
    --check (exit 1) printed nothing under -q before, unlike exit 3 and 4."""
    clip = SAMPLES / "wave.bvh"
    spec = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
    extra = (["--check", str(clip), "--tol", "0.001"] if failure == "regression"
             else ["--max-residual-px", "0.0001"])
    result = CliRunner().invoke(main, ["edit", str(clip), str(spec), "-o",
                                       str(tmp_path / "o.bvh"), "-q", *extra])
    assert result.exit_code == (1 if failure == "regression" else 3), result.stderr
    lines = result.stderr.splitlines()
    status = f"sketchimo: {failure.replace('_', ' ')}: "
    assert lines[-1].startswith(status), lines
    assert all(line.startswith("sketchimo: warning: ") for line in lines[:-1]), lines
    if failure == "regression":
        assert lines == [lines[-1]] and f"differs from golden '{clip}'" in lines[-1], lines
    assert result.stdout == ""


def test_every_command_takes_dash_q():
    """-q on every command: a script may pass it to each one (info, positions, space and the
    capture commands said 'No such option: -q', exit 2)."""
    for path, command in LEAVES:
        assert any("-q" in getattr(p, "opts", ()) for p in command.params), path


def test_dash_q_drops_the_warnings_of_commands_that_print_data(tmp_path):
    """info, positions and space print their warnings unless -q; the data is the same."""
    text = (SAMPLES / "wave.bvh").read_text()
    frames = next(line for line in text.splitlines() if line.startswith("Frames:"))
    count = int(frames.split()[1])
    clip = tmp_path / "off.bvh"
    clip.write_text(text.replace(frames, f"Frames: {count + 3}", 1))
    spec = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
    runs = {"info": ["info", str(clip), "--lenient"],
            "positions": ["positions", str(clip), "--lenient", "--frames", "0-2",
                          "--joints", "Hips"],
            "space": ["space", str(clip), str(spec), "--lenient", "-o", "-"]}
    runner = CliRunner()
    for name, args in runs.items():
        loud = runner.invoke(main, args)
        quiet = runner.invoke(main, [*args, "-q"])
        assert loud.exit_code == quiet.exit_code == 0, (name, loud.output, quiet.output)
        assert "sketchimo: warning:" in loud.stderr, name
        assert quiet.stderr == "", (name, quiet.stderr)
        assert quiet.stdout == loud.stdout, name
        env = runner.invoke(main, args, env={f"SKETCHIMO_{name.upper()}_QUIET": "1"})
        assert env.stderr == "", name
