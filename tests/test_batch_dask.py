"""`sketchimo batch --scheduler`: jobs on a local Dask cluster of 2 worker processes give the
same files as the local pool; a worker killed mid-batch costs a retry, never a job; Ctrl-C
leaves no worker process and no partial job."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sketchimo_cli import api, batch
from sketchimo_cli.backends.dask import local_cluster, parse_scheduler
from sketchimo_cli.batch import load_manifest, run_batch
from sketchimo_cli.errors import InputError

from .conftest import ROOT, SAMPLES

distributed = pytest.importorskip(
    "distributed", reason="Dask is not installed (pip install 'sketchimo-cli[dask]'; "
                          "make test installs it)")
psutil = pytest.importorskip("psutil", reason="psutil (a Dask dependency) is not installed")

EXAMPLES = ROOT / "stroke_specs" / "examples"
SPECS = ["wave_hand_path.yaml", "walk_arm_swing.yaml", "jump_body_line.yaml",
         "wave_local_arc.yaml", "wave_hand_smooth.yaml", "walk_hand_retime.yaml"]
CLIPS = {"wave": "wave.bvh", "walk": "walk.bvh", "jump": "jump.bvh"}


def _write_manifest(folder: Path, count: int = 12) -> Path:
    lines = ["sketchimo_batch: 1", "max_residual_px: 100", "jobs:"]
    for i in range(count):
        spec = SPECS[i % len(SPECS)]
        clip = CLIPS[spec.split("_")[0]]
        lines.append(f"  - {{clip: {clip}, spec: {spec}, output: out/j{i}.bvh, "
                     f"report: out/j{i}.json}}")
    path = folder / "manifest.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _folder(root: Path) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    for clip in CLIPS.values():
        shutil.copy(SAMPLES / clip, root / clip)
    for spec in SPECS:
        shutil.copy(EXAMPLES / spec, root / spec)
    (root / "out").mkdir()
    _write_manifest(root)
    return root


def _files(folder: Path) -> dict[str, object]:
    """Every output: BVH bytes, reports without their timings."""
    out = {}
    for p in sorted((folder / "out").iterdir()):
        if p.suffix == ".json":
            data = json.loads(p.read_bytes())
            data.pop("timings")
            out[p.name] = data
        else:
            out[p.name] = p.read_bytes()
    return out


def _summary(result) -> dict:
    data = batch.summary_json(result)
    data.pop("timings")
    data.pop("manifest")  # each run has its own folder
    return data


@pytest.fixture(scope="module")
def local_run(tmp_path_factory) -> tuple[dict, dict]:
    """The 12-job manifest run on the local pool with --jobs 2: its files and summary."""
    folder = _folder(tmp_path_factory.mktemp("local"))
    result = run_batch(load_manifest(folder / "manifest.yaml"), jobs=2)
    assert result.ok, batch.summary_table(result)
    return _files(folder), _summary(result)


@pytest.fixture
def cluster():
    """A local Dask cluster of 2 worker processes on the loopback interface."""
    with local_cluster(2) as running:
        assert running.scheduler_address.startswith("tcp://127.0.0.1:")
        yield running


def test_scheduler_forms():
    assert parse_scheduler("local:2") == ("local", 2)
    assert parse_scheduler("local")[0] == "local"
    assert parse_scheduler("tcp://127.0.0.1:8786") == ("address", "tcp://127.0.0.1:8786")
    assert parse_scheduler("tcp://sched.example:8786")[0] == "address"
    assert parse_scheduler("tls://[::1]:8786")[0] == "address"
    for bad in ("local:0", "local:x", "no-such-file.json"):
        with pytest.raises(InputError, match="--scheduler"):
            parse_scheduler(bad)
    # no Dask connect timeout (20 s) for an address no scheduler can have
    for bad, why in [("tcp://256.0.0.1:8786", "is not an IP address"),
                     ("tcp://127.0.0.1:99999", "port must be"), ("tcp://127.0.0.1:0", "port"),
                     ("tcp://127.0.0.1:", "port"), ("tcp://127.0.0.1:x", "port"),
                     ("tcp://:8786", "names no host")]:
        with pytest.raises(InputError, match=why):
            parse_scheduler(bad)


def test_local_cluster_gives_the_local_pool_s_files(tmp_path, local_run):
    folder = _folder(tmp_path / "dask")
    seen = []
    # --backend dask without --scheduler: a local cluster of --jobs workers (local:2)
    result = run_batch(load_manifest(folder / "manifest.yaml"), backend="dask", jobs=2,
                       progress=lambda done, total, r: seen.append((done, total, r.index)))
    assert result.ok and result.workers == 2 and result.backend == "dask"
    assert [d for d, _, _ in seen] == list(range(1, 13))
    assert sorted(i for _, _, i in seen) == list(range(12))
    files, summary = local_run
    assert _files(folder) == files
    assert _summary(result) == summary
    edited = api.edit_clip(folder / "wave.bvh", folder / SPECS[0])  # as `sketchimo edit`
    assert (folder / "out" / "j0.bvh").read_bytes() == edited.bvh_text.encode()


def test_a_worker_killed_mid_batch_costs_a_retry_not_a_job(tmp_path, local_run, cluster):
    folder = _folder(tmp_path / "killed")
    client = distributed.Client(cluster)
    killed = []

    def kill_a_busy_worker(done, total, result):
        if killed:
            return
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy:
                pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
            time.sleep(0.05)

    seen = []

    def progress(done, total, result):
        seen.append(result.index)
        kill_a_busy_worker(done, total, result)

    try:
        result = run_batch(load_manifest(folder / "manifest.yaml"),
                           scheduler=cluster.scheduler_address, progress=progress)
    finally:
        client.close()
    assert killed, "no worker was busy to kill"
    assert not psutil.pid_exists(killed[0]) or \
        psutil.Process(killed[0]).status() == psutil.STATUS_ZOMBIE
    assert sorted(seen) == list(range(12))  # every job finished exactly once
    assert result.ok, batch.summary_table(result)
    files, summary = local_run
    assert _files(folder) == files
    assert _summary(result) == summary


def _descendants(pid: int) -> list:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _alive(procs: list) -> list:
    """The processes still running, leaving out detached kernel compilers (solve/jit.py
    starts them on purpose to finish a cache entry whatever happens to the batch)."""
    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE and \
                    "sketchimo_cli.solve.jit" not in " ".join(p.cmdline()):
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def _interrupt(folder: Path, args: list[str]) -> tuple[int, str, list, dict]:
    """Run a batch, press Ctrl-C (SIGINT to its process group) once a job has finished and
    another is running; return the exit code, stderr, the processes it had started and the
    JSON summary on stdout."""
    command = [sys.executable, "-c", "from sketchimo_cli.cli import main; main()", "batch",
               str(folder / "manifest.yaml"), *args]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, text=True)
    seen: dict[int, psutil.Process] = {}
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        for child in _descendants(proc.pid):
            seen.setdefault(child.pid, child)
        if any((folder / "out").glob("*.bvh")):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the batch ended before it could be interrupted"
    for child in _descendants(proc.pid):
        seen.setdefault(child.pid, child)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:  # hung: leave nothing running behind the failure
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    return proc.returncode, err, list(seen.values()), json.loads(out) if out else {}


def _no_partial_job(folder: Path) -> int:
    out = folder / "out"
    names = {p.name for p in out.iterdir()}
    assert not [n for n in names if n.endswith(".tmp") or n.startswith(".")], names
    done = 0
    for i in range(12):
        pair = {f"j{i}.bvh" in names, f"j{i}.json" in names}
        assert len(pair) == 1, f"job {i} is half-written: {sorted(names)}"
        done += f"j{i}.bvh" in names
    return done


def _check_interrupted(err: str, summary: dict, done: int) -> None:
    """One line on stderr; the summary has the completed jobs ok and the rest skipped."""
    assert err.splitlines() == [err.strip()] and \
        err.startswith("sketchimo: interrupted (SIGINT): "), err
    statuses = [job["status"] for job in summary["jobs"]]
    assert statuses.count("ok") == done and statuses.count("skipped") == 12 - done, statuses
    assert all("interrupted (SIGINT)" in job["message"] for job in summary["jobs"]
               if job["status"] == "skipped")


def test_ctrl_c_cancels_and_leaves_no_worker_and_no_partial_job(tmp_path):
    local = _folder(tmp_path / "local")
    code_local, err_local, _, summary_local = _interrupt(local, ["--jobs", "2"])
    _check_interrupted(err_local, summary_local, _no_partial_job(local))

    folder = _folder(tmp_path / "dask")
    code, err, started, summary = _interrupt(folder, ["--scheduler", "local:2"])
    assert code == code_local == 130, err
    assert "Traceback" not in err, err
    assert len(started) >= 2, "the local cluster's worker processes were not seen"
    deadline = time.monotonic() + 30
    while _alive(started) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(started), [p.cmdline() for p in _alive(started)]
    done = _no_partial_job(folder)
    assert done < 12
    _check_interrupted(err, summary, done)


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path):
    folder = _folder(tmp_path / "x")
    proc = subprocess.run([sys.executable, "-c", "from sketchimo_cli.cli import main; main()",
                           "batch", str(folder / "manifest.yaml"), "--scheduler",
                           "tcp://127.0.0.1:9"], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"})
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("sketchimo: error: --scheduler: ")
    assert not any((folder / "out").iterdir())
