"""SIGINT/SIGTERM: a run stops promptly at any phase (start-up, reading, inside IPOPT,
writing), prints one line, exits 130/143 and leaves either nothing or the complete output
set, never a temporary file."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from sketchimo_cli import fileio, job, signals
from sketchimo_cli.cli import main
from sketchimo_cli.solve import ik, newton

from .conftest import ROOT, SAMPLES

CLIP = SAMPLES / "wave.bvh"
SPEC = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
SCRIPT = Path(sys.executable).with_name("sketchimo")


def _edit_args(out: Path) -> list[str]:
    return ["edit", str(CLIP), str(SPEC), "-o", str(out / "e.bvh"), "--report",
            str(out / "r.json"), "--html", str(out / "r.html"), "-q"]


def _state(out: Path) -> list[str]:
    names = sorted(p.name for p in out.iterdir())
    assert not [n for n in names if n.startswith(".sketchimo-") or n.endswith(".tmp")], names
    return names


def _assert_interrupted(result, signum: int) -> None:
    assert result.exit_code == 128 + signum, (result.exit_code, result.stderr)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("sketchimo: interrupted ("), lines
    assert signal.Signals(signum).name in lines[0]


def _raise_signal(signum: int) -> None:
    """What the installed handler does when the signal arrives."""
    signals._handler(signum, None)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("phase", ["load", "plan", "format", "temp_written", "second_temp",
                                   "rename"])
def test_signal_at_each_phase_leaves_nothing_or_everything(tmp_path, monkeypatch, phase,
                                                           signum):
    out = tmp_path / "out"
    out.mkdir()
    hits = {"n": 0}

    def after(module, name, nth=1):
        real = getattr(module, name)

        def hooked(*args, **kwargs):
            result = real(*args, **kwargs)
            hits["n"] += 1
            if hits["n"] == nth:
                _raise_signal(signum)
            return result
        monkeypatch.setattr(module, name, hooked)

    if phase == "load":
        after(job, "read_bvh")
    elif phase == "plan":
        after(job, "run_spec")
    elif phase == "format":
        after(job, "format_bvh")
    elif phase == "temp_written":
        after(fileio, "_write_temp")
    elif phase == "second_temp":
        after(fileio, "_write_temp", nth=2)
    elif phase == "rename":
        after(fileio, "_backup", nth=1)
    result = CliRunner().invoke(main, _edit_args(out))
    _assert_interrupted(result, signum)
    # a signal during the renames is held until they are done: the whole set is there
    assert _state(out) == (["e.bvh", "r.html", "r.json"] if phase == "rename" else [])
    assert not fileio._LIVE


def _class_made_when_the_signal_lands(signum: int) -> None:
    """A class whose body's __set_name__ (a dataclass field's, as report.plots has) receives
    the signal: Python 3.11 raises the handler's Interrupted as a RuntimeError."""
    class Field:
        def __set_name__(self, owner, name):
            _raise_signal(signum)

    type("Plot", (), {"shaded": Field()})


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_python_wrapped_in_another_exception_is_an_interrupt(tmp_path, monkeypatch,
                                                                       signum):
    """A SIGTERM landing while a lazily imported module defined its dataclasses was printed
    as 'internal error: RuntimeError: Error calling __set_name__ ...', exit 1 (a probe at
    0.55 s into an edit); it is the interrupt: one line, 128 + N, nothing written. A batch
    run in this process stops there too instead of counting it as the job's crash."""
    from sketchimo_cli.batch import load_manifest, run_batch

    out = tmp_path / "out"
    out.mkdir()
    real = job.run_spec

    def run_spec_then_signal(*args, **kwargs):
        result = real(*args, **kwargs)
        _class_made_when_the_signal_lands(signum)
        return result

    monkeypatch.setattr(job, "run_spec", run_spec_then_signal)
    result = CliRunner().invoke(main, _edit_args(out))
    _assert_interrupted(result, signum)
    assert _state(out) == [] and not fileio._LIVE
    try:
        batch = run_batch(load_manifest(_batch_manifest(tmp_path, 2)))
    finally:
        signals._pending.clear()
    assert batch.interrupted == signum
    assert [j.status for j in batch.jobs] == ["skipped", "skipped"], batch.jobs
    assert _state(out) == []


def _long_ipopt(seconds_before_signal: float, signum: int):
    """A real IPOPT solve that runs for seconds, with `signum` sent to this process while it
    iterates; returns the CPU seconds it took when casadi gives control back (CPU, not wall
    time: on a loaded machine the wall clock runs on while IPOPT waits for a core)."""
    import casadi as ca

    n = 2000
    x = ca.MX.sym("x", n)
    f = ca.sum1((1 - x[:-1]) ** 2 + 100 * (x[1:] - x[:-1] ** 2) ** 2)
    solver = ca.nlpsol("long", "ipopt", {"x": x, "f": f}, {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
        "ipopt.max_iter": 100000, "ipopt.tol": 1e-30,
        "ipopt.hessian_approximation": "limited-memory"})
    timer = threading.Timer(seconds_before_signal, os.kill, (os.getpid(), signum))
    timer.start()
    start = time.process_time()
    solver(x0=[-1.2] * n)
    timer.join()
    return time.process_time() - start


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_inside_ipopt_stops_the_edit_promptly(tmp_path, monkeypatch, signum):
    """casadi catches the signal inside IPOPT and returns early; solve_frames re-raises it."""
    out = tmp_path / "out"
    out.mkdir()
    real = ik.batch_solver
    timing = {}

    class SlowSolver:
        def __init__(self, solver):
            self.solver = solver

        def __call__(self, **kwargs):
            timing["elapsed"] = _long_ipopt(0.3, signum)
            return self.solver(**kwargs)

        def stats(self):
            return self.solver.stats()

    monkeypatch.setattr(ik, "batch_solver", lambda *a, **k: SlowSolver(real(*a, **k)))
    fast = newton.least_squares

    def unconverged(*args, **kwargs):  # so IPOPT, not the batched Newton, solves the level
        result = fast(*args, **kwargs)
        result.converged[:] = False
        return result

    monkeypatch.setattr(newton, "least_squares", unconverged)
    result = CliRunner().invoke(main, _edit_args(out))
    _assert_interrupted(result, signum)
    assert timing["elapsed"] < 2.0  # IPOPT stopped promptly (~0.3 s of CPU up to the signal)
    assert _state(out) == []


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_inside_the_batched_newton_stops_the_edit(tmp_path, monkeypatch, signum):
    """The batched Newton is a Python loop over kernel calls: a signal stops it at once."""
    out = tmp_path / "out"
    out.mkdir()
    real = newton.Residuals.__call__
    calls = {"n": 0}

    def kernel(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            _raise_signal(signum)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(newton.Residuals, "__call__", kernel)
    result = CliRunner().invoke(main, _edit_args(out))
    _assert_interrupted(result, signum)
    assert calls["n"] == 2  # nothing ran after the signal
    assert _state(out) == []


def test_casadi_warning_lines_never_reach_stderr(capfd):
    signals.install()
    try:
        with pytest.raises(signals.Interrupted):
            from sketchimo_cli.numerics import solver_output_dropped
            with solver_output_dropped():
                _long_ipopt(0.2, signal.SIGINT)
            signals.raise_pending()
    finally:
        signals.restore({s: signal.default_int_handler if s == signal.SIGINT
                         else signal.SIG_DFL for s in signals.HANDLED})
    captured = capfd.readouterr()
    assert "CasADi" not in captured.err and "CasADi" not in captured.out


# ------------------------------------------------------------------- real processes, real signals

def _batch_manifest(folder: Path, count: int) -> Path:
    """m.yaml in `folder`: `count` jobs of the wave edit, each writing out/eK.bvh and
    out/rK.json."""
    lines = "".join(f"  - {{clip: {CLIP}, spec: {SPEC}, output: out/e{k}.bvh, "
                    f"report: out/r{k}.json}}\n" for k in range(count))
    path = folder / "m.yaml"
    path.write_text(f"sketchimo_batch: 1\njobs:\n{lines}")
    return path


def _script() -> list[str]:
    if not SCRIPT.exists():
        pytest.skip(f"console script {SCRIPT} not installed")
    return [str(SCRIPT)]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("delay", [0.0, 0.15, 0.4, 0.7, 1.0, 1.4])
def test_real_signal_at_any_moment(tmp_path, delay, signum):
    """Start-up, imports, reading, planning, solving, writing: whenever the signal lands the
    run ends with the complete set (exit 0) or nothing (exit 130/143), in one line."""
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen(_script() + _edit_args(out), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=tmp_path)
    time.sleep(delay)
    proc.send_signal(signum)
    sent = time.perf_counter()
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    elapsed = time.perf_counter() - sent
    lines = err.decode().splitlines()
    state = _state(out)
    if proc.returncode == 0:  # finished before the signal was handled
        assert state == ["e.bvh", "r.html", "r.json"]
    elif proc.returncode == -signum:
        # before the interpreter ran any of our code (nothing written; how long start-up takes
        # depends on the machine's load), or after the run was over (the set is complete)
        assert not err and state in ([], ["e.bvh", "r.html", "r.json"])
    else:
        assert proc.returncode == 128 + signum, (proc.returncode, err)
        assert len(lines) == 1 and lines[0].startswith("sketchimo: interrupted"), lines
        assert state == []
        assert elapsed < 3.0  # ~0.5 s typical; the machine is shared


LOST_INTERRUPT = """
import signal, sys
from sketchimo_cli import fileio, signals

signals.install()

class Lost:  # a signal handled inside a callback Python cannot raise from (as in the
    def __del__(self):  # import machinery's module-lock clean-up): the exception is lost
        signals._handler(signal.SIGTERM, None)

Lost()
print("pending", signals.pending(), flush=True)
try:
    with fileio.output_set() as out:
        out.add(sys.argv[1], "written")
except signals.Interrupted as exc:
    print("interrupted", exc.exit_code)
"""


def test_an_interrupt_whose_exception_was_lost_still_stops_the_run(tmp_path):
    """Python drops an exception raised where it cannot pass it on and prints 'Exception
    ignored in ...' (the start-up test above caught a SIGHUP landing in importlib's lock
    clean-up: the edit then ran to the end, exit 0, with a traceback on stderr). The signal
    stays pending, nothing is printed, and no output lands: the run stops at the commit."""
    target = tmp_path / "out.txt"
    proc = subprocess.run([sys.executable, "-c", LOST_INTERRUPT, str(target)],
                          capture_output=True, text=True, timeout=60)
    assert proc.stdout.split() == ["pending", str(int(signal.SIGTERM)), "interrupted",
                                   str(128 + signal.SIGTERM)], proc.stdout
    assert proc.stderr == "" and not target.exists()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_signal_during_the_interpreters_own_start_up(tmp_path, signum):
    """A signal in the first milliseconds, while Python itself starts (site.py and the .pth
    files run before any of our code; Python's own SIGINT handler turned a Ctrl-C there into
    a 'Fatal Python error' traceback, exit 1): the console script holds it until the CLI
    handles it, one line and exit 130/143/129."""
    script = _script()
    with open(script[0], "rb") as fh:
        line = fh.readline()
    if b"--block-signal" not in line:
        pytest.skip("console script not installed by `make` (it starts Python directly, "
                    "not through env --block-signal)")
    held = line.split(b"--block-signal=")[1].split()[0].decode().split(",")
    if signal.Signals(signum).name[3:] not in held:
        pytest.skip(f"console script installed by an older `make`: it holds no "
                    f"{signal.Signals(signum).name} ({line.decode().strip()})")
    out = tmp_path / "out"
    out.mkdir()
    outcomes = []
    for step in range(16):
        proc = subprocess.Popen(script + _edit_args(out), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, cwd=tmp_path)
        time.sleep(step * 0.0025)  # 0-37 ms: exec, the interpreter, site, our imports
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=30)
        lines = err.decode().splitlines()
        outcomes.append(proc.returncode)
        if proc.returncode == -signum:  # before env blocked it: nothing ran
            assert not err
        else:
            assert proc.returncode == 128 + signum, (step, proc.returncode, err.decode())
            assert len(lines) == 1 and lines[0].startswith("sketchimo: interrupted ("), lines
        assert _state(out) == []
    assert outcomes.count(128 + signum) >= 8, outcomes


@pytest.mark.parametrize("signum, to_group, jobs", [
    (signal.SIGTERM, False, 2),   # a scheduler stopping the batch
    (signal.SIGINT, True, 2),     # Ctrl-C in a terminal: the whole process group
    (signal.SIGTERM, True, 2),
    (signal.SIGINT, True, 1),
    (signal.SIGHUP, True, 2),     # the terminal closed: the whole process group
])
def test_signal_to_batch_stops_every_worker(tmp_path, signum, to_group, jobs):
    """A signal to `batch`: no process left, no traceback, completed jobs keep both files, the
    rest is reported as not run (in the summary too)."""
    out = tmp_path / "out"
    out.mkdir()
    manifest = _batch_manifest(tmp_path, 8)
    proc = subprocess.Popen(_script() + ["batch", str(manifest), "--jobs", str(jobs), "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path,
                            start_new_session=True, env={**os.environ, "PYTHONFAULTHANDLER": "1"})
    deadline = time.time() + 60
    while time.time() < deadline and not list(out.glob("e*.bvh")):
        time.sleep(0.05)
    if to_group:
        os.killpg(proc.pid, signum)
    else:
        proc.send_signal(signum)
    try:
        stdout, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:  # show where it hangs (faulthandler), then fail
        proc.send_signal(signal.SIGABRT)
        stdout, err = proc.communicate(timeout=10)
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail(f"batch still running 30 s after the signal:\n{err.decode()}")
    deadline = time.time() + 20  # the resource tracker ends just after its parent (loaded: later)
    while (left := _session_processes(proc.pid)) and time.time() < deadline:
        time.sleep(0.05)
    assert not left, left
    assert proc.returncode == 128 + signum, (proc.returncode, err)
    lines = err.decode().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0], lines
    names = _state(out)
    done = {n[1:-4] for n in names if n.endswith(".bvh")}
    assert done == {n[1:-5] for n in names if n.endswith(".json")}  # each job whole
    summary = json.loads(stdout)  # the summary is still printed, in strict JSON
    statuses = [j["status"] for j in summary["jobs"]]
    assert statuses.count("ok") == len(done) and len(done) < 8
    assert all(s in ("ok", "skipped") for s in statuses), statuses
    name = signal.Signals(signum).name
    assert all(f"interrupted ({name})" in j["message"] for j in summary["jobs"]
               if j["status"] == "skipped")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_a_batch_job_renames_its_files_counts_that_job(tmp_path, monkeypatch,
                                                                      signum):
    """A signal during a job's renames waits for them; the job is then reported ok with its
    files (it was reported 'skipped, not run' beside its complete files: the signal was raised
    between the last rename and the job's result being recorded)."""
    from sketchimo_cli.batch import load_manifest, run_batch

    out = tmp_path / "out"
    out.mkdir()
    manifest = _batch_manifest(tmp_path, 2)
    real = fileio.OutputSet._rename_all

    def renames_then_signal(self):
        real(self)
        _raise_signal(signum)  # inside the commit's deferred section: held, raised after

    monkeypatch.setattr(fileio.OutputSet, "_rename_all", renames_then_signal)
    try:
        result = run_batch(load_manifest(manifest))
    finally:
        signals._pending.clear()
    assert result.interrupted == signum
    first, second = result.jobs
    assert first.status == "ok" and first.written == ["out/e0.bvh", "out/r0.json"]
    assert second.status == "skipped" and "interrupted" in second.message
    assert _state(out) == ["e0.bvh", "r0.json"]


def _session_processes(sid: int) -> list[str]:
    """Live processes of session `sid` (zombies aside)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat_text = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat_text.rsplit(")", 1)[1].split()
        state, session = fields[0], int(fields[3])
        if session == sid and state != "Z":
            found.append(f"{entry.name}: {(entry / 'cmdline').read_bytes()[:80]!r}")
    return found


def test_a_second_signal_while_stopping_does_not_cut_the_clean_up_short():
    try:
        with pytest.raises(signals.Interrupted) as first:
            signals._handler(signal.SIGINT, None)
        assert first.value.exit_code == 130
        signals._handler(signal.SIGTERM, None)  # returns: the run is already stopping
        assert signals.pending() == signal.SIGINT
    finally:
        signals._pending.clear()


# ------------------------------------------------------- a Ctrl-C while batch helpers start

def _restore_default_handlers() -> None:
    signals.restore({signal.SIGINT: signal.default_int_handler,
                     signal.SIGTERM: signal.SIG_DFL})


def test_a_signal_while_children_start_is_held_not_dropped():
    """Another thread takes the process's SIGINT while the main one has it blocked (the pool
    starts its fork server from a process that runs threads): it is raised as the block
    ends (it was ignored, so lost, before)."""
    idle = threading.Event()
    helper = threading.Thread(target=idle.wait, daemon=True)
    signals.install()
    try:
        helper.start()
        reached_end = False
        with pytest.raises(signals.Interrupted) as stopped:
            with signals.children_ignore_sigint():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
                reached_end = True  # held: the block is not cut in the middle
        assert reached_end and stopped.value.signum == signal.SIGINT
    finally:
        idle.set()
        _restore_default_handlers()


def _blocked_in_child() -> str:
    code = ("import signal; print(signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, "
            "[]), signal.getsignal(signal.SIGINT))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.split()[0]


def test_children_started_inside_begin_with_sigint_blocked():
    """The mask survives fork and exec: a child interpreter cannot turn a Ctrl-C into a
    KeyboardInterrupt traceback before it sets its own handlers."""
    signals.install()
    try:
        with signals.children_ignore_sigint():
            inside = _blocked_in_child()
        assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, [])
        assert (inside, _blocked_in_child()) == ("True", "False")
    finally:
        _restore_default_handlers()


FORK_SERVER_DROP = """
import os, signal, sys, threading
from sketchimo_cli import signals
signals.install()
from multiprocessing import forkserver
from sketchimo_cli.backends import pool
from sketchimo_cli.entry import run

pool._single_threaded = lambda: False  # as when a native library runs a thread: fork server
idle = threading.Event()
threading.Thread(target=idle.wait, daemon=True).start()  # takes a SIGINT the main one blocks
real = forkserver.ensure_running

def ensure_running():
    os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C while the fork server starts
    real()

forkserver.ensure_running = ensure_running
run()
"""


def test_ctrl_c_while_the_pool_starts_its_fork_server_stops_the_batch(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    _batch_manifest(tmp_path, 4)
    proc = subprocess.run([sys.executable, "-c", FORK_SERVER_DROP, "batch", "m.yaml",
                           "--jobs", "2", "-q"], capture_output=True, text=True, cwd=tmp_path,
                          timeout=120, start_new_session=True)
    assert proc.returncode == 130, proc.stderr  # it ran all 4 jobs, exit 0, before
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("sketchimo: interrupted (SIGINT)"), lines
    assert _state(out) == []  # the pool's workers run every job: none had started
    statuses = [j["status"] for j in json.loads(proc.stdout)["jobs"]]
    assert statuses == ["skipped"] * 4


def test_ctrl_c_while_the_dask_fork_server_imports_the_editor(tmp_path):
    """Ctrl-C to the process group while the local cluster's fork server is importing Dask
    and the editor: one line, exit 130, no traceback from the server, no process left."""
    pytest.importorskip("distributed", reason="Dask is not installed (sketchimo-cli[dask])")
    out = tmp_path / "out"
    out.mkdir()
    _batch_manifest(tmp_path, 2)
    proc = subprocess.Popen(_script() + ["batch", "m.yaml", "--scheduler", "local:1", "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path,
                            start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None \
            and not any(b"multiprocessing.forkserver" in c for c in _session_cmdlines(proc.pid)):
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    deadline = time.time() + 10
    while (left := _session_processes(proc.pid)) and time.time() < deadline:
        time.sleep(0.1)
    assert not left, left
    assert proc.returncode == 130, err
    lines = err.decode().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sketchimo: interrupted (SIGINT)"), lines
    assert _state(out) == []


def _session_cmdlines(sid: int) -> list[bytes]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if int((entry / "stat").read_text().rsplit(")", 1)[1].split()[3]) == sid:
                    found.append((entry / "cmdline").read_bytes())
            except (OSError, IndexError, ValueError):
                pass
    return found


def _staged(pid: int, folder: Path) -> int:
    """The temporary files a process holds in `folder`: named ones, and unnamed ones (O_TMPFILE,
    '/folder/#inode (deleted)' in /proc/PID/fd)."""
    named = [p for p in folder.iterdir() if p.name.startswith(".sketchimo-")]
    unnamed = []
    with contextlib.suppress(OSError):
        for fd in os.listdir(f"/proc/{pid}/fd"):
            with contextlib.suppress(OSError):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith(f"{folder}/#") and link.endswith(" (deleted)"):
                    unnamed.append(link)
    return len(named) + len(unnamed)


def _edit_held_in_its_commit(tmp_path: Path) -> tuple[subprocess.Popen, Path]:
    """An edit held in its commit (its report is a FIFO no one reads yet) with the BVH's and
    the page's temporary files written: the process and its output folder."""
    out = tmp_path / "out"
    out.mkdir()
    fifo = out / "r.fifo"
    os.mkfifo(fifo)
    args = ["edit", str(CLIP), str(SPEC), "-o", str(out / "e.bvh"), "--html",
            str(out / "r.html"), "--report", str(fifo), "-q"]
    proc = subprocess.Popen(_script() + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=tmp_path, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and _staged(proc.pid, out) < 2:
        time.sleep(0.02)
    assert _staged(proc.pid, out) == 2
    return proc, out


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_while_the_outputs_are_written_leaves_no_temporary_file(tmp_path, signum):
    """The run is held in its commit (its report is a FIFO no one reads yet) with the BVH's
    and the page's temporary files written beside their targets: a signal then removes them,
    one line, exit 128 + signal. SIGHUP (a closed terminal, an ssh session that dropped)
    killed the run there and left both temporary files."""
    proc, out = _edit_held_in_its_commit(tmp_path)
    time.sleep(0.1)  # into the FIFO's open (it waits there for a reader)
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    assert proc.returncode == 128 + signum, (proc.returncode, err)
    assert err.decode() == (f"sketchimo: interrupted ({signal.Signals(signum).name}): outputs "
                            "not completed were not written\n")
    assert sorted(p.name for p in out.iterdir()) == ["r.fifo"]


def test_a_sigkill_while_the_outputs_are_written_leaves_no_temporary_file(tmp_path):
    """SIGKILL cannot be handled, but the files being written have no name until the commit
    links each one just before its rename (O_TMPFILE): killed with both staged, the run
    leaves no '.sketchimo-*.tmp' beside the outputs (it left both, named, before)."""
    if not hasattr(os, "O_TMPFILE"):
        pytest.skip("no O_TMPFILE here: the temporary files are named while written")
    proc, out = _edit_held_in_its_commit(tmp_path)
    proc.kill()
    proc.communicate(timeout=30)
    assert sorted(p.name for p in out.iterdir()) == ["r.fifo"]


@pytest.mark.parametrize("where", ["index", "report"])
def test_a_signal_after_the_batch_jobs_ran_still_prints_their_summary(tmp_path, monkeypatch,
                                                                      where):
    """A signal after every job wrote its files, while the HTML index is made ('index') or
    the batch's lines are printed ('report'), escaped the batch: exit 143 with edit's line
    'outputs not completed were not written' and no JSON summary, though every job's files
    were there (faults2 probe: 21 of 240 SIGTERM/SIGINT/SIGHUP at random moments of a
    6-job batch --jobs 2). Now the summary is printed (the index is not written), one line,
    exit 143."""
    from sketchimo_cli import batch as batch_mod

    out = tmp_path / "out"
    out.mkdir()
    (tmp_path / "html").mkdir()
    manifest = _batch_manifest(tmp_path, 2)
    target = (batch_mod, "index_html") if where == "index" else (batch_mod, "summary_table")
    real = getattr(*target)

    def then_signal(result):
        _raise_signal(signal.SIGTERM)
        return real(result)

    monkeypatch.setattr(*target, then_signal)
    args = ["batch", str(manifest), "--html-dir", str(tmp_path / "html")]
    result = CliRunner().invoke(main, args + (["-q"] if where == "index" else []))
    assert result.exit_code == 143, result.output
    lines = [line for line in result.stderr.splitlines() if line.startswith("sketchimo: ")]
    assert lines == [line for line in result.stderr.splitlines() if "interrupted" in line]
    assert len(lines) == 1 and "interrupted (SIGTERM)" in lines[0], result.stderr
    summary = json.loads(result.stdout)
    assert [j["status"] for j in summary["jobs"]] == ["ok", "ok"]
    assert _state(out) == ["e0.bvh", "e1.bvh", "r0.json", "r1.json"]
    if where == "index":
        assert sorted(p.name for p in (tmp_path / "html").iterdir()) == [
            "job-000-e0.html", "job-001-e1.html"]


def test_the_batch_summary_write_is_not_held_against_signals(tmp_path, monkeypatch):
    """The lines before the summary hold a signal (so the summary still comes), but the
    summary's own write does not: into a pipe nobody reads (a summary over 64 KiB, ~80
    jobs), a held SIGTERM would wait for the reader instead of stopping the run."""
    from sketchimo_cli import cli_batch

    (tmp_path / "out").mkdir()
    manifest = _batch_manifest(tmp_path, 1)
    depths = []
    real = cli_batch.write_stdout

    def recording(data):
        depths.append(signals._defer_depth)
        real(data)

    monkeypatch.setattr(cli_batch, "write_stdout", recording)
    result = CliRunner().invoke(main, ["batch", str(manifest), "-q"])
    assert result.exit_code == 0, result.stderr
    assert depths == [0]
    assert [j["status"] for j in json.loads(result.stdout)["jobs"]] == ["ok"]
