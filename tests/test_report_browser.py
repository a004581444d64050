"""The HTML report in a real browser: Playwright for Python driving Debian's Chromium
(`apt-get install -y chromium`; `executable_path` points at it, so no browser is downloaded).

Checks: the demo report loads with no console errors; play advances the figure; the slider
at frame t draws the edited pose of frame t where `sketchimo positions` of the edited BVH
projects it (within 1 px); a batch index's links resolve. Screenshots of a body-line, a
root-path, a re-timing and a two-edit report are written under the test's temporary folder
(`docs/make_screenshots.py` writes the committed ones in docs/).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "stroke_specs" / "examples"
SAMPLES = ROOT / "sample_motions"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update",
                 "--no-first-run"]

sys.path.insert(0, str(ROOT / "docs"))
from make_screenshots import REPORTS, chromium_path, screenshot, two_edit_spec  # noqa: E402


def _browser_or_skip():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install -e '.[browser]')")
    exe = chromium_path()
    if exe is None:
        pytest.skip("chromium is not installed (apt-get install -y chromium)")
    return sync_playwright, exe


@pytest.fixture(scope="module")
def browser():
    sync_playwright, exe = _browser_or_skip()
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        yield b
        b.close()


def _cli(*args: object) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).parent / "sketchimo"
    return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True,
                          check=False)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The demo edit, as `make demo` runs it."""
    out = tmp_path_factory.mktemp("demo")
    done = _cli("edit", SAMPLES / "wave.bvh", EXAMPLES / "wave_hand_raise.yaml",
                "-o", out / "edited.bvh", "--html", out / "report.html", "-q")
    assert done.returncode == 0, done.stderr
    return out


def _open(browser, path: Path):
    page = browser.new_page(viewport={"width": 1100, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.as_uri())
    page.wait_for_selector("div.player:not([hidden])")
    return page, errors


def _edited_dots(page) -> dict[int, tuple[float, float]]:
    dots = page.eval_on_selector_all(
        "div.player g.view-camera g.pose.edited circle",
        "els => els.filter(e => e.getAttribute('display') !== 'none')"
        ".map(e => [+e.dataset.joint, +e.getAttribute('cx'), +e.getAttribute('cy')])")
    return {j: (x, y) for j, x, y in dots}


def test_demo_report_loads_without_console_errors(browser, demo):
    page, errors = _open(browser, demo / "report.html")
    assert page.locator("div.player").count() == 1
    assert errors == []
    page.close()


def test_play_advances_the_figure(browser, demo):
    page, errors = _open(browser, demo / "report.html")
    start = int(page.get_attribute("div.player", "data-frame"))
    before = _edited_dots(page)
    page.click("div.player button.play")
    page.wait_for_function(f"+document.querySelector('div.player').dataset.frame != {start}",
                           timeout=5000)
    page.click("div.player button.play")  # pause
    assert page.text_content("div.player button.play") == "play"
    assert _edited_dots(page) != before
    assert errors == []
    page.close()


def test_arrow_keys_step_the_frame(browser, demo):
    page, errors = _open(browser, demo / "report.html")
    start = int(page.get_attribute("div.player", "data-frame"))
    page.focus("div.player")
    page.keyboard.press("ArrowRight")
    page.keyboard.press("ArrowRight")
    page.keyboard.press("ArrowLeft")
    assert int(page.get_attribute("div.player", "data-frame")) == start + 1
    assert errors == []
    page.close()


def test_the_rendered_verdict_is_the_exit_codes(browser, tmp_path):
    """The walk's arm swing at --max-residual-px 2: exit 0 on its Hausdorff distance (0.9
    px) although its eased ends leave 3.0 px; the page as rendered says pass and names the
    gated figure (it said FAIL, judging the residual)."""
    done = _cli("edit", SAMPLES / "walk.bvh", EXAMPLES / "walk_arm_swing.yaml",
                "-o", tmp_path / "o.bvh", "--html", tmp_path / "r.html", "-q",
                "--max-residual-px", "2")
    assert done.returncode == 0, done.stderr
    page, errors = _open(browser, tmp_path / "r.html")
    assert page.inner_text("table.summary tbody tr td:last-child") == "PASS"
    assert "0 failing" in page.inner_text("p.verdict")
    assert "Hausdorff distance" in page.inner_text("table.summary tbody td.gate")
    assert "Hausdorff distance" in page.inner_text("p.gate")
    assert errors == []
    page.close()


@pytest.mark.parametrize("frame", [100, 120, 140])
def test_slider_draws_the_edited_pose_where_positions_projects_it(browser, demo, frame):
    from sketchimo_cli.spec.schema import load_spec

    page, _ = _open(browser, demo / "report.html")
    page.eval_on_selector("div.player input.frame",
                          f"s => {{ s.value = {frame}; s.dispatchEvent(new Event('input')); }}")
    assert page.get_attribute("div.player", "data-frame") == str(frame)
    drawn = _edited_dots(page)
    page.close()
    done = _cli("positions", demo / "edited.bvh", "--frames", frame, "-o",
                demo / f"pos{frame}.json")
    assert done.returncode == 0, done.stderr
    pos = json.loads((demo / f"pos{frame}.json").read_text())
    camera = load_spec(EXAMPLES / "wave_hand_raise.yaml").cameras["front"]
    px, _ = camera.project(np.asarray(pos["positions"][0]))
    assert len(drawn) == len(pos["joints"])
    err = max(np.hypot(*(np.asarray(drawn[j]) - px[j])) for j in drawn)
    assert err <= 1.0


def test_batch_index_links_resolve(browser, tmp_path):
    jobs = [{"clip": str(SAMPLES / "wave.bvh"), "spec": str(EXAMPLES / "wave_hand_raise.yaml"),
             "output": "a.bvh"},
            {"clip": str(SAMPLES / "walk.bvh"), "spec": str(EXAMPLES / "walk_hips_path.yaml"),
             "output": "b.bvh"}]
    (tmp_path / "html").mkdir()
    (tmp_path / "m.yaml").write_text(json.dumps({"sketchimo_batch": 1, "html_dir": "html",
                                                 "jobs": jobs}))
    done = _cli("batch", tmp_path / "m.yaml", "-q")
    assert done.returncode == 0, done.stderr
    index = tmp_path / "html" / "index.html"
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(index.as_uri())
    links = page.eval_on_selector_all("a.report", "els => els.map(e => e.href)")
    assert len(links) == 2 and page.locator("td.thumb svg").count() == 2
    for link in links:
        page.goto(link)
        page.wait_for_selector("div.player:not([hidden])")
        assert page.locator("section[id^=edit-]").count() == 1
    assert errors == []
    page.close()


@pytest.mark.parametrize("name", sorted(REPORTS))
def test_screenshots_of_each_kind_of_report(browser, tmp_path, name):
    clip, spec = REPORTS[name]
    if spec == "two_edits":
        spec = two_edit_spec(tmp_path / "two_edits.yaml")
    done = _cli("edit", SAMPLES / clip, spec, "-o", tmp_path / "e.bvh", "--html",
                tmp_path / "r.html", "-q")
    assert done.returncode in (0, 3), done.stderr
    png = tmp_path / f"{name}.png"
    errors = screenshot(browser, tmp_path / "r.html", png)
    assert errors == [] and png.stat().st_size > 20_000
    page = (tmp_path / "r.html").read_text()
    if name == "two_edits":
        assert 'id="result"' in page and "the result of edit 0" in page


def test_committed_screenshots_are_linked_from_the_readme():
    readme = (ROOT / "README.md").read_text()
    for name in REPORTS:
        assert (ROOT / "docs" / f"report_{name}.png").is_file()
        assert f"docs/report_{name}.png" in readme

