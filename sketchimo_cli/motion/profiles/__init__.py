"""Skeleton profiles: per-joint degrees of freedom, joint limits and rigidity for the IK solver.

A profile is a YAML file (built-ins live beside this module) that says, per joint:

* ``dof``: ``ball`` (3 DoF, the default), ``hinge`` (1 DoF about ``axis``), ``two_dof`` (the two
  ``axes`` allowed, twist about the remaining axis locked) or ``fixed`` (0 DoF). Axes are in the
  joint's LOCAL frame as the family's rest pose (the BVH OFFSETs) defines it. The solver edits a
  joint by a displacement ``R = R_original @ exp(v)`` (paper Eq. 4-5), so the DoF restrict the
  edit, not the original motion: a hinge still keeps whatever twist the capture had.
* ``limits``: bounds in degrees on the components of the joint's local rotation written as a
  rotation vector relative to the identity, ``Rotation.from_matrix(R).as_rotvec(degrees=True)``,
  per local axis ``x``/``y``/``z`` (any subset).
* ``rigidity``: alpha_i of E_P (paper Eq. 14), >= 0, default 1; larger is stiffer.

Joints are picked by ``name`` (exact) or ``match`` (a regular expression, ``re.search``), both
tested on the joint name with any ``namespace:`` prefix removed (``mixamorig7:LeftForeArm`` ->
``LeftForeArm``); an exact ``name`` also matches the full name. The first entry that matches a
joint wins. ``detect`` (``all_of``/``any_of``/``none_of`` name lists) lets `detect_profile`
recognise a skeleton family.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from ...errors import InputError
from ..rotations import (
    matrix_from_rotvec,
    quat_conjugate,
    quat_from_matrix,
    quat_multiply,
    rotvec_from_matrix,
    rotvec_from_quat,
)

PROFILE_DIR = Path(__file__).resolve().parent
DOF_TYPES = ("ball", "hinge", "two_dof", "fixed")
AXIS_NAMES = ("x", "y", "z")
GENERIC = "generic"

SCHEMA_FILE = "profile_v1.schema.json"


@dataclass(frozen=True, eq=False)
class JointDoF:
    """One joint's editable rotation axes (k x 3 unit rows, local frame), limits and rigidity."""

    axes: np.ndarray
    limits_deg: dict[int, tuple[float, float]] = field(default_factory=dict)
    rigidity: float = 1.0
    kind: str = "ball"

    @property
    def num_dof(self) -> int:
        return int(self.axes.shape[0])


BALL = JointDoF(axes=np.eye(3), limits_deg={}, rigidity=1.0, kind="ball")
BALL.axes.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Profile:
    """Per-joint DoF of one skeleton; joints absent from `joints` are free balls, rigidity 1."""

    name: str
    joints: dict[int, JointDoF]
    source: str = ""

    def dof(self, joint: int) -> JointDoF:
        return self.joints.get(int(joint), BALL)


# ---------------------------------------------------------------------------------------------
# names and built-ins


def strip_namespace(name: str) -> str:
    """The joint name without a ``namespace:`` prefix (``mixamorig7:Hips`` -> ``Hips``)."""
    return name.rsplit(":", 1)[-1]


def _builtin_files() -> dict[str, Path]:
    return {p.stem: p for p in sorted(PROFILE_DIR.glob("*.yaml"))}


def builtin_profiles() -> list[str]:
    """Names of the built-in profiles (``generic`` included)."""
    names = set(_builtin_files())
    names.add(GENERIC)
    return sorted(names)


def preload() -> None:
    """Read and check every built-in profile now (cached), as a batch's fork server does
    before it forks workers."""
    for path in _builtin_files().values():
        _read_yaml(path)


def generic_profile() -> Profile:
    """Every joint a ball joint with no limits and rigidity 1."""
    return Profile(name=GENERIC, joints={}, source="<built-in generic>")


def load_profile(name_or_path: str, skeleton) -> Profile:
    """A built-in profile by name, or a profile YAML file by path, resolved on `skeleton`."""
    key = str(name_or_path)
    files = _builtin_files()
    if key in files:
        return _resolve(_read_yaml(files[key]), skeleton, str(files[key]))
    if key == GENERIC:
        return generic_profile()
    path = Path(key)
    if not path.is_file():
        raise InputError(key, "no such profile file, and not a built-in profile "
                         f"(built-ins: {', '.join(builtin_profiles())})")
    return _resolve(_read_yaml(path), skeleton, str(path))


def detect_profile(skeleton) -> Profile:
    """The built-in profile whose ``detect`` rule fits the joint names best, else ``generic``.

    A rule fits when every ``all_of`` name is present, at least one ``any_of`` name is (if the
    list is given) and no ``none_of`` name is; names are compared after namespace stripping.
    Among fitting rules the one naming the most present joints wins (ties: by profile name).
    """
    names = {strip_namespace(n) for n in skeleton.names}
    best: tuple[int, str] | None = None
    files = _builtin_files()
    for stem, path in files.items():
        # only the chosen profile is validated and resolved (the built-ins are tested valid)
        detect = _detect_rule(path)
        if not detect:
            continue
        all_of = set(detect.get("all_of") or [])
        any_of = set(detect.get("any_of") or [])
        none_of = set(detect.get("none_of") or [])
        if not all_of <= names or (any_of and not any_of & names) or none_of & names:
            continue
        score = len(all_of) + len(any_of & names)
        if best is None or (-score, stem) < (-best[0], best[1]):
            best = (score, stem)
    if best is None:
        return generic_profile()
    path = files[best[1]]
    return _resolve(_read_yaml(path), skeleton, str(path))


@lru_cache(maxsize=64)
def _detect_rule(path: Path) -> dict:
    """A built-in profile's ``detect`` block, read without the schema check and the joint
    entries' preparation that the whole profile gets when it is chosen."""
    from ...spec.yaml_lines import read_yaml

    data = read_yaml(path.read_text(encoding="utf-8"), str(path))[0]
    detect = data.get("detect") if isinstance(data, dict) else None
    return detect if isinstance(detect, dict) else {}


# ---------------------------------------------------------------------------------------------
# limits


def rotation_vectors_deg(local_rotations: np.ndarray) -> np.ndarray:
    """F x J x 3 x 3 local rotation matrices -> F x J x 3 rotation vectors in degrees."""
    mats = np.asarray(local_rotations, dtype=float)
    flat = np.degrees(rotvec_from_matrix(mats.reshape(-1, 3, 3)))
    return flat.reshape(mats.shape[:-2] + (3,))


def limit_excess_deg(dof: JointDoF, rotvec_deg: np.ndarray) -> np.ndarray:
    """F x 3: how far (degrees) each axis of a rotation vector lies past the joint's limits
    (0 inside them and on axes without limits)."""
    phi = np.asarray(rotvec_deg, dtype=float)
    out = np.zeros(phi.shape)
    for axis, (lo, hi) in (dof.limits_deg or {}).items():
        out[..., axis] = np.maximum(phi[..., axis] - hi, lo - phi[..., axis]).clip(0)
    return out


def widened_limits(dof: JointDoF, base_rad: np.ndarray, unlimited: float = np.inf
                   ) -> tuple[np.ndarray, np.ndarray]:
    """F x 3 lower and upper bounds (radians) of a rotation vector: the joint's limits,
    widened to wherever `base_rad` (the edit's input) already is, so an edit never has to
    do better than its input; `unlimited` on axes without limits."""
    base = np.asarray(base_rad, dtype=float)
    lo = np.full(base.shape, -unlimited)
    hi = np.full(base.shape, unlimited)
    for axis, (low, high) in (dof.limits_deg or {}).items():
        lo[..., axis] = np.minimum(np.radians(low), base[..., axis])
        hi[..., axis] = np.maximum(np.radians(high), base[..., axis])
    return lo, hi


def limit_violation_deg(profile: Profile, skeleton, local_rotations: np.ndarray) -> np.ndarray:
    """F x J: how far (degrees) each joint's rotation vector lies outside its limit box.

    The distance is the Euclidean norm of the per-axis excess (0 inside the limits); joints
    without limits are always 0.
    """
    mats = np.asarray(local_rotations, dtype=float)
    if mats.ndim == 3:
        mats = mats[None]
    frames, count = mats.shape[0], mats.shape[1]
    out = np.zeros((frames, count))
    limited = [j for j in range(count) if profile.dof(j).limits_deg]
    if not limited:
        return out
    rv = rotation_vectors_deg(mats[:, limited])
    for k, j in enumerate(limited):
        out[:, j] = np.linalg.norm(limit_excess_deg(profile.dof(j), rv[:, k]), axis=1)
    return out


# ---------------------------------------------------------------------------------------------
# deriving axes from data (used to write the built-ins, and by the tests to check them)


def bone_direction(skeleton, joint: int) -> np.ndarray | None:
    """Unit direction of the joint's bone in its local frame: its first child's OFFSET (or its
    End Site's), or None when that is zero-length or the joint is a leaf without End Site."""
    kids = skeleton.children[joint]
    if kids:
        off = np.asarray(skeleton.offsets[kids[0]], dtype=float)
    elif skeleton.joints[joint].end_sites:
        off = np.asarray(skeleton.joints[joint].end_sites[0][0], dtype=float)
    else:
        return None
    n = float(np.linalg.norm(off))
    return off / n if n > 1e-9 else None


def swing_twist(rotations: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split local rotations (N x 3 x 3) as R = swing @ twist, twist about `axis`.

    Returns the swing rotation vectors (N x 3, degrees, perpendicular to `axis`) and the twist
    angles (N, degrees, about `axis`).
    """
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    q = quat_from_matrix(np.asarray(rotations).reshape(-1, 3, 3))  # x y z w
    along = q[:, :3] @ axis
    tw = np.concatenate([along[:, None] * axis, q[:, 3:4]], axis=1)
    norm = np.linalg.norm(tw, axis=1, keepdims=True)
    tw = np.where(norm > 1e-12, tw / np.maximum(norm, 1e-12), np.array([0, 0, 0, 1.0]))
    swing = quat_multiply(q, quat_conjugate(tw))
    return np.degrees(rotvec_from_quat(swing)), np.degrees(rotvec_from_quat(tw)) @ axis


def displacement_axes(dof: JointDoF, rotations: np.ndarray,
                      bone: np.ndarray | None) -> np.ndarray:
    """The DoF axes for a displacement applied on the right, R_new = R @ exp(v) (paper Eq. 5).

    Returns N x k x 3 for N rotations. Profile axes are fixed in the joint's local (parent-side)
    frame: captured knees and elbows fit R = exp(angle * axis) @ twist far better than
    twist @ exp(angle * axis) (Mixamo knee: swing share 0.9995 against 0.98). When the original
    has twist T about the bone, bending about `axis` is R @ exp(t * T^-1 axis); this returns
    T^-1 axis for hinges. Two-DoF axes span the plane normal to the bone, which T maps onto
    itself, and ball / fixed joints have nothing to turn, so those are returned as they are.
    """
    rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    axes = np.broadcast_to(dof.axes, (rotations.shape[0],) + dof.axes.shape).copy()
    if dof.kind != "hinge" or bone is None:
        return axes
    _, twist = swing_twist(rotations, bone)
    untwist = matrix_from_rotvec(-np.radians(twist)[:, None] * bone / np.linalg.norm(bone))
    return np.einsum("nab,nb->na", untwist, axes[:, 0])[:, None, :]


@dataclass(frozen=True, eq=False)
class AxisFit:
    """The principal rotation axis of some observed local rotations.

    `swing_share` is the fraction of the bending (swing, twist about the bone removed) the axis
    explains, as squared rotation angle; `total_share` the fraction of the whole rotation
    (twist included); `angles` the observed rotation about the axis per sample (degrees).
    """

    axis: np.ndarray
    swing_share: float
    total_share: float
    angles: np.ndarray


def axis_share(rotvecs: np.ndarray, axis: np.ndarray) -> float:
    """Fraction of sum |rotvec|^2 that lies along `axis` (1 when there is no rotation)."""
    rotvecs = np.asarray(rotvecs, dtype=float).reshape(-1, 3)
    total = float(np.sum(rotvecs**2))
    if total <= 1e-12:
        return 1.0
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return float(np.sum((rotvecs @ axis) ** 2) / total)


def fit_hinge_axis(rotations: np.ndarray, bone: np.ndarray | None) -> AxisFit:
    """Principal axis (SVD of rotation vectors) of local rotations N x 3 x 3.

    With a `bone` direction the twist about the bone is removed first: a hinge cannot represent
    it (the solver keeps it from the original motion), and in some families (Mixamo forearms) it
    is larger than the bending itself, which would otherwise pull the axis towards the bone. The
    sign is chosen so the mean rotation about the axis is positive (flexion positive).
    """
    rotations = np.asarray(rotations).reshape(-1, 3, 3)
    full = np.degrees(rotvec_from_matrix(rotations))
    swing = swing_twist(rotations, bone)[0] if bone is not None else full
    _, s, vt = np.linalg.svd(swing, full_matrices=False)
    axis = vt[0]
    if float(np.mean(swing @ axis)) < 0:
        axis = -axis
    return AxisFit(axis=axis, swing_share=axis_share(swing, axis),
                   total_share=axis_share(full, axis), angles=swing @ axis)


# ---------------------------------------------------------------------------------------------
# YAML reading and validation


@dataclass
class _Doc:
    data: dict
    lines: dict[str, int]
    source: str


def _read_yaml(path: Path) -> _Doc:
    """Parse and validate a profile file (cached while the file is unchanged)."""
    try:
        stamp = path.stat()
    except OSError:
        return _parse_yaml(path, None, None)
    return _parse_yaml(path, stamp.st_mtime_ns, stamp.st_size)


@lru_cache(maxsize=1)
def profile_schema() -> dict:
    """The version-1 profile JSON Schema (profile_v1.schema.json beside this module)."""
    text = resources.files(__package__).joinpath(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


@lru_cache(maxsize=1)
def _validator():
    import jsonschema

    return jsonschema.Draft202012Validator(profile_schema())


@lru_cache(maxsize=64)
def _parse_yaml(path: Path, mtime_ns: int | None, size: int | None) -> _Doc:
    from ...spec.schema_errors import raise_first_error
    from ...spec.yaml_lines import read_yaml

    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(source, f"cannot read profile: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(source, f"not UTF-8 text (byte offset {exc.start})") from None
    try:
        data, lines, root_line = read_yaml(text, source)
    except InputError as exc:
        if exc.message.startswith("empty file"):
            raise InputError(source, "empty file (a profile needs 'profile', 'name' and "
                             "'joints')", exc.line) from None
        raise
    if not isinstance(data, dict):
        raise InputError(source, "a profile must be a YAML mapping with 'profile', 'name' and "
                         "'joints'", 1)
    raise_first_error(_validator(), data, lines, root_line, source, _explain)
    doc = _Doc(data=data, lines=lines, source=source)
    if data.get("joints") is None:
        data["joints"] = []
    for i, entry in enumerate(data["joints"]):
        _prepare_entry(doc, i, entry)
    return doc


def _explain(error) -> tuple[str, str]:
    """Schema errors worded for profiles (the spec loader's wording otherwise)."""
    from ...spec.schema_errors import explain
    from ...spec.yaml_lines import join_path

    path = ""
    for part in error.absolute_path:
        path = join_path(path, part)
    if error.validator == "const" and path == "profile":
        return path, f"must be 1 (the profile format version), got {error.instance!r}"
    if error.validator == "oneOf" and path.startswith("joints["):
        return path, ("needs exactly one of 'name' (exact joint name) or 'match' (regular "
                      "expression)")
    if error.validator in ("required", "not") and path.startswith("joints[") and \
            isinstance(error.instance, dict):
        dof = error.instance.get("dof", "ball")
        if dof == "hinge":
            return path, ("a hinge needs 'axis': [x, y, z] in the joint's local frame (and "
                          "takes no 'axes')")
        if dof == "two_dof":
            return path, ("a two_dof joint needs 'axes': [[x, y, z], [x, y, z]], the two "
                          "allowed local axes (and takes no 'axis')")
        return path, f"a {dof} joint takes no 'axis' or 'axes'"
    return explain(error)


def _line(doc: _Doc, path: tuple) -> int | None:
    """1-based line of the YAML value at `path` (keys and list indices), or of its parent."""
    from ...spec.yaml_lines import join_path, line_of

    text = ""
    for part in path:
        text = join_path(text, part)
    return line_of(doc.lines, text)


def _fail(doc: _Doc, path: tuple, message: str) -> InputError:
    where = "".join(f"[{p}]" if isinstance(p, int) else (f".{p}" if i else str(p))
                    for i, p in enumerate(path))
    return InputError(doc.source, f"{where}: {message}" if where else message, _line(doc, path))


def _number(value) -> bool:
    """A finite number (a huge YAML integer that no float holds is not)."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return bool(np.isfinite(float(value)))
    except OverflowError:
        return False


def _vector(doc: _Doc, path: tuple, value) -> np.ndarray:
    if not all(_number(v) for v in value):
        raise _fail(doc, path, f"must be 3 finite numbers [x, y, z], got {value!r}")
    vec = np.array(value, dtype=float)
    n = float(np.linalg.norm(vec))
    if n < 1e-9:
        raise _fail(doc, path, "must not be the zero vector")
    return vec / n


def _prepare_entry(doc: _Doc, i: int, entry: dict) -> None:
    """The checks a schema cannot make (regular expressions, vectors, limit order, finite
    numbers), and the entry's parsed axes and limits."""
    here = ("joints", i)
    if "match" in entry:
        try:
            entry["_regex"] = re.compile(entry["match"])
        except re.error as exc:
            raise _fail(doc, here + ("match",), f"bad regular expression: {exc}") from None
    dof = entry.get("dof", "ball")
    if dof == "hinge":
        entry["_axes"] = _vector(doc, here + ("axis",), entry["axis"])[None]
    elif dof == "two_dof":
        a = _vector(doc, here + ("axes", 0), entry["axes"][0])
        b = _vector(doc, here + ("axes", 1), entry["axes"][1])
        b = b - (b @ a) * a
        if np.linalg.norm(b) < 1e-3:
            raise _fail(doc, here + ("axes",), "the two axes are parallel")
        entry["_axes"] = np.vstack([a, b / np.linalg.norm(b)])
    else:
        entry["_axes"] = np.eye(3) if dof == "ball" else np.zeros((0, 3))
    parsed = {}
    for key, value in (entry.get("limits") or {}).items():
        if not all(_number(v) for v in value):
            raise _fail(doc, here + ("limits", key), f"must be [lo, hi] in degrees, got "
                        f"{value!r}")
        lo, hi = float(value[0]), float(value[1])
        if lo > hi:
            raise _fail(doc, here + ("limits", key), f"lo > hi ({lo:g} > {hi:g})")
        parsed[AXIS_NAMES.index(key)] = (lo, hi)
    entry["_limits"] = parsed
    if not _number(entry.get("rigidity", 1.0)):
        raise _fail(doc, here + ("rigidity",), f"must be a finite number >= 0, got "
                    f"{entry['rigidity']!r}")


def _entry_matches(entry: dict, name: str) -> bool:
    short = strip_namespace(name)
    if "name" in entry:
        return entry["name"] in (name, short)
    return entry["_regex"].search(short) is not None


def _resolve(doc: _Doc, skeleton, source: str) -> Profile:
    joints: dict[int, JointDoF] = {}
    entries = doc.data["joints"]
    for j, name in enumerate(skeleton.names):
        for entry in entries:
            if _entry_matches(entry, name):
                axes = np.array(entry["_axes"], dtype=float)
                axes.setflags(write=False)
                joints[j] = JointDoF(axes=axes, limits_deg=dict(entry["_limits"]),
                                     rigidity=float(entry.get("rigidity", 1.0)),
                                     kind=entry.get("dof", "ball"))
                break
    return Profile(name=doc.data["name"], joints=joints, source=source)
