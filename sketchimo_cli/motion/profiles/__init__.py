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

import os
from pathlib import Path

from ...errors import InputError
from .axes import (
    AxisFit,
    axis_share,
    bone_direction,
    displacement_axes,
    fit_hinge_axis,
    swing_twist,
)
from .limits import limit_excess_deg, limit_violation_deg, rotation_vectors_deg, widened_limits
from .model import (
    AXIS_NAMES,
    BALL,
    DOF_TYPES,
    GENERIC,
    PROFILE_DIR,
    SCHEMA_FILE,
    JointDoF,
    Profile,
    strip_namespace,
)
from .reader import detect_rule, profile_schema, read_profile_yaml, resolve

__all__ = ["AXIS_NAMES", "BALL", "DOF_TYPES", "GENERIC", "PROFILE_DIR", "SCHEMA_FILE",
           "AxisFit", "JointDoF", "Profile", "axis_share", "bone_direction",
           "builtin_profiles", "detect_profile", "displacement_axes", "fit_hinge_axis",
           "generic_profile", "limit_excess_deg", "limit_violation_deg", "load_profile",
           "missing_profile", "profile_reference",
           "preload", "profile_schema", "read_profile_yaml", "rotation_vectors_deg",
           "strip_namespace",
           "swing_twist", "widened_limits"]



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
        read_profile_yaml(path)


def generic_profile() -> Profile:
    """Every joint a ball joint with no limits and rigidity 1."""
    return Profile(name=GENERIC, joints={}, source="<built-in generic>")


def profile_reference(name_or_path: str, folder: str | None) -> str:
    """What a spec's `settings.profile` names: a built-in name as it is; a relative path
    beside the spec (in its `folder`; None for a spec read from stdin), or in the working
    folder when the file is only there (as before: a spec's profile was read from there)."""
    key = str(name_or_path)
    if folder is None or key in builtin_profiles() or os.path.isabs(key):
        return key
    beside = os.path.join(folder, key)
    if os.path.isfile(beside) or not os.path.isfile(key):
        return beside
    return key


def load_profile(name_or_path: str, skeleton) -> Profile:
    """A built-in profile by name, or a profile YAML file by path, resolved on `skeleton`."""
    key = str(name_or_path)
    files = _builtin_files()
    if key in files:
        return resolve(read_profile_yaml(files[key]), skeleton, str(files[key]))
    if key == GENERIC:
        return generic_profile()
    path = Path(key)
    problem = missing_profile(key)
    if problem:
        raise InputError(key, problem)
    return resolve(read_profile_yaml(path), skeleton, str(path))


def missing_profile(name_or_path: str) -> str | None:
    """What is wrong when `name_or_path` is neither a built-in profile nor a file, else None
    (a spec's settings.profile is checked with it before the edit runs)."""
    key = str(name_or_path)
    if key in builtin_profiles() or Path(key).is_file():
        return None
    return ("no such profile file, and not a built-in profile "
            f"(built-ins: {', '.join(builtin_profiles())})")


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
        detect = detect_rule(path)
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
    return resolve(read_profile_yaml(path), skeleton, str(path))
