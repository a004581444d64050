"""Screenshots of the HTML report for the README: a body-line, a root-path, a re-timing and a
two-edit report of the sample motions, taken with Playwright driving the system's Chromium.

Run: .venv/bin/python docs/make_screenshots.py   (writes docs/report_NAME.png)
The browser tests (tests/test_report_browser.py) take the same screenshots into their
temporary folder. Chromium: `apt-get install -y chromium` (or SKETCHIMO_CHROMIUM=/path).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "stroke_specs" / "examples"
SAMPLES = ROOT / "sample_motions"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--no-first-run"]

# name -> (sample clip, spec); "two_edits" is built by two_edit_spec
REPORTS = {
    "body_line": ("jump.bvh", EXAMPLES / "jump_body_line.yaml"),
    "root_path": ("walk.bvh", EXAMPLES / "walk_hips_path.yaml"),
    "retime": ("walk.bvh", EXAMPLES / "walk_hand_retime.yaml"),
    "two_edits": ("wave.bvh", "two_edits"),
}
MAX_HEIGHT = 2600  # px of the page kept in a screenshot (the figures tables below are cut)


def chromium_path() -> str | None:
    """The Chromium to drive: $SKETCHIMO_CHROMIUM, else `chromium` on PATH, else Debian's."""
    for candidate in (os.environ.get("SKETCHIMO_CHROMIUM"), shutil.which("chromium"),
                      "/usr/bin/chromium"):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


def two_edit_spec(path: Path) -> Path:
    """A spec with two edits of the waving clip: the hand raised, then its arc swung about
    the shoulder (solved on the first edit's result)."""
    first = yaml.safe_load((EXAMPLES / "wave_hand_raise.yaml").read_text())
    second = yaml.safe_load((EXAMPLES / "wave_local_arc.yaml").read_text())
    first["cameras"]["front_local"] = second["cameras"]["front"]
    edit = second["edits"][0]
    edit["camera"] = "front_local"
    first["edits"].append(edit)
    path.write_text(yaml.safe_dump(first, sort_keys=False))
    return path


def screenshot(browser, html: Path, png: Path) -> list[str]:
    """A screenshot of a report once its players are shown; returns the console errors."""
    page = browser.new_page(viewport={"width": 1100, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(html.as_uri())
    page.wait_for_selector("div.player:not([hidden])")
    height = min(MAX_HEIGHT, page.evaluate("document.body.scrollHeight"))
    page.screenshot(path=str(png), clip={"x": 0, "y": 0, "width": 1100, "height": height},
                    full_page=True)
    page.close()
    return errors


def main() -> int:
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        print("chromium not found: apt-get install -y chromium", file=sys.stderr)
        return 1
    sketchimo = Path(sys.executable).parent / "sketchimo"
    work = ROOT / "out" / "screenshots"  # relative names, so the pages name no machine path
    work.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=ARGS)
        for name, (clip, spec) in REPORTS.items():
            if spec == "two_edits":
                spec = two_edit_spec(work / "two_edits.yaml")
            html = work / f"{name}.html"
            subprocess.run([str(sketchimo), "edit", f"sample_motions/{clip}",
                            str(Path(spec).relative_to(ROOT)), "-o",
                            str((work / f"{name}.bvh").relative_to(ROOT)), "--html",
                            str(html.relative_to(ROOT)), "-q"], cwd=ROOT, check=False)
            png = ROOT / "docs" / f"report_{name}.png"
            errors = screenshot(browser, html, png)
            print(f"wrote {png.relative_to(ROOT)}" + (f" (console: {errors})" if errors else ""))
        browser.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
