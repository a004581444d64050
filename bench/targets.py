"""Issue 16's targets, measured in fresh processes of any sketchimo install (`make bench`
runs them on this tree and prints the figures of the code before issue 16 beside them).

    .venv/bin/python bench/targets.py [--runs 7] [--python OTHER/.venv/bin/python] [-o OUT]

With --python the same measurements run on another install (its interpreter and its
`sketchimo` script next to it): that is how bench/baseline_issue16.json, the figures of
the code before issue 16, was measured. Only APIs both have are used (read_bvh, FK,
parse_spec, run_spec, framing_camera, synthetic_stroke, the CLI).

Cases (the clips come from ../shared/mocap; rows skip without them):
  help           `sketchimo --help` wall
  parse_fk       read_bvh + forward_kinematics of cmu_01_01.bvh (2752 frames, 31 joints): the
                 first call in a fresh process, after the imports (numpy and the reader),
                 as pybvh's parse + FK figure is; the child's CPU seconds and import seconds
                 are recorded beside it
  ik_fit_60/600  IK + fit of a hand-path line edit (LeftShoulder..LeftHand, 10 deg turn of
                 LeftArm) over 60 / 600 frames of lafan1_push1_subject2.bvh (22 joints); the
                 60-frame camera frames the pose at t_c from 2.5 heights at the side, the
                 600-frame one looks at the range's mean joint position from 5 heights in
                 front, so that all 600 frames are in the image (see bench/README.md)
  ik_fit_75j     the same kind of edit (Spine..LeftHand) over 600 frames of a 75-joint
                 skeleton: mixamo_Walk-In-Circle.bvh (65 joints) with a 10-joint chain added
  edit_60/600    `sketchimo edit` wall of the 60 / 600-frame edits (kernel cache warm)
  first_edit     `sketchimo edit` wall of an elephant-trunk edit (BN_Nose_01..06) with an
                 empty kernel cache: the first edit on a never-seen layout
  batch          32 jobs (the example specs on their clips, repeated) with `sketchimo batch
                 --jobs 1` and `--jobs 2`; the speed-up is jobs1 / jobs2. These jobs are
                 small (sample clips of 150-300 frames, ~45 ms a job)
  batch_real     the same with 32 real-clip jobs: the ik_fit_60 and ik_fit_600 edits in
                 turn on lafan1_push1_subject2.bvh (2 MB; ~90 and ~250 ms a job)
Each figure is the median of --runs fresh processes (one untimed warm-up first), with the
1-minute load average beside it. The measured install's package is byte-compiled first
(python -m compileall), as pip leaves an installed package: this machine's environment sets
PYTHONDONTWRITEBYTECODE=1, under which every process would compile the package's ~60
modules from source again (60-90 ms of each CLI run that no installed copy pays).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "mocap"
EXAMPLES = ROOT / "stroke_specs" / "examples"
SAMPLES = ROOT / "sample_motions"

TARGETS = {"help": 0.15, "parse_fk": 0.070, "ik_fit_60": 0.010, "ik_fit_600": 0.120,
           "ik_fit_75j": 0.300, "edit_60": 0.6, "edit_600": 0.8, "first_edit": 3.0}
BATCH_JOBS = 32
BATCH_SPECS = ("jump_body_line", "jump_hands_average", "walk_arm_swing", "walk_hand_retime",
               "walk_hips_path", "wave_hand_linearize", "wave_hand_path", "wave_hand_smooth",
               "wave_local_arc")   # the examples every version has
BATCH_SPEEDUP_TARGET = 1.8

# (clip, chain, target joint, first frame, frames, t_c, turned joint)
EDITS = {
    "60": ("lafan1_push1_subject2.bvh", ("LeftShoulder", "LeftHand"), "LeftHand", 1270, 60,
           1300, "LeftArm"),
    "600": ("lafan1_push1_subject2.bvh", ("LeftShoulder", "LeftHand"), "LeftHand", 1000, 600,
            1300, "LeftArm"),
    "75j": ("<75 joints>", ("mixamorig7:Spine", "mixamorig7:LeftHand"), "mixamorig7:LeftHand",
            100, 600, 400, "mixamorig7:LeftArm"),
    "trunk": ("truebones_elephant_idle1.bvh", ("BN_Nose_01", "BN_Nose_06"), "BN_Nose_06", 40,
              120, 100, "BN_Nose_02"),
}
EXTRA_CHAIN = 10   # joints added to the 65-joint Mixamo clip
# Per edit: the camera (aim, view, distance in skeleton heights). "t_c" frames the pose at
# t_c (framing_camera); "range" looks at the mean joint position over the edit's range. The
# 600-frame edit's character walks out of a camera framed at t_c (190 of 600 frames outside
# the 1920 x 1080 image, a path 4473 px wide): no stroke a user could draw.
CAMERAS = {"60": ("t_c", "side", 2.5), "600": ("range", "front", 5.0),
           "75j": ("t_c", "side", 2.5), "trunk": ("t_c", "side", 2.5)}


IMPORT_START = time.perf_counter()   # before the child imports the package


def load1() -> float:
    return os.getloadavg()[0]


# --------------------------------------------------------------------------- child side

def seventy_five_joint_clip(folder: Path) -> Path:
    """mixamo_Walk-In-Circle.bvh with a 10-joint chain under its root (zero rotations): a
    75-joint skeleton with real motion on the other 65."""
    path = folder / "mixamo_75_joints.bvh"
    if path.exists():
        return path
    lines = (SHARED / "mixamo_Walk-In-Circle.bvh").read_text().splitlines()
    motion_at = lines.index("MOTION")
    close = max(i for i in range(motion_at) if lines[i].strip() == "}")
    chain = []
    for k in range(EXTRA_CHAIN):
        pad = "\t" * (k + 1)
        chain += [f"{pad}JOINT Extra_{k + 1:02d}", f"{pad}{{", f"{pad}\tOFFSET 0 4 0",
                  f"{pad}\tCHANNELS 3 Zrotation Xrotation Yrotation"]
    pad = "\t" * (EXTRA_CHAIN + 1)
    chain += [f"{pad}End Site", f"{pad}{{", f"{pad}\tOFFSET 0 4 0", f"{pad}}}"]
    chain += [f"{chr(9) * (k + 1)}}}" for k in reversed(range(EXTRA_CHAIN))]
    zeros = " 0" * (3 * EXTRA_CHAIN)
    data = [line + zeros if line.strip() else line for line in lines[motion_at + 3:]]
    path.write_text("\n".join(lines[:close] + chain + lines[close:motion_at + 3] + data)
                    + "\n")
    return path


def edit_camera(motion, edit: tuple, aim: str, view: str, distance: float,
                framing_camera) -> dict:
    """The edit's camera in spec form (see CAMERAS)."""
    _, _, _, first, frames, t_c, _ = edit
    camera = framing_camera(motion, t_c, view, distance=distance)
    if aim == "t_c":
        return camera
    import numpy as np

    from sketchimo_cli.motion.kinematics import forward_kinematics

    centre = forward_kinematics(motion.skeleton, motion.values[first:first + frames])[0] \
        .reshape(-1, 3).mean(axis=0)
    away = np.array(camera["position"]) - np.array(camera["look_at"])
    return {**camera, "look_at": [round(float(v), 3) for v in centre],
            "position": [round(float(v), 3) for v in centre + away]}


def spec_text(motion, edit: tuple, name: str) -> str:
    """A reachable line-brush joint-path edit (the stroke the turned chain would draw)."""
    import yaml

    from sketchimo_cli.pipeline import run_spec
    from sketchimo_cli.spec.schema import parse_spec

    try:   # older installs keep the helpers in the package, matching their API
        from sketchimo_cli.sketch.synthetic import framing_camera, synthetic_stroke
    except ImportError:   # the test helpers' home since they left the package
        sys.path.insert(0, str(ROOT))  # (not part of the package)
        from tests.synthetic import framing_camera, synthetic_stroke

    _, chain, target, first, frames, t_c, turned = edit
    camera = edit_camera(motion, edit, *CAMERAS[name], framing_camera)

    def document(stroke) -> str:
        return yaml.safe_dump({"sketchimo": 1, "cameras": {"side": camera}, "edits": [
            {"camera": "side", "frame": t_c, "select": list(chain),
             "target": {"joint_path": target}, "range": [first, first + frames - 1],
             "stroke": stroke}]})

    plan = run_spec(motion, parse_spec(document([[0.0, 0.0], [1.0, 1.0]]), name),
                    solve=False).plans[0]
    stroke = synthetic_stroke(motion, plan, [(turned, (0.0, 0.0, 1.0), 10.0)])
    return document([[float(x), float(y)] for x, y in stroke])


def clip_path(edit: tuple, folder: Path) -> Path:
    return seventy_five_joint_clip(folder) if edit[0] == "<75 joints>" else SHARED / edit[0]


def child(case: str, folder: Path) -> dict:
    """One measurement in this (fresh) process."""
    import sketchimo_cli  # noqa: F401  (the editor's thread settings before numpy loads)
    from sketchimo_cli.motion.bvh import read_bvh
    from sketchimo_cli.motion.kinematics import forward_kinematics

    if case == "parse_fk":
        start, cpu = time.perf_counter(), time.process_time()
        motion = read_bvh(SHARED / "cmu_01_01.bvh")
        forward_kinematics(motion.skeleton, motion.values)
        return {"seconds": time.perf_counter() - start, "cpu_seconds": time.process_time() - cpu,
                "import_seconds": start - IMPORT_START}
    if case == "spec":  # write the spec files the CLI rows use
        for key, edit in EDITS.items():
            motion = read_bvh(clip_path(edit, folder))
            (folder / f"edit_{key}.yaml").write_text(spec_text(motion, edit, key))
        return {}
    from sketchimo_cli.pipeline import run_spec
    from sketchimo_cli.spec.schema import load_spec

    edit = EDITS[case.removeprefix("ik_fit_")]
    motion = read_bvh(clip_path(edit, folder))
    spec = load_spec(folder / f"edit_{case.removeprefix('ik_fit_')}.yaml")
    run_spec(motion, spec)        # the kernels are built (or loaded) once per process
    out = []
    for _ in range(5):
        t = run_spec(motion, spec).timings[0]
        out.append(t["ik_s"] + t["fit_s"])
    # The same figures in CPU seconds of this process (steadier on a shared machine): the
    # solver's own clock switched to process_time.
    import sketchimo_cli.solve.edit as edit_module

    clock = edit_module.time
    edit_module.time = type("CPUClock", (), {"perf_counter": staticmethod(time.process_time)})
    try:
        cpu = []
        for _ in range(5):
            t = run_spec(motion, spec).timings[0]
            cpu.append(t["ik_s"] + t["fit_s"])
    finally:
        edit_module.time = clock
    return {"seconds": statistics.median(out), "cpu_seconds": statistics.median(cpu)}


# --------------------------------------------------------------------------- parent side

CPU: list[float] = []   # CPU seconds (user + system) of each timed child, in order


def timed(cmd: list[str], env: dict | None = None, cwd: Path = ROOT,
          codes: tuple[int, ...] = (0, 3)) -> tuple[float, str]:
    """Wall seconds and stdout of a child; its CPU seconds go to CPU (the machine is shared:
    CPU time is the steadier figure under load)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    if proc.returncode not in codes:
        raise RuntimeError(f"{cmd} failed ({proc.returncode}): {proc.stderr[-1500:]}")
    settle(env)
    return wall, proc.stdout


def settle(env: dict | None, timeout: float = 300.0) -> None:
    """Wait for the background kernel compiles a child left running (their `.building`
    locks in its kernel cache; one older than 10 minutes is a dead compiler's), so they do
    not load the machine under the next measurement (7 first edits left 7 gcc builds under
    the batch rows)."""
    env = os.environ if env is None else env
    cache = Path(env.get("SKETCHIMO_CACHE") or Path(env.get("XDG_CACHE_HOME")
                                                     or Path.home() / ".cache") / "sketchimo")
    end = time.monotonic() + timeout
    while time.monotonic() < end and _building(cache):
        time.sleep(0.1)


def _building(cache: Path) -> bool:
    for lock in cache.rglob("*.building"):
        with contextlib.suppress(OSError):  # (a build that has just ended)
            if time.time() - lock.stat().st_mtime < 600:
                return True
    return False


def compile_package(python: str) -> None:
    """Byte-compile the install's package, as pip does for an installed one (see the module
    docstring: PYTHONDONTWRITEBYTECODE would otherwise recompile it in every process)."""
    where = subprocess.run([python, "-c", "import os, sketchimo_cli; print(os.path.dirname("
                            "sketchimo_cli.__file__))"], capture_output=True, text=True,
                           check=True).stdout.strip()
    subprocess.run([python, "-m", "compileall", "-q", where], check=True)


def measure(python: str, runs: int, log=print, only: list[str] | None = None) -> dict:
    """Every case (or `only` these) with `python` and the sketchimo script beside it;
    figures in seconds."""
    cli = [str(Path(python).with_name("sketchimo"))]
    here = [python, str(Path(__file__).resolve())]
    results: dict[str, dict] = {}

    def want(name: str) -> bool:
        return only is None or name in only

    def record(name: str, samples: list[float], cpu: bool = True) -> None:
        results[name] = {"median": statistics.median(samples), "min": min(samples),
                         "runs": len(samples), "load": load1(), "samples": samples}
        if cpu:   # the CLI rows: wall and CPU of the same runs
            results[name]["cpu_median"] = statistics.median(CPU[-len(samples):])
        log(f"[targets] {name}: {statistics.median(samples):.4f} s (load {load1():.1f})")

    compile_package(python)
    with tempfile.TemporaryDirectory(prefix="sketchimo-targets-") as tmp:
        folder = Path(tmp)
        if want("help"):
            record("help", [timed(cli + ["--help"])[0] for _ in range(runs + 1)][1:])
        if not SHARED.is_dir():
            return results
        timed(here + ["--child", "spec", str(folder)])
        if want("parse_fk"):
            outs = [json.loads(timed(here + ["--child", "parse_fk", str(folder)])[1])
                    for _ in range(runs + 1)][1:]
            record("parse_fk", [o["seconds"] for o in outs], cpu=False)
            for key in ("cpu_seconds", "import_seconds"):   # not in older figures
                if all(key in o for o in outs):
                    results["parse_fk"][key.replace("seconds", "median")] = \
                        statistics.median(o[key] for o in outs)
        for case in [c for c in ("ik_fit_60", "ik_fit_600", "ik_fit_75j") if want(c)]:
            outs = [json.loads(timed(here + ["--child", case, str(folder)])[1])
                    for _ in range(runs + 1)][1:]
            record(case, [o["seconds"] for o in outs], cpu=False)
            results[case]["cpu_median"] = statistics.median(o["cpu_seconds"] for o in outs)
        for key in [k for k in ("60", "600") if want(f"edit_{k}")]:
            cmd = cli + ["edit", str(clip_path(EDITS[key], folder)),
                         str(folder / f"edit_{key}.yaml"), "-o", str(folder / "out.bvh"),
                         "--report", str(folder / "out.json")]
            record(f"edit_{key}", [timed(cmd)[0] for _ in range(runs + 1)][1:])
        first = []
        for k in range(runs if want("first_edit") else 0):  # each cache empty: no warm-up
            cache = folder / f"cache{k}"
            cmd = cli + ["edit", str(clip_path(EDITS["trunk"], folder)),
                         str(folder / "edit_trunk.yaml"), "-o", str(folder / "trunk.bvh")]
            first.append(timed(cmd, dict(os.environ, SKETCHIMO_CACHE=str(cache)))[0])
        if first:
            record("first_edit", first)
        specs = [EXAMPLES / f"{name}.yaml" for name in BATCH_SPECS]
        if want("batch"):
            batch_rows("", [(SAMPLES / f"{s.stem.split('_')[0]}.bvh", s)
                            for s in specs], folder, cli, runs, record, results)
        if want("batch_real"):
            clip = clip_path(EDITS["60"], folder)
            batch_rows("_real", [(clip, folder / "edit_60.yaml"), (clip, folder /
                                 "edit_600.yaml")], folder, cli, runs, record, results)
    return results


def batch_rows(suffix: str, kinds: list[tuple[Path, Path]], folder: Path, cli: list[str],
               runs: int, record, results: dict) -> None:
    """BATCH_JOBS jobs (the kinds repeated in turn) with `--jobs 1` and `--jobs 2`,
    interleaved so that noise hits both alike: batch_jobs1/2 and batch_speedup + suffix."""
    manifest = folder / f"batch{suffix}.yaml"
    jobs = [{"clip": str(clip), "spec": str(spec), "output": str(folder / f"job{i}.bvh")}
            for i, (clip, spec) in enumerate(kinds[i % len(kinds)] for i in range(BATCH_JOBS))]
    manifest.write_text(json.dumps({"sketchimo_batch": 1, "jobs": jobs}))
    walls: dict[int, list[float]] = {1: [], 2: []}
    for k in range(runs + 1):
        for n in (1, 2):
            wall = timed(cli + ["batch", str(manifest), "--jobs", str(n), "-q"],
                         codes=(0, 1))[0]
            if k:
                walls[n].append(wall)
    record(f"batch{suffix}_jobs1", walls[1], cpu=False)
    record(f"batch{suffix}_jobs2", walls[2], cpu=False)
    results[f"batch{suffix}_speedup"] = {"median": statistics.median(walls[1])
                                         / statistics.median(walls[2]), "load": load1()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--python", default=sys.executable,
                        help="the interpreter of the install to measure (default: this one)")
    parser.add_argument("-o", "--output", type=Path, default=None)
    parser.add_argument("--only", nargs="*", default=None,
                        help="measure only these cases: help parse_fk ik_fit_60 ik_fit_600 "
                        "ik_fit_75j edit_60 edit_600 first_edit batch batch_real")
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child[0], Path(args.child[1]))))
        return 0
    results = measure(args.python, args.runs, log=lambda m: print(m, file=sys.stderr),
                      only=args.only)
    text = json.dumps({"python": args.python, "date": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                                    time.gmtime()),
                       "runs": args.runs, "results": results}, indent=2) + "\n"
    if args.output:
        args.output.write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
