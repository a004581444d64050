"""More hostile inputs and faults, through the CLI: a deleted working folder, ... Each case
asserts the standard of tests/test_fault_catalogue.py: the exit code, one `sketchimo: error:`
line naming the file, nothing written, no temporary file, inputs untouched."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from sketchimo_cli.cli import main

from .conftest import ROOT, SAMPLES

WAVE = SAMPLES / "wave.bvh"
SPEC = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"


def _one_error_line(result) -> str:
    lines = result.stderr.splitlines()
    assert result.exit_code == 2, (result.exit_code, result.stderr)
    assert len(lines) == 1 and lines[0].startswith("sketchimo: error: "), lines
    return lines[0]


def _temps(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob("*") if ".sketchimo-" in p.name]


# ------------------------------------------------------------- a deleted working folder

GONE_RUNS = {
    "edit_output": (["edit", str(WAVE), str(SPEC), "-q", "-o", "e.bvh"], "e.bvh"),
    "edit_report": (["edit", str(WAVE), str(SPEC), "-q", "-o", "{t}/e.bvh", "--report",
                     "r.json"], "r.json"),
    "edit_html": (["edit", str(WAVE), str(SPEC), "-q", "-o", "{t}/e.bvh", "--html", "r.html"],
                  "r.html"),
    "positions": (["positions", str(WAVE), "-o", "p.json"], "p.json"),
    "space": (["space", str(WAVE), str(SPEC), "-o", "s.json"], "s.json"),
    "space_svg": (["space", str(WAVE), str(SPEC), "-o", "{t}/s.json", "--svg", "s.svg"],
                  "s.svg"),
    "batch_junit": (["batch", "-q", "{t}/m.yaml", "--junit", "j.xml"], "j.xml"),
    "clip_input": (["info", "wave.bvh"], "wave.bvh"),
}


@pytest.mark.parametrize("name", list(GONE_RUNS))
def test_relative_paths_in_a_deleted_working_folder_name_the_file(tmp_path, monkeypatch, name):
    """The working folder was deleted under the run: a relative output was 'sketchimo:
    error: No such file or directory' (no file named), after the whole edit had run."""
    args, named = GONE_RUNS[name]
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "m.yaml").write_text(f"sketchimo_batch: 1\njobs:\n  - {{clip: {WAVE}, spec: {SPEC},"
                                 f" output: {keep}/b.bvh}}\n")
    gone = tmp_path / "gone"
    gone.mkdir()
    monkeypatch.chdir(gone)
    gone.rmdir()
    result = CliRunner().invoke(main, [a.format(t=keep) for a in args])
    line = _one_error_line(result)
    assert line.startswith(f"sketchimo: error: {named}: "), line
    assert "working folder" in line, line
    assert sorted(p.name for p in keep.iterdir()) == ["m.yaml"]


# ------------------------------------------- the residual limit: one rule, CLI, manifest, API

@pytest.mark.parametrize("value, yaml_number", [(0, "0"), (0.0, "0.0"), (-1.0, "-1"),
                                                (float("nan"), ".nan"), (float("inf"), ".inf")])
def test_a_residual_limit_is_a_finite_number_over_zero_everywhere(tmp_path, value,
                                                                  yaml_number):
    """A manifest's max_residual_px: 0 was refused ('must be > 0') while `edit
    --max-residual-px 0` and the API ran (and failed every edit): one rule, > 0."""
    from sketchimo_cli import api
    from sketchimo_cli.errors import InputError

    result = CliRunner().invoke(main, ["edit", str(WAVE), str(SPEC), "-o",
                                       str(tmp_path / "e.bvh"), "--max-residual-px",
                                       str(value)])
    assert "must be a finite number > 0" in _one_error_line(result)
    with pytest.raises(InputError, match="max_residual_px: must be a finite number > 0"):
        api.edit_clip(WAVE, SPEC, tmp_path / "e.bvh", max_residual_px=value)
    with pytest.raises(InputError, match="max_residual_px: must be a finite number > 0"):
        api.run_job(api.JobRequest(WAVE, SPEC, tmp_path / "e.bvh", max_residual_px=value))
    manifest = tmp_path / "m.yaml"
    manifest.write_text(f"sketchimo_batch: 1\nmax_residual_px: {yaml_number}\njobs:\n  - {{clip: "
                        f"{WAVE}, spec: {SPEC}, output: {tmp_path}/b.bvh}}\n")
    result = CliRunner().invoke(main, ["batch", "-q", str(manifest)])
    line = _one_error_line(result)
    assert "max_residual_px" in line and ("> 0" in line or "finite" in line), line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.yaml"]


# ------------------------------------------------ unreadable inputs, unwritable output folders

SCRIPT = Path(sys.executable).with_name("sketchimo")
NO_DAC = ["setpriv", "--bounding-set=-dac_override,-dac_read_search"]


def _without_root_file_access() -> list[str]:
    """A prefix that runs a command without root's power over file modes (chmod 000 then
    means unreadable), or a skip saying why it cannot be had here."""
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    if os.geteuid() != 0:
        return []  # chmod 000 already stops this user
    if shutil.which("setpriv") is None:
        pytest.skip("running as root and setpriv (util-linux) is absent: chmod 000 would not "
                    "stop the reads")
    probe = subprocess.run(NO_DAC + ["true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"setpriv cannot drop CAP_DAC_OVERRIDE here: {probe.stderr.decode()[:200]}")
    return NO_DAC


UNREADABLE_RUNS = {
    "info": ["info", "{x}"],
    "positions": ["positions", "{x}", "-o", "{o}/p.json"],
    "diff": ["diff", "{x}", str(WAVE)],
    "edit_clip": ["edit", "{x}", str(SPEC), "-q", "-o", "{o}/e.bvh"],
    "edit_spec": ["edit", str(WAVE), "{x}", "-q", "-o", "{o}/e.bvh"],
    "validate": ["validate", "{x}"],
    "space": ["space", str(WAVE), "{x}", "-o", "{o}/s.json"],
    "batch": ["batch", "-q", "{x}"],
    "capture_svg": ["capture", "svg", "{x}", "-o", "{o}/c.yaml"],
}


@pytest.mark.parametrize("name", list(UNREADABLE_RUNS))
def test_an_unreadable_input_is_one_line_naming_it(tmp_path, name):
    """chmod 000: 'x: cannot read: Permission denied' from every command (click's own check
    said "sketchimo info: Invalid value for 'CLIP': Path 'x' is not readable.")."""
    prefix = _without_root_file_access()
    locked = tmp_path / "locked"
    locked.write_text("anything")
    locked.chmod(0)
    out = tmp_path / "out"
    out.mkdir()
    args = [a.format(x=locked, o=out) for a in UNREADABLE_RUNS[name]]
    proc = subprocess.run(prefix + [str(SCRIPT)] + args, capture_output=True, text=True,
                          cwd=tmp_path, timeout=120, stdin=subprocess.DEVNULL)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stderr == f"sketchimo: error: {locked}: cannot read: Permission denied\n"
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("mode", [0o555, 0o000])
def test_an_output_folder_without_write_permission_is_one_line(tmp_path, mode):
    prefix = _without_root_file_access()
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(mode)
    try:
        proc = subprocess.run(prefix + [str(SCRIPT), "edit", str(WAVE), str(SPEC), "-q", "-o",
                                        str(folder / "e.bvh")], capture_output=True,
                              text=True, cwd=tmp_path, timeout=120, stdin=subprocess.DEVNULL)
    finally:
        folder.chmod(0o755)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"sketchimo: error: {folder / 'e.bvh'}: ")
    assert list(folder.iterdir()) == []


# ------------------------------------------------------------- text encodings the reader refuses

TINY = (SAMPLES / "wave.bvh").read_text()


@pytest.mark.parametrize("name, data, expect", [
    # the mark is invisible: "expected HIERARCHY, found 'HIERARCHY'" read as nonsense
    ("utf8_bom", b"\xef\xbb\xbf" + TINY.encode(), ":1: a UTF-8 byte-order mark before HIERARCHY"),
    ("utf16_bom", TINY.encode("utf-16"), ":1: UTF-16 or UTF-32 text"),
    ("utf32_bom", TINY.encode("utf-32"), ":1: UTF-16 or UTF-32 text"),
])
def test_a_clip_in_another_encoding_says_which(tmp_path, name, data, expect):
    clip = tmp_path / "c.bvh"
    clip.write_bytes(data)
    for args in (["info", str(clip)], ["edit", str(clip), str(SPEC), "-q", "-o",
                                        str(tmp_path / "e.bvh")]):
        line = _one_error_line(CliRunner().invoke(main, args))
        assert line.startswith(f"sketchimo: error: {clip}{expect}"), line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.bvh"]


# ------------------------------------------------------------------------ very deep skeletons

def _chain(depth: int) -> str:
    head = "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
    body = "".join(f"JOINT J{k}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
                   for k in range(1, depth))
    tail = "End Site\n{\nOFFSET 0 1 0\n}\n" + "}\n" * depth
    return head + body + tail + "MOTION\nFrames: 1\nFrame Time: 0.04\n" + \
        " ".join(["0"] * (3 * depth)) + "\n"


def test_info_on_a_very_deep_chain_is_linear_in_its_output(tmp_path):
    """`info` indented each joint by its depth: a 20000-joint chain printed 400 MB of spaces
    (28 s of CPU; --json took 26 s working out each depth from its ancestors). The tree is
    indented up to 40 levels; deeper joints say their depth."""
    import json

    clip = tmp_path / "deep.bvh"
    clip.write_text(_chain(5000))
    text = CliRunner().invoke(main, ["info", str(clip)])
    assert text.exit_code == 0, text.stderr
    assert len(text.stdout) < 1 << 20  # ~260 KB (25 MB of indentation before)
    lines = text.stdout.splitlines()
    assert lines[-1].strip() == "[depth 4999] J4999  [Zrotation Xrotation Yrotation], 1 End Site"
    assert lines[43].startswith(" " * 80 + "[depth 41] J41  ")
    as_json = CliRunner().invoke(main, ["info", "--json", str(clip)])
    assert [j["depth"] for j in json.loads(as_json.stdout)["joints"]] == list(range(5000))


# ------------------------------------------------------------- huge files are refused unread

def _with_a_memory_ceiling() -> None:  # a run that tried to read a huge file fails, not the box
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (3 << 29, 3 << 29))  # 1.5 GiB


@pytest.mark.parametrize("size, head, expect", [
    (3 << 30, b"HIERARCHY\n", "3.0 GiB: more than the 2 GiB a file can be, not a BVH file"),
    (100 << 20, b"", "binary data (a NUL byte), not a BVH file"),
])
def test_a_huge_or_sparse_clip_is_refused_before_it_is_read(tmp_path, size, head, expect):
    """A 3 GiB sparse file was read whole (a 20 GiB one would fill the machine's memory)
    before the reader looked at it; a big file of NUL bytes is refused from its first MiB."""
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    clip = tmp_path / "huge.bvh"
    with open(clip, "wb") as fh:
        fh.write(head)
        fh.truncate(size)  # sparse: no disk space used
    for args in (["info", str(clip)], ["edit", str(clip), str(SPEC), "-q", "-o",
                                        str(tmp_path / "e.bvh")]):
        proc = subprocess.run([str(SCRIPT)] + args, capture_output=True, text=True,
                              timeout=120, preexec_fn=_with_a_memory_ceiling,
                              stdin=subprocess.DEVNULL)
        assert (proc.returncode, proc.stderr) == (2, f"sketchimo: error: {clip}: {expect}\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.bvh"]


# ------------------------------------------------------------------ symlinks as outputs

@pytest.mark.parametrize("args", [
    ["positions", str(WAVE), "--frames", "0", "-o", "{d}/loop"],
    ["edit", str(WAVE), str(SPEC), "-q", "-o", "{d}/loop"],
    ["edit", str(WAVE), str(SPEC), "-q", "-o", "{d}/e.bvh", "--report", "{d}/a"],
    ["space", str(WAVE), str(SPEC), "-o", "{d}/a"],
], ids=["positions", "edit", "edit_report", "space"])
def test_an_output_that_is_a_loop_of_symlinks_is_one_line(tmp_path, args):
    """`-o loop` where loop -> loop (or a -> b -> a): the rename replaced the looping link
    with a regular file, exit 0 (a write through the link, as `cat > loop`, fails)."""
    (tmp_path / "loop").symlink_to("loop")
    (tmp_path / "a").symlink_to("b")
    (tmp_path / "b").symlink_to("a")
    result = CliRunner().invoke(main, [a.format(d=tmp_path) for a in args])
    named = [a for a in args if a.startswith("{d}/") and a[4:] in ("loop", "a")][0]
    assert _one_error_line(result) == (f"sketchimo: error: {named.format(d=tmp_path)}: cannot "
                                       "write: Too many levels of symbolic links")
    assert all(p.is_symlink() for p in tmp_path.iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b", "loop"]


# ------------------------------------------------- an output that is an input by another name

@pytest.mark.parametrize("alias", ["hard_link", "dot_dot", "symlink"])
@pytest.mark.parametrize("command", ["edit", "edit_report", "positions", "batch"])
def test_an_input_under_another_name_is_never_an_output(tmp_path, alias, command):
    inp = tmp_path / "in"
    inp.mkdir()
    clip, spec = inp / "c.bvh", inp / "s.yaml"
    clip.write_bytes(WAVE.read_bytes())
    spec.write_bytes(SPEC.read_bytes())
    victim = spec if command == "edit_report" else clip
    other = {"hard_link": inp / "other", "symlink": inp / "other",
             "dot_dot": tmp_path / "in" / ".." / "in" / "." / victim.name}[alias]
    if alias == "hard_link":
        os.link(victim, other)
    elif alias == "symlink":
        other.symlink_to(victim.name)
    before = {p.name: p.read_bytes() for p in (clip, spec)}
    args = {"edit": ["edit", str(clip), str(spec), "-q", "-o", str(other)],
            "edit_report": ["edit", str(clip), str(spec), "-q", "-o", str(tmp_path / "e.bvh"),
                            "--report", str(other)],
            "positions": ["positions", str(clip), "-o", str(other)],
            "batch": ["batch", "-q", str(tmp_path / "m.yaml")]}[command]
    (tmp_path / "m.yaml").write_text(f"sketchimo_batch: 1\njobs:\n  - {{clip: '{clip}', spec: "
                                     f"'{spec}', output: '{other}'}}\n")
    line = _one_error_line(CliRunner().invoke(main, args))
    assert "overwrite an input" in line or "overwrite the input" in line, line
    assert {p.name: p.read_bytes() for p in (clip, spec)} == before
    assert not (tmp_path / "e.bvh").exists() and not _temps(tmp_path)


# --------------------------------------------------------------- capture svg: absurd numbers

@pytest.mark.parametrize("path, transform", [
    ("M 1 1 L 1" + "0" * 400 + " 50", ""),   # 1e400 without an exponent: inf
    ("M 1 1 L 50 50", ' transform="scale(1e308)"'),
    ("M 1e308 1 L -1e308 50", ""),
])
def test_a_drawing_with_points_past_any_float_names_the_stroke(tmp_path, path, transform):
    """Points that overflow to infinity were dropped as repeated points: 'the stroke has
    fewer than 2 distinct points' (or 'stroke ? has a non-finite point')."""
    drawing = tmp_path / "d.svg"
    drawing.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">'
                       f'<path d="{path}"{transform}/></svg>')
    result = CliRunner().invoke(main, ["capture", "svg", str(drawing), "-o",
                                       str(tmp_path / "c.yaml"), "--into", str(SPEC),
                                       "--edit", "0"])
    assert _one_error_line(result) == (f"sketchimo: error: {drawing}: cannot read stroke "
                                       "number 1: a point is not a finite number (too large "
                                       "for the pixel frame?)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.svg"]


@pytest.mark.parametrize("where", ["edit_svg_dir", "batch_svg_dir", "batch_page", "batch_index"])
def test_a_picture_or_page_linked_to_an_input_never_replaces_it(tmp_path, where):
    """The pictures and pages a run names itself (svg_dir/edit-0.svg, html_dir's
    job-000-e.html and index.html) were written through a symlink onto the clip: the input
    became an SVG or HTML file. Now the run refuses in one line (a batch job fails alone; the
    index: exit 2, the summary still printed)."""
    clip, spec = tmp_path / "c.bvh", tmp_path / "s.yaml"
    clip.write_bytes(WAVE.read_bytes())
    spec.write_bytes(SPEC.read_bytes())
    folder = tmp_path / "pics"
    folder.mkdir()
    name = {"batch_page": "job-000-e.html", "batch_index": "index.html"}.get(where,
                                                                            "edit-0.svg")
    (folder / name).symlink_to(clip)
    extra = ", svg_dir: pics" if where == "batch_svg_dir" else ""
    (tmp_path / "m.yaml").write_text("sketchimo_batch: 1\njobs:\n  - {clip: c.bvh, spec: "
                                     f"s.yaml, output: e.bvh{extra}}}\n")
    args = (["edit", str(clip), str(spec), "-q", "-o", str(tmp_path / "e.bvh"), "--svg-dir",
             str(folder)] if where == "edit_svg_dir" else
            ["batch", "-q", str(tmp_path / "m.yaml")] + (
                ["--html-dir", str(folder)] if where != "batch_svg_dir" else []))
    result = CliRunner().invoke(main, args)
    message = f"{folder / name}: output would overwrite an input ('{clip}')"
    if where in ("edit_svg_dir", "batch_index"):
        assert _one_error_line(result) == f"sketchimo: error: {message}"
    if where.startswith("batch"):
        import json

        job = json.loads(result.stdout)["jobs"][0]
        if where == "batch_index":
            assert job["status"] == "ok"  # the job itself wrote its files
        else:
            assert result.exit_code == 1 and (job["status"], job["message"]) == ("error",
                                                                                message)
    assert clip.read_bytes() == WAVE.read_bytes()
    assert (tmp_path / "e.bvh").exists() == (where == "batch_index")
    assert not _temps(tmp_path)


# ------------------------------------------------- a huge kernel is not handed to the compiler

def test_a_kernel_too_big_to_compile_runs_interpreted(tmp_path, monkeypatch):
    """A spec of 20000 pins left a detached gcc behind for over 20 minutes (43 MB of C, 3 GB
    of memory; 400 pins: 8 minutes) after the edit itself had ended; in the foreground
    (SKETCHIMO_BACKGROUND_JIT=0) the edit waited for it. Such a kernel runs interpreted."""
    import casadi as ca

    from sketchimo_cli.solve import jit

    if jit._compiler() is None:
        pytest.skip("no C compiler: nothing is compiled anyway")
    monkeypatch.setenv("SKETCHIMO_CACHE", str(tmp_path / "cache"))
    x = ca.SX.sym("x")
    big = ca.Function("big_kernel", [x], [ca.SX.ones(jit.MAX_OUTPUTS + 1) * x])
    assert jit.compile_function(big, "k") == (big, False)
    assert jit.compile_later(big, "k") is False
    assert not (tmp_path / "cache").exists() or not list((tmp_path / "cache").iterdir())
    small = ca.Function("small_kernel", [x], [ca.SX.ones(4) * x])
    compiled, ran = jit.compile_function(small, "k")
    assert ran and compiled is not small


# ------------------------------------ a signal to the background compiler leaves nothing

@pytest.mark.skipif(os.name != "posix", reason="POSIX signals and a shell script compiler")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_signal_to_the_background_compiler_leaves_no_temporary_folder(tmp_path, signum):
    """The background compiler (`jit.compile_later`, its own session) had the default
    handlers: a SIGTERM sent to it left its sketchimo-jit-* folder in TMPDIR and the build
    lock in the cache (taken as stale only after 10 minutes). It now stops as the CLI does."""
    import casadi as ca

    started = tmp_path / "compiler.pid"
    slow_cc = tmp_path / "slow-cc"
    slow_cc.write_text(f"#!/bin/sh\necho $$ > {started}\nexec sleep 60\n")
    slow_cc.chmod(0o755)
    temp, cache = tmp_path / "tmp", tmp_path / "cache"
    temp.mkdir()
    cache.mkdir()
    target, lock = cache / "k.so", cache / "k.building"
    lock.write_text("")
    x = ca.SX.sym("x")
    kernel = ca.Function("small_kernel", [x], [ca.SX.ones(4) * x])
    env = {**os.environ, "CC": str(slow_cc), "TMPDIR": str(temp), "SKETCHIMO_JIT": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "sketchimo_cli.solve.jit", str(target),
                             str(lock)], stdin=subprocess.PIPE, env=env,
                            start_new_session=True)
    proc.stdin.write(kernel.serialize().encode())
    proc.stdin.close()
    deadline = time.monotonic() + 60
    while not started.exists() or not started.read_text().strip():
        assert proc.poll() is None and time.monotonic() < deadline, "the compiler never ran"
        time.sleep(0.02)
    assert list(temp.iterdir())  # its folder, with the generated C
    compiler = int(started.read_text())
    proc.send_signal(signum)
    assert proc.wait(timeout=30) == 128 + signum
    assert list(temp.iterdir()) == []
    assert not lock.exists() and not target.exists()
    assert list(cache.iterdir()) == []
    deadline = time.monotonic() + 10
    while _alive(compiler):  # killed by subprocess.run as the signal unwound it
        assert time.monotonic() < deadline, "the compiler outlived the signal"
        time.sleep(0.02)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (its parent, the test's background compiler, is gone: reaped by init)
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True


# ----------------------------------------------- a very deep chain: descends() without walking

def test_descends_agrees_with_the_ancestor_walk_on_any_tree():
    """Skeleton.descends answers from depth-first entry/exit counts (walking the ancestors
    for each pair made the edit of a 20000-joint chain take over 5 minutes, 25 s now; a
    4000-joint one 14.8 -> 1.7 s, the same BVH): the same answer as the walk on random
    forests, whatever the order of siblings in the file."""
    import random

    from sketchimo_cli.motion.skeleton import Joint, Skeleton

    rng = random.Random(5)
    for _ in range(40):
        n = rng.randint(1, 60)
        parents = [-1] + [rng.choice([-1] + list(range(k))) if rng.random() < 0.1
                          else rng.randrange(k) for k in range(1, n)]
        skeleton = Skeleton([Joint(f"J{k}", p, (0.0, 0.0, 0.0), []) for k, p in
                             enumerate(parents)])
        for joint in range(n):
            for ancestor in range(n):
                walk = joint == ancestor or ancestor in skeleton.ancestors(joint)
                assert skeleton.descends(joint, ancestor) == walk, (parents, joint, ancestor)
