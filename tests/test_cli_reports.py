"""The CLI's report and regression surface: diff, edit --check, --dry-run, --html, --svg-dir,
batch over many jobs with a broken one, and byte-identical runs."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from sketchimo_cli.cli import main

from .conftest import ROOT, SAMPLES

EXAMPLES = sorted((ROOT / "stroke_specs" / "examples").glob("*.yaml"))
SKETCHIMO = [sys.executable, "-m", "sketchimo_cli.cli"]


def clip_of(spec: Path) -> Path:
    return ROOT / re.search(r"sample_motions/[\w.-]+\.bvh", spec.read_text()).group(0)


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def edited(tmp_path_factory):
    """One real edit with every output: BVH, report, HTML, SVGs."""
    out = tmp_path_factory.mktemp("edited")
    spec = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
    result = run("edit", clip_of(spec), spec, "-o", out / "o.bvh", "--report", out / "r.json",
                 "--html", out / "r.html", "--svg-dir", out, "-q")
    assert result.exit_code == 0, result.output
    return out


def test_diff_exit_codes(edited):
    wave = SAMPLES / "wave.bvh"
    same = run("diff", wave, wave)
    assert same.exit_code == 0 and "within tolerance" in same.output
    over = run("diff", wave, edited / "o.bvh", "--tol", "0.1", "--json")
    assert over.exit_code == 1
    result = json.loads(over.output)
    assert not result["within_tolerance"] and result["worst"]["joint"].startswith("RightHand")
    within = run("diff", wave, edited / "o.bvh", "--tol", "100")
    assert within.exit_code == 0
    other = run("diff", wave, SAMPLES / "walk.bvh")
    assert other.exit_code == 2 and "not comparable" in other.output
    assert "240 frames" in other.output and "300" in other.output


def test_diff_quiet_says_it_by_the_exit_code_alone(edited):
    wave = SAMPLES / "wave.bvh"
    for args, code in [((wave, wave), 0), ((wave, edited / "o.bvh", "--tol", "0.1"), 1),
                       ((wave, edited / "o.bvh", "--tol", "0.1", "--json"), 1)]:
        result = CliRunner().invoke(main, ["diff", *map(str, args), "-q"])
        assert result.exit_code == code and result.stdout == result.stderr == "", args
    other = CliRunner().invoke(main, ["diff", str(wave), str(SAMPLES / "walk.bvh"), "-q",
                                      "--json"])
    assert other.exit_code == 2 and other.stdout == ""
    assert other.stderr.startswith("sketchimo: error: ") and "not comparable" in other.stderr


def test_edit_check_against_golden(tmp_path, edited):
    spec = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
    ok = run("edit", clip_of(spec), spec, "-o", tmp_path / "a.bvh", "--check",
             edited / "o.bvh", "--tol", "1e-6", "-q")
    assert ok.exit_code == 0, ok.output
    regression = run("edit", clip_of(spec), spec, "-o", tmp_path / "b.bvh", "--check",
                     SAMPLES / "wave.bvh", "--tol", "0.1", "--report", tmp_path / "b.json",
                     "-q")
    assert regression.exit_code == 1
    assert json.loads((tmp_path / "b.json").read_text())["check"]["within_tolerance"] is False
    missing_tol = run("edit", clip_of(spec), spec, "-o", tmp_path / "c.bvh", "--check",
                      SAMPLES / "wave.bvh")
    assert missing_tol.exit_code == 2 and not (tmp_path / "c.bvh").exists()


def test_dry_run_writes_nothing(tmp_path):
    spec = ROOT / "stroke_specs" / "examples" / "jump_body_line.yaml"
    result = run("edit", clip_of(spec), spec, "-o", tmp_path / "o.bvh", "--report",
                 tmp_path / "r.json", "--dry-run")
    assert result.exit_code == 0, result.output
    assert list(tmp_path.iterdir()) == []
    bad = tmp_path / "bad.yaml"
    bad.write_text(spec.read_text().replace("select: [Spine, Head]", "select: [Spine, Haed]"))
    result = run("edit", clip_of(spec), bad, "--dry-run")
    assert result.exit_code == 2 and "did you mean 'Head'" in result.output


def test_html_is_self_contained_and_svgs_written(edited):
    html = (edited / "r.html").read_text()
    assert "<svg" in html and "wave_hand_path.yaml" in html
    assert not re.search(r"(src|href)=\"(https?:)?//", html)
    assert "http://" not in html.replace("http://www.w3.org/2000/svg", "")
    svg = (edited / "edit-0.svg").read_text()
    assert svg.startswith("<svg") and "stroke" in svg


def test_report_has_sha256_versions_and_timings_under_one_key(edited):
    report = json.loads((edited / "r.json").read_text())
    assert report["schema_version"] == 1 and report["tool"]["name"] == "sketchimo"
    assert len(report["inputs"]["clip_sha256"]) == 64
    timing_keys = [k for k in _all_keys(report) if k.split(".")[-1].endswith("_s")]
    assert timing_keys and all(k.startswith("timings") for k in timing_keys)


def _all_keys(node, prefix=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield f"{prefix}{k}"
            yield from _all_keys(v, f"{prefix}{k}.")
    elif isinstance(node, list):
        for item in node:
            yield from _all_keys(item, prefix)


def test_demo_twice_is_byte_identical(tmp_path):
    """`make demo`'s edit, run twice from the command line: identical BVH and report."""
    spec = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
    outputs = []
    for k in range(2):
        bvh, rep = tmp_path / f"o{k}.bvh", tmp_path / f"r{k}.json"
        subprocess.run(SKETCHIMO + ["edit", str(clip_of(spec)), str(spec), "-o", str(bvh),
                                    "--report", str(rep), "-q"], check=True, cwd=ROOT)
        report = json.loads(rep.read_text())
        report.pop("timings")
        report.pop("output")
        outputs.append((bvh.read_bytes(), json.dumps(report, sort_keys=True)))
    assert outputs[0] == outputs[1]


def test_batch_of_twelve_jobs_with_a_broken_one(tmp_path):
    """>= 12 jobs (sample motions x example specs), --jobs 2, one deliberately broken job:
    a correct summary, exit 1, the broken job writes nothing, the others are all written."""
    jobs = []
    for spec in EXAMPLES:
        name = spec.stem
        shutil.copy(spec, tmp_path / f"{name}.yaml")
        jobs.append({"clip": str(clip_of(spec)), "spec": f"{name}.yaml",
                     "output": f"out/{name}.bvh", "report": f"out/{name}.json"})
    while len(jobs) < 12:  # the same specs again, into other outputs
        again = dict(jobs[len(jobs) % len(EXAMPLES)])
        again["output"] = again["output"].replace(".bvh", f"-{len(jobs)}.bvh")
        again["report"] = again["report"].replace(".json", f"-{len(jobs)}.json")
        jobs.append(again)
    broken = tmp_path / "broken.yaml"
    broken.write_text(EXAMPLES[0].read_text().replace("frame: ", "frame: 9999 #", 1))
    jobs.append({"clip": jobs[0]["clip"], "spec": "broken.yaml", "output": "out/broken.bvh"})
    (tmp_path / "out").mkdir()
    manifest = tmp_path / "batch.yaml"
    manifest.write_text(yaml.safe_dump({"sketchimo_batch": 1, "max_residual_px": 100,
                                        "jobs": jobs}))
    proc = subprocess.run(SKETCHIMO + ["batch", str(manifest), "--jobs", "2", "--keep-going"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 1, proc.stderr
    summary = json.loads(proc.stdout)
    statuses = [job["status"] for job in summary["jobs"]]
    assert len(statuses) == len(jobs) >= 13
    assert statuses[-1] == "error" and statuses[:-1] == ["ok"] * (len(jobs) - 1)
    assert not (tmp_path / "out" / "broken.bvh").exists()
    for job in jobs[:-1]:
        assert (tmp_path / job["output"]).is_file()
    assert "error" in proc.stderr  # the summary table names the failed job


REGRESSION = sorted((ROOT / "tests" / "specs").glob("*.yaml"))


def _regression_clip(spec: Path) -> Path:
    return ROOT.parent / "shared" / "mocap" / re.search(r"shared/mocap/([\w.-]+\.bvh)",
                                                        spec.read_text()).group(1)


@pytest.mark.parametrize("spec", [pytest.param(p, id=p.stem) for p in EXAMPLES + REGRESSION])
def test_space_runs_on_every_example_and_real_clip_spec(tmp_path, spec):
    clip = clip_of(spec) if spec in EXAMPLES else _regression_clip(spec)
    if not clip.is_file():
        pytest.skip(f"real clip not available: {clip} is absent")
    out, svg = tmp_path / "space.json", tmp_path / "space.svg"
    result = run("space", clip, spec, "-o", out, "--svg", svg)
    assert result.exit_code == 0, result.output
    spaces = json.loads(out.read_text())
    assert [s["edit"] for s in spaces] == list(range(len(spaces))) and spaces
    for space in spaces:
        chosen = space["candidates"][space["chosen"]]
        assert len(space["correspondence"]) == len(chosen["points_px"])
        first, last = space["range"]
        assert first <= space["frame"] <= last
        if space["brush"] != "line":
            assert len(space["brushed"]) == len(chosen["points_px"]) and any(space["brushed"])
    assert svg.read_text().startswith("<svg")


def test_space_of_a_later_edit_is_built_on_the_earlier_edits_result(tmp_path):
    """`space` shows edit 1 as `edit` would plan it: on the motion edit 0 leaves."""
    first = ROOT / "stroke_specs" / "examples" / "walk_hips_path.yaml"
    doc = yaml.safe_load(first.read_text())
    second = dict(doc["edits"][0], frame=160, range=[140, 175])
    doc["edits"].append(second)
    spec = tmp_path / "two.yaml"
    spec.write_text(yaml.safe_dump(doc))
    alone = tmp_path / "alone.yaml"
    alone.write_text(yaml.safe_dump(dict(doc, edits=[second])))
    clip = SAMPLES / "walk.bvh"
    both = run("space", clip, spec, "--edit", "1", "-o", tmp_path / "b.json")
    single = run("space", clip, alone, "-o", tmp_path / "s.json")
    assert both.exit_code == 0 and single.exit_code == 0, both.output + single.output
    after = json.loads((tmp_path / "b.json").read_text())[0]
    before = json.loads((tmp_path / "s.json").read_text())[0]
    moved = [abs(a[1] - b[1]) for a, b in zip(after["candidates"][0]["points_px"],
                                             before["candidates"][0]["points_px"])]
    assert max(moved) > 1.0  # edit 0 lowered the hips under edit 1's frames


def _plain(html: str) -> str:
    """The page's text as a reader sees it (tags dropped, white space collapsed)."""
    text = re.sub(r"<script>.*?</script>|<style>.*?</style>", " ", html, flags=re.S)
    return " ".join(re.sub(r"<[^>]+>", " ", text).replace("&lt;", "<")
                    .replace("&gt;", ">").split())


def test_html_and_svg_judge_the_edit_as_its_exit_code_does(tmp_path):
    """Issue 10 judge, bug 3: the HTML verdict re-read the largest per-vertex residual
    against the limit. The walk's arm swing leaves 3.0 px at its eased ends while its gated
    Hausdorff distance is 0.9 px: at --max-residual-px 2 it exits 0, and the page, picture
    and status line all say pass, naming the Hausdorff distance."""
    spec = ROOT / "stroke_specs" / "examples" / "walk_arm_swing.yaml"
    result = run("edit", clip_of(spec), spec, "-o", tmp_path / "o.bvh", "--report",
                 tmp_path / "r.json", "--html", tmp_path / "r.html", "--svg-dir", tmp_path,
                 "--max-residual-px", "2")
    assert result.exit_code == 0, result.output
    edit = json.loads((tmp_path / "r.json").read_text())["edits"][0]
    assert edit["residual_px"]["after"]["max"] > 2.0 >= edit["gate"]["value"], edit["gate"]
    assert edit["gate"]["figure"] == "shape_px.hausdorff" and "worst" not in edit["gate"]
    text = _plain((tmp_path / "r.html").read_text())
    assert "1 edit, 0 failing" in text and "exit 0" in text and "FAIL" not in text
    assert re.search(r"gate: Hausdorff distance \d\.\d\d px <= 2 px", text)
    svg = _plain((tmp_path / "edit-0.svg").read_text())
    assert "gate: Hausdorff distance" in svg and "stroke as drawn" in svg
    assert "conditioned stroke" in svg
    assert re.search(r"gate Hausdorff distance \d\.\d\d px <= 2 px, ok", result.stderr)


def test_a_missed_stroke_names_where_it_is_worst(tmp_path):
    """Exit 3: the warning and the status line name the gated figure and where the miss is
    worst (the frames of the path), in one line each; the report's gate says the same."""
    spec = ROOT / "stroke_specs" / "examples" / "walk_arm_swing.yaml"
    result = run("edit", clip_of(spec), spec, "-o", tmp_path / "o.bvh", "--report",
                 tmp_path / "r.json", "--html", tmp_path / "r.html",
                 "--max-residual-px", "0.3")
    assert result.exit_code == 3, result.output
    gate = json.loads((tmp_path / "r.json").read_text())["edits"][0]["gate"]
    worst = gate["worst"]
    assert worst["joint"] is None and worst["frames"][0] <= worst["frame"] <= worst["frames"][1]
    where = f"worst at frame {worst['frame']}"
    lines = result.stderr.splitlines()
    assert any(line.startswith("sketchimo: warning: edits[0]: stroke not reached: Hausdorff "
                               "distance") and where in line for line in lines), lines
    assert any(line.startswith("sketchimo: residual over limit: edit 0:") and where in line
               for line in lines), lines
    text = _plain((tmp_path / "r.html").read_text())
    assert "1 edit, 1 failing" in text and "exit 3" in text and where in text


def test_validate_takes_the_clip_as_edit_does(tmp_path):
    """`validate CLIP SPEC` (edit's order) and `validate SPEC CLIP` check against the clip as
    `validate SPEC --motion CLIP` does (it was "Got unexpected extra argument")."""
    spec = ROOT / "stroke_specs" / "examples" / "walk_arm_swing.yaml"
    doc = yaml.safe_load(spec.read_text())
    doc["edits"][0].update(frame=5000, range=[4990, 5010])
    late = tmp_path / "late.yaml"
    late.write_text(yaml.safe_dump(doc))
    clip = clip_of(spec)
    assert run("validate", late).exit_code == 0  # only the clip can tell
    for args in ([clip, spec], [spec, clip], [spec, "--motion", clip]):
        ok = run("validate", *args)
        assert ok.exit_code == 0 and "valid" in ok.stdout, ok.output
    for args in ([clip, late], [late, clip], [late, "--motion", clip]):
        bad = run("validate", *args)
        assert bad.exit_code == 2 and "outside the clip" in bad.stderr, bad.output
    twice = run("validate", spec, clip, "--motion", clip)
    assert twice.exit_code == 2 and "give the clip once" in twice.stderr
