"""`sketchimo batch`: every bad manifest is one line naming the manifest, the line and the YAML
path; jobs give byte-identical outputs and reports across --jobs values; a failed job writes
nothing; keep-going, stop-on-failure, dry runs, goldens and summaries."""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import time
from pathlib import Path

import jsonschema
import pytest
from click.testing import CliRunner

from sketchimo_cli import api, batch
from sketchimo_cli.batch import ManifestError, load_manifest, run_batch
from sketchimo_cli.cli import main
from sketchimo_cli.errors import InputError, SpecError

from .conftest import ROOT, SAMPLES

EXAMPLES = ROOT / "stroke_specs" / "examples"
GOOD_SPECS = ["wave_hand_path.yaml", "walk_arm_swing.yaml", "jump_body_line.yaml",
              "wave_local_arc.yaml"]

# A spec that passes its schema but names a joint the sample skeleton does not have (line 7).
BROKEN_SPEC = """\
sketchimo: 1
cameras:
  front: {position: [0, 100, 400], look_at: [0, 100, 0]}
edits:
  - camera: front
    frame: 10
    select: [RightShoulder, NoSuchJoint]
    stroke: [[900, 400], [950, 380]]
"""


def _clip_of(spec: Path) -> str:
    """The sample clip an example spec names in its header comment."""
    match = re.search(r"# Clip: sample_motions/(\S+?\.bvh)", spec.read_text())
    assert match, f"{spec} names no clip"
    return match.group(1)


@pytest.fixture
def work(tmp_path: Path) -> Path:
    """A folder with the sample clips, four example specs, a broken spec and out/."""
    for clip in SAMPLES.glob("*.bvh"):
        shutil.copy(clip, tmp_path / clip.name)
    for name in GOOD_SPECS:
        shutil.copy(EXAMPLES / name, tmp_path / name)
    (tmp_path / "broken.yaml").write_text(BROKEN_SPEC)
    (tmp_path / "out").mkdir()
    return tmp_path


def _job(spec: str, out: str, report: bool = True, **extra) -> str:
    """One job line. The residual limit is generous by default: these tests are about the
    batch, not about how close the solver gets to the example strokes."""
    clip = "wave.bvh" if spec == "broken.yaml" else _clip_of(EXAMPLES / spec)
    extra.setdefault("max_residual_px", 100)
    fields = [f"clip: {clip}", f"spec: {spec}", f"output: out/{out}.bvh"]
    if report:
        fields.append(f"report: out/{out}.json")
    fields += [f"{k}: {v}" for k, v in extra.items()]
    return "  - {" + ", ".join(fields) + "}\n"


def _manifest(folder: Path, jobs: list[str], name: str = "manifest.yaml",
              head: str = "") -> Path:
    path = folder / name
    path.write_text("sketchimo_batch: 1\n" + head + "jobs:\n" + "".join(jobs))
    return path


def _good_jobs() -> list[str]:
    return [_job(spec, f"job{i}") for i, spec in enumerate(GOOD_SPECS)]


def _outputs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "out").iterdir())}


def _without_timings(report: bytes) -> dict:
    data = json.loads(report)
    data.pop("timings")
    return data


# --------------------------------------------------------------------------- schema, loading

def test_schema_is_valid_and_linked_beside_the_spec_schema():
    schema = batch.batch_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    link = ROOT / "stroke_specs" / "batch_v1.schema.json"
    assert link.is_symlink()
    assert json.loads(link.read_text()) == schema


def test_load_manifest_resolves_paths_against_the_manifest_folder(work: Path, monkeypatch):
    sub = work / "sub"
    sub.mkdir()
    path = _manifest(work, [
        "  - clip: wave.bvh\n    spec: wave_hand_path.yaml\n    output: sub/a.bvh\n",
        "  - {clip: ../" + work.name + "/walk.bvh, spec: walk_arm_swing.yaml, output: b.bvh, "
        "report: sub/b.json, golden: walk.bvh, tol: 0.01, max_residual_px: 5}\n",
    ], head="max_residual_px: 2.5\n")
    monkeypatch.chdir(sub)  # the working directory does not matter
    manifest = load_manifest(path)
    assert manifest.version == 1 and manifest.max_residual_px == 2.5
    a, b = manifest.jobs
    assert (a.index, a.path, a.line, b.line) == (0, "jobs[0]", 4, 7)
    assert a.clip == str(work / "wave.bvh") and a.output == str(sub / "a.bvh")
    assert a.report is None and a.golden is None and a.tol is None
    assert a.max_residual_px == 2.5 and b.max_residual_px == 5.0
    assert b.clip == str(work / "walk.bvh") and b.golden == str(work / "walk.bvh")
    assert b.tol == 0.01 and b.report == str(sub / "b.json")
    assert b.given["clip"] == f"../{work.name}/walk.bvh"
    assert manifest.line_of("jobs[1].report") == 7


def test_the_issue_s_example_line(work: Path):
    bad = _job("wave_hand_path.yaml", "job3").replace("wave.bvh", "x.bvh")
    path = _manifest(work, _good_jobs()[:3] + [bad])
    with pytest.raises(SpecError) as info:
        load_manifest(path)
    assert str(info.value) == f"{path}:6: jobs[3].clip: no such file 'x.bvh'"
    assert info.value.line == 6


def _bad(work: Path, body: str) -> ManifestError:
    path = work / "manifest.yaml"
    path.write_text(body)
    with pytest.raises(ManifestError) as info:
        load_manifest(path)
    return info.value


J0 = "  - {clip: wave.bvh, spec: wave_hand_path.yaml, output: out/a.bvh}\n"
J1 = "  - {clip: walk.bvh, spec: walk_arm_swing.yaml, output: out/b.bvh}\n"


@pytest.mark.parametrize("body, line, expected", [
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0
                 + "  - {clip: nope.bvh, spec: walk_arm_swing.yaml, output: out/b.bvh}\n",
                 4, "jobs[1].clip: no such file 'nope.bvh'", id="missing-clip"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - clip: out\n    spec: wave_hand_path.yaml\n"
                 "    output: out/a.bvh\n",
                 3, "jobs[0].clip: 'out' is a directory, not a BVH clip", id="clip-is-dir"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - clip: wave.bvh\n    spec: wave.yaml\n"
                 "    output: out/a.bvh\n",
                 4, "jobs[0].spec: no such file 'wave.yaml'", id="missing-spec"),
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0 + J1.replace("out/b.bvh", "out/a.bvh"),
                 4, "jobs[1].output: 'out/a.bvh' is also written by jobs[0].output (line 3)",
                 id="duplicate-output"),
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0 + J1.replace("}", ", report: out/a.bvh}"),
                 4, "jobs[1].report: 'out/a.bvh' is also written by jobs[0].output",
                 id="report-is-another-output"),
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0.replace("}", ", report: out/a.bvh}"),
                 3, "jobs[0].report: 'out/a.bvh' is also written by jobs[0].output",
                 id="report-is-own-output"),
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0 + J1.replace("out/b.bvh", "wave.bvh"),
                 4, "jobs[1].output: 'wave.bvh' would overwrite the input jobs[0].clip "
                    "(line 3)", id="output-is-an-input"),
    pytest.param("sketchimo_batch: 1\njobs:\n"
                 + J0.replace("out/a.bvh", "out/../walk_arm_swing.yaml") + J1,
                 3, "would overwrite the input jobs[1].spec (line 4)",
                 id="output-is-a-later-job-s-input"),
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0.replace("out/a.bvh", "manifest.yaml"),
                 3, "jobs[0].output: 'manifest.yaml' would overwrite the input the manifest "
                    "itself", id="output-is-the-manifest"),
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0.replace("out/a.bvh", "renders/a.bvh"),
                 3, "jobs[0].output: output folder 'renders' does not exist",
                 id="missing-output-folder"),
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0.replace("out/a.bvh", "out"),
                 3, "jobs[0].output: 'out' is a directory", id="output-is-dir"),
    pytest.param("sketchimo_batch: 1\njobs:\n"
                 + J0.replace("}", ", golden: gone.bvh, tol: 0.1}"),
                 3, "jobs[0].golden: no such file 'gone.bvh'", id="missing-golden"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - clip: wave.bvh\n    spec: wave_hand_path.yaml"
                 "\n    output: out/a.bvh\n    golden: wave.bvh\n",
                 6, "jobs[0].golden: 'golden' needs 'tol'", id="golden-without-tol"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - clip: wave.bvh\n    spec: wave_hand_path.yaml"
                 "\n    output: out/a.bvh\n    tol: 0.1\n",
                 6, "jobs[0].tol: 'tol' is only used with 'golden'", id="tol-without-golden"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - clip: wave.bvh\n    spec: wave_hand_path.yaml"
                 "\n    output: out/a.bvh\n    golden: walk.bvh\n    tol: -1\n",
                 7, "jobs[0].tol: -1 is out of range: must be >= 0", id="negative-tol"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - clip: wave.bvh\n    spec: wave_hand_path.yaml"
                 "\n    output: out/a.bvh\n    golden: walk.bvh\n    tol: .inf\n",
                 7, "jobs[0].tol: must be a finite number (got .inf)", id="infinite-tol"),
    pytest.param("sketchimo_batch: 1\nmax_residual_px: 0\njobs:\n" + J0,
                 2, "max_residual_px: 0 is out of range: must be > 0", id="zero-limit"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - clip: wave.bvh\n    spec: wave_hand_path.yaml"
                 "\n    outptu: out/a.bvh\n",
                 5, "jobs[0].outptu: unknown key 'outptu' (did you mean 'output'?)",
                 id="typo"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - clip: wave.bvh\n    spec: wave_hand_path.yaml"
                 "\n", 3, "jobs[0]: missing required key 'output'", id="missing-output"),
    pytest.param("sketchimo_batch: 2\njobs:\n" + J0, 1, "sketchimo_batch: unsupported manifest "
                 "version 2: this sketchimo reads version 1", id="version"),
    pytest.param("sketchimo_batch: 1\njobs: []\n", 2, "jobs: needs at least 1 job",
                 id="no-jobs"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - {clip: 12, spec: s.yaml, output: o.bvh}\n",
                 3, "jobs[0].clip: expected a string, got the integer 12", id="wrong-type"),
    pytest.param("sketchimo_batch: 1\njobs:\n  - {clip: wave.bvh, spec: [\n", 4,
                 "invalid YAML", id="yaml-syntax"),
    pytest.param("sketchimo_batch: 1\njobs:\n" + J0 + J1.replace("spec:", "clip:"), 4,
                 "jobs[1]: duplicate key 'clip' (first on line 4)", id="duplicate-key"),
    pytest.param("# nothing here\n", 1, "empty file (a batch manifest needs 'sketchimo_batch' "
                 "and 'jobs')", id="empty"),
    pytest.param("sketchimo: 1\ncameras: {}\nedits: []\n", 1, "top level: this is a stroke "
                 "spec, not a batch manifest", id="a-stroke-spec"),
    pytest.param("sketchimo_batch: 1\nhtml: out\njobs:\n" + J0, 2, "html: the top-level HTML "
                 "folder is now 'html_dir' (a job's 'html' is its page file); rename the key",
                 id="old-html-folder-key"),
    pytest.param("sketchimo_batch: 1\nhtml_dir: nowhere\njobs:\n" + J0, 2,
                 "html_dir: folder 'nowhere' does not exist", id="no-html-dir"),
])
def test_bad_manifest_is_one_line_with_its_line(work: Path, body: str, line: int,
                                                expected: str):
    error = _bad(work, body)
    assert isinstance(error, SpecError) and isinstance(error, InputError)
    assert error.line == line, error.one_line()
    assert error.source == str(work / "manifest.yaml")
    assert expected in error.message, error.one_line()
    assert "\n" not in error.one_line()
    assert error.one_line().startswith(f"{work / 'manifest.yaml'}:{line}: ")


def test_every_file_problem_is_listed_in_file_order(work: Path):
    error = _bad(work, "sketchimo_batch: 1\njobs:\n"
                 "  - {clip: a.bvh, spec: wave_hand_path.yaml, output: out/a.bvh}\n"
                 "  - {clip: wave.bvh, spec: b.yaml, output: nowhere/b.bvh}\n"
                 "  - {clip: walk.bvh, spec: walk_arm_swing.yaml, output: out/a.bvh}\n")
    lines = error.lines()
    assert len(lines) == 4, lines
    assert [ln.split(": ")[0].rsplit(":", 1)[1] for ln in lines] == ["3", "4", "4", "5"]
    assert "jobs[0].clip: no such file 'a.bvh'" in lines[0]
    assert "jobs[1].spec: no such file 'b.yaml'" in lines[1]
    assert "jobs[1].output: output folder 'nowhere' does not exist" in lines[2]
    assert "jobs[2].output: 'out/a.bvh' is also written by jobs[0].output" in lines[3]
    assert str(error) == lines[0]


def test_hard_links_and_symlinked_folders_are_the_same_file(work: Path):
    os.link(work / "wave.bvh", work / "out" / "linked.bvh")
    (work / "alias").symlink_to(work / "out")
    error = _bad(work, "sketchimo_batch: 1\njobs:\n"
                 + J0.replace("out/a.bvh", "out/linked.bvh")
                 + J1.replace("out/b.bvh", "alias/a.bvh")
                 + J1.replace("out/b.bvh", "out/a.bvh"))
    lines = error.lines()
    assert "jobs[0].output: 'out/linked.bvh' would overwrite the input jobs[0].clip" in lines[0]
    assert "jobs[2].output: 'out/a.bvh' is also written by jobs[1].output" in lines[1]


def test_unwritable_output_folder(work: Path, monkeypatch):
    locked = work / "locked"
    locked.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False
                        if os.path.abspath(p) == str(locked) and mode & os.W_OK
                        else real_access(p, mode, **kw))
    error = _bad(work, "sketchimo_batch: 1\njobs:\n" + J0
                 + J1.replace("out/b.bvh", "locked/b.bvh"))
    assert error.one_line() == (f"{work / 'manifest.yaml'}:4: jobs[1].output: output folder "
                                "'locked' is not writable")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="needs a non-root POSIX user for a real read-only folder")
def test_unwritable_output_folder_for_real(work: Path):
    locked = work / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        error = _bad(work, "sketchimo_batch: 1\njobs:\n"
                     + J0.replace("out/a.bvh", "locked/a.bvh"))
    finally:
        locked.chmod(0o755)
    assert "output folder 'locked' is not writable" in error.message


def test_missing_or_directory_manifest(tmp_path: Path):
    with pytest.raises(ManifestError, match="no such file"):
        load_manifest(tmp_path / "nope.yaml")
    with pytest.raises(ManifestError, match="is a directory, not a batch manifest"):
        load_manifest(tmp_path)


def test_jobs_must_be_at_least_one(work: Path):
    manifest = load_manifest(_manifest(work, [J0]))
    with pytest.raises(InputError, match="--jobs"):
        run_batch(manifest, jobs=0)


# --------------------------------------------------------------------------- running

def test_jobs_1_and_2_give_byte_identical_outputs_and_reports(work: Path):
    path = _manifest(work, _good_jobs())
    manifest = load_manifest(path)
    seen: list[tuple[int, int, object]] = []
    first = run_batch(manifest, jobs=1, progress=lambda d, t, r: seen.append((d, t, r.index)))
    assert [r.status for r in first.jobs] == ["ok"] * 4, batch.summary_table(first)
    assert first.exit_code == 0 and first.ok and first.workers == 1
    assert [(d, t) for d, t, _ in seen] == [(1, 4), (2, 4), (3, 4), (4, 4)]
    one = _outputs(work)
    assert sorted(one) == sorted(f"job{i}.{ext}" for i in range(4) for ext in ("bvh", "json"))
    shutil.rmtree(work / "out")
    (work / "out").mkdir()

    second = run_batch(load_manifest(path), jobs=2)
    assert second.workers == 2 and (first.backend, second.backend) == ("inprocess", "pool")
    two = _outputs(work)
    assert sorted(two) == sorted(one)
    for name in one:
        if name.endswith(".bvh"):
            assert one[name] == two[name], name
        else:
            assert _without_timings(one[name]) == _without_timings(two[name]), name
    a, b = batch.summary_json(first), batch.summary_json(second)
    assert a.pop("timings")["workers"] == 1 and b.pop("timings")["workers"] == 2
    assert a == b

    report = json.loads(one["job0.json"])  # names files as the manifest does
    assert report["inputs"]["clip"] == "wave.bvh"
    assert report["inputs"]["spec"] == "wave_hand_path.yaml"
    assert report["output"] == "out/job0.bvh"
    direct = api.edit_clip(work / "wave.bvh", work / "wave_hand_path.yaml")
    assert direct.bvh_text.encode() == one["job0.bvh"]  # the same edit as `sketchimo edit`


def test_jobs_bigger_than_the_pipes_pass_both_ways_while_the_next_is_sent_ahead(work: Path):
    """A clip (and so its job and its result) several times what a worker's pipe holds
    (backends.pool.PIPE_BYTES): each job is sent ahead while the worker sends back the last
    one's 3 MB result, and nothing waits on anything for good; the files are those of
    --jobs 1, byte for byte."""
    from sketchimo_cli.backends import pool

    lines = (work / "walk.bvh").read_text().splitlines(keepends=True)
    at = next(i for i, line in enumerate(lines) if line.startswith("Frames:"))
    motion = lines[at + 2:]
    copies = 3 * pool.PIPE_BYTES // sum(map(len, motion)) + 1
    lines[at] = f"Frames: {len(motion) * copies}\n"
    (work / "walk.bvh").write_text("".join(lines[:at + 2] + motion * copies))
    assert (work / "walk.bvh").stat().st_size > 3 * pool.PIPE_BYTES
    path = _manifest(work, [_job("walk_arm_swing.yaml", f"job{i}", report=False)
                            for i in range(5)])
    first = run_batch(load_manifest(path), jobs=1)
    one = _outputs(work)
    shutil.rmtree(work / "out")
    (work / "out").mkdir()
    second = run_batch(load_manifest(path), jobs=2)
    assert first.ok and second.ok and second.workers == 2
    assert _outputs(work) == one


def test_a_worker_is_sent_an_input_it_holds_as_a_word_and_any_other_whole():
    """backends.pool._Inputs: both sides step through the same jobs, so the worker rebuilds
    exactly the bytes read for each job: an unchanged clip goes as SAME, a clip changed on
    disk (or evicted: the last INPUTS files, INPUT_BYTES at most) goes whole."""
    from types import SimpleNamespace

    from sketchimo_cli.backends import pool

    here, worker = pool._Inputs(), pool._Inputs()
    steps = [("a", b"A" * 100, True), ("a", b"A" * 100, False), ("a", b"B" * 100, True)]
    steps += [(f"c{k}", b"C", True) for k in range(pool.INPUTS)]  # a is evicted
    steps += [("a", b"B" * 100, True), ("a", b"B" * 100, False)]
    for clip, content, whole in steps:
        job = SimpleNamespace(clip=f"{clip}.bvh", spec="s.yaml")
        data = {"clip": content, "spec": b"spec"}
        sent = here.send(job, data)
        assert (sent["clip"] == content) is whole and (whole or sent["clip"] == pool.SAME)
        assert worker.take(job, sent) == data
    assert list(here.held) == list(worker.held)
    big = SimpleNamespace(clip="big.bvh", spec="s.yaml")
    here.send(big, {"clip": b"x" * (pool.INPUT_BYTES + 1)})
    assert here.held == {}  # more than a worker holds: sent whole every time


def test_the_first_worker_forks_the_others_once_it_has_the_editor(monkeypatch):
    """The pool's first worker imports the editor, then forks the others (so the import is
    paid once): they are this process's children all the same (adopted), and end, reaped,
    with it."""
    from sketchimo_cli.backends import pool

    monkeypatch.setattr(pool, "_single_threaded", lambda: True)
    workers: list = []
    pool._start(workers, 3)
    first, *siblings = workers
    assert [type(w.process) for w in siblings] == [pool._Sibling] * 2
    for worker in siblings:
        assert worker.process.announced(wait=True)  # its pid, sent first
    if sys.platform.startswith("linux"):
        def parent(pid: int) -> int:
            return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])

        for worker in siblings:  # once the process between (which forked it) has ended
            deadline = time.time() + 10
            while parent(worker.process.pid) != os.getpid() and time.time() < deadline:
                time.sleep(0.01)
            assert parent(worker.process.pid) == os.getpid()  # its parent now
    for worker in workers:
        worker.tell_end()
    for worker in workers:
        worker.close()
    assert not [w for w in workers if w.process.is_alive()]
    for worker in siblings:  # reaped, not left for init
        assert not Path(f"/proc/{worker.process.pid}").exists()


def test_a_first_worker_that_dies_before_forking_the_others_is_replaced(work: Path,
                                                                        monkeypatch):
    """The first worker dies before it forks the others: the job it was sent fails (as a
    worker's death always does), the others' jobs go to new workers, the batch completes."""
    from sketchimo_cli.backends import pool

    monkeypatch.setattr(pool, "_single_threaded", lambda: True)
    monkeypatch.setattr(pool, "_fork_sibling", lambda: os._exit(9))  # in the first worker
    result = run_batch(load_manifest(_manifest(work, _good_jobs())), jobs=2, keep_going=True)
    statuses = sorted(r.status for r in result.jobs)
    assert statuses == ["error", "ok", "ok", "ok"], [r.message for r in result.jobs]
    assert "ended unexpectedly" in next(r.message for r in result.jobs if r.status == "error")


def test_backend_choices_are_the_registry():
    """`--backend` offers exactly the registered backends (a new one is a module and a line)."""
    from sketchimo_cli.backends import BACKENDS

    option = next(p for p in main.commands["batch"].params if p.name == "backend")
    assert list(option.type.choices) == list(BACKENDS) == ["inprocess", "pool", "dask"]


def test_a_backend_by_name_and_a_scheduler_only_for_dask(work: Path):
    path = _manifest(work, _good_jobs()[:2])
    result = run_batch(load_manifest(path), jobs=2, backend="inprocess")
    assert result.ok and result.workers == 1 and result.backend == "inprocess"
    out = CliRunner().invoke(main, ["batch", str(path), "--backend", "pool", "--scheduler",
                                    "local:2", "-q"])
    assert out.exit_code == 2
    assert out.stderr.strip() == "sketchimo: error: --scheduler: is for the dask backend, " \
                                 "not 'pool'"
    with pytest.raises(InputError, match="unknown backend 'ray'"):
        run_batch(load_manifest(path), backend="ray")


def test_html_dir_gets_each_job_s_page_and_the_index_beside_a_job_s_own_html(work: Path):
    """The manifest's `html_dir` is a folder (pages + index); a job's `html` is one file."""
    (work / "pages").mkdir()
    jobs = [_job("wave_hand_path.yaml", "job0", html="out/own.html"),
            _job("walk_arm_swing.yaml", "job1")]
    path = _manifest(work, jobs, head="html_dir: pages\n")
    manifest = load_manifest(path)
    assert manifest.html_dir == str(work / "pages")
    result = run_batch(manifest)
    assert result.ok, batch.summary_table(result)
    assert sorted(p.name for p in (work / "pages").iterdir()) == [
        "index.html", "job-000-job0.html", "job-001-job1.html"]
    assert (work / "out" / "own.html").read_text().startswith("<!DOCTYPE html>")
    assert {"out/own.html", "job-000-job0.html"} <= set(result.jobs[0].written)
    for option in ("--html-dir", "--html"):  # the command line's folder, old name too
        other = work / option.strip("-")
        other.mkdir()
        out = CliRunner().invoke(main, ["batch", str(_manifest(work, jobs[1:])), option,
                                        str(other), "-q"])
        assert out.exit_code == 0, out.output
        assert sorted(p.name for p in other.iterdir()) == ["index.html", "job-000-job1.html"]


def test_keep_going_runs_the_others_and_the_broken_job_writes_nothing(work: Path):
    jobs = _good_jobs()
    jobs[1] = _job("broken.yaml", "job1")
    result = run_batch(load_manifest(_manifest(work, jobs)), jobs=1, keep_going=True)
    assert [r.status for r in result.jobs] == ["ok", "error", "ok", "ok"]
    broken = result.jobs[1]
    assert broken.message == (f"{work / 'broken.yaml'}:7: edits[0].select[1]: no joint "
                              "'NoSuchJoint' in the skeleton")
    assert broken.written == [] and broken.report is None
    assert sorted(_outputs(work)) == ["job0.bvh", "job0.json", "job2.bvh", "job2.json",
                                      "job3.bvh", "job3.json"]
    assert result.exit_code == 1 and not result.ok
    assert result.counts == {"ok": 3, "residual_over_limit": 0, "solver_failed": 0,
                             "pin_missed": 0, "regression": 0, "warned": 0, "error": 1,
                             "skipped": 0}
    table = batch.summary_table(result)
    assert f"jobs[1] (line 4): error: {broken.message}" in table
    assert "4 jobs: 3 ok, 1 error" in table


def test_without_keep_going_later_jobs_are_skipped(work: Path):
    jobs = _good_jobs()
    jobs[1] = _job("broken.yaml", "job1")
    result = run_batch(load_manifest(_manifest(work, jobs)), jobs=1)
    assert [r.status for r in result.jobs] == ["ok", "error", "skipped", "skipped"]
    assert result.jobs[2].message == "not run: jobs[1] failed (use --keep-going to run every " \
                                     "job)"
    assert sorted(_outputs(work)) == ["job0.bvh", "job0.json"]
    assert result.exit_code == 1


def test_without_keep_going_in_workers_no_job_starts_after_a_failure(work: Path, monkeypatch):
    """Jobs running when job 0 fails are finished and reported; none starts after it, not
    even those sent ahead to a worker (backends.pool.PREFETCH) or waiting for one."""
    from sketchimo_cli import batch_jobs
    from sketchimo_cli.backends import pool

    monkeypatch.setattr(pool, "_single_threaded", lambda: True)  # forked: they see the patch
    parent, real = os.getpid(), batch_jobs._edit_job

    def slow(job, data):  # the other worker's first job is surely running when job 0 fails
        if os.getpid() != parent:
            time.sleep(0.3)
        return real(job, data)

    monkeypatch.setattr(batch_jobs, "_edit_job", slow)
    jobs = [_job("broken.yaml", "job0")] + [_job(s, f"job{i + 1}") for i, s in
                                            enumerate(GOOD_SPECS)]
    result = run_batch(load_manifest(_manifest(work, jobs)), jobs=2)
    statuses = [r.status for r in result.jobs]
    assert statuses[0] == "error"
    assert sorted(statuses[1:]) == ["ok", "skipped", "skipped", "skipped"], statuses
    assert all(r.message.startswith("not run: jobs[0] failed") for r in result.jobs
               if r.status == "skipped")
    expected = {f"job{i}.{ext}" for i, s in enumerate(statuses) if s == "ok"
                for ext in ("bvh", "json")}
    assert set(_outputs(work)) == expected


def test_workers_from_the_fork_server_give_the_same_files(work: Path, monkeypatch):
    """Where workers cannot be forked from the batch's process (another platform, or threads
    running), they come from the preloading fork server: the same files, byte for byte."""
    from sketchimo_cli.backends import pool

    path = _manifest(work, _good_jobs())
    run_batch(load_manifest(path), jobs=1)
    one = _outputs(work)
    shutil.rmtree(work / "out")
    (work / "out").mkdir()
    monkeypatch.setattr(pool, "_fork_platform", lambda: False)
    result = run_batch(load_manifest(path), jobs=2)
    assert result.ok and result.workers == 2
    two = _outputs(work)
    assert sorted(two) == sorted(one)
    for name in one:
        same = one[name] == two[name] if name.endswith(".bvh") else \
            _without_timings(one[name]) == _without_timings(two[name])
        assert same, name


def test_a_worker_killed_mid_job_fails_that_job_alone(work: Path, monkeypatch):
    """The job whose worker dies is an error (and only that one); a new worker runs the jobs
    that waited for it; the rest is untouched."""
    from sketchimo_cli import batch_jobs
    from sketchimo_cli.backends import pool

    # Workers forked from this process (they see the patch below), even where an earlier
    # test left a native thread here (the fork server's workers would not see it).
    monkeypatch.setattr(pool, "_single_threaded", lambda: True)
    parent, real = os.getpid(), batch_jobs._edit_job

    def dying(job, data):
        if os.getpid() != parent and job.index == 1:  # in a worker only (forked with this)
            os._exit(9)
        return real(job, data)

    monkeypatch.setattr(batch_jobs, "_edit_job", dying)
    result = run_batch(load_manifest(_manifest(work, _good_jobs())), jobs=2, keep_going=True)
    statuses = [r.status for r in result.jobs]
    assert statuses == ["ok", "error", "ok", "ok"], [r.message for r in result.jobs]
    assert "ended unexpectedly" in result.jobs[1].message
    assert set(_outputs(work)) == {f"job{i}.{ext}" for i in (0, 2, 3) for ext in ("bvh", "json")}


def test_dry_run_checks_every_job_and_writes_nothing(work: Path):
    jobs = _good_jobs()
    jobs[1] = _job("broken.yaml", "job1")
    jobs.append(_job("wave_hand_path.yaml", "job4", golden="jump.bvh", tol=0.1))
    for n in (1, 2):
        result = run_batch(load_manifest(_manifest(work, jobs)), jobs=n, dry_run=True)
        assert [r.status for r in result.jobs] == ["ok", "error", "ok", "ok", "error"]
        assert "no joint 'NoSuchJoint'" in result.jobs[1].message
        assert "not comparable with wave.bvh" in result.jobs[4].message
        assert all(r.written == [] for r in result.jobs)
        assert result.jobs[0].edits == 1
        assert list((work / "out").iterdir()) == []
        assert result.exit_code == 1
        assert "dry run, nothing written" in batch.summary_table(result)
        assert batch.summary_json(result)["dry_run"] is True


def test_golden_within_and_over_tolerance(work: Path):
    first = run_batch(load_manifest(_manifest(work, [_job("wave_hand_path.yaml", "a")])))
    assert first.ok
    shutil.copy(work / "out" / "a.bvh", work / "golden.bvh")
    jobs = [_job("wave_hand_path.yaml", "a", golden="golden.bvh", tol=0),
            _job("wave_hand_path.yaml", "b", golden="wave.bvh", tol=0.01)]
    result = run_batch(load_manifest(_manifest(work, jobs)), keep_going=True)
    same, moved = result.jobs
    assert same.status == "ok" and same.golden["within_tolerance"] and same.golden["max"] == 0
    assert same.golden["golden"] == "golden.bvh"
    assert moved.status == "regression" and moved.edit_status == "ok"
    assert not moved.golden["within_tolerance"] and moved.golden["max"] > 0.01
    assert moved.message.startswith("differs from golden 'wave.bvh' by ")
    # Like `sketchimo edit` over its residual limit: written, but the job failed.
    assert moved.written == ["out/b.bvh", "out/b.json"] and result.exit_code == 1
    summary = batch.summary_json(result)
    assert summary["counts"]["regression"] == 1
    assert summary["jobs"][1]["golden_diff"]["frames_over_count"] > 0


def test_residual_over_limit_writes_unless_strict(work: Path):
    jobs = [_job("wave_hand_path.yaml", "a", max_residual_px=0.001)]
    result = run_batch(load_manifest(_manifest(work, jobs)))
    (job,) = result.jobs
    assert job.status == "residual_over_limit" and job.failed
    assert "max stroke residual" in job.message and "over 0.001 px" in job.message
    assert job.written == ["out/a.bvh", "out/a.json"]
    assert json.loads((work / "out" / "a.json").read_text())["max_residual_px"] == 0.001
    shutil.rmtree(work / "out")
    (work / "out").mkdir()
    strict = run_batch(load_manifest(_manifest(work, jobs)), strict=True)
    assert strict.jobs[0].written == ["out/a.json"]
    assert sorted(_outputs(work)) == ["a.json"]


def test_quiet_prints_only_a_failed_job_s_warnings(work: Path):
    """-q, as with `edit -q`: a job that passed keeps its warnings in the summary only; one
    that failed (here a warning under the job's strict) still says why on stderr."""
    shutil.copy(EXAMPLES / "walk_hand_retime.yaml", work / "walk_hand_retime.yaml")
    jobs = [_job("walk_hand_retime.yaml", "a"), _job("walk_hand_retime.yaml", "b", strict="true")]
    path = _manifest(work, jobs)
    loud = CliRunner().invoke(main, ["batch", str(path)])
    quiet = CliRunner().invoke(main, ["batch", str(path), "-q"])
    assert loud.exit_code == quiet.exit_code == 1
    summary = json.loads(quiet.stdout)
    assert [job["status"] for job in summary["jobs"]] == ["ok", "warned"]
    assert summary["jobs"][0]["warnings"] and summary["jobs"][1]["warnings"]
    warned = [line for line in loud.stderr.splitlines() if line.startswith("sketchimo: warning")]
    assert {line.split(":")[2] for line in warned} == {" jobs[0]", " jobs[1]"}
    assert quiet.stderr.splitlines() == [line for line in warned if "jobs[1]" in line]


def test_a_job_that_cannot_write_its_report_leaves_nothing(work: Path, monkeypatch):
    from sketchimo_cli import fileio

    real = fileio._write_temp

    def failing(target, data, *rest):
        if str(target).endswith(".json"):
            raise fileio._output_error(target, OSError(28, "No space left on device"))
        return real(target, data, *rest)

    monkeypatch.setattr(fileio, "_write_temp", failing)
    result = run_batch(load_manifest(_manifest(work, [_job("wave_hand_path.yaml", "a")])))
    (job,) = result.jobs
    assert job.status == "error" and "cannot write: no space left on the device" in job.message
    assert job.written == [] and list((work / "out").iterdir()) == []


def test_summary_json_keeps_every_timing_under_timings(work: Path):
    jobs = [_job("wave_hand_path.yaml", "a"), _job("broken.yaml", "b"),
            _job("walk_arm_swing.yaml", "c")]
    result = run_batch(load_manifest(_manifest(work, jobs)))
    summary = batch.summary_json(result)
    assert summary["sketchimo_batch_summary"] == 1 and summary["ok"] is False
    assert [j["status"] for j in summary["jobs"]] == ["ok", "error", "skipped"]
    assert summary["jobs"][0]["written"] == ["out/a.bvh", "out/a.json"]
    assert summary["jobs"][0]["line"] == 3 and summary["jobs"][2]["clip"] == "walk.bvh"
    timings = summary.pop("timings")
    assert set(timings) == {"total_s", "workers", "jobs"}
    assert [t["index"] for t in timings["jobs"]] == [0, 1, 2]
    assert timings["jobs"][2]["seconds"] is None

    def keys(value):
        if isinstance(value, dict):
            for k, v in value.items():
                yield k
                yield from keys(v)
        elif isinstance(value, list):
            for v in value:
                yield from keys(v)

    assert not [k for k in keys(summary) if k.endswith("_s") or k == "seconds"]
    assert json.loads(batch.summary_json_text(result)) == batch.summary_json(result)
    table = batch.summary_table(result).splitlines()
    assert table[0].split() == ["job", "clip", "spec", "status", "gated", "px", "seconds"]
    assert table[1].split()[:4] == ["0", "wave.bvh", "wave_hand_path.yaml", "ok"]
    assert table[3].split()[3:] == ["skipped", "-", "-"]


def test_the_pool_hands_out_in_order_each_spec_to_the_worker_that_ran_it():
    """The local pool's hand-out (backends.pool._assign): manifest order; a job goes to the
    worker handed its spec (then its clip) before while that one holds fewer than DEPTH jobs,
    so a spec's one-time costs are paid once; at the end a free worker takes a waiting job."""
    from collections import deque
    from types import SimpleNamespace

    from sketchimo_cli.backends import pool

    class Stub:
        def __init__(self):
            self.waiting, self.keys, self.alive, self.sent = deque(), set(), True, deque()

        held = pool._Worker.held

        @property
        def job(self):  # the job it runs (None: free)
            return self.sent[0] if self.sent else None

        @job.setter
        def job(self, job):
            self.sent = deque([job] if job is not None else [])

    jobs = [SimpleNamespace(index=i, spec=f"{s}.yaml", clip=f"{s[0]}.bvh")
            for i, s in enumerate(["a1", "b1", "a1", "a2", "b1", "a1", "b2", "c1"])]
    queue, one, two = deque(jobs), Stub(), Stub()
    pool._assign(queue, one, [one, two])
    one.job = one.waiting.popleft()              # job 0 (a1) runs on one
    pool._assign(queue, two, [one, two])         # job 1 (b1) to two, the free one
    assert [j.index for j in two.waiting] == [1] and not one.waiting
    two.job = two.waiting.popleft()
    one.job = None                               # one finished job 0
    pool._assign(queue, one, [one, two])         # job 2: a1 again, one ran it
    assert [j.index for j in one.waiting] == [2]
    one.job, two.job = one.waiting.popleft(), None
    pool._assign(queue, two, [one, two])         # job 3 (a2, clip a) waits for one; 4 (b1)
    assert [j.index for j in one.waiting] == [3] and [j.index for j in two.waiting] == [4]
    two.job = two.waiting.popleft()
    one.job = None
    one.job = one.waiting.popleft()              # one runs job 3, two runs job 4
    one.job = None
    pool._assign(queue, one, [one, two])         # job 5 (a1) to one
    assert [j.index for j in one.waiting] == [5]
    one.job = one.waiting.popleft()
    two.job = None
    pool._assign(queue, two, [one, two])         # job 6 (b2, clip b) to two
    assert [j.index for j in two.waiting] == [6] and [j.index for j in queue] == [7]
    handed = sorted(j.index for w in (one, two) for j in [w.job, *w.waiting] if j is not None)
    assert handed == [5, 6]                      # nothing handed out of order
    # At the end a free worker takes a job waiting for another: the last of a spec it ran
    # before, else the last one.
    one.waiting.append(queue.popleft())          # job 7 (c1): new to two
    one.waiting.append(SimpleNamespace(index=8, spec="b2.yaml", clip="b.bvh"))  # two ran b2
    one.waiting.append(SimpleNamespace(index=9, spec="c2.yaml", clip="c.bvh"))
    two.job = None
    two.waiting.clear()
    pool._steal(two, [one, two])
    assert [j.index for j in two.waiting] == [8] and [j.index for j in one.waiting] == [7, 9]
    two.waiting.clear()
    pool._steal(two, [one, two])                 # none it ran: the last
    assert [j.index for j in two.waiting] == [9] and [j.index for j in one.waiting] == [7]
    one.waiting.extend([SimpleNamespace(index=10, spec="b3.yaml", clip="b.bvh"),
                        SimpleNamespace(index=11, spec="e1.yaml", clip="e.bvh")])
    two.waiting.clear()
    pool._steal(two, [one, two])                 # a spec new to it, on a clip it ran
    assert [j.index for j in two.waiting] == [10] and [j.index for j in one.waiting] == [7, 11]


def test_the_pool_hands_out_each_kind_once_then_the_longest_kinds_first():
    """backends.pool._Queue: each spec + clip's first job in manifest order, then by the
    mean seconds its jobs took (a kind with none finished yet first), ties in manifest
    order."""
    from types import SimpleNamespace

    from sketchimo_cli.backends import pool

    jobs = [SimpleNamespace(index=i, spec=f"{s}.yaml", clip="c.bvh")
            for i, s in enumerate("abcabcabca")]
    queue = pool._Queue(jobs)
    assert len(queue) == 10
    first = [queue.popleft() for _ in range(3)]
    assert [j.index for j in first] == [0, 1, 2]
    for job, seconds in zip(first[:2], (0.05, 0.2)):  # c (job 2) is still running
        queue.learn(job, seconds)
    assert queue.popleft().index == 5               # c: none finished, the longest
    queue.learn(jobs[2], 0.01)
    assert queue.popleft().index == 4               # b (0.2 s)
    queue.learn(jobs[4], 0.3)
    assert [queue.popleft().index for _ in range(5)] == [7, 3, 6, 9, 8]   # b, a, a, a, c
    assert not queue and len(queue) == 0


def test_pool_outputs_do_not_depend_on_the_order_jobs_ran(work: Path, monkeypatch):
    """The same files byte for byte and the same summary, whatever order the pool ran the
    jobs in (here: manifest order reversed) and in one process."""
    from sketchimo_cli.backends import pool

    jobs = _good_jobs() + [_job(s, f"again{i}") for i, s in enumerate(GOOD_SPECS[:2])]
    path = _manifest(work, jobs)
    ones = run_batch(load_manifest(path), jobs=1)
    first = _outputs(work)
    shutil.rmtree(work / "out")
    (work / "out").mkdir()
    real = pool._Queue.popleft
    order = []

    def last_first(self):  # every kind's first job, then the rest from the manifest's end
        job = real(self) if self.fresh else self._take(
            max(self.kinds, key=lambda k: self.kinds[k][-1].index))
        order.append(job.index)
        return job

    monkeypatch.setattr(pool._Queue, "popleft", last_first)
    pooled = run_batch(load_manifest(path), jobs=2)
    again = _outputs(work)
    assert sorted(again) == sorted(first)
    for name in first:
        if name.endswith(".bvh"):
            assert again[name] == first[name], name
        else:
            assert _without_timings(again[name]) == _without_timings(first[name]), name
    a, b = batch.summary_json(ones), batch.summary_json(pooled)
    assert a.pop("timings")["workers"] == 1 and b.pop("timings")["workers"] == 2
    assert a == b
    assert order == [0, 1, 2, 3, 5, 4]


def test_the_batch_process_loads_no_editor_with_a_pool(work: Path):
    """With --jobs 2 the batch's own process only hands out jobs and writes files: the
    workers load the editor, this process does not (so it forks them in milliseconds)."""
    import subprocess
    import sys

    path = _manifest(work, _good_jobs())
    code = ("import sys\nfrom sketchimo_cli.batch import load_manifest, run_batch\n"
            f"r = run_batch(load_manifest({str(path)!r}), jobs=2)\n"
            "print(r.ok, r.workers, 'sketchimo_cli.pipeline' in sys.modules, "
            "'casadi' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["True", "2", "False", "False"]
    assert set(_outputs(work)) == {f"job{i}.{e}" for i in range(4) for e in ("bvh", "json")}


def test_a_bad_manifest_with_jobs_2_leaves_no_worker(tmp_path: Path):
    """`batch --jobs 2` starts its workers before it reads the manifest (they import the
    editor meanwhile); a bad manifest ends them with the command: exit 2, one line, no
    process left."""
    import subprocess
    import time

    from .test_signals import _script, _session_processes

    (tmp_path / "m.yaml").write_text("sketchimo_batch: 1\njobs: 3\n")
    proc = subprocess.Popen(_script() + ["batch", "m.yaml", "--jobs", "2"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.count("\n") == 1, err
    deadline = time.time() + 3
    while (left := _session_processes(proc.pid)) and time.time() < deadline:
        time.sleep(0.05)
    assert not left, left


SIGNAL_WHILE_LOADING = """
import signal, sys, types
from sketchimo_cli import entry, signals
from sketchimo_cli.backends import pool

pool._single_threaded = lambda: True  # workers forked from here, as from a shell
sys.argv = ["sketchimo", "batch", "m.yaml", "--jobs", "2"]
loading = types.ModuleType("sketchimo_cli.cli")
if sys.argv_when == "import":  # the signal lands while the CLI module loads
    def __getattr__(name):
        if name == "main":
            raise signals.Interrupted(signal.SIGINT)
        raise AttributeError(name)
    loading.__getattr__ = __getattr__
else:  # ... or in the command, before the batch takes the workers (the CLI's own handler)
    def main():
        print("sketchimo: interrupted (SIGINT): outputs not completed were not written",
              file=sys.stderr)
        sys.exit(130)
    loading.main = main
sys.modules["sketchimo_cli.cli"] = loading
entry.run()
"""


@pytest.mark.parametrize("when", ["import", "command"])
def test_a_signal_before_the_batch_takes_its_workers_ends_them(tmp_path: Path, when: str):
    """`batch --jobs 2` forks its workers before the CLI loads; a Ctrl-C while it loads, or in
    the command before the batch takes them, ends them before the process exits: one line,
    exit 130, and no process of the session left, not even one waiting to be reaped."""
    import subprocess

    code = SIGNAL_WHILE_LOADING.replace("sys.argv_when", repr(when))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            start_new_session=True)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and "interrupted (SIGINT)" in err, err
    if sys.platform.startswith("linux"):
        session = [p.name for p in Path("/proc").iterdir() if p.name.isdigit()
                   and _session_of(p) == proc.pid]
        assert session == []


def _session_of(proc_dir: Path) -> int | None:
    try:
        return int((proc_dir / "stat").read_text().rsplit(")", 1)[1].split()[3])
    except (OSError, ValueError, IndexError):
        return None


def test_workers_started_for_a_bad_manifest_are_ended_with_the_command(tmp_path: Path):
    """In-process (a script or test calling the CLI), no worker the bad manifest's batch
    started lingers for the next batch to pick up."""
    from sketchimo_cli.backends import pool

    (tmp_path / "m.yaml").write_text("sketchimo_batch: 1\njobs: 3\n")
    out = CliRunner().invoke(main, ["batch", str(tmp_path / "m.yaml"), "--jobs", "2"])
    assert out.exit_code == 2
    assert pool._started == []


@pytest.mark.parametrize("words,started", [
    (["batch", "m.yaml", "--jobs", "2", "-q"], 2),
    (["batch", "-j2", "m.yaml"], 2),
    (["batch", "m.yaml", "-j", "3"], 3),
    (["batch", "--jobs=4", "m.yaml", "--backend", "pool"], 4),
    (["batch", "m.yaml", "--junit", "-j", "--jobs", "2"], 2),   # -j is --junit's file name
    (["batch", "m.yaml"], None),
    (["batch", "m.yaml", "--jobs", "1"], None),
    (["batch", "m.yaml", "--jobs", "2", "--backend", "inprocess"], None),
    (["batch", "m.yaml", "--jobs", "2", "--backend=dask"], None),
    (["batch", "m.yaml", "--jobs", "2", "--scheduler", "local:2"], None),
    (["batch", "m.yaml", "--jobs", "two"], None),
    (["batch", "--help", "--jobs", "2"], None),
    (["batch", "--", "-j2"], None),
    (["edit", "--jobs", "2"], None),
    ([], None),
])
def test_the_pool_starts_from_the_command_lines_words(monkeypatch, words, started):
    """entry starts a `batch --jobs N` pool's workers before the CLI loads (a guess from the
    words; the command starts or ends them itself where the guess was wrong)."""
    from sketchimo_cli import backends

    calls = []
    monkeypatch.setattr(backends.Backend, "prepare", lambda self, jobs: calls.append(
        (self.name, jobs)))
    backends.start_early(words)
    assert calls == ([("pool", started)] if started else [])


@pytest.mark.parametrize("extra", [["--backend", "inprocess"], ["--bogus"]])
def test_workers_started_from_the_words_end_when_no_pool_takes_them(work: Path, extra):
    """`--jobs 2` on another backend, or a usage error: the workers the words started are
    ended with the command (no process left)."""
    import subprocess
    import time

    from .test_signals import _script, _session_processes

    path = _manifest(work, _good_jobs()[:1])
    proc = subprocess.Popen(_script() + ["batch", str(path), "--jobs", "2", "-q"] + extra,
                            cwd=work, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    proc.communicate(timeout=120)
    assert proc.returncode == (0 if extra[0] == "--backend" else 2)
    deadline = time.time() + 3
    while (left := _session_processes(proc.pid)) and time.time() < deadline:
        time.sleep(0.05)
    assert not left, left
