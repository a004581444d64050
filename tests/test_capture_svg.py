"""capture svg (issue 12): a `space --svg` drawing template, a stroke drawn on it (a path with
a layer transform and Bezier curves), read back to 0.25 px; plain SVGs over a rendered frame;
bad drawings are one line and write nothing."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from sketchimo_cli.cli import main
from sketchimo_cli.spec.schema import load_spec

from .conftest import ROOT

SVG = "{http://www.w3.org/2000/svg}"
CLIP = ROOT / "sample_motions" / "wave.bvh"
SPEC = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
TOL = 0.25


def run(*args: str, code: int | None = 0):
    result = CliRunner().invoke(main, [str(a) for a in args])
    assert code is None or result.exit_code == code, result.output
    return result


def cubic(p0, p1, p2, p3, n=4001):
    t = np.linspace(0.0, 1.0, n)[:, None]
    p0, p1, p2, p3 = (np.asarray(p, dtype=float) for p in (p0, p1, p2, p3))
    return ((1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t ** 2 * p2
            + t ** 3 * p3)


def affine(points, matrix):
    pts = np.asarray(points, dtype=float)
    return pts @ np.asarray(matrix)[:2, :2].T + np.asarray(matrix)[:2, 2]


def distance_to_polyline(points, poly):
    """Distance of each point to the polyline (n points, m-vertex polyline)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    out = np.empty(len(points))
    for i, p in enumerate(points):
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(
            np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
        out[i] = np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1))
    return out


def hausdorff(poly, dense):
    return max(distance_to_polyline(dense, poly).max(), distance_to_polyline(poly, dense).max())


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    out = tmp_path_factory.mktemp("tpl")
    run("space", CLIP, SPEC, "-o", out / "space.json", "--svg", out / "template.svg")
    return out / "template.svg"


def draw(template_path, out_path, d: str, layer_transform: str, path_transform: str = ""):
    """Add a path to the template's strokes layer, as a script (or Inkscape) would."""
    ET.register_namespace("", SVG[1:-1])
    tree = ET.parse(template_path)
    layer = next(g for g in tree.getroot().iter(f"{SVG}g") if g.get("id") == "strokes")
    layer.set("transform", layer_transform)
    path = ET.SubElement(layer, f"{SVG}path", {"id": "drawn", "d": d, "fill": "none"})
    if path_transform:
        path.set("transform", path_transform)
    tree.write(out_path)


def test_template_carries_metadata(template):
    text = template.read_text()
    meta = json.loads(re.search(r"<sketchimo:template[^>]*>(.*?)</sketchimo:template>",
                                text, re.S).group(1))
    spec = load_spec(SPEC)
    import hashlib
    assert meta["clip_sha256"] == hashlib.sha256(CLIP.read_bytes()).hexdigest()
    assert meta["edit"] == 0 and meta["t_c"] == spec.edits[0].frame == 120
    assert meta["selection"] == ["RightShoulder", "RightHand"]
    assert meta["resolution"] == [1920, 1080]
    cam = spec.cameras["front"]
    np.testing.assert_allclose(meta["camera"]["world_from_camera"], cam.world_from_camera)
    assert meta["camera"]["intrinsics"]["fx"] == pytest.approx(cam.fx)
    assert 'inkscape:label="strokes"' in text


def test_bezier_on_a_transformed_layer_is_read_to_a_quarter_pixel(template, tmp_path):
    drawn = tmp_path / "drawn.svg"
    c1 = [(600, 150), (650, 100), (750, 120), (800, 200)]
    c2 = [(800, 200), (850, 280), (900, 300), (950, 250)]  # written as a smooth 'S'
    draw(template, drawn, "M 600 150 C 650 100 750 120 800 200 S 900 300 950 250",
         "translate(100,50) rotate(10)", "scale(1.1, 0.9)")
    run("capture", "svg", drawn, "-o", tmp_path / "spec.yaml")
    doc = yaml.safe_load((tmp_path / "spec.yaml").read_text())
    stroke = np.array(doc["edits"][0]["stroke"])
    r = np.radians(10)
    layer = np.array([[np.cos(r), -np.sin(r), 100], [np.sin(r), np.cos(r), 50], [0, 0, 1]])
    m = layer @ np.diag([1.1, 0.9, 1.0])
    exact = affine(np.vstack([cubic(*c1), cubic(*c2)]), m)
    assert hausdorff(stroke, exact) <= TOL
    np.testing.assert_allclose(stroke[0], exact[0], atol=1e-3)
    np.testing.assert_allclose(stroke[-1], exact[-1], atol=1e-3)  # drawn order kept
    assert len(stroke) < 400  # flattened, not sampled densely
    spec = load_spec(tmp_path / "spec.yaml")  # a spec the editor reads as it is
    assert spec.edits[0].frame == 120 and spec.cameras["front"].fx == pytest.approx(
        load_spec(SPEC).cameras["front"].fx)
    assert doc["capture"]["tool"] == "svg" and doc["capture"]["template_edit"] == 0


def test_template_stroke_into_base_spec_edits_like_the_original(template, tmp_path):
    """The example's own stroke, drawn as a polyline in the template, replaces the edit's
    stroke; the captured spec is the original up to rounding."""
    base = yaml.safe_load(SPEC.read_text())
    pts = np.array(base["edits"][0]["stroke"])
    shifted = pts - [5.0, 7.0]
    d = "M " + " L ".join(f"{x:.4f} {y:.4f}" for x, y in shifted)
    drawn = tmp_path / "drawn.svg"
    draw(template, drawn, d, "translate(5,7)")
    run("capture", "svg", drawn, "--into", SPEC, "--edit", 0, "-o", tmp_path / "spec.yaml")
    doc = yaml.safe_load((tmp_path / "spec.yaml").read_text())
    np.testing.assert_allclose(doc["edits"][0]["stroke"], pts, atol=2e-3)
    assert doc["cameras"] == base["cameras"] and doc["capture"]["base"] == str(SPEC)


def test_template_keeps_every_edit_field(tmp_path):
    """Fields beyond the paper (pins, twist, ...) travel through the template too."""
    spec = ROOT / "stroke_specs" / "examples" / "wave_pinned_hand.yaml"
    run("space", CLIP, spec, "-o", tmp_path / "s.json", "--svg", tmp_path / "t.svg")
    text = (tmp_path / "t.svg").read_text().replace(
        'inkscape:label="strokes"/>', 'inkscape:label="strokes"><path d="M 600 150 L 700 200"/>'
        '</g>')
    (tmp_path / "d.svg").write_text(text)
    run("capture", "svg", tmp_path / "d.svg", "-o", tmp_path / "c.yaml")
    base = yaml.safe_load(spec.read_text())["edits"][0]
    got = yaml.safe_load((tmp_path / "c.yaml").read_text())["edits"][0]
    assert {k: v for k, v in got.items() if k != "stroke"} == {
        k: v for k, v in base.items() if k != "stroke"}
    assert got["stroke"] == [[600.0, 150.0], [700.0, 200.0]]


def test_plain_svg_over_a_rendered_frame(tmp_path):
    """An <image> at (10, 20) shown at half size is the camera's 1920 x 1080 frame."""
    drawn = tmp_path / "plain.svg"
    drawn.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
        'width="1000" height="600" viewBox="0 0 1000 600">'
        '<image x="10" y="20" width="960" height="540" xlink:href="frame.png"/>'
        '<g transform="translate(10,20)"><path d="M 100 100 Q 200 0 300 100"/></g></svg>')
    run("capture", "svg", drawn, "--into", SPEC, "--edit", 0, "--camera", "front",
        "-o", tmp_path / "spec.yaml")
    stroke = np.array(yaml.safe_load((tmp_path / "spec.yaml").read_text())["edits"][0]["stroke"])
    t = np.linspace(0, 1, 2001)[:, None]
    quad = (1 - t) ** 2 * [100, 100] + 2 * (1 - t) * t * [200, 0] + t ** 2 * [300, 100]
    assert hausdorff(stroke, 2.0 * quad) <= TOL
    # no image: the viewBox is the frame
    drawn.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="96" height="54" '
                     'viewBox="0 0 192 108"><polyline points="10,10 20,30 40,50"/></svg>')
    run("capture", "svg", drawn, "--into", SPEC, "--edit", 0, "-o", tmp_path / "spec2.yaml")
    stroke = yaml.safe_load((tmp_path / "spec2.yaml").read_text())["edits"][0]["stroke"]
    np.testing.assert_allclose(stroke, [[100, 100], [200, 300], [400, 500]], atol=1e-6)


@pytest.mark.parametrize("body, extra, words", [
    ("", [], "no stroke: draw a path on the layer 'strokes'"),
    ('<path d="M 0 0 L 1 1"/><path d="M 5 5 L 9 9"/>', ["--into", SPEC, "--edit", "0"],
     "2 strokes"),
    ('<path d="M 0 0 L 1 1"/>', [], "a plain SVG needs a camera"),
    ('<path d="M 0 0 L 1 1"/>', ["--into", SPEC, "--edit", "7"], "edit 7 does not exist"),
    ('<path d="M 0 0 L 1 1"/>', ["--into", SPEC, "--edit", "0", "--camera", "side"],
     "no camera 'side'"),
    ('<path d="M 0 0 L 0 0"/>', ["--into", SPEC, "--edit", "0"], "fewer than 2 distinct"),
    ('<path d="M 0 0 L 1 1"', [], "not a readable SVG"),
])
def test_bad_drawings_are_one_line_and_write_nothing(tmp_path, body, extra, words):
    drawn = tmp_path / "bad.svg"
    drawn.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">{body}</svg>')
    result = run("capture", "svg", drawn, "-o", tmp_path / "out.yaml", *extra, code=2)
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sketchimo: error: ") and words in lines[0], \
        result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.svg"]


@pytest.mark.parametrize("change", [
    ("sketchimo:template", "sketchimo:other"),                # metadata gone: a plain SVG
    ('"spec_edit": {', '"spec_edit": 3, "x": {'),                # damaged metadata
    ('"resolution": [1920, 1080]', '"resolution": "big"'),
    ('"camera": "front"', '"camera": 7'),
    ('{"sketchimo_template"', '{"sketchimo_template'),          # not JSON
])
def test_damaged_templates_are_one_line(template, tmp_path, change):
    text = template.read_text().replace('inkscape:label="strokes"/>', 'inkscape:label='
                                        '"strokes"><path d="M 600 150 L 700 200"/></g>')
    assert change[0] in text
    drawn = tmp_path / "drawn.svg"
    drawn.write_text(text.replace(change[0], change[1]))
    result = run("capture", "svg", drawn, "-o", tmp_path / "o.yaml", code=2)
    assert result.output.startswith("sketchimo: error: ") and len(
        result.output.strip().splitlines()) == 1, result.output
    assert not (tmp_path / "o.yaml").exists()


@pytest.mark.parametrize("d", ["M 0 0 L 1e400 5", "M 0 0 C 1e308 0 -1e308 0 5 5",
                               "M 0 0 A 0 0 0 0 1 5 5", "M 0 0 A 1e-300 1e300 45 1 1 5 5",
                               "M nan 0 L 4 4", "M 0 0 Q 5"])
def test_hostile_path_data(tmp_path, d):
    drawn = tmp_path / "bad.svg"
    drawn.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
                     f'<path d="{d}"/></svg>')
    result = run("capture", "svg", drawn, "--into", SPEC, "--edit", 0, "-o",
                 tmp_path / "o.yaml", code=None)
    assert result.exit_code in (0, 2), result.output
    if result.exit_code == 2:
        assert result.output.startswith("sketchimo: error: ") and len(
            result.output.strip().splitlines()) == 1, result.output
    else:
        assert len(load_spec(tmp_path / "o.yaml").edits[0].stroke) >= 2


def test_template_of_another_camera_is_refused(template, tmp_path):
    drawn = tmp_path / "drawn.svg"
    draw(template, drawn, "M 600 150 L 700 200", "")
    base = yaml.safe_load(SPEC.read_text())
    base["cameras"]["front"]["fov_y"] = 30.0
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(base))
    result = run("capture", "svg", drawn, "--into", other, "--edit", 0, "-o",
                 tmp_path / "o.yaml", code=2)
    assert "not camera 'front'" in result.output
    result = run("capture", "svg", drawn, "-o", drawn, code=2)
    assert "overwrite an input" in result.output
