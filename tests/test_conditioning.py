"""Issue 10, stroke conditioning: the jitter estimate is read at a fixed pixel scale, so a
stroke a tablet or Grease Pencil gives (a point every 0.5 px, also quantised to whole
pixels) is smoothed like a hand-drawn one with a point every 2-14 px, and like one of 8
points, while a clean polyline or SVG path, dense or sparse, is kept as drawn."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.sketch.conditioning import (
    CLEAN_PX,
    clean_limit,
    condition_stroke,
    estimate_jitter,
)
from sketchimo_cli.sketch.matching import curve_distances, sample_at

from .handdrawn import CASES, available, clean_spec, figures


def _length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _arc(n=400, radius=300.0):
    t = np.linspace(0.2, 2.6, n)
    return np.column_stack([960 + radius * np.cos(t), 540 - radius * np.sin(t)])


def dense_drawn(clean: np.ndarray, seed: int, spacing: float = 0.5, wobble_px: float = 1.6,
                noise_px: float = 0.3, quantise: bool = False) -> np.ndarray:
    """A stroke as a tablet or Grease Pencil records it: a point every `spacing` px, a slow
    hand wobble (+-wobble_px, wavelengths 15-80 px), +-noise_px on each point, rounded to
    whole pixels when `quantise` (a tablet's resolution) or to 0.01 px."""
    rng = np.random.default_rng(seed)
    length = _length(clean)
    n = max(int(length / spacing), 10)
    s = np.linspace(0.0, length, n)
    points = sample_at(clean, np.linspace(0.0, 1.0, n))
    wobble = np.zeros((n, 2))
    for _ in range(4):
        wavelength = rng.uniform(15, 80)
        phase = rng.uniform(0, 2 * np.pi, 2)
        wobble += np.column_stack([np.sin(2 * np.pi * s / wavelength + phase[0]),
                                   np.sin(2 * np.pi * s / wavelength + phase[1])])
    points = points + wobble * wobble_px / np.abs(wobble).max() \
        + rng.uniform(-noise_px, noise_px, points.shape)
    return np.round(points, 0 if quantise else 2)


def sparse_drawn(clean: np.ndarray, seed: int, count: int = 8, jitter_px: float = 1.5):
    """A stroke of `count` points at random places along the clean one, each moved +-jitter."""
    rng = np.random.default_rng(seed)
    u = np.sort(np.r_[0.0, rng.uniform(0.05, 0.95, count - 2), 1.0])
    return np.round(sample_at(clean, u) + rng.uniform(-jitter_px, jitter_px, (count, 2)), 2)


@pytest.mark.parametrize("quantise", [False, True])
@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_a_dense_stroke_is_smoothed_like_a_sparse_one(seed, quantise):
    """A point every 0.5 px with 0.3 px of noise on each lengthens the stroke by 8-15%: its
    jitter reads 0.18-0.23 px (it read 0.09-0.106 from the two neighbours on each side, under
    CLEAN_PX, and the stroke was kept as drawn), it is smoothed and gets its length back."""
    clean = _arc()
    drawn = dense_drawn(clean, seed, quantise=quantise)
    assert _length(drawn) / _length(clean) > 1.05
    cond = condition_stroke(drawn)
    assert cond.jitter_px >= clean_limit(drawn) and cond.sigma_px >= 4.0, cond.jitter_px
    assert abs(_length(cond.points) / _length(clean) - 1) < 0.02
    assert curve_distances(cond.points, clean).max() < 2.5


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_stroke_of_eight_points_is_smoothed(seed):
    cond = condition_stroke(sparse_drawn(_arc(), seed))
    assert cond.sigma_px > 0 and cond.jitter_px > 2 * CLEAN_PX, cond.jitter_px


@pytest.mark.parametrize("spacing", [0.5, 2.0, 8.0])
def test_the_jitter_estimate_does_not_depend_on_the_point_spacing(spacing):
    """The same hand noise (0.6 px standard deviation across the stroke) drawn with a point
    every 0.5, 2 or 8 px reads 0.6 px within 15% on average over five strokes (it read
    0.57 of it, and a smooth curve's own bend on top where the points lie far apart)."""
    clean = _arc()
    n = int(_length(clean) / spacing)
    base = sample_at(clean, np.linspace(0.0, 1.0, n))
    tangent = np.gradient(base, axis=0)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    readings = []
    for seed in range(5):
        rng = np.random.default_rng(seed)
        readings.append(estimate_jitter(base + normal * rng.normal(0.0, 0.6, (n, 1))))
    assert abs(np.mean(readings) / 0.6 - 1) < 0.15, readings


@pytest.mark.parametrize("spacing", [0.5, 1.0, 5.0])
def test_a_clean_path_is_kept_as_drawn_at_any_density(spacing):
    """An SVG-like path with right-angle corners and a tight round turn, sampled every 0.5, 1
    or 5 px and rounded to 0.01 px, and a smooth curve sampled as sparsely as the frames of a
    fast kick (a point every 9 px on a 60 px radius): no jitter to remove, kept as drawn."""
    t = np.linspace(0, np.pi, 200)
    path = np.vstack([[[0, 0], [150, 0], [150, 100]],
                      np.column_stack([190 - 40 * np.cos(t), 100 + 40 * np.sin(t)])[1:],
                      [[230, 0], [330, 0]]]).astype(float) + [400.0, 300.0]
    dense = np.round(sample_at(path, np.linspace(0, 1, int(_length(path) / spacing))), 2)
    cond = condition_stroke(dense)
    assert cond.sigma_px == 0.0 and cond.jitter_px < clean_limit(dense), cond.jitter_px
    np.testing.assert_allclose(cond.points, dense)
    u = np.linspace(0, 1.5 * np.pi, int(1.5 * np.pi * 60 / 9))
    kick = np.round(np.column_stack([800 + 60 * np.cos(u), 500 + 60 * np.sin(u)]), 2)
    assert condition_stroke(kick).sigma_px == 0.0


DENSE_CASES = ["walk_arm_path", "wave_hand_dynamic", "jump_spine_line"]


@pytest.mark.parametrize("style", ["dense", "dense_quantised", "sparse"])
@pytest.mark.parametrize("name", DENSE_CASES)
def test_edits_from_dense_and_sparse_strokes(name, style, tmp_path):
    """The team's reachable hand-drawn cases redrawn a point every 0.5 px (as drawn, and
    quantised to whole pixels as a tablet gives) and with 8 points: the edit takes the
    stroke's shape, within 3 px of the conditioned stroke."""
    if not available(name):
        pytest.skip(f"{CASES[name].path} not found")
    draft, motion = clean_spec(name)
    clean = np.asarray(draft["edits"][0]["stroke"], dtype=float)
    stroke = sparse_drawn(clean, 5) if style == "sparse" else \
        dense_drawn(clean, 5, quantise=style == "dense_quantised")
    draft["edits"][0]["stroke"] = stroke.tolist()
    spec = tmp_path / f"{name}_{style}.yaml"
    spec.write_text(yaml.safe_dump(draft, default_flow_style=None, width=100))
    outcome = api.edit_clip(CASES[name].path, spec)
    e = outcome.report["edits"][0]
    f = figures(outcome, motion)
    assert e["stroke"]["smooth_sigma_px"] > 0
    assert f["status"] == "ok" and f["hausdorff_px"] <= 3.0, (f, outcome.report["warnings"])
    assert f["new_euler_steps"] == 0 and f["outside_identical"], f
