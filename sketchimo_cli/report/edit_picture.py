"""The picture of one solved edit (`edit_svg`): the character before and after at t_c with
onion skins, the chosen target before (muted) and after (strong) with a dot per frame, the
stroke over them, the side view, a legend, and plots over the range: the per-frame stroke
residual, the joint displacement and, for timing brushes, the speed before and after with
the brushed frames shaded. It draws an `EditPicture`: the edit's sketch space as planned (the
`sketchimo space` JSON) and its typed report entry."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..brushes.base import PathFigures
from .figure import character
from .labels import LabelPlacer, LegendLine
from .marks import pin_marks, twist_mark
from .plots import PLOT_H, PLOT_W, Plot, Series, plot_svg
from .space_picture import (
    MARGIN,
    brushed_band,
    candidates,
    chosen_candidate,
    chosen_index,
    compose,
    conditioned_stroke,
    figure_legend,
    frames_of,
    head_block,
    header,
    is_warped,
    space_explanation,
    speed_note,
    stroke_legend,
    views_block,
    world_path,
)
from .svg import (
    CHOSEN,
    DISPLACEMENT,
    EDITED_POSE,
    INPUT_POSE,
    MUTED,
    PATH_KINDS,
    STROKE,
    Style,
    as_dict,
    as_list,
    attr,
    finite,
    floats,
    frame_of,
    frame_ticks,
    joints_label,
    num,
    points,
    polyline_body,
    speed_range,
    stroke_lines,
    tc_marker,
)

if TYPE_CHECKING:
    from ..solve.result import Residuals
    from .report import EditReport


@dataclass
class EditPicture:
    """What an edit's picture draws: its sketch space as planned (`space`, the dict of
    `sketch.plan.plan_to_dict`, as `sketchimo space` writes it), its typed report entry
    (`edit`), the character before and after (`figure`, report/scene.py; None when not
    known) and what it was solved on."""

    space: dict
    edit: EditReport
    figure: dict | None = None
    solved_on: str = ""


def plots_speed(kind: object) -> bool:
    """Whether a brush's edit plots the target's speed before and after: a registered brush
    that brushes paths (its report figures carry the path's speeds)."""
    from ..brushes import BRUSHES

    brush = BRUSHES.get(kind) if isinstance(kind, str) else None
    return brush is not None and brush.paths_only


def residual_caption(res: Residuals) -> str:
    def pair(mean: float | None, mx: float | None) -> str:
        mean, mx = finite(mean), finite(mx)
        return (f"mean {num(mean) if mean is not None else '-'} / "
                f"max {num(mx) if mx is not None else '-'} px")

    return (f"stroke residual before: {pair(res.before.mean, res.before.max)}; "
            f"after: {pair(res.after.mean, res.after.max)}")


def gate_caption(edit: EditReport) -> str:
    """The edit's verdict as its exit code gives it: the gated figure, value and limit."""
    from .report import edit_passed, gate_text

    verdict = "pass" if edit_passed(edit.status) else "FAIL"
    worst = getattr(edit.gate, "worst", None)
    where = f", worst {worst}" if worst else ""
    return (f"gate: {gate_text(edit.gate)}{where}; status {edit.status.replace('_', ' ')}: "
            f"{verdict}")


def _scene(picture: EditPicture, fig: dict):
    space, figures = picture.space, picture.edit.figures

    def scene(st: Style, box) -> list[str]:
        t_c = frame_of(space.get("frame"))
        cands = candidates(space)
        chosen = chosen_index(space)
        cand = cands[chosen] if chosen is not None else {}
        kind = str(cand.get("kind", ""))
        original = points(cand.get("points_px"))
        edited = points(figures.edited_px)
        frames = frames_of(cand, space, len(original))
        speed = floats(cand.get("speed"), len(original))
        lim = speed_range(speed)
        placer = LabelPlacer(st)
        rings = []
        if kind in PATH_KINDS:  # the t_c label is placed first, the joint labels around it
            edited_frames = frames if frames is not None and len(edited) == len(original) \
                else None
            rings = (tc_marker(original, frames, t_c, box, st, strong=False, label="")
                     + tc_marker(edited, edited_frames, t_c, box, st, strong=True,
                                 placer=placer))
        out = character(fig, "camera", st, box, placer=placer)
        if is_warped(space):
            out += world_path(fig, "world_input", INPUT_POSE, st)
            out += world_path(fig, "world_edited", EDITED_POSE, st)
        out += brushed_band(space, cands, chosen, st)
        out.append(f'<g class="original" data-kind="{attr(kind)}" stroke="{MUTED}" '
                   'opacity="0.8">')
        out += polyline_body(kind, original, speed, lim, MUTED, st, strong=False)
        out.append("</g>")
        out.append(f'<g class="edited" data-kind="{attr(kind)}" stroke="{CHOSEN}">')
        out += polyline_body(kind, edited, None, lim, CHOSEN, st, strong=True)
        out.append("</g>")
        if kind in PATH_KINDS:
            out += frame_ticks(original, "#5f738a", st, "original", bars=True)
            out += frame_ticks(edited, CHOSEN, st, "edited")
        # a thin stroke over the edited target: where the edit met it, a red line runs
        # inside the blue one; where it did not, the two visibly part
        out += stroke_lines(points(space.get("stroke_px")), st, width_scale=0.6)
        out += conditioned_stroke(space, st)
        out += brush_layer(picture)
        out += pin_marks(figures.pins, st, placer) + twist_mark(figures.twist, st, placer)
        return out + rings
    return scene


def brush_layer(picture: EditPicture) -> list[str]:
    """What the edit's brush adds to its picture (the brushes' `picture_layer` hook)."""
    from ..brushes import BRUSHES

    found = BRUSHES.get(picture.edit.brush.kind)
    return list(found.picture_layer(picture)) if found is not None else []


def edit_plots(picture: EditPicture) -> list[Plot]:
    """The plots of an edit: residual and displacement per frame; speed for timing brushes."""
    space, figures = picture.space, picture.edit.figures
    per, stretch = figures.per_frame, figures.stretch
    frames = [finite(f) for f in per.frames]
    rng = as_list(space.get("range"))
    x_range = (float(rng[0]), float(rng[1])) if len(rng) == 2 and all(
        finite(r) is not None for r in rng) else None
    if x_range and stretch is not None:
        after_rng = stretch.range_after
        x_range = (min(x_range[0], float(after_rng[0])), max(x_range[1], float(after_rng[1])))
    t_c = frame_of(space.get("frame"))
    resid = floats(per.residual_px, len(frames)) or []
    disp = floats(per.displacement, len(frames)) or []
    brush = picture.edit.brush
    path = brush if isinstance(brush, PathFigures) else None
    shaded = list(path.brushed_frames) if path else []
    shade_label = "shaded: brushed frames" if shaded else ""
    plots = [Plot("stroke residual (px)", "px", [Series("residual", frames, resid, STROKE)],
                  t_c, shaded, shade_label, x_range),
             Plot("max joint displacement (file units)", "file units",
                  [Series("displacement", frames, disp, DISPLACEMENT)], t_c, shaded,
                  shade_label, x_range)]
    if plots_speed(brush.kind):
        cand = chosen_candidate(space)
        vframes = frames_of(cand, space, len(as_list(cand.get("points_px"))))
        vframes = [float(f) if f is not None else None for f in vframes or []]
        before = floats(path.speed_before if path else None, len(vframes)) or []
        after = floats(path.speed_after if path else None, len(vframes)) or []
        if stretch is not None:  # a time stretch: the speed after over the new range
            new = stretch.range_after
            after_frames = [float(f) for f in range(int(new[0]), int(new[1]) + 1)]
            after = floats(path.speed_after if path else None, len(after_frames)) or []
            plots.append(Plot(f"speed of {joints_label(cand.get('joints'))} "
                              "(units/s), stretched", "units/s",
                              [Series("before", vframes, before, INPUT_POSE, True),
                               Series("after", after_frames, after, EDITED_POSE)],
                              t_c, shaded, shade_label, x_range))
            return plots
        plots.append(Plot(f"speed of {joints_label(cand.get('joints'))} (file units/s)",
                          "units/s", [Series("before", vframes, before, INPUT_POSE, True),
                                      Series("after", vframes, after, EDITED_POSE)],
                          t_c, shaded, shade_label, x_range))
    return plots


def plots_block(plots: list[Plot]) -> tuple[list[str], float]:
    """Plots two to a row in page pixels, from y = 0."""
    out: list[str] = []
    for i, plot in enumerate(plots):
        x = MARGIN + (i % 2) * (PLOT_W + MARGIN)
        y = (i // 2) * (PLOT_H + MARGIN)
        out += plot_svg(plot, x, y)
    rows = (len(plots) + 1) // 2
    return out, rows * (PLOT_H + MARGIN)


def edit_svg(picture: EditPicture) -> str:
    """One edit as SVG text: a header (edit, camera, t_c, range, space; what the edit was
    solved on; the residual before/after), the camera view framed on the character and the
    stroke with the original target (muted) and the edited one (strong, on top; paths
    thicker where faster on one speed scale, a dot per frame, t_c ringed), the side view, a
    legend and the plots (`edit_plots`)."""
    space = picture.space
    fig = as_dict(picture.figure)
    cand = chosen_candidate(space)
    kind = str(cand.get("kind", ""))
    original = points(cand.get("points_px"))
    edited = points(picture.edit.figures.edited_px)
    focus = [original, edited, points(space.get("stroke_px"))]
    if is_warped(space):
        cam = as_dict(fig.get("camera"))
        focus += [points(cam.get("world_input")), points(cam.get("world_edited"))]
    extra = [residual_caption(picture.edit.figures.residual_px), gate_caption(picture.edit)]
    if picture.solved_on:
        extra.insert(0, f"solved on {picture.solved_on}")
    extra.append(space_explanation(space))
    head_lines, top = head_block(header(space, "edit", extra))
    views = views_block(space, fig, focus, _scene(picture, fig), top,
                        f"edit-{space.get('edit', 0)}",
                        [original, edited, points(space.get("stroke_px"))])
    joints = f"{kind or '?'} {joints_label(cand.get('joints'))}"
    speed = floats(cand.get("speed"), len(original))
    legend = [LegendLine(f"original {joints}{speed_note(speed_range(speed))}", swatch=MUTED,
                         dashed=kind == "relational_line"),
              LegendLine(f"edited {joints}{speed_note(None)}",
                         swatch=CHOSEN, bold=True, dashed=kind == "relational_line"),
              *stroke_legend(space, "; path width ~ joint speed; a frame is a dot on the "
                             "edited path, a bar beside the original"
                             if kind in PATH_KINDS else "")]
    if is_warped(space):
        legend.append(LegendLine("dashed: the target joint in the world (input grey, edited "
                                 "blue)", swatch=INPUT_POSE, dashed=True))
    legend += figure_legend(fig)
    below, below_h = plots_block(edit_plots(picture))
    return compose(f"edit {space.get('edit', '?')}", head_lines, top, views[:2], legend, below,
                   below_h)


def thumbnail_svg(picture: EditPicture, width: float = 240.0, height: float = 160.0,
                  uid: str = "thumb") -> str:
    """A small camera view of an edit for a batch index: the character at t_c (input grey,
    edited blue), the target before and after and the stroke, framed on them. `uid` keeps
    its clip path's id apart from other thumbnails on the same page."""
    from .figure import View, camera_box
    from .space_picture import resolution
    from .svg import svg_open

    space = picture.space
    fig = as_dict(picture.figure)
    cand = chosen_candidate(space)
    edited = points(picture.edit.figures.edited_px)
    focus = [points(cand.get("points_px")), edited, points(space.get("stroke_px"))]
    w, h = resolution(space)
    box = camera_box(fig, focus, 0.12 * h) or (0.0, 0.0, w, h)
    view = View(box, (0.0, 0.0, width, height), uid)
    st = view.style
    out = svg_open(width, height, f"edit {space.get('edit', '?')}: "
                   f"{gate_caption(picture.edit)}")   # its verdict, as the exit code's
    out += view.open("camera-view", "#e9e9e4")
    out += character(fig, "camera", st, box, labels=False)
    kind = str(cand.get("kind", ""))
    out += polyline_body(kind, points(cand.get("points_px")), None, None, MUTED, st, False)
    out += polyline_body(kind, edited, None, None, CHOSEN, st, True)
    out += stroke_lines(points(space.get("stroke_px")), st, 0.6)
    out += ["</g>", "</g>", "</svg>"]
    return "\n".join(out) + "\n"
