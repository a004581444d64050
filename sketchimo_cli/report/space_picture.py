"""The picture of one edit's sketch space (`space_svg`) and the layout it shares with the
edit picture: a header naming the edit and its space, the camera view framed on the
character, the targets and the stroke, the orthographic side view beside it, and a legend.

As in the paper (Sec. 5.1), joint paths are drawn thicker where the joint moves faster, and a
dot marks every frame, so timing is visible in a still picture.
"""

from __future__ import annotations

from collections.abc import Callable

from .figure import View, camera_box, character, image_border, side_view
from .labels import LabelPlacer, LegendLine, legend_rows
from .svg import (
    BRUSHED,
    CHOSEN,
    CONDITIONED,
    EDITED_POSE,
    GROUND,
    HELD,
    INPUT_POSE,
    MUTED,
    PAGE,
    PATH_KINDS,
    STROKE,
    TEXT,
    Point,
    Style,
    as_dict,
    as_list,
    attr,
    bounds_of,
    finite,
    fit_box,
    floats,
    frame_of,
    frame_ticks,
    joints_label,
    num,
    points,
    polyline_body,
    pts_attr,
    runs,
    speed_range,
    stroke_lines,
    svg_open,
    tc_marker,
)

PAGE_W = 1000.0
MARGIN = 10.0
SIDE_W = 330.0
VIEW_MAX_H = 560.0
VIEW_MIN_H = 320.0


# --------------------------------------------------------------------------------------------
# reading a space dict


def candidates(data: dict) -> list[dict]:
    return [c for c in as_list(data.get("candidates")) if isinstance(c, dict)]


def chosen_index(data: dict) -> int | None:
    """Index of the chosen candidate, or None when missing or out of range."""
    chosen = frame_of(data.get("chosen"))
    return chosen if chosen is not None and 0 <= chosen < len(candidates(data)) else None


def chosen_candidate(data: dict) -> dict:
    """The chosen candidate, or an empty dict when there is none."""
    chosen = chosen_index(data)
    return candidates(data)[chosen] if chosen is not None else {}


def frames_of(cand: dict, data: dict, n: int) -> list[int | None] | None:
    """The frame of each vertex: the candidate's `frames`, or for a path whose vertex count
    equals the range length, the range's frames."""
    frames = cand.get("frames")
    if isinstance(frames, (list, tuple)) and len(frames) == n:
        return [frame_of(f) for f in frames]
    rng = data.get("range")
    if (cand.get("kind") in PATH_KINDS and isinstance(rng, (list, tuple)) and len(rng) == 2
            and all(frame_of(r) is not None for r in rng) and rng[1] - rng[0] + 1 == n):
        return list(range(rng[0], rng[1] + 1))
    return None


def resolution(data: dict) -> tuple[float, float]:
    res = data.get("resolution")
    if isinstance(res, (list, tuple)) and len(res) >= 2:
        w, h = finite(res[0]), finite(res[1])
        if w is not None and h is not None and w > 0 and h > 0:
            return w, h
    return 1920.0, 1080.0


def range_label(data: dict) -> str:
    rng = data.get("range")
    if isinstance(rng, (list, tuple)) and len(rng) == 2:
        try:
            return f"frames {rng[0]}-{rng[1]} ({int(rng[1]) - int(rng[0]) + 1} frames)"
        except (TypeError, ValueError):
            pass
    return "frames ?"


def space_name(data: dict) -> str:
    """The space in words: global, local to J, dynamic alpha."""
    space = as_dict(data.get("space"))
    joint = space.get("frame_joint")
    alpha = finite(space.get("dynamic"))
    parts = [f"local to {joint}" if joint else "global"]
    if alpha:
        parts.append(f"dynamic alpha {num(alpha)}")
    return " + ".join(parts) + " space"


def space_explanation(data: dict) -> str:
    """What the space does to the drawn target, one sentence."""
    space = as_dict(data.get("space"))
    joint = space.get("frame_joint")
    alpha = finite(space.get("dynamic"))
    words = []
    if joint:
        words.append(f"paths are drawn relative to {joint}'s parent, frozen at t_c "
                     f"(only {joint}'s chain animates)")
    if alpha:
        words.append(f"each frame is shifted by alpha = {num(alpha)} times the root's motion "
                     "toward the camera, and along the camera's x axis with time")
    if not words:
        return "global space: targets are drawn where they move in the world"
    return ("; ".join(words) + ". Solid: the path as drawn in the space; dashed: the same "
            "joint in the world.")


def header(data: dict, what: str, extra: list[str]) -> list[LegendLine]:
    t_c = frame_of(data.get("frame"))
    lines = [LegendLine(f"{what} {data.get('edit', '?')} | camera {data.get('camera', '?')} | "
                        f"t_c = {t_c if t_c is not None else '?'} | {range_label(data)} | "
                        f"{space_name(data)}", bold=True)]
    lines += [LegendLine(e) for e in extra]
    return lines


def cand_label(i: int, cand: dict, chosen: bool) -> str:
    cost = finite(cand.get("cost"))
    return (f"[{i}] {cand.get('kind', '?')} cost {num(cost) if cost is not None else '-'}"
            f"{' reversed' if cand.get('reversed') else ''}{' (chosen)' if chosen else ''}: "
            f"{joints_label(cand.get('joints'))}")


def speed_note(lim: tuple[float, float] | None) -> str:
    return "" if lim is None else f", speed {num(lim[0])}-{num(lim[1])} units/s"


CONTACT_WORDS = {"held": "held in place by the solve",
                 "free": "not held: its limb moves with the edit",
                 "untouched": "not held: the edit does not move its limb",
                 "detected": "in contact in the motion the edit receives"}


CONTACT_SHORT = {"held": "held", "free": "not held (limb moves)",
                 "untouched": "not held (untouched)", "detected": "in contact"}


def _short_state(contact: dict) -> str:
    fallback = "held" if contact.get("held") else "not held"
    words = CONTACT_SHORT.get(str(contact.get("state")), fallback)
    share = finite(contact.get("drift_of_height"))
    if contact.get("stayed") is False and share is not None:  # it did not stay: say so
        words += (" but slid" if contact.get("held") else ", moved") + \
            f" {contact.get('drift_text') or ''} ({100 * share:.1f}% H)"
    return words


def contact_words(contact: dict) -> str:
    """Whether a contact was held during the edit, in words."""
    state = contact.get("state") or ("held" if contact.get("held") else "free")
    return CONTACT_WORDS.get(str(state), str(state))


def figure_legend(fig: dict, edited: bool = True) -> list[LegendLine]:
    """Legend rows of the character (when the picture has one)."""
    if not fig:
        return []
    if edited:
        rows = [LegendLine("input pose at t_c", swatch=INPUT_POSE, dot=True),
                LegendLine("edited pose at t_c (faint: edited poses over the range)",
                           swatch=EDITED_POSE, dot=True, bold=True)]
    else:
        rows = [LegendLine("pose at t_c of the motion this edit receives (faint: its poses "
                           "over the range)", swatch=EDITED_POSE, dot=True, bold=True)]
    rows.append(LegendLine("ground: lowest foot height over the range", swatch=GROUND))
    kept = [as_dict(c) for c in as_list(fig.get("contacts"))]
    if kept:
        rows.append(LegendLine("contacts in the range: "
                               + "; ".join(f"{c.get('joint')} {c.get('first')}-{c.get('last')} "
                                           f"{_short_state(c)}"
                                           for c in kept[:8]) + " (square on the foot at t_c: "
                               "filled = held)"
                               + (f" (+{len(kept) - 8} more)" if len(kept) > 8 else ""),
                               swatch=HELD))
    else:
        rows.append(LegendLine("no foot contact overlaps the range"))
    return rows


# --------------------------------------------------------------------------------------------
# the shared layout


Scene = Callable[[Style, tuple[float, float, float, float]], list[str]]


DETAIL_COVER = 0.4  # a detail panel when the target and stroke fill less of the view than this
DETAIL_MAX_H = 340.0


def views_block(data: dict, fig: dict, focus: list[list[Point | None]], scene: Scene,
                top: float, uid: str,
                detail: list[list[Point | None]] | None = None) -> tuple[list[str], float, View]:
    """The camera view (framed on the character and `focus`, drawn by `scene` in image
    pixels) and the side view beside it, from `top`; below them a detail panel magnifying
    `detail` (target and stroke) when it fills under DETAIL_COVER of the view, its region
    dashed on the view. Returns lines, the block height and the camera view."""
    width, height = resolution(data)
    box = camera_box(fig, focus, 0.12 * height) or (0.0, 0.0, width, height)
    has_side = bool(as_dict(fig.get("side"))) and frame_of(fig.get("t_c")) is not None
    cam_w = PAGE_W - 2 * MARGIN - ((SIDE_W + MARGIN) if has_side else 0.0)
    cam_h = min(VIEW_MAX_H, max(VIEW_MIN_H, cam_w * box[3] / box[2]))
    view = View(box, (MARGIN, top, cam_w, cam_h), f"{uid}-camera")
    st = view.style
    zoom = fit_box([bounds_of([p for line in detail or [] for p in line])], 0.15,
                   0.04 * height)
    if zoom is not None and (zoom[2] >= DETAIL_COVER * box[2] or zoom[3] >= DETAIL_COVER * box[3]):
        zoom = None
    out = view.open("camera-view", "#e9e9e4")
    out += image_border(width, height, st)
    out += scene(st, box)
    if zoom is not None:
        out.append(f'<rect class="detail-mark" x="{num(zoom[0])}" y="{num(zoom[1])}" '
                   f'width="{num(zoom[2])}" height="{num(zoom[3])}" fill="none" '
                   f'stroke="#3a3a3a" stroke-width="{num(st.px(1.2))}" '
                   f'stroke-dasharray="{num(st.px(5))},{num(st.px(3))}"/>')
    out += ["</g>", "</g>"]
    out.append(f'<text class="view-title" x="{num(MARGIN + 6)}" y="{num(top + 16)}" '
               f'font-size="12.5" fill="{TEXT}">camera {attr(data.get("camera", "?"))} '
               f'(image {num(width, 0)}x{num(height, 0)} px; shown x{num(view.scale)})</text>')
    if has_side:
        _, side = side_view(fig, (PAGE_W - MARGIN - SIDE_W, top, SIDE_W, cam_h), f"{uid}-side")
        out += side
    total = cam_h
    if zoom is not None:
        d_w = PAGE_W - 2 * MARGIN
        d_h = min(DETAIL_MAX_H, max(200.0, d_w * zoom[3] / zoom[2]))
        d_top = top + cam_h + MARGIN
        dview = View(zoom, (MARGIN, d_top, d_w, d_h), f"{uid}-detail")
        out += dview.open("detail-view", "#e9e9e4")
        out += image_border(width, height, dview.style)
        out += scene(dview.style, zoom)
        out += ["</g>", "</g>"]
        out.append(f'<text class="view-title" x="{num(MARGIN + 6)}" y="{num(d_top + 16)}" '
                   f'font-size="12.5" fill="{TEXT}">detail of the dashed box '
                   f'(shown x{num(dview.scale)}): target before and after, and the stroke'
                   '</text>')
        total += MARGIN + d_h
    return out, total, view


def head_block(head: list[LegendLine]) -> tuple[list[str], float]:
    """The header lines and the top of the views below them."""
    lines, height = legend_rows(head, MARGIN, MARGIN, PAGE_W - 2 * MARGIN, PAGE)
    return lines, MARGIN + height + 8


def compose(title: str, head_lines: list[str], top: float, views: tuple[list[str], float],
            legend: list[LegendLine], below: list[str] | None = None,
            below_h: float = 0.0) -> str:
    """Header, views, legend and an optional block below, as one SVG document."""
    view_lines, view_h = views
    leg_top = top + view_h + 8
    leg_lines, leg_h = legend_rows(legend, MARGIN, leg_top, PAGE_W - 2 * MARGIN, PAGE)
    total = leg_top + leg_h + 8 + below_h
    out = svg_open(PAGE_W, total, title)
    out.append(f'<rect class="page" x="0" y="0" width="{num(PAGE_W)}" height="{num(total)}" '
               'fill="#ffffff"/>')
    out += head_lines + view_lines + leg_lines
    if below:
        out.append(f'<g class="below" transform="translate(0 {num(leg_top + leg_h + 8)})">')
        out += below
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def world_path(fig: dict, key: str, colour: str, st: Style) -> list[str]:
    """The target joint's path in the world (dashed), for local and dynamic spaces."""
    pts = points(as_dict(fig.get("camera")).get(key))
    return [f'<polyline class="world-path {key}" points="{pts_attr(r)}" fill="none" '
            f'stroke="{colour}" stroke-width="{num(st.px(1.8))}" '
            f'stroke-dasharray="{num(st.px(6))},{num(st.px(4))}"/>'
            for r in runs(pts) if len(r) >= 2]


def is_warped(data: dict) -> bool:
    space = as_dict(data.get("space"))
    return bool(space.get("frame_joint")) or bool(finite(space.get("dynamic")))


# --------------------------------------------------------------------------------------------
# the space picture


def _space_scene(space: dict, fig: dict) -> Scene:
    def scene(st: Style, box) -> list[str]:
        t_c = frame_of(space.get("frame"))
        cands = candidates(space)
        chosen = chosen_index(space)
        placer = LabelPlacer(st)
        out = character(fig, "camera", st, box, placer=placer, edited=False)
        if is_warped(space):
            out += world_path(fig, "world_input", INPUT_POSE, st)
        out += brushed_band(space, cands, chosen, st)
        rings: list[str] = []
        order = [i for i in range(len(cands)) if i != chosen] + (
            [chosen] if chosen is not None else [])
        for i in order:
            cand = cands[i]
            kind = str(cand.get("kind", ""))
            pts = points(cand.get("points_px"))
            speed = floats(cand.get("speed"), len(pts))
            strong = i == chosen
            colour = CHOSEN if strong else MUTED
            out.append(f'<g class="candidate" data-index="{i}" data-kind="{attr(kind)}" '
                       f'data-joints="{attr(joints_label(cand.get("joints")))}" '
                       f'data-chosen="{"true" if strong else "false"}" stroke="{colour}">')
            out += polyline_body(kind, pts, speed, speed_range(speed), colour, st, strong)
            out.append("</g>")
            if kind in PATH_KINDS:
                if strong:
                    out += frame_ticks(pts, colour, st, "chosen")
                ring = tc_marker(pts, frames_of(cand, space, len(pts)), t_c, box, st, strong,
                                 None if strong else "", placer)
                rings = rings + ring if strong else ring + rings
        out += _correspondence(space, cands, chosen, st)
        out += rings
        out += stroke_lines(points(space.get("stroke_px")), st)
        out += conditioned_stroke(space, st)
        return out
    return scene


def _conditioned_points(data: dict) -> list:
    raw = data.get("conditioned_stroke_px")
    if raw is None:
        raw = as_dict(data.get("stroke")).get("conditioned_px")
    return points(raw)


def _line_ends(data: dict) -> tuple[float, float] | None:
    """A body line's stroke ends read to the line's length (px, as drawn: > 0 continued,
    < 0 trimmed; sketch.plan's `line_ends`), None when none was read."""
    ends = as_dict(data.get("line_ends"))
    start, end = finite(ends.get("start_px")), finite(ends.get("end_px"))
    if start is None or end is None or (start == 0.0 and end == 0.0):
        return None
    return start, end


def _warn_px(data: dict) -> float:
    """The reading an end needs to be named and drawn (sketch.plan.ENDS_WARN_PX): smaller
    ones are jitter, and the picture stays as if nothing was read."""
    warn = finite(as_dict(data.get("line_ends")).get("warn_px"))
    return 1.0 if warn is None else warn


def conditioned_stroke(data: dict, st: Style) -> list[str]:
    """The conditioned stroke (what the solver was given), when the report carries one; a
    body line's stroke continued past its drawn ends to the line's length is dashed there
    (where it was trimmed, the drawn stroke beneath shows alone), by ENDS_WARN_PX or more."""
    pts = _conditioned_points(data)
    if not pts:
        return []
    ends, warn = _line_ends(data), _warn_px(data)
    dashed = tuple(px if px >= warn else 0.0 for px in ends) if ends else (0.0, 0.0)
    return stroke_lines(pts, st, 0.6, CONDITIONED, "conditioned-stroke", dashed)


def _ends_words(data: dict) -> str:
    """', its LeftFoot end read 12.4 px shorter' per end read by the warning's threshold or
    more, then what the picture shows of it; '' when none was."""
    ends = _line_ends(data)
    if ends is None:
        return ""
    info, warn = as_dict(data.get("line_ends")), _warn_px(data)
    parts = [f"its {info.get(key + '_joint', key)} end read {abs(px):.1f} px "
             f"{'longer' if px > 0 else 'shorter'}"
             for key, px in (("start", ends[0]), ("end", ends[1])) if abs(px) >= warn]
    if not parts:
        return ""
    shown = [w for w, read in (("dashed: continued past the drawn end", max(ends) >= warn),
                               ("red alone: the drawn part trimmed off", min(ends) <= -warn))
             if read]
    return f", {' and '.join(parts)} to the line's length ({'; '.join(shown)})"


def stroke_legend(data: dict, note: str = "") -> list[LegendLine]:
    """Legend rows of the strokes drawn: the stroke as drawn (red) and, when the picture
    draws it, the conditioned stroke (purple) the solver matched (with a body line's ends
    read to the line's length, by joint)."""
    rows = [LegendLine("stroke as drawn (dot = start, arrow = end)" + note, swatch=STROKE)]
    if _conditioned_points(data):
        rows.append(LegendLine("conditioned stroke: the drawn stroke smoothed, its hooks cut"
                               f"{_ends_words(data)} "
                               "(what the edit was matched and gated against)",
                               swatch=CONDITIONED))
    return rows


def brushed_band(space: dict, cands: list[dict], chosen: int | None, st: Style) -> list[str]:
    """Under the candidates: a wide translucent band over the chosen path's brushed
    segments (re-timing, linearize and smoothing brushes act only there)."""
    mask = space.get("brushed")
    if chosen is None or not isinstance(mask, list):
        return []
    pts = points(cands[chosen].get("points_px"))
    if len(mask) != len(pts):
        return []
    out = [f'<g class="brushed" stroke="{BRUSHED}" stroke-opacity="0.55" '
           f'stroke-width="{num(st.px(20.0))}" stroke-linecap="round" fill="none">']
    for i in range(len(pts) - 1):
        if mask[i] and mask[i + 1] and pts[i] is not None and pts[i + 1] is not None:
            (x0, y0), (x1, y1) = pts[i], pts[i + 1]  # type: ignore[misc]
            out.append(f'<line x1="{num(x0)}" y1="{num(y0)}" x2="{num(x1)}" y2="{num(y1)}"/>')
    out.append("</g>")
    return out if len(out) > 2 else []


def _correspondence(space: dict, cands: list[dict], chosen: int | None,
                    st: Style) -> list[str]:
    """Thin dotted ties from the chosen target's vertices to their stroke points (c_i)."""
    corr = space.get("correspondence")
    if chosen is None or not isinstance(corr, list):
        return []
    pts = points(cands[chosen].get("points_px"))
    out = [f'<g class="correspondence" stroke="{TEXT}" stroke-opacity="0.35" '
           f'stroke-width="{num(st.px(1.0))}" '
           f'stroke-dasharray="{num(st.px(3))},{num(st.px(3))}">']
    for item in corr:
        item = as_dict(item)
        v = frame_of(item.get("vertex"))
        c = points([item.get("stroke_px")])[0]
        if v is None or not 0 <= v < len(pts) or pts[v] is None or c is None:
            continue
        a = pts[v]
        out.append(f'<line x1="{num(a[0])}" y1="{num(a[1])}" x2="{num(c[0])}" '  # type: ignore[index]
                   f'y2="{num(c[1])}"/>')
    out.append("</g>")
    return out if len(out) > 2 else []


def space_svg(space: dict) -> str:
    """One edit's sketch space as SVG text. The canvas starts with the camera image at its
    own size (user units are image pixels, 0..w x 0..h, so a drawing template made from it
    maps strokes drawn on it straight to pixels): the character at t_c with its onion skins
    and ground (when the dict has a `figure`), every candidate target, the stroke. Below the
    image: a header naming edit, camera, t_c, range and the space (global, local to J,
    dynamic alpha) and what the space does, the side view, and a legend naming every
    candidate with its kind, joints and cost.

    Candidates are groups `<g class="candidate">`, muted grey-blue, the chosen one strong
    blue on a white halo, drawn last; body lines carry joint dots, relational lines are
    dashed, paths are per-segment lines whose width grows with the joint's speed, with a dot
    per frame, and a ring at t_c. For local and dynamic spaces the chosen joint's world path
    is drawn dashed beside its path as shown in the space. The stroke (red, dot at its start,
    arrow at its end) is drawn on top.
    """
    fig = as_dict(space.get("figure"))
    cands = candidates(space)
    chosen = chosen_index(space)
    width, height = resolution(space)
    page_w = max(width, PAGE_W)
    view = View((0.0, 0.0, width, height), (0.0, 0.0, width, height),
                f"space-{space.get('edit', 0)}")
    st = view.style
    image = view.open("camera-view", "#f6f6f3")
    image += image_border(width, height, st)
    image += _space_scene(space, fig)(st, (0.0, 0.0, width, height))
    image += ["</g>", "</g>"]
    head = header(space, "edit", [space_explanation(space)])
    head_lines, head_h = legend_rows(head, MARGIN, height + MARGIN, page_w - 2 * MARGIN)
    top = height + MARGIN + head_h + 8
    side_lines: list[str] = []
    side_h = 0.0
    if fig:
        _, side_lines = side_view(fig, (MARGIN, top, SIDE_W, SIDE_W),
                                  f"space-{space.get('edit', 0)}-side", edited=False)
        side_h = SIDE_W + 8 if side_lines else 0.0
    legend = []
    for i, cand in enumerate(cands):
        lim = speed_range(floats(cand.get("speed"), len(points(cand.get("points_px")))))
        legend.append(LegendLine(cand_label(i, cand, i == chosen) + speed_note(lim),
                                 swatch=CHOSEN if i == chosen else MUTED, bold=i == chosen,
                                 dashed=cand.get("kind") == "relational_line"))
    if not cands:
        legend.append(LegendLine("no candidates"))
    legend += stroke_legend(space, "; path width ~ joint speed, a dot per frame")
    legend += figure_legend(fig, edited=False)
    leg_x = MARGIN + (SIDE_W + MARGIN if side_lines else 0.0)
    leg_lines, leg_h = legend_rows(legend, leg_x, top, page_w - leg_x - MARGIN)
    total = top + max(side_h, leg_h + 8)
    out = svg_open(page_w, total, f"sketch space of edit {space.get('edit', '?')}")
    out.append(f'<rect class="page" x="0" y="0" width="{num(page_w)}" height="{num(total)}" '
               'fill="#ffffff"/>')
    out += image + head_lines + side_lines + leg_lines
    out.append("</svg>")
    return "\n".join(out) + "\n"


__all__ = ["space_svg", "views_block", "compose", "head_block", "header", "figure_legend"]
