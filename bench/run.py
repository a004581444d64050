"""Performance benchmark of sketchimo (`make bench`): parse + FK, solve, brushes, batch.

Every figure is measured here, never in the unit tests. The machine is assumed shared and
noisy, so each measurement is repeated after a warm-up and reported as its median and its
minimum, with the ratio of the median to the target where there is one. Inputs are fixed
(clips, frames, cameras and strokes are built the same way on every run). The table goes to
stdout, progress to stderr, and everything (with the machine's description) to
`bench/results/bench.json`, written atomically.

Sections (issue numbers in brackets):

  parse+fk  [2]  read_bvh, then forward_kinematics over every frame of two long real clips
  solve     [4]  joint-path line-brush edits over 60 and 600 frames, a body-line edit, the
                 compile time with an empty kernel cache, the CLI wall time
  brushes   [5]  a re-timing and a smoothing edit
  batch     [6]  a manifest of the example specs on their clips with jobs=1 and jobs=2
  dask     [14]  32 jobs: local pool --jobs 2 vs --scheduler local:2 (ratio), jobs/s on 1 and
                 2 Dask workers, and on a running 2-worker cluster (no start-up)
  profile        cProfile of one warm 600-frame solve (top 10 cumulative and own time)

Real clips come from ../shared/mocap (next to the repository); without them the rows that need
them are skipped and say so, and the solve rows fall back to the sample walk looped 3 times.

Run: .venv/bin/python bench/run.py [--runs 7] [--sub-runs 5] [--cold-runs 3] [--quick]
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import json
import os
import platform
import pstats
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

# isort: off
import sketchimo_cli  # noqa: F401  (first: the editor's BLAS threads, before numpy loads)
# isort: on
import numpy as np
import targets
import yaml

from sketchimo_cli import api
from sketchimo_cli.batch import load_manifest, run_batch
from sketchimo_cli.fileio import atomic_write_text
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.motion.motion import Motion
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.report.report import figures_json
from sketchimo_cli.spec.model import Spec
from sketchimo_cli.spec.schema import load_spec, parse_spec

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the test helpers (tests/synthetic.py) are not in the package
from tests.synthetic import framing_camera, synthetic_stroke  # noqa: E402

SHARED = ROOT.parent / "shared" / "mocap"
SAMPLES = ROOT / "sample_motions"
EXAMPLES = ROOT / "stroke_specs" / "examples"
RESULTS = ROOT / "bench" / "results"
BENCH_VERSION = 1

PARSE_FK_TARGET_S = 0.070                    # issue 16 (was 0.1, issue 2): cmu parse + FK
SOLVE_TARGET_S = {60: 0.010, 600: 0.120}     # issue 4: IK + fit, 10x the paper's figures
PAPER_SOLVE_S = {60: 0.100, 600: 1.200}

CHAIN = ("LeftShoulder", "LeftHand")         # lafan1 and sample naming
TARGET_JOINT = "LeftHand"
TURN = ("LeftArm", (0.0, 0.0, 1.0), 10.0)    # what the synthetic stroke asks for
BATCH_ROUNDS = 2                             # example specs x clips, this many times over
CLI_MAX_RESIDUAL_PX = 3.0                    # `sketchimo edit --max-residual-px` default
# Where a solve's time goes: cumulative time of these sketchimo_cli functions in the profile.
PROFILE_FOCUS = ("run_spec", "detect_contacts", "plan_edit", "run_edit", "parameters",
                 "solve_frames", "displacement_vectors", "fit_displacement",
                 "evaluate_displacement", "apply_displacement", "set_rotations",
                 "_refine_for_contacts", "edit_report", "limit_report", "forward_kinematics",
                 "local_rotations")


# --------------------------------------------------------------------------- rows

def load1() -> float | None:
    """The 1-minute load average now (the machine is shared: read figures against it)."""
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else None


@dataclass
class Row:
    """One measurement: its samples (seconds), the target and what else is worth knowing."""

    section: str
    name: str
    samples: list[float]
    target: float | None = None
    note: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    skipped: str | None = None
    load: float | None = field(default_factory=load1)   # when the row was measured

    @property
    def median(self) -> float | None:
        return statistics.median(self.samples) if self.samples else None

    @property
    def minimum(self) -> float | None:
        return min(self.samples) if self.samples else None

    @property
    def ratio(self) -> float | None:
        """Median over target (<= 1 meets it)."""
        if self.target is None or self.median is None:
            return None
        return self.median / self.target

    def to_dict(self) -> dict[str, Any]:
        return {"section": self.section, "name": self.name, "unit": "s",
                "median": self.median, "min": self.minimum,
                "max": max(self.samples) if self.samples else None,
                "runs": len(self.samples), "samples": self.samples, "target": self.target,
                "median_over_target": self.ratio,
                "meets_target": None if self.ratio is None else self.ratio <= 1.0,
                "note": self.note, "skipped": self.skipped, "loadavg_1min": self.load,
                **self.extra}


def skipped_row(section: str, name: str, why: str) -> Row:
    return Row(section, name, [], note=f"SKIPPED: {why}", skipped=why)


def log(message: str) -> None:
    print(f"[bench] {message}", file=sys.stderr, flush=True)


def repeat(fn: Callable[[], Any], runs: int, warmup: int = 1) -> list[tuple[float, Any]]:
    """(seconds, result) of `runs` calls of fn after `warmup` untimed ones."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(runs):
        gc.collect()
        start = time.perf_counter()
        value = fn()
        out.append((time.perf_counter() - start, value))
    return out


def residual_note(residual: dict) -> str:
    after, before = residual["after"], residual["before"]
    flag = f" OVER the CLI's {CLI_MAX_RESIDUAL_PX:g} px limit" \
        if after["max"] > CLI_MAX_RESIDUAL_PX else ""
    return (f"residual after mean {after['mean']:.2f} / max {after['max']:.2f} px{flag} "
            f"(before {before['mean']:.1f} / {before['max']:.1f})")


# --------------------------------------------------------------------------- inputs

def looped_walk(copies: int = 3) -> Motion:
    """The sample walk played `copies` times, the root carried on by one cycle's travel."""
    walk = read_bvh(SAMPLES / "walk.bvh")
    sk = walk.skeleton
    values = walk.values
    cols = list(sk.position_columns(sk.roots()[0]).values())
    travel = values[-1, cols] - values[0, cols] + (values[-1, cols] - values[-2, cols])
    blocks = []
    for k in range(copies):
        block = values.copy()
        block[:, cols] += k * travel
        blocks.append(block)
    return Motion(sk, np.concatenate(blocks), walk.frame_time)


@dataclass
class SolveClip:
    """The clip of the 60/600-frame solves and where on it the edits sit."""

    label: str
    motion: Motion
    t_c: int
    first: dict[int, int]    # frames in the range -> its first frame


def solve_clip() -> SolveClip:
    """lafan1_push1_subject2.bvh (22 joints, 3066 frames) when the shared clips are there,
    else the sample walk (22 joints) looped to 900 frames."""
    lafan = SHARED / "lafan1_push1_subject2.bvh"
    if lafan.is_file():
        return SolveClip("lafan1_push1_subject2.bvh", read_bvh(lafan), 1300,
                         {60: 1270, 600: 1000})
    return SolveClip("sample walk.bvh looped x3 (shared clips absent)", looped_walk(3), 450,
                     {60: 420, 600: 150})


def line_edit_spec(motion: Motion, first: int, last: int, t_c: int, name: str) -> Spec:
    """A joint-path line-brush edit of CHAIN over [first, last] whose stroke the skeleton
    can reach (make_examples.py's pattern: plan with a dummy stroke, then draw)."""
    camera = framing_camera(motion, t_c, "side", distance=2.5)

    def document(stroke: list[list[float]]) -> str:
        edit = {"camera": "side", "frame": t_c, "select": list(CHAIN),
                "target": {"joint_path": TARGET_JOINT}, "range": [first, last],
                "stroke": stroke}
        return yaml.safe_dump({"sketchimo": 1, "cameras": {"side": camera}, "edits": [edit]})

    draft = parse_spec(document([[0.0, 0.0], [1.0, 1.0]]), name)
    plan = run_spec(motion, draft, solve=False).plans[0]
    stroke = synthetic_stroke(motion, plan, [TURN])
    return parse_spec(document([[float(x), float(y)] for x, y in stroke]), name)


def solve_spec(clip: SolveClip, frames: int) -> Spec:
    first = clip.first[frames]
    return line_edit_spec(clip.motion, first, first + frames - 1, clip.t_c,
                          f"bench_line_{frames}")


def solve_once(motion: Motion, spec: Spec) -> dict[str, Any]:
    """One run_spec with its wall time, the edit's timings, residuals and solver summary."""
    start = time.perf_counter()
    run = run_spec(motion, spec)
    wall = time.perf_counter() - start
    report = figures_json(run.figures[0])
    return {"wall_s": wall, **run.timings[0], "residual_px": {
        k: report["residual_px"][k] for k in ("before", "after")},
        "solver": report["solver"]}


# --------------------------------------------------------------------------- children

def child_solve(frames: int) -> None:
    """In a fresh process: build the frames-long edit, solve it once, print the timings."""
    clip = solve_clip()
    spec = solve_spec(clip, frames)
    print(json.dumps(solve_once(clip.motion, spec)))


def child_batch(manifest_path: str, jobs: str) -> None:
    """In a fresh process: run the manifest once (JOBS workers, or a Dask scheduler such as
    local:2), print its time and counts."""
    manifest = load_manifest(manifest_path)
    scheduler = None if jobs.isdigit() else jobs
    result = run_batch(manifest, jobs=int(jobs) if scheduler is None else 1, keep_going=True,
                       scheduler=scheduler)
    print(json.dumps({"seconds": result.seconds, "counts": result.counts, "ok": result.ok,
                      "workers": result.workers,
                      "job_seconds_sum": sum(r.seconds or 0.0 for r in result.jobs)}))


def run_child(args: list[str], env: dict[str, str] | None = None) -> tuple[float, dict]:
    """Run this script in a child mode; return its wall time and the JSON it printed."""
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), *args], cwd=ROOT,
                          env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"child {args} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return wall, json.loads(proc.stdout.strip().splitlines()[-1])


def cli_command() -> list[str]:
    exe = Path(sys.executable).with_name("sketchimo")
    if exe.is_file():
        return [str(exe)]
    return [sys.executable, "-c", "from sketchimo_cli.cli import main; main()"]


def run_timed(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, int]:
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode not in (0, 3):  # 3: the edit ran, a residual is over the limit
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return wall, proc.returncode


# --------------------------------------------------------------------------- sections

def bench_parse_fk(runs: int) -> list[Row]:
    """Issue 2: read_bvh and forward_kinematics (all frames) separately and together."""
    rows: list[Row] = []
    clips = (("cmu_01_01.bvh", PARSE_FK_TARGET_S,
              "for scale: bvhio readAsBvh ~0.6 s on this file (quoted, not measured)"),
             ("lafan1_push1_subject2.bvh", None, ""))
    for name, target, quote in clips:
        path = SHARED / name
        if not path.is_file():
            why = f"{path} not found (shared clips absent)"
            rows += [skipped_row("parse+fk", f"{name}: {what}", why)
                     for what in ("parse", "FK", "parse + FK")]
            continue
        log(f"parse + FK: {name}")
        motion = read_bvh(path)
        forward_kinematics(motion.skeleton, motion.values)  # warm-up
        parse, fk, both = [], [], []
        for _ in range(runs):
            gc.collect()
            t0 = time.perf_counter()
            motion = read_bvh(path)
            t1 = time.perf_counter()
            forward_kinematics(motion.skeleton, motion.values)
            t2 = time.perf_counter()
            parse.append(t1 - t0)
            fk.append(t2 - t1)
            both.append(t2 - t0)
        size = f"{motion.num_frames} frames, {len(motion.skeleton)} joints"
        extra = {"clip": name, "frames": motion.num_frames, "joints": len(motion.skeleton)}
        rows.append(Row("parse+fk", f"{name}: parse (read_bvh)", parse, note=size,
                        extra=extra))
        rows.append(Row("parse+fk", f"{name}: FK (all frames)", fk, extra=extra))
        rows.append(Row("parse+fk", f"{name}: parse + FK", both, target, note=quote,
                        extra=extra))
    return rows


def bench_line_solve(clip: SolveClip, frames: int, runs: int, cold_runs: int,
                     profile_out: dict | None = None) -> list[Row]:
    """Issue 4: a frames-long joint-path line edit: warm IK + fit, compile cold and warm."""
    log(f"solve: line edit over {frames} frames on {clip.label}")
    spec = solve_spec(clip, frames)
    results = repeat(lambda: solve_once(clip.motion, spec), runs)
    last = results[-1][1]
    first = clip.first[frames]
    where = f"{clip.label} [{first}, {first + frames - 1}], t_c {clip.t_c}"
    solver = last["solver"]
    extra = {"clip": clip.label, "range": [first, first + frames - 1], "t_c": clip.t_c,
             "chain": list(CHAIN), "residual_px": last["residual_px"], "solver": solver}
    ik_fit = [r["ik_s"] + r["fit_s"] for _, r in results]
    target = SOLVE_TARGET_S[frames]
    section = "solve"
    label = f"line {frames}f"
    rows = [
        Row(section, f"{label}: IK + fit (warm)", ik_fit, target,
            note=f"{residual_note(last['residual_px'])}; target = paper "
                 f"{PAPER_SOLVE_S[frames] * 1e3:.0f} ms / 10", extra=extra),
        Row(section, f"{label}: IK (ik_s)", [r["ik_s"] for _, r in results],
            note=f"{solver['iterations']} IPOPT iterations over {solver['levels']} levels, "
                 f"{solver['status']}"),
        Row(section, f"{label}: fit (fit_s)", [r["fit_s"] for _, r in results]),
        Row(section, f"{label}: compile (warm, in-process cache)",
            [r["compile_s"] for _, r in results]),
        Row(section, f"{label}: run_spec wall (warm)", [r["wall_s"] for _, r in results],
            note=where),
    ]
    cold, disk, cold_wall = [], [], []
    for _ in range(cold_runs):
        with tempfile.TemporaryDirectory(prefix="sketchimo-bench-cache-") as cache:
            env = dict(os.environ, SKETCHIMO_CACHE=cache)
            wall, out = run_child(["--child-solve", str(frames)], env)
            cold.append(out["compile_s"])
            cold_wall.append(wall)
            _, out = run_child(["--child-solve", str(frames)], env)
            disk.append(out["compile_s"])
    rows.append(Row(section, f"{label}: compile, empty cache (fresh process)", cold,
                    note=f"SKETCHIMO_CACHE = new temp dir; process wall median "
                         f"{statistics.median(cold_wall):.2f} s"))
    rows.append(Row(section, f"{label}: compile, disk cache warm (fresh process)", disk,
                    note="the same cache dir, second process"))
    if profile_out is not None:
        profile_out.update(profile_solve(clip.motion, spec, frames, clip.label))
    return rows


def bench_body_line(runs: int) -> list[Row]:
    """Issue 4: the body-line example (one solve frame) on the sample jump."""
    log("solve: body-line edit (jump_body_line.yaml)")
    motion = read_bvh(SAMPLES / "jump.bvh")
    spec = load_spec(EXAMPLES / "jump_body_line.yaml")
    results = repeat(lambda: solve_once(motion, spec), runs)
    last = results[-1][1]
    return [
        Row("solve", "body line: IK + fit (warm)",
            [r["ik_s"] + r["fit_s"] for _, r in results],
            note=f"jump_body_line.yaml on jump.bvh; {residual_note(last['residual_px'])}",
            extra={"residual_px": last["residual_px"], "solver": last["solver"]}),
        Row("solve", "body line: run_spec wall (warm)", [r["wall_s"] for _, r in results]),
    ]


def bench_conditioning(runs: int) -> list[Row]:
    """Issue 10: conditioning a hand-drawn stroke (hooks, jitter) against planning an edit
    with it: the stroke of walk_arm_swing.yaml redrawn with +-2 px jitter, uneven spacing and
    a hook at both ends (tests/handdrawn.py's recipe, seed 1)."""
    from sketchimo_cli.sketch.conditioning import condition_stroke
    from sketchimo_cli.sketch.plan import plan_edit

    log("stroke conditioning: walk_arm_swing.yaml, hand-drawn")
    motion = read_bvh(SAMPLES / "walk.bvh")
    spec = load_spec(EXAMPLES / "walk_arm_swing.yaml")
    edit = spec.edits[0]
    rng = np.random.default_rng(1)
    clean = np.asarray(edit.stroke, dtype=float)
    dense = np.repeat(clean, 3, axis=0) + rng.uniform(-2.0, 2.0, (3 * len(clean), 2))
    hook = dense[0] + np.outer(np.linspace(12, 2, 3), [0.7, 0.7])
    drawn = np.vstack([hook, dense, dense[-1] - np.outer(np.linspace(2, 12, 3), [0.7, -0.7])])
    edit.stroke = drawn
    cond = repeat(lambda: condition_stroke(drawn), runs * 10)
    planned = repeat(lambda: plan_edit(motion, edit, spec.cameras[edit.camera],
                                       spec.settings), runs)
    c = cond[-1][1]
    note = (f"{len(drawn)} drawn points -> {len(c.points)}, sigma {c.sigma_px:.1f} px, hooks "
            f"{c.hooks_px[0]:.1f}/{c.hooks_px[1]:.1f} px")
    return [Row("stroke", "conditioning (resample, hooks, jitter)", [t for t, _ in cond],
                note=note),
            Row("stroke", "plan_edit with it (incl. conditioning twice)", [t for t, _ in planned],
                note="hooks are checked against the chosen target, so plan_edit conditions "
                     "twice")]


def bench_cli(spec_name: str, clip_name: str, section: str, runs: int, cold_runs: int,
              tmp: Path) -> list[Row]:
    """`sketchimo edit` wall time in a fresh process (disk kernel cache warm, then empty)."""
    log(f"CLI: sketchimo edit {clip_name} {spec_name}")
    out = tmp / f"cli_{Path(spec_name).stem}.bvh"
    cmd = cli_command() + ["edit", str(SAMPLES / clip_name), str(EXAMPLES / spec_name),
                           "-o", str(out), "--report", str(out.with_suffix(".json"))]
    results = repeat(lambda: run_timed(cmd), runs)
    codes = sorted({rc for _, (_, rc) in results})
    report = json.loads(out.with_suffix(".json").read_text())
    residual = report["edits"][0]["residual_px"]
    rows = [Row(section, f"CLI wall: {spec_name}", [w for w, _ in results],
                note=f"{clip_name}; exit {codes}; {residual_note(residual)}",
                extra={"command": cmd[-7:], "residual_px": {k: residual[k]
                                                            for k in ("before", "after")}})]
    if cold_runs:
        cold = []
        for _ in range(cold_runs):
            with tempfile.TemporaryDirectory(prefix="sketchimo-bench-cache-") as cache:
                cold.append(run_timed(cmd, dict(os.environ, SKETCHIMO_CACHE=cache))[0])
        rows.append(Row(section, f"CLI wall, empty kernel cache: {spec_name}", cold,
                        note="SKETCHIMO_CACHE = new temp dir (includes the C compile)"))
    return rows


def bench_import(runs: int) -> Row:
    """The floor of every fresh process (CLI run, batch worker): interpreter + imports."""
    log("CLI: interpreter + import")
    cmd = [sys.executable, "-c", "import sketchimo_cli.api, sketchimo_cli.cli"]
    results = repeat(lambda: run_timed(cmd), runs)
    return Row("solve", "fresh python + import sketchimo_cli", [w for w, _ in results],
               note="floor of every CLI run and batch worker")


def bench_brush(spec_name: str, clip_name: str, runs: int) -> list[Row]:
    """Issue 5: one brush edit in-process: edit_clip wall, IK + fit, compile."""
    log(f"brushes: {spec_name}")
    clip, spec = SAMPLES / clip_name, EXAMPLES / spec_name
    results = repeat(lambda: api.edit_clip(clip, spec), runs)
    outcome = results[-1][1]
    timings = [o.run.timings[0] for _, o in results]
    residual = outcome.report["edits"][0]["residual_px"]
    brush = outcome.report["edits"][0].get("brush", {})
    label = Path(spec_name).stem
    extra = {"clip": clip_name, "spec": spec_name, "status": outcome.status,
             "residual_px": {k: residual[k] for k in ("before", "after")},
             "solver": outcome.report["edits"][0]["solver"], "brush": brush}
    return [
        Row("brushes", f"{label}: edit_clip wall (warm)", [w for w, _ in results],
            note=f"{clip_name}; parse + plan + solve + report + BVH text; "
                 f"status {outcome.status}", extra=extra),
        Row("brushes", f"{label}: IK + fit (warm)",
            [t["ik_s"] + t["fit_s"] for t in timings],
            note=f"{residual_note(residual)} (to the brush goals)"),
        Row("brushes", f"{label}: IK (ik_s)", [t["ik_s"] for t in timings],
            note=f"{extra['solver']['iterations']} IPOPT iterations"),
        Row("brushes", f"{label}: fit (fit_s)", [t["fit_s"] for t in timings]),
    ]


def write_manifest(folder: Path) -> tuple[Path, int]:
    """Every example spec on its sample clip, BATCH_ROUNDS times; outputs in `folder`."""
    jobs = []
    for rnd in range(BATCH_ROUNDS):
        for spec in sorted(EXAMPLES.glob("*.yaml")):
            clip = SAMPLES / f"{spec.stem.split('_')[0]}.bvh"
            jobs.append({"clip": str(clip), "spec": str(spec),
                         "output": str(folder / f"{spec.stem}_{rnd}.bvh"),
                         "report": str(folder / f"{spec.stem}_{rnd}.json")})
    path = folder / "manifest.yaml"
    path.write_text(yaml.safe_dump({"sketchimo_batch": 1, "jobs": jobs}, sort_keys=False))
    return path, len(jobs)


def bench_batch(runs: int, tmp: Path) -> tuple[list[Row], dict]:
    """Issue 6: the manifest with jobs=1 and jobs=2, each in a fresh process (as `sketchimo
    batch` runs), interleaved so noise hits both alike; plus jobs=1 warm in this process."""
    folder = tmp / "batch"
    folder.mkdir()
    path, count = write_manifest(folder)
    log(f"batch: {count} jobs, jobs=1 and jobs=2, {runs} runs each in fresh processes")
    seconds: dict[int, list[float]] = {1: [], 2: []}
    walls: dict[int, list[float]] = {1: [], 2: []}
    counts: dict[int, dict] = {}
    job_sums: dict[int, list[float]] = {1: [], 2: []}
    for k in range(runs + 1):
        for jobs in (1, 2):
            wall, out = run_child(["--child-batch", str(path), str(jobs)])
            counts[jobs] = out["counts"]
            if k:  # the first round is the warm-up
                seconds[jobs].append(out["seconds"])
                job_sums[jobs].append(out["job_seconds_sum"])
                walls[jobs].append(wall)
    manifest = load_manifest(path)
    warm = repeat(lambda: run_batch(manifest, jobs=1, keep_going=True), runs)
    rows = []
    for jobs in (1, 2):
        med = statistics.median(seconds[jobs])
        rows.append(Row("batch", f"{count} jobs, jobs={jobs} (fresh process)", seconds[jobs],
                        note=f"{count / med:.2f} jobs/s (best {count / min(seconds[jobs]):.2f})"
                             f"; process wall {statistics.median(walls[jobs]):.2f} s; sum "
                             f"of job times {statistics.median(job_sums[jobs]):.2f} s; "
                             f"{counts[jobs]['ok']} ok",
                        extra={"jobs_per_s": count / med, "process_wall_s": walls[jobs],
                               "job_seconds_sum": job_sums[jobs], "counts": counts[jobs]}))
    warm_s = [w for w, _ in warm]
    rows.append(Row("batch", f"{count} jobs, jobs=1 (warm, in-process)", warm_s,
                    note=f"{count / statistics.median(warm_s):.2f} jobs/s; solvers already "
                         "built: the per-job cost alone",
                    extra={"jobs_per_s": count / statistics.median(warm_s)}))
    t1, t2 = statistics.median(seconds[1]), statistics.median(seconds[2])
    summary = {"jobs": count, "jobs_per_s": {"1": count / t1, "2": count / t2,
                                             "1_warm_in_process": count / statistics.median(
                                                 warm_s)},
               "speedup_jobs2_over_jobs1": t1 / t2, "manifest": "example specs x sample "
               f"clips x {BATCH_ROUNDS} (temp dir)"}
    return rows, summary


def bench_dask(runs: int, tmp: Path, count: int = 32) -> tuple[list[Row], dict]:
    """Issue 14: `count` jobs on the local pool (--jobs 2) and on Dask (local:1, local:2, a
    cluster start included; and a running 2-worker cluster), fresh processes, interleaved."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return [skipped_row("dask", f"{count} jobs", "dask is not installed")], {}
    from sketchimo_cli.backends.dask import local_cluster

    folder = tmp / "dask"
    folder.mkdir()
    path, examples = write_manifest(folder)
    data = yaml.safe_load(path.read_text())
    data["jobs"] = [dict(data["jobs"][i % examples], output=str(folder / f"j{i}.bvh"),
                         report=str(folder / f"j{i}.json")) for i in range(count)]
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    runs = min(runs, 3)  # 4 modes x 32 jobs: about a minute a round on a shared machine
    log(f"dask: {count} jobs, local pool vs Dask, {runs} runs each in fresh processes")
    seconds: dict[str, list[float]] = {}
    with local_cluster(2) as cluster:
        modes = {"--jobs 2": "2", "--scheduler local:2": "local:2",
                 "--scheduler local:1": "local:1",
                 "running 2-worker cluster": cluster.scheduler_address}
        for k in range(runs + 1):
            for label, arg in modes.items():
                _, out = run_child(["--child-batch", str(path), arg])
                if k:  # the first round is the warm-up
                    seconds.setdefault(label, []).append(out["seconds"])
    med = {label: statistics.median(v) for label, v in seconds.items()}
    ratio = med["--scheduler local:2"] / med["--jobs 2"]
    steady = med["running 2-worker cluster"] / med["--jobs 2"]
    rows = [Row("dask", f"{count} jobs, {label}", v,
                note=f"{count / med[label]:.2f} jobs/s"
                     + (f"; {med[label] / med['--jobs 2']:.2f}x the local pool's time"
                        if label != "--jobs 2" else ""),
                extra={"jobs_per_s": count / med[label]}) for label, v in seconds.items()]
    summary = {"jobs": count, "jobs_per_s": {k: count / v for k, v in med.items()},
               "dask_local2_over_pool_jobs2": ratio, "running_cluster_over_pool_jobs2": steady}
    return rows, summary


# --------------------------------------------------------------------------- issue 16

TARGET_LABELS = {
    "help": "sketchimo --help wall", "parse_fk": "cmu_01_01 parse + FK (fresh process)",
    "ik_fit_60": "IK + fit, 60 frames, lafan1 hand path",
    "ik_fit_600": "IK + fit, 600 frames, lafan1 hand path",
    "ik_fit_75j": "IK + fit, 600 frames, 75-joint skeleton",
    "edit_60": "sketchimo edit wall, 60 frames", "edit_600": "sketchimo edit wall, 600 frames",
    "first_edit": "first edit on a never-seen layout (empty cache)",
    "batch_jobs1": f"batch {targets.BATCH_JOBS} example jobs --jobs 1",
    "batch_jobs2": f"batch {targets.BATCH_JOBS} example jobs --jobs 2",
    "batch_real_jobs1": f"batch {targets.BATCH_JOBS} lafan1 60/600-frame jobs --jobs 1",
    "batch_real_jobs2": f"batch {targets.BATCH_JOBS} lafan1 60/600-frame jobs --jobs 2",
}
SPEEDUPS = {"batch_speedup": "example jobs", "batch_real_speedup": "lafan1 60/600-frame jobs"}
BASELINE = ROOT / "bench" / "baseline_issue16.json"


def bench_targets(runs: int) -> list[Row]:
    """Issue 16's targets (bench/targets.py) in fresh processes, each beside the figure the
    code before issue 16 gave (bench/baseline_issue16.json, measured with the same script)."""
    log("issue 16 targets (bench/targets.py)")
    now = targets.measure(sys.executable, runs, log=log)
    before = json.loads(BASELINE.read_text())["results"] if BASELINE.is_file() else {}
    rows = []
    for key, label in TARGET_LABELS.items():
        if key not in now:
            rows.append(skipped_row("issue16", label, "needs ../shared/mocap"))
            continue
        old = before.get(key)
        cpu = now[key].get("cpu_median")
        note = (f"CPU {fmt_s(cpu)}; " if cpu is not None else "") + (
            f"before issue 16: {fmt_s(old['median'])} at load {old['load']:.1f} "
            f"({old['median'] / now[key]['median']:.1f}x)"
            + (f", CPU {fmt_s(old['cpu_median'])}" if old.get("cpu_median") else "")
            if old else "")
        rows.append(Row("issue16", label, now[key]["samples"], targets.TARGETS.get(key),
                        note=note))
    for key, jobs in SPEEDUPS.items():
        if key not in now:
            continue
        ratio = now[key]["median"]
        old = before.get(key)
        rows.append(Row("issue16", f"batch --jobs 2 speed-up over --jobs 1, {jobs} (target "
                        f">= {targets.BATCH_SPEEDUP_TARGET}x)", [], note=f"x{ratio:.2f}"
                        + (f"; before issue 16: x{old['median']:.2f}" if old else "")))
    return rows


# --------------------------------------------------------------------------- profile

def _where(func: tuple[str, int, str]) -> str:
    file, line, name = func
    if file == "~":
        return name
    path = Path(file)
    try:
        short = str(path.relative_to(ROOT))
    except ValueError:
        parts = path.parts
        short = "/".join(parts[parts.index("site-packages") + 1:]) \
            if "site-packages" in parts else path.name
    return f"{short}:{line}({name})"


def profile_solve(motion: Motion, spec: Spec, frames: int, label: str) -> dict:
    """cProfile of one warm run_spec of the edit: the top 10 by cumulative and by own time."""
    log(f"profile: one warm {frames}-frame solve")
    run_spec(motion, spec)
    prof = cProfile.Profile()
    start = time.perf_counter()
    prof.enable()
    run = run_spec(motion, spec)
    prof.disable()
    result = {"wall_s": time.perf_counter() - start, **run.timings[0]}
    stats = pstats.Stats(prof).stats  # func -> (prim calls, calls, own, cumulative, callers)

    def top(index: int) -> list[dict]:
        best = sorted(stats.items(), key=lambda kv: kv[1][index], reverse=True)[:10]
        return [{"function": _where(f), "calls": s[1], "own_s": s[2], "cumulative_s": s[3]}
                for f, s in best]

    focus = []
    for func, s in stats.items():
        if func[2] in PROFILE_FOCUS and "sketchimo_cli" in func[0]:
            focus.append({"function": _where(func), "calls": s[1], "own_s": s[2],
                          "cumulative_s": s[3]})
    focus.sort(key=lambda e: e["cumulative_s"], reverse=True)
    return {"what": f"run_spec, line edit over {frames} frames on {label} (warm; timings "
                    "under cProfile are inflated)",
            "breakdown": focus,
            "timings_under_profile": {k: result[k] for k in ("wall_s", "ik_s", "fit_s",
                                                               "compile_s", "plan_s")},
            "top_cumulative": top(3), "top_own": top(2)}


# --------------------------------------------------------------------------- output

def fmt_s(value: float | None) -> str:
    if value is None:
        return "-"
    if value < 1e-3:
        return f"{value * 1e6:.0f} us"
    if value < 1.0:
        return f"{value * 1e3:.1f} ms"
    return f"{value:.2f} s"


def table(rows: list[Row]) -> str:
    header = ("section", "measurement", "median", "min", "runs", "target", "med/target",
              "load", "note")
    lines = [header]
    for r in rows:
        ratio = "-" if r.ratio is None else f"{r.ratio:.2f}x {'ok' if r.ratio <= 1 else 'OVER'}"
        lines.append((r.section, r.name, fmt_s(r.median), fmt_s(r.minimum),
                      str(len(r.samples)) if r.samples else "-", fmt_s(r.target), ratio,
                      "-" if r.load is None else f"{r.load:.1f}", r.note))
    widths = [max(len(line[c]) for line in lines) for c in range(len(header) - 1)]
    right = {2, 3, 4, 5, 6, 7}
    out = []
    for k, line in enumerate(lines):
        cells = [cell.rjust(w) if c in right else cell.ljust(w)
                 for c, (cell, w) in enumerate(zip(line, widths))]
        out.append("  ".join(cells + [line[-1]]).rstrip())
        if k == 0:
            out.append("-" * len(out[0]))
    return "\n".join(out)


def profile_text(profile: dict) -> str:
    lines = [f"Profile: {profile['what']}"]
    t = profile["timings_under_profile"]
    lines.append("  under profile: " + ", ".join(f"{k} {fmt_s(v)}" for k, v in t.items()))
    titles = (("top_cumulative", "top 10 cumulative"), ("top_own", "top 10 own time"),
              ("breakdown", "where run_spec's time goes (cumulative, sketchimo_cli)"))
    for key, title in titles:
        lines.append(f"  {title}:")
        lines.append(f"    {'cumul':>9}  {'own':>9}  {'calls':>7}  function")
        for e in profile[key]:
            lines.append(f"    {fmt_s(e['cumulative_s']):>9}  {fmt_s(e['own_s']):>9}  "
                         f"{e['calls']:>7}  {e['function']}")
    return "\n".join(lines)


def _git(*args: str) -> str | None:
    try:
        proc = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                              timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict[str, Any]:
    """What the figures were measured on."""
    import casadi
    import scipy

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    try:
        version = metadata.version("sketchimo-cli")
    except metadata.PackageNotFoundError:
        version = None
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "python_implementation": platform.python_implementation(),
        "numpy": np.__version__, "scipy": scipy.__version__, "casadi": casadi.__version__,
        "sketchimo_cli": version,
        "git_commit": _git("rev-parse", "HEAD"),
        "git_dirty": None if status is None else bool(status),
        "platform": platform.platform(), "machine": platform.machine(),
        "cpu_model": _cpu_model(), "cpu_count": os.cpu_count(), "cpus_usable": usable,
        "loadavg_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "c_compiler": shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc"),
        "SKETCHIMO_JIT": os.environ.get("SKETCHIMO_JIT", "1"),
        "thread_env": {k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                  "MKL_NUM_THREADS") if k in os.environ},
    }


# --------------------------------------------------------------------------- main

def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="timed runs of in-process "
                        "measurements and of issue 16's fresh-process targets, after one "
                        "warm-up (default 7)")
    parser.add_argument("--sub-runs", type=int, default=5, help="timed runs of fresh-process "
                        "measurements: CLI, batch (default 5)")
    parser.add_argument("--cold-runs", type=int, default=3, help="runs with an empty kernel "
                        "cache (default 3)")
    parser.add_argument("--quick", action="store_true", help="3 / 2 / 1 runs: a smoke test, "
                        "not figures to quote")
    parser.add_argument("-o", "--output", type=Path, default=RESULTS / "bench.json")
    parser.add_argument("--child-solve", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--child-batch", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.quick:
        args.runs, args.sub_runs, args.cold_runs = 3, 2, 1
    if min(args.runs, args.sub_runs, args.cold_runs) < 1:
        parser.error("run counts must be >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.child_solve is not None:
        child_solve(args.child_solve)
        return 0
    if args.child_batch is not None:
        child_batch(args.child_batch[0], args.child_batch[1])
        return 0

    start = time.perf_counter()
    machine = machine_info()
    rows: list[Row] = []
    notes: list[str] = []
    profile: dict = {}
    if not SHARED.is_dir():
        notes.append(f"{SHARED} is absent: the real-clip rows are skipped and the solve rows "
                     "use the sample walk looped x3")
    with tempfile.TemporaryDirectory(prefix="sketchimo-bench-") as tmp_name:
        tmp = Path(tmp_name)
        rows += bench_parse_fk(args.runs)
        clip = solve_clip()
        notes.append(f"60/600-frame solves: {clip.label}, chain {list(CHAIN)}, target "
                     f"joint_path {TARGET_JOINT}, stroke from {TURN[0]} turned {TURN[2]:g} deg "
                     f"about local {TURN[1]}, camera framing_camera(side, distance=2.5)")
        rows += bench_line_solve(clip, 60, args.runs, args.cold_runs)
        rows += bench_line_solve(clip, 600, args.runs, args.cold_runs, profile)
        rows += bench_body_line(args.runs)
        rows += bench_conditioning(args.runs)
        rows.append(bench_import(args.sub_runs))
        rows += bench_cli("wave_hand_path.yaml", "wave.bvh", "solve", args.sub_runs,
                          args.cold_runs, tmp)
        rows += bench_brush("walk_hand_retime.yaml", "walk.bvh", args.runs)
        rows += bench_cli("walk_hand_retime.yaml", "walk.bvh", "brushes", args.sub_runs, 0, tmp)
        rows += bench_brush("wave_hand_smooth.yaml", "wave.bvh", args.runs)
        rows += bench_cli("wave_hand_smooth.yaml", "wave.bvh", "brushes", args.sub_runs, 0, tmp)
        rows += bench_targets(args.runs)  # (7: the medians) before the Dask cluster
        batch_rows, batch = bench_batch(args.sub_runs, tmp)
        rows += batch_rows
        dask_rows, batch["dask"] = bench_dask(args.sub_runs, tmp)
        rows += dask_rows
    total = time.perf_counter() - start
    machine["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    over = [r for r in rows if r.ratio is not None and r.ratio > 1]

    print(f"sketchimo bench  {machine['date']}  python {machine['python']}  numpy "
          f"{machine['numpy']}  casadi {machine['casadi']}  cpus {machine['cpus_usable']}/"
          f"{machine['cpu_count']}  load {machine['loadavg_start']}")
    print("median and min of the timed runs (after a warm-up); med/target <= 1 meets the "
          "target; load = 1-min load average when the row finished\n")
    print(table(rows))
    print(f"\nbatch: {batch['jobs']} jobs; jobs/s jobs=1 {batch['jobs_per_s']['1']:.2f}, "
          f"jobs=2 {batch['jobs_per_s']['2']:.2f} (speed-up x"
          f"{batch['speedup_jobs2_over_jobs1']:.2f}); warm in-process jobs=1 "
          f"{batch['jobs_per_s']['1_warm_in_process']:.2f}")
    if batch.get("dask"):
        d = batch["dask"]
        print(f"dask: {d['jobs']} jobs; --scheduler local:2 takes "
              f"{d['dask_local2_over_pool_jobs2']:.2f}x the time of --jobs 2 (a running cluster "
              f"{d['running_cluster_over_pool_jobs2']:.2f}x); jobs/s "
              + ", ".join(f"{k} {v:.2f}" for k, v in d["jobs_per_s"].items()))
    for note in notes:
        print(f"note: {note}")
    if over:
        print("\nover target: " + "; ".join(f"{r.name} {fmt_s(r.median)} ({r.ratio:.2f}x)"
                                            for r in over))
    if profile:
        print("\n" + profile_text(profile))

    document = {"sketchimo_bench": BENCH_VERSION, "machine": machine,
                "settings": {"runs": args.runs, "sub_runs": args.sub_runs,
                             "cold_runs": args.cold_runs, "warmup": 1,
                             "shared_clips": str(SHARED) if SHARED.is_dir() else None},
                "rows": [r.to_dict() for r in rows], "batch": batch, "profile": profile,
                "notes": notes, "over_target": [r.name for r in over], "total_s": total}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.output, json.dumps(document, indent=2) + "\n")
    out = args.output.resolve()
    shown = out.relative_to(ROOT) if out.is_relative_to(ROOT) else out
    print(f"\nwrote {shown}  ({total:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
