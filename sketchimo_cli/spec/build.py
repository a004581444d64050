"""Building the typed spec model (`model.Spec`) from a schema-valid YAML tree, with the
checks a schema cannot make (camera rotations, ranges, brushes against targets)."""

from __future__ import annotations

import math

import numpy as np

from .. import brushes
from ..errors import SpecError
from ..targets import TARGET_KINDS
from .camera import Camera
from .model import (
    BrushSpec,
    EditSpec,
    PinSpec,
    Selection,
    Settings,
    SpaceSpec,
    Spec,
    TargetSpec,
    TwistSpec,
)
from .schema_errors import number_text, quoted, suggest
from .yaml_lines import join_path, line_of, path_text

ROTATION_TOL = 1e-6        # world_from_camera: |R^T R - I| and |det R - 1| bounds
# Any number of a spec (coordinates, pixels, weights, factors): past this, figures overflow.
MAX_SPEC_NUMBER = 1e12
MAX_CAMERA_SCALE = 1e9     # px: focal lengths and principal points past it overflow pictures
MAX_CAMERA_DISTANCE = 1e9  # file units (as far as BVH values may reach)
_WEIGHT_KEYS = {"pose": "w_pose", "sketch": "w_sketch", "depth": "w_depth",
                "constraint": "w_constraint", "root": "w_root"}
_RANGE_KEYS = {"eta_px": float, "frames_per_height": float, "max_frames": int,
               "speed_threshold": float}
class _Builder:
    """Turns schema-valid data into the model dataclasses, checking what a schema cannot."""

    def __init__(self, lines: dict[str, int], source: str):
        self.lines = lines
        self.source = source

    def fail(self, path: str, message: str) -> None:
        raise SpecError(self.source, f"{path_text(path)}: {message}", line_of(self.lines, path))

    def check_finite(self, value, path: str) -> None:
        """Every number must be finite (YAML .nan, .inf pass a JSON Schema `number`)."""
        if isinstance(value, dict):
            for k, v in value.items():
                self.check_finite(v, join_path(path, k))
        elif isinstance(value, list):
            for i, v in enumerate(value):
                self.check_finite(v, join_path(path, i))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                ok = math.isfinite(float(value))
            except OverflowError:
                ok = False
            if ok and abs(float(value)) <= MAX_SPEC_NUMBER:
                return
            what = "a finite number" if not ok else f"a number within +-{MAX_SPEC_NUMBER:g}"
            parent, _, last = path.rpartition("[")
            head = parent.rpartition("[")[0]
            if head.endswith(".stroke") and last.rstrip("]").isdigit():
                self.fail(parent, f"point has a coordinate that is not {what} "
                                  f"({number_text(value)})")
            self.fail(path, f"must be {what} (got {number_text(value)})")

    def usable_camera(self, name: str, raw: dict) -> Camera:
        """`camera`, refusing one whose numbers would overflow a projection (a field of view
        near 0 or 180 degrees, a huge resolution or scale, a position past 1e9 units)."""
        camera = self.camera(name, raw)
        path = join_path("cameras", name)
        scales = np.array([camera.fx, camera.fy, camera.cx, camera.cy], dtype=float)
        if not (np.all(np.isfinite(scales)) and 1e-9 <= min(camera.fx, camera.fy)
                and np.max(np.abs(scales)) <= MAX_CAMERA_SCALE):
            self.fail(path, f"unusable projection (focal length {camera.fy:.3g} px, principal "
                      f"point {camera.cx:.3g}, {camera.cy:.3g}): field of view, resolution or "
                      "scale out of any usable range")
        if not np.max(np.abs(camera.world_from_camera[:3, 3])) <= MAX_CAMERA_DISTANCE:
            self.fail(path, f"position is more than {MAX_CAMERA_DISTANCE:g} units from the "
                      "origin")
        return camera

    def camera(self, name: str, raw: dict) -> Camera:
        path = join_path("cameras", name)
        w, h = (int(v) for v in raw.get("resolution", (1920, 1080)))
        if "world_from_camera" in raw:
            return self.matrix_camera(name, raw, path, w, h)
        position = np.asarray(raw["position"], dtype=float)
        look_at = np.asarray(raw["look_at"], dtype=float)
        up = np.asarray(raw.get("up", (0.0, 1.0, 0.0)), dtype=float)
        fov_y = float(raw.get("fov_y", 40.0))
        ortho = raw.get("orthographic")
        if ortho is not None and "fov_y" in raw:
            self.fail(join_path(path, "orthographic"), "an orthographic camera has no fov_y: "
                      "give orthographic: {scale: ...} or fov_y, not both")
        forward = look_at - position
        if np.linalg.norm(forward) < 1e-12:
            self.fail(join_path(path, "look_at"),
                      "equals position: the view direction is undefined")
        if np.linalg.norm(up) == 0.0:
            self.fail(join_path(path, "up"), "must not be the zero vector")
        up = up / np.linalg.norm(up)
        if np.linalg.norm(np.cross(forward / np.linalg.norm(forward), up)) < 1e-9:
            where = join_path(path, "up") if "up" in raw else path
            what = "up" if "up" in raw else "the default up [0, 1, 0]"
            self.fail(where, f"{what} is parallel to the view direction (position to "
                             "look_at); give an up vector across the view")
        try:
            return Camera.look_at(name, position, look_at, up, fov_y, (w, h),
                                  raw.get("principal_point"), float(raw.get("pixel_aspect", 1.0)),
                                  None if ortho is None else float(ortho["scale"]))
        except ValueError as exc:
            self.fail(path, str(exc))
        raise AssertionError  # unreachable: fail() raises

    def matrix_camera(self, name: str, raw: dict, path: str, w: int, h: int) -> Camera:
        mpath = join_path(path, "world_from_camera")
        m = np.asarray(raw["world_from_camera"], dtype=float).reshape(4, 4)  # rows or flat 16
        if np.max(np.abs(m[3] - [0.0, 0.0, 0.0, 1.0])) > ROTATION_TOL:
            flat = np.ndim(raw["world_from_camera"]) == 1
            self.fail(mpath if flat else join_path(mpath, 3), "the last row must be [0, 0, 0, 1]"
                      + (" (entries 12-15 of the flat list)" if flat else ""))
        rot = m[:3, :3]
        off = float(np.max(np.abs(rot.T @ rot - np.eye(3))))
        if off > ROTATION_TOL:
            self.fail(mpath, f"the upper-left 3x3 block is not orthonormal (largest error of "
                             f"R^T R - I is {off:.3g}, allowed {ROTATION_TOL:g})")
        det = float(np.linalg.det(rot))
        if abs(det - 1.0) > ROTATION_TOL:
            self.fail(mpath, f"the upper-left 3x3 block has determinant {det:.6g}: a "
                             "reflection, not a rotation (it must be +1)")
        k = raw["intrinsics"]
        return Camera(name, m, float(k["fx"]), float(k["fy"]), float(k["cx"]), float(k["cy"]),
                      w, h, raw.get("projection") == "orthographic")

    def edit(self, i: int, raw: dict, cameras: dict[str, Camera]) -> EditSpec:
        path = f"edits[{i}]"
        cam = raw["camera"]
        if cam not in cameras:
            guess = suggest(cam, cameras)
            known = f"defined: {quoted(cameras)}" if cameras else "no cameras are defined"
            self.fail(join_path(path, "camera"), f"unknown camera '{cam}' ({known}"
                      + (f"; did you mean '{guess}'?)" if guess else ")"))
        frame = int(raw["frame"])
        twist = self.twist(raw["twist"]) if "twist" in raw else None
        select = self.selection(raw["select"]) if "select" in raw \
            else Selection("single", (twist.joint,))
        space = self.space(raw.get("space", "global"))
        target = self.target(path, raw.get("target", "auto"), select)
        brush = self.brush(raw.get("brush", "line"))
        if twist is not None and brush.kind != "line":
            self.fail(join_path(path, "brush"), f"a twist edit takes no '{brush.kind}' brush "
                      "(only line, whose level shapes the twist's ease over the range)")
        line_kind = "relational_line" if select.kind == "relational" else target.kind
        if (brushes.brush(brush.kind).paths_only and line_kind in TARGET_KINDS
                and not TARGET_KINDS[line_kind].is_path):
            self.fail(join_path(path, "brush"), f"brush '{brush.kind}' works on a path over time, "
                      f"not on a {line_kind.replace('_', ' ')}")
        frame_range = None
        if raw.get("range", "auto") != "auto":
            first, last = (int(v) for v in raw["range"])
            if first > last:
                self.fail(join_path(path, "range"),
                          f"first frame {first} is after last frame {last}")
            if not first <= frame <= last:
                self.fail(join_path(path, "range"), f"[{first}, {last}] does not contain the "
                          f"edit's frame {frame}")
            frame_range = (first, last)
        stroke = np.asarray(raw.get("stroke", []), dtype=float).reshape(-1, 2)
        if len(stroke) and np.all(stroke == stroke[0]):
            self.fail(join_path(path, "stroke"),
                      "all points are the same: the stroke has no length")
        return EditSpec(index=i, camera=cam, frame=frame, select=select, space=space,
                        target=target, frame_range=frame_range, brush=brush, stroke=stroke,
                        path=path, line=line_of(self.lines, path),
                        pins=self.pins(raw.get("pins", []), join_path(path, "pins")), twist=twist,
                        correspondence=raw.get("correspondence"))

    def pins(self, raw: list, path: str) -> tuple[PinSpec, ...]:
        out = []
        for k, pin in enumerate(raw):
            ppath = join_path(path, k)
            frames = None
            if "frames" in pin:
                first, last = (int(v) for v in pin["frames"])
                if first > last:
                    self.fail(join_path(ppath, "frames"), f"first frame {first} is after last "
                              f"frame {last}")
                frames = (first, last)
            at = tuple(float(v) for v in pin["at"]) if "at" in pin else None
            out.append(PinSpec(pin["joint"], frames, at, bool(pin.get("orientation", False)),
                               float(pin.get("weight", PinSpec.weight)), ppath))
        return tuple(out)

    @staticmethod
    def twist(raw: dict) -> TwistSpec:
        degrees = float(raw["degrees"]) if "degrees" in raw else None
        return TwistSpec(raw["joint"], degrees, float(raw.get("radius", TwistSpec.radius)))

    @staticmethod
    def selection(raw) -> Selection:
        if isinstance(raw, list):
            return Selection("chain" if len(raw) == 2 else "single", tuple(raw))
        (kind, joints), = raw.items()
        return Selection(kind, tuple(joints))

    @staticmethod
    def space(raw) -> SpaceSpec:
        if raw == "global":
            return SpaceSpec()
        return SpaceSpec(local=raw.get("local"), dynamic=float(raw.get("dynamic", 0.0)))

    def target(self, path: str, raw, select: Selection) -> TargetSpec:
        tpath = join_path(path, "target")
        if isinstance(raw, dict):
            joint = raw["joint_path"]
            if select.kind not in ("chain", "single"):
                self.fail(join_path(tpath, "joint_path"), f"a {select.kind} selection offers no "
                          f"joint paths (use target {select.kind}_"
                          f"{'path' if select.kind == 'average' else 'line'} or auto)")
            if joint not in select.joints:
                self.fail(join_path(tpath, "joint_path"), f"'{joint}' is not one of the selected "
                          f"joints ({quoted(select.joints)})")
            return TargetSpec("joint_path", joint)
        needs = TARGET_KINDS[raw].selections if raw in TARGET_KINDS else (select.kind,)
        if select.kind not in needs:
            form = {"chain": "two end joints [A, B]", "average": "{average: [A, B, ...]}",
                    "relational": "{relational: [A, B, ...]}"}[needs[0]]
            self.fail(tpath, f"target {raw} needs a selection of {form}, not a "
                             f"{select.kind} selection")
        return TargetSpec(raw)

    @staticmethod
    def brush(raw) -> BrushSpec:
        if isinstance(raw, str):
            return BrushSpec(raw)
        (kind, opts), = raw.items()
        defaults = BrushSpec()
        return BrushSpec(kind, level=int(opts.get("level", defaults.level)),
                         weight=float(opts.get("weight", defaults.weight)),
                         radius_px=float(opts.get("radius_px", defaults.radius_px)),
                         keep_length=bool(opts.get("keep_length", defaults.keep_length)),
                         sigma_s=float(opts.get("sigma_s", defaults.sigma_s)),
                         options=tuple(sorted(opts.items())))

    @staticmethod
    def settings(raw: dict) -> Settings:
        out: dict = {}
        for key, attr in _WEIGHT_KEYS.items():
            if key in raw.get("weights", {}):
                out[attr] = float(raw["weights"][key])
        for key, cast in _RANGE_KEYS.items():
            if key in raw.get("range", {}):
                out[key] = cast(raw["range"][key])
        if "profile" in raw:
            out["profile"] = raw["profile"]
        if "contact_joints" in raw:
            out["contact_joints"] = list(raw["contact_joints"])
        stroke = raw.get("stroke", {})
        if "smooth_px" in stroke:
            out["stroke_smooth_px"] = float(stroke["smooth_px"])
        if "hooks" in stroke:
            out["stroke_hooks"] = bool(stroke["hooks"])
        if "line_length" in stroke:
            out["stroke_line_length"] = stroke["line_length"]
        if "correspondence" in stroke:
            out["correspondence"] = stroke["correspondence"]
        if "contacts" in raw:
            out["contact_params"] = {k: float(v) for k, v in raw["contacts"].items()}
        if "unselected" in raw:
            out["unselected"] = raw["unselected"]
        return Settings(**out)


def build_spec(data: dict, lines: dict[str, int], source: str,
           problems: list[SpecError] | None = None) -> Spec:
    """The typed spec; raises the first problem, or with `problems` given collects every
    camera's and every edit's first problem there and goes on."""
    b = _Builder(lines, source)
    failed: set[str] = set()  # blocks with a problem already (not built again)

    def each(block: str, make, *args):
        if problems is None:
            return make(*args)
        if block in failed:
            return None
        try:
            return make(*args)
        except SpecError as exc:
            problems.append(exc)
            failed.add(block)
            return None

    if problems is None:
        b.check_finite(data, "")
    else:  # per block, so a bad number in one edit does not hide another edit's problem
        for key, value in data.items():
            items = enumerate(value) if isinstance(value, list) else \
                value.items() if key == "cameras" and isinstance(value, dict) else [(None, value)]
            for k, v in items:
                block = key if k is None else join_path(key, k)
                each(block, b.check_finite, v, block)
    cameras = {name: each(join_path("cameras", name), b.usable_camera, name, raw)
               for name, raw in data["cameras"].items()}
    edits = [each(join_path("edits", i), b.edit, i, raw, cameras)
             for i, raw in enumerate(data["edits"])]
    settings = b.settings(data.get("settings", {}))
    pins = each("pins", b.pins, data.get("pins", []), "pins")
    if problems is not None:  # what could be built, for the checks against a clip
        cameras = {name: cam for name, cam in cameras.items() if cam is not None}
        edits = [e for e in edits if e is not None]
    return Spec(version=int(data["sketchimo"]), cameras=cameras, edits=edits,
                settings=settings, source=source, lines=lines, pins=pins or ())


# --------------------------------------------------------------------------- against a clip
