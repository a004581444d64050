"""The API functions behind `diff`, `space` and `warm`: the CLI only prints what they return
(api.diff_clips, api.space_outputs, api.warm_kernels)."""

from __future__ import annotations

import json

import pytest
import yaml
from click.testing import CliRunner

from sketchimo_cli import api
from sketchimo_cli.cli import main
from sketchimo_cli.errors import InputError
from sketchimo_cli.fileio import output_set
from sketchimo_cli.jsonout import strict_json
from sketchimo_cli.report.diff import NotComparable, compare_motions
from sketchimo_cli.spec.manifest import ManifestError
from sketchimo_cli.warm import warm_pairs

from .conftest import ROOT, SAMPLES

SPEC = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
WAVE = SAMPLES / "wave.bvh"
WALK = SAMPLES / "walk.bvh"


def _shifted(tmp_path, dx: float):
    """wave.bvh with its root moved by dx on every frame."""
    motion = api.load_motion(WAVE)
    motion.values[:, 0] += dx
    path = tmp_path / f"shifted-{dx}.bvh"
    api.save_motion(motion, path)
    return path


def test_diff_clips_default_tolerance_is_1e4_of_a_height(tmp_path):
    height = api.load_motion(WAVE).skeleton.height()
    default = api.DIFF_TOL_OF_HEIGHT * height
    assert api.DIFF_TOL_OF_HEIGHT == 1e-4
    near, far = _shifted(tmp_path, 0.5 * default), _shifted(tmp_path, 2.0 * default)
    result = api.diff_clips(WAVE, near)
    assert result["within_tolerance"] and result["tol"] == pytest.approx(default)
    assert not api.diff_clips(WAVE, far)["within_tolerance"]
    assert api.diff_clips(WAVE, far, tol=3.0 * default)["within_tolerance"]
    a, b = api.load_motion(WAVE), api.load_motion(far)
    assert api.diff_clips(WAVE, far) == compare_motions(a, b, default, WAVE, far)


def test_diff_clips_is_what_the_cli_prints(tmp_path):
    far = _shifted(tmp_path, 0.5)
    result = CliRunner().invoke(main, ["diff", str(WAVE), str(far), "--json"])
    assert result.exit_code == 1
    assert result.stdout == strict_json(api.diff_clips(str(WAVE), str(far)), indent=2) + "\n"
    with pytest.raises(NotComparable) as caught:
        api.diff_clips(WAVE, WALK)
    assert caught.value.as_dict()["comparable"] is False


def _two_edit_spec(tmp_path):
    raw = yaml.safe_load(SPEC.read_text())
    raw["edits"] = [raw["edits"][0], raw["edits"][0]]
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def test_space_outputs_numbers_the_templates_and_the_cli_writes_them(tmp_path):
    spec = _two_edit_spec(tmp_path)
    out = str(tmp_path / "o.json")
    svg = str(tmp_path / "t.svg")
    outputs, warnings = api.space_outputs(WAVE, spec, out, svg)
    assert [p for p, _ in outputs] == [str(tmp_path / "t-0.svg"), str(tmp_path / "t-1.svg"), out]
    assert all(text.lstrip().startswith("<") and "</svg>" in text for _, text in outputs[:2])
    spaces = json.loads(outputs[-1][1])
    assert [s["edit"] for s in spaces] == [0, 1] and "figure" not in spaces[0]
    assert not any((tmp_path / n).exists() for n in ("o.json", "t-0.svg", "t-1.svg"))

    one, _ = api.space_outputs(WAVE, spec, out, svg, edit=1)
    assert [p for p, _ in one] == [svg, out]  # one space shown: the name as given

    cli_dir = tmp_path / "cli"
    cli_dir.mkdir()
    result = CliRunner().invoke(main, ["space", str(WAVE), str(spec), "-o",
                                       str(cli_dir / "o.json"), "--svg", str(cli_dir / "t.svg")])
    assert result.exit_code == 0, result.output
    for path, text in outputs:
        name = path.replace(str(tmp_path), str(cli_dir))
        assert open(name, encoding="utf-8", newline="").read() == text
    with output_set() as written:  # the pairs are one output set as they are
        for path, text in outputs:
            written.add(path, text)
    assert (tmp_path / "t-1.svg").read_text() == outputs[1][1]


def test_space_svg_on_stdout_takes_one_space(tmp_path):
    """`--svg -` with several edits shown is one clear line (not files named --0, --1)."""
    spec = _two_edit_spec(tmp_path)
    result = CliRunner().invoke(main, ["space", str(WAVE), str(spec), "-o",
                                       str(tmp_path / "o.json"), "--svg", "-"])
    assert result.exit_code == 2, result.output
    assert "sketchimo: error: --svg: '-' (stdout) takes one template, but 2 edits" in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["two.yaml"]
    one = CliRunner().invoke(main, ["space", str(WAVE), str(spec), "-o",
                                    str(tmp_path / "o.json"), "--svg", "-", "--edit", "1"])
    assert one.exit_code == 0 and "</svg>" in one.output, one.output


def test_space_outputs_refuses_an_input_as_output_before_building(tmp_path):
    with pytest.raises(InputError):
        api.space_outputs(WAVE, SPEC, str(tmp_path / "o.json"), str(WAVE))
    without, _ = api.space_outputs(WAVE, SPEC, "-")
    assert [p for p, _ in without] == ["-"]
    assert [s["edit"] for s in json.loads(without[0][1])] == [0]


def test_warm_pairs_pair_clips_with_specs_and_dedupe_a_manifest(tmp_path):
    manifest = tmp_path / "m.yaml"
    (tmp_path / "wave.bvh").write_bytes(WAVE.read_bytes())
    (tmp_path / "s.yaml").write_bytes(SPEC.read_bytes())
    manifest.write_text("sketchimo_batch: 1\njobs:\n"
                        "  - {clip: wave.bvh, spec: s.yaml, output: a.bvh}\n"
                        "  - {clip: wave.bvh, spec: s.yaml, output: b.bvh}\n")
    pairs = warm_pairs(["x.bvh", "y.bvh"], ["s1.yaml", "s2.yaml"], manifest)
    assert pairs[:4] == [("x.bvh", "s1.yaml"), ("x.bvh", "s2.yaml"), ("y.bvh", "s1.yaml"),
                         ("y.bvh", "s2.yaml")]
    assert pairs[4:] == [(str(tmp_path / "wave.bvh"), str(tmp_path / "s.yaml"))]
    for clips, specs, text in ([["x.bvh"], [], "--spec"], [[], ["s.yaml"], "CLIP"],
                               [[], [], "nothing to warm"]):
        with pytest.raises(InputError, match=text if text != "CLIP" else "at least one"):
            warm_pairs(clips, specs)
    (tmp_path / "bad.yaml").write_text("sketchimo_batch: 1\njobs:\n  - {clip: no.bvh}\n")
    with pytest.raises(ManifestError):
        api.warm_kernels(manifest=tmp_path / "bad.yaml")


def test_warm_kernels_runs_each_pair_once(tmp_path, monkeypatch):
    monkeypatch.setenv("SKETCHIMO_CACHE", str(tmp_path / "cache"))
    seen: list[dict] = []
    items = api.warm_kernels([str(WAVE)], [str(SPEC)], progress=seen.append)
    assert items == seen and len(items) == 1
    assert items[0]["clip"] == str(WAVE) and items[0]["spec"] == str(SPEC)
    assert items[0]["cache"] == str(tmp_path / "cache") and items[0]["seconds"] > 0
