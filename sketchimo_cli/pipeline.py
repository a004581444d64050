"""The one-way data flow of an edit run: clip + spec -> plans -> solves -> edited clip.

Each edit is planned on the motion the earlier edits leave, solved, and its result feeds the
next; contacts are detected once on the input clip.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .brushes import brush
from .errors import SpecError
from .motion.contacts import Contact, contact_params, detect_contacts
from .motion.kinematics import forward_kinematics
from .motion.motion import Motion
from .motion.profiles import Profile, detect_profile, load_profile
from .sketch.plan import EditPlan, plan_edit
from .solve.edit import run_edit
from .solve.pins import resolve_pins
from .solve.result import EditFigures, EditResult
from .solve.stretch import frame_map, remap_contacts, run_stretch
from .spec.model import EditSpec, Spec


@dataclass
class RunResult:
    """The edited motion, each edit's plan and figures, and everything worth a warning."""

    motion: Motion
    plans: list[EditPlan]
    figures: list[EditFigures]
    profile: Profile
    contacts: list[Contact]
    warnings: list[str] = field(default_factory=list)
    timings: list[dict] = field(default_factory=list)
    input_frames: int | None = None   # the input clip's frames (a time stretch changes them)
    received: list[Motion] = field(default_factory=list)  # the motion each edit was solved on


def choose_profile(spec: Spec, motion: Motion) -> Profile:
    """The spec's profile override, else the built-in one that matches the joint names."""
    profile = spec.profile  # (resolved beside the spec: a stat or two)
    if profile:
        return load_profile(profile, motion.skeleton)
    return detect_profile(motion.skeleton)


def run_spec(motion: Motion, spec: Spec, solve: bool = True,
             progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Apply the spec's edits in order (or only plan them when solve is False).

    `progress(done, total)` is called after each edit.
    """
    profile = choose_profile(spec, motion)
    # World FK of the whole clip once per edit: the planner, the contacts, the solver and
    # the report share it, and each edit hands the next the FK of its result.
    fk = forward_kinematics(motion.skeleton, motion.values)
    contacts = detect_contacts(motion, spec.settings.contact_joints, fk[0],
                               params=contact_params(spec.settings.contact_params)) \
        if solve else []
    current = motion
    edit_contacts = contacts  # carried into a time-stretched clip's frames for later edits
    plans, figures, warnings, timings, received = [], [], [], [], []
    edits = spec.edits
    for i, edit in enumerate(edits):
        received.append(current)
        start = time.perf_counter()
        if edit.twist is not None:  # a twist is planned and solved in one go (solve.twist)
            from .solve.twist import run_twist  # loads scipy.spatial: only twist edits pay
            plan, twisted = run_twist(current, edit, spec.cameras[edit.camera], spec.settings,
                                      profile, edit_contacts, fk)
        else:
            plan = plan_edit_checked(current, spec, edit, fk, profile)
        plan_s = time.perf_counter() - start
        plans.append(plan)
        warnings.extend(plan.warnings)
        if solve:
            pins = resolve_pins(spec.pins, current.skeleton, (0, current.num_frames - 1)) + \
                resolve_pins(edit.pins, current.skeleton, plan.frame_range)
            if edit.twist is not None:
                result: EditResult = twisted if not pins else run_twist(
                    current, edit, spec.cameras[edit.camera], spec.settings, profile,
                    edit_contacts, fk, pins)[1]
            elif brush(edit.brush.kind).stretches(edit.brush):
                check_stretch(spec, edit, plan)
                result = run_stretch(current, plan, edit_contacts, fk)
                if pins:
                    result.warnings.append(f"{edit.path}: pins do not act on a time stretch "
                                           "(it resamples the whole pose)")
                stretch = result.figures.stretch
                first, last = stretch.range_before
                edit_contacts = remap_contacts(edit_contacts, frame_map(
                    first, last, np.asarray(stretch.new_to_old) - first,
                    current.num_frames))
            else:
                result = run_edit(current, plan, profile, edit_contacts, spec.settings, fk,
                                  pins)
            current = result.motion
            fk = result.fk if result.fk is not None else forward_kinematics(
                current.skeleton, current.values)
            timings.append({"plan_s": plan_s, **result.timings.to_json()})
            figures.append(result.figures)
            warnings.extend(result.warnings)
        if progress:
            progress(i + 1, len(edits))
    return RunResult(current, plans, figures, profile, contacts, warnings, timings,
                     motion.num_frames, received)


MAX_STRETCH = 100  # a time stretch makes a range at most this many times longer


def check_stretch(spec: Spec, edit: EditSpec, plan: EditPlan) -> None:
    """A SpecError for a time stretch that would make its range absurdly long."""
    n = plan.frame_range[1] - plan.frame_range[0] + 1
    grown = float(np.where(plan.brushed, 1.0 / edit.brush.weight, 1.0).sum())
    if grown > MAX_STRETCH * n:
        path = f"{edit.path}.brush.retime.weight"
        raise SpecError(spec.source, f"{path}: a time stretch at weight {edit.brush.weight:g} "
                        f"would make the range's {n} frames {grown:.0f}; at most "
                        f"{MAX_STRETCH} times as many are allowed", spec.line_of(path))


def plan_edit_checked(motion: Motion, spec: Spec, edit: EditSpec, fk=None,
                      profile: Profile | None = None) -> EditPlan:
    """Build one edit's sketch plan; a target the selection does not offer is a SpecError."""
    try:
        return plan_edit(motion, edit, spec.cameras[edit.camera], spec.settings, fk, profile)
    except ValueError as exc:
        raise SpecError(spec.source, f"{edit.path}: {exc}", spec.line_of(edit.path)) from None
