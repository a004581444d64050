"""Camera forms (issue 12): orthographic cameras, lens shift and non-square pixels in the look-at
form, world_from_camera as a flat list of 16; an orthographic edit is solved onto its stroke."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli.errors import SpecError
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.bounds import view_dependent_range
from sketchimo_cli.sketch.spaces import build_space
from sketchimo_cli.spec.camera import Camera
from sketchimo_cli.spec.schema import parse_spec

from .conftest import ROOT
from .synthetic import synthetic_stroke


def spec_text(camera: str) -> str:
    return f"sketchimo: 1\ncameras:\n  cam:\n{camera}edits: []\n"


def one_camera(camera: str) -> Camera:
    return parse_spec(spec_text(camera), "s.yaml").cameras["cam"]


def test_orthographic_look_at_uses_blender_ortho_scale():
    cam = one_camera("    position: [0, 0, 10]\n    look_at: [0, 0, 0]\n"
                     "    orthographic: {scale: 4}\n    resolution: [400, 200]\n")
    assert cam.orthographic and cam.fx == cam.fy == 100.0  # 4 units span the 400 px width
    px, depth = cam.project(np.array([[2.0, 1.0, 0.0], [2.0, 1.0, -30.0]]))
    np.testing.assert_allclose(px, [[400.0, 0.0], [400.0, 0.0]])  # no perspective division
    np.testing.assert_allclose(depth, [10.0, 40.0])
    tall = Camera.look_at("t", [0, 0, 10], [0, 0, 0], ortho_scale=4, resolution=(200, 400))
    assert tall.fy == tall.fx == 100.0  # the larger side is the height


def test_look_at_principal_point_and_pixel_aspect():
    cam = one_camera("    position: [0, 0, 10]\n    look_at: [0, 0, 0]\n    fov_y: 90\n"
                     "    principal_point: [120, 40]\n    pixel_aspect: 2\n"
                     "    resolution: [200, 100]\n")
    assert (cam.fy, cam.fx, cam.cx, cam.cy) == pytest.approx((50.0, 25.0, 120.0, 40.0))
    px, _ = cam.project(np.array([[10.0, 10.0, 0.0]]))
    np.testing.assert_allclose(px, [[145.0, -10.0]])


def test_flat_world_from_camera_equals_rows():
    rows = [[1, 0, 0, 1], [0, 0, -1, -5], [0, 1, 0, 2], [0, 0, 0, 1]]
    flat = [v for r in rows for v in r]
    k = "    intrinsics: {fx: 500, fy: 600, cx: 320, cy: 240}\n    resolution: [640, 480]\n"
    a = one_camera(f"    world_from_camera: {rows}\n{k}")
    b = one_camera(f"    world_from_camera: {flat}\n{k}    projection: orthographic\n")
    np.testing.assert_array_equal(a.world_from_camera, b.world_from_camera)
    assert not a.orthographic and b.orthographic


@pytest.mark.parametrize("camera, where, words", [
    ("    position: [0, 0, 1]\n    look_at: [0, 0, 0]\n    fov_y: 30\n"
     "    orthographic: {scale: 2}\n", "cameras.cam.orthographic", "not both"),
    ("    position: [0, 0, 1]\n    look_at: [0, 0, 0]\n    orthographic: {scale: 0}\n",
     "cameras.cam.orthographic.scale", "must be > 0"),
    ("    world_from_camera: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0]\n"
     "    intrinsics: {fx: 1, fy: 1, cx: 0, cy: 0}\n    resolution: [2, 2]\n",
     "cameras.cam.world_from_camera", "needs exactly 16 matrix entries (got 15)"),
    ("    world_from_camera: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1]\n"
     "    intrinsics: {fx: 1, fy: 1, cx: 0, cy: 0}\n    resolution: [2, 2]\n",
     "cameras.cam.world_from_camera", "last row must be [0, 0, 0, 1] (entries 12-15"),
    ("    position: [0, 0, 1]\n    look_at: [0, 0, 0]\n    pixel_aspect: -1\n",
     "cameras.cam.pixel_aspect", "must be > 0"),
])
def test_bad_camera_forms_are_one_line(camera, where, words):
    with pytest.raises(SpecError) as err:
        parse_spec(spec_text(camera), "s.yaml")
    assert where in str(err.value) and words in str(err.value), str(err.value)


def test_orthographic_range_and_warp():
    """Eq. 9-10 on an orthographic camera: zooming out twice bounds twice the frames (as a
    perspective camera twice as far does); the dynamic warp is the same construction."""
    centroids = np.zeros((401, 3))
    centroids[:, 0] = np.linspace(0.0, 1e-3, 401)  # still on screen
    near = Camera.look_at("n", [0, 0, 5], [0, 0, 0], ortho_scale=2.0, resolution=(400, 400))
    far = Camera.look_at("f", [0, 0, 5], [0, 0, 0], ortho_scale=4.0, resolution=(400, 400))
    first_n, last_n = view_dependent_range(centroids, near, 200, 1.0, 1e9, 20.0, 1000)
    first_f, last_f = view_dependent_range(centroids, far, 200, 1.0, 1e9, 20.0, 1000)
    assert last_n - 200 > 5 and last_f - 200 in (2 * (last_n - 200), 2 * (last_n - 200) + 1)
    motion = read_bvh(ROOT / "sample_motions" / "wave.bvh")
    from sketchimo_cli.motion.kinematics import forward_kinematics
    pos, rot = forward_kinematics(motion.skeleton, motion.values)
    persp = Camera.look_at("p", [0, 100, 400], [0, 100, 0])
    space_o = build_space(motion.skeleton, pos, rot, near, 60, None, 1.5)
    space_p = build_space(motion.skeleton, pos, rot, persp, 60, None, 1.5)
    np.testing.assert_allclose(space_o.warp, space_p.warp)  # same n and x_camera here
    assert np.abs(space_o.warp).max() > 1.0


def test_orthographic_edit_lands_on_its_stroke():
    motion = read_bvh(ROOT / "sample_motions" / "wave.bvh")
    camera = {"position": [-0.245, 97.256, 397.017], "look_at": [-0.245, 97.256, 5.417],
              "orthographic": {"scale": 260.0}, "pixel_aspect": 1.25,
              "principal_point": [1000, 500], "resolution": [1920, 1080]}
    edit = {"camera": "front", "frame": 60, "select": ["RightShoulder", "RightHand"],
            "target": {"joint_path": "RightHand"}, "range": [40, 80]}
    draft = {"sketchimo": 1, "cameras": {"front": camera},
             "edits": [{**edit, "stroke": [[0, 0], [1, 1]]}]}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft)), solve=False).plans[0]
    stroke = synthetic_stroke(motion, plan, [("RightArm", (0, 0, 1), -12.0)])
    draft["edits"][0]["stroke"] = stroke.tolist()
    result = run_spec(motion, parse_spec(yaml.safe_dump(draft)))
    figures = result.figures[0]
    assert figures.solver.success, figures.solver
    shape, before = figures.shape_px, figures.residual_px.before
    assert shape.mean <= 1.0 and shape.hausdorff <= 3.0, shape
    assert before.max > 3 * shape.hausdorff
