"""Pictures of a finished job: per edit the dict the edit picture draws (its sketch space as
planned, the stroke, the edited polyline, the character before and after), the whole run's
figure, and the HTML page and SVGs built from them (report/pictures.py draws them). The edits'
figures are read from the typed report (`EditOutcome.summary`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..motion.kinematics import joint_positions
from ..motion.motion import Motion
from ..sketch.plan import plan_to_dict
from .edit_picture import EditPicture

if TYPE_CHECKING:
    from ..job import EditOutcome
    from ..solve.result import EditFigures


def edit_pictures(outcome: EditOutcome) -> list[EditPicture]:
    """Per edit, the `EditPicture` that `report.pictures.edit_svg` draws: its sketch space as
    planned, its typed report entry (the edited polyline, residuals, pins, ...), what it was
    solved on and its `figure` (the character before and after it, report/scene.py)."""
    from .scene import edit_figure

    run = outcome.run
    skeleton = run.motion.skeleton
    frame_time = run.motion.frame_time
    stages = list(run.received[:len(run.plans)]) + [run.motion]
    fk = [joint_positions(skeleton, m.values) for m in _distinct(stages)]
    positions = {id(m): p for m, p in zip(_distinct(stages), fk)}
    out = []
    for k, (plan, edit) in enumerate(zip(run.plans, outcome.summary.edits)):
        figures = edit.figures
        picture = EditPicture(plan_to_dict(plan, skeleton, frame_time), edit, None,
                              "the input clip" if k == 0 else f"the result of edit {k - 1}")
        if k + 1 < len(stages):
            picture.figure = edit_figure(
                skeleton, positions[id(stages[k])],
                _on_input_frames(positions[id(stages[k + 1])], figures,
                                 len(stages[k].values)),
                plan.camera,
                plan.edit.frame, plan.frame_range, list(plan.target.joints),
                _contact_dicts(outcome, figures), list(plan.edit.select.joints),
                list(figures.moving_joints), figures.translated_joint, 1.0 / frame_time)
        out.append(picture)
    return out


def _on_input_frames(after: np.ndarray, figures: EditFigures, frames: int) -> np.ndarray:
    """An edit's result on the frames of the clip it received: as is, except after a time
    stretch, where each received frame shows the stretched clip's nearest frame."""
    stretch = figures.stretch
    if stretch is None:
        return after
    first, last = stretch.range_before
    inside = np.rint(np.asarray(stretch.old_to_new, dtype=float)).astype(int)
    index = np.concatenate([np.arange(first), inside,
                            np.arange(last + 1, frames) + int(stretch.shift)])
    return after[np.clip(index, 0, len(after) - 1)]


def _distinct(motions: list[Motion]) -> list[Motion]:
    seen: dict[int, Motion] = {}
    for m in motions:
        seen.setdefault(id(m), m)
    return list(seen.values())


def _contact_dicts(outcome: EditOutcome, figures: EditFigures | None) -> list[dict]:
    """The clip's contact runs, each marked `held` when the edit (any edit, without one)
    held it, and `state`: held, free (its limb moves with the edit) or untouched; for one
    edit, the contacts its range overlaps also carry their drift and whether they stayed."""
    from .report import drift_text

    sk = outcome.run.motion.skeleton
    measured = {(c.joint, c.first, c.last): c for c in
                (figures.contacts or [] if figures is not None else [])}
    edits = [figures] if figures is not None else [e.figures for e in outcome.summary.edits]
    held = {(c.joint, c.first, c.last) for e in edits for c in e.held_contacts}
    moved = {sk.index[n] for e in edits for n in [*e.moving_joints, e.translated_joint]
             if n in sk.index}
    out = []
    for c in outcome.run.contacts:
        key = (sk.names[c.joint], int(c.first), int(c.last))
        state = ("held" if key in held else
                 "free" if moved & {c.joint, *sk.ancestors(c.joint)} else "untouched")
        entry = {"joint": key[0], "first": key[1], "last": key[2], "held": key in held,
                 "state": state}
        if key in measured:
            c = measured[key]
            entry.update(drift=c.drift, drift_of_height=c.drift_of_height, stayed=c.stayed,
                         drift_text=drift_text(c.drift, sk))
        out.append(entry)
    return out


def result_picture(outcome: EditOutcome) -> dict | None:
    """The figure of the whole run, input clip against the final result (several edits)."""
    from .scene import result_figure

    run = outcome.run
    if len(run.plans) < 2 or not run.received:
        return None
    skeleton = run.motion.skeleton
    first = min(p.frame_range[0] for p in run.plans)
    last = max(p.frame_range[1] for p in run.plans)
    plan = run.plans[0]
    return result_figure(skeleton, joint_positions(skeleton, run.received[0].values),
                         joint_positions(skeleton, run.motion.values), plan.camera,
                         (first, last), plan.edit.frame, _contact_dicts(outcome, None),
                         1.0 / run.motion.frame_time)


def html_page(outcome: EditOutcome) -> str:
    """The self-contained HTML report of an edit run (pictures and players of each edit)."""
    from .pictures import html_report

    return html_report(outcome.summary, edit_pictures(outcome), result_picture(outcome))


def html_page_and_thumbnail(outcome: EditOutcome,
                            uid: str = "thumb") -> tuple[str, str | None]:
    """The HTML report and a thumbnail SVG of its first edit (for a batch index; `uid` makes
    its ids unique on that page)."""
    from .pictures import html_report, thumbnail_svg

    pictures = edit_pictures(outcome)
    page = html_report(outcome.summary, pictures, result_picture(outcome))
    return page, thumbnail_svg(pictures[0], uid=uid) if pictures else None


def edit_svgs(outcome: EditOutcome) -> list[str]:
    from .pictures import edit_svg

    return [edit_svg(p) for p in edit_pictures(outcome)]
