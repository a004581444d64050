"""The character in a picture: stick figures of the input and edited poses, onion skins, the
ground line, held contacts on the feet and labels on the selected and moved joints, in the
camera's view and in the orthographic side view of a `figure` dict (report/scene.py).

Views are drawn in their own coordinates (image pixels, or file units for the side view)
inside a group that scales them onto a panel of the page; sizes use a `Style` whose zoom is
that scale, so lines and text keep their page size.
"""

from __future__ import annotations

from dataclasses import dataclass

from .labels import LabelPlacer
from .svg import (
    EDITED_POSE,
    GROUND,
    HELD,
    INPUT_POSE,
    MUTED_RING,
    TEXT,
    Box,
    Point,
    Style,
    as_dict,
    as_list,
    attr,
    bounds_of,
    dim,
    fit_box,
    frame_of,
    halo_text,
    num,
    points,
    pts_attr,
    runs,
)

ONION_COUNT = 6  # onion-skin poses over the range


@dataclass(frozen=True)
class View:
    """A region `box` of a view's coordinates shown on the page `panel` (both x0, y0, w, h),
    scaled with the aspect kept and centred."""

    box: Box
    panel: Box
    uid: str

    @property
    def scale(self) -> float:
        return min(self.panel[2] / self.box[2], self.panel[3] / self.box[3])

    @property
    def style(self) -> Style:
        return Style(self.scale)

    def to_page(self, p: Point) -> Point:
        s = self.scale
        ox = self.panel[0] + (self.panel[2] - self.box[2] * s) / 2 - self.box[0] * s
        oy = self.panel[1] + (self.panel[3] - self.box[3] * s) / 2 - self.box[1] * s
        return ox + p[0] * s, oy + p[1] * s

    def open(self, cls: str, background: str = "#ffffff") -> list[str]:
        """The clip path and the opening of the scaled group (close with `</g></g>`)."""
        x, y, w, h = self.panel
        ox, oy = self.to_page((0.0, 0.0))
        return [f'<clipPath id="clip-{attr(self.uid)}"><rect x="{num(x)}" y="{num(y)}" '
                f'width="{num(w)}" height="{num(h)}"/></clipPath>',
                f'<rect class="panel" x="{num(x)}" y="{num(y)}" width="{num(w)}" '
                f'height="{num(h)}" fill="{background}" stroke="#c8c8c8"/>',
                f'<g class="{cls}" clip-path="url(#clip-{attr(self.uid)})">',
                f'<g class="view-content" data-box="{num(self.box[0])} {num(self.box[1])} '
                f'{num(self.box[2])} {num(self.box[3])}" '
                f'transform="translate({num(ox, 3)} {num(oy, 3)}) scale({num(self.scale, 5)})">']


def frame_index(fig: dict, frame: int) -> int | None:
    """Index of a frame in the figure's per-frame lists, or None outside its window."""
    frames = as_list(fig.get("frames"))
    if len(frames) != 2 or frame_of(frames[0]) is None:
        return None
    i = frame - frames[0]
    return i if 0 <= i <= frames[1] - frames[0] else None


def pose(fig: dict, view: str, which: str, frame: int) -> list[Point | None]:
    """The joints of one pose ("input" or "edited") at a frame in a view ("camera", "side")."""
    i = frame_index(fig, frame)
    poses = as_list(as_dict(fig.get(view)).get(which))
    if i is None or i >= len(poses):
        return []
    return points(poses[i])


def onion_frames(fig: dict) -> list[int]:
    """About ONION_COUNT frames spread over the range, t_c left out (it is drawn in full)."""
    rng = as_list(fig.get("range"))
    t_c = frame_of(fig.get("t_c"))
    if len(rng) != 2 or frame_of(rng[0]) is None or frame_of(rng[1]) is None:
        return []
    step = max(1, (rng[1] - rng[0]) // ONION_COUNT)
    return [f for f in range(rng[0], rng[1] + 1, step) if f != t_c]


def bones(parents: list, joints: list[Point | None], colour: str, st: Style, cls: str,
          width: float, names: list | None = None, dots: bool = True) -> list[str]:
    """A stick figure: a line from each joint to its parent, a dot on each joint (with its
    name in `data-joint`, so a test or a script can find it)."""
    out = [f'<g class="pose {cls}" stroke="{colour}" fill="{colour}" '
           f'stroke-width="{num(st.px(width))}" stroke-linecap="round">']
    for j, p in enumerate(joints):
        parent = parents[j] if j < len(parents) else -1
        if p is None or not isinstance(parent, int) or not 0 <= parent < len(joints):
            continue
        q = joints[parent]
        if q is not None:
            out.append(f'<line data-joint="{j}" x1="{num(p[0])}" y1="{num(p[1])}" '
                       f'x2="{num(q[0])}" y2="{num(q[1])}"/>')
    if dots:
        for j, p in enumerate(joints):
            if p is None:
                continue
            name = f' data-name="{attr(names[j])}"' if names and j < len(names) else ""
            out.append(f'<circle data-joint="{j}"{name} cx="{num(p[0])}" cy="{num(p[1])}" '
                       f'r="{num(st.px(width * 0.9))}" stroke="none"/>')
    out.append("</g>")
    return out


def figure_bounds(fig: dict, view: str) -> Box | None:
    """The box holding the input and edited poses at t_c and the onion skins in a view."""
    t_c = frame_of(fig.get("t_c"))
    if t_c is None:
        return None
    pts: list[Point | None] = []
    for frame in [t_c, *onion_frames(fig)]:
        pts += pose(fig, view, "input", frame) + pose(fig, view, "edited", frame)
    return bounds_of(pts)


def ground_line(fig: dict, view: str, st: Style, box: Box) -> list[str]:
    """The ground (lowest foot height over the range) as a line: a projected polyline in
    the camera view, a horizontal line across the side view."""
    data = as_dict(fig.get(view))
    if view == "camera":
        pts = points(data.get("ground"))
    else:
        y = data.get("ground")
        if not isinstance(y, (int, float)):
            return []
        pts = [(box[0] - box[2], float(y)), (box[0] + 2 * box[2], float(y))]
    out = [f'<g class="ground" stroke="{GROUND}" stroke-width="{num(st.px(2.0))}" '
           f'fill="none">']
    out += [f'<polyline points="{pts_attr(r)}"/>' for r in runs(pts) if len(r) >= 2]
    out.append("</g>")
    return out if len(out) > 2 else []


def contact_marks(fig: dict, view: str, frame: int, st: Style) -> list[str]:
    """A square on each contact joint in contact at `frame`: filled green when the edit held
    it, hollow grey when it did not."""
    names = as_list(fig.get("joints"))
    edited = pose(fig, view, "edited", frame)
    out = ['<g class="contacts">']
    for c in as_list(fig.get("contacts")):
        c = as_dict(c)
        if not (frame_of(c.get("first")) is not None and c["first"] <= frame <= c.get("last", -1)):
            continue
        j = names.index(c.get("joint")) if c.get("joint") in names else None
        if j is None or j >= len(edited) or edited[j] is None:
            continue
        x, y = edited[j]  # type: ignore[misc]
        s = st.px(9.0)
        held = bool(c.get("held"))
        fill = HELD if held else "none"
        colour = HELD if held else MUTED_RING
        out.append(f'<rect class="{"held" if held else "free"}" data-joint="{attr(c["joint"])}" '
                   f'x="{num(x - s / 2)}" y="{num(y - s / 2)}" width="{num(s)}" '
                   f'height="{num(s)}" fill="{fill}" fill-opacity="0.8" stroke="{colour}" '
                   f'stroke-width="{num(st.px(1.8))}"/>')
    out.append("</g>")
    return out if len(out) > 2 else []


def joint_labels(fig: dict, view: str, frame: int, st: Style,
                 placer: LabelPlacer) -> list[str]:
    """Names on the selected joints (bold) and on the other moved joints (and the
    translated joint), beside the edited pose, placed so they do not overlap."""
    names = as_list(fig.get("joints"))
    edited = pose(fig, view, "edited", frame)
    selected = [n for n in as_list(fig.get("selected")) if n in names]
    moved = [n for n in as_list(fig.get("moving")) if n in names and n not in selected]
    translated = fig.get("translated")
    if translated in names and translated not in selected:
        moved.append(translated)
    out = ['<g class="joint-labels">']
    size = st.small
    for name, bold in [(n, True) for n in selected] + [(n, False) for n in moved]:
        j = names.index(name)
        if j >= len(edited) or edited[j] is None:
            continue
        x, y = edited[j]  # type: ignore[misc]
        short = str(name).rsplit(":", 1)[-1]
        spot = placer.place(x, y, short, size)
        if spot is None:
            continue
        out.append(halo_text(spot[0], spot[1], short, size, TEXT if bold else MUTED_RING, st,
                             spot[2], bold=bold, cls="joint-label"))
    out.append("</g>")
    return out if len(out) > 2 else []


def character(fig: dict, view: str, st: Style, box: Box, labels: bool = True,
              placer: LabelPlacer | None = None, edited: bool = True) -> list[str]:
    """The whole character of a still: ground, faint onion skins over the range, the input
    pose at t_c (grey) under the edited one (blue), contacts and labels. Without `edited`
    (a space not yet solved) only the input pose is drawn, in blue."""
    t_c = frame_of(fig.get("t_c"))
    if t_c is None or not pose(fig, view, "input", t_c):
        return []
    parents = as_list(fig.get("parents"))
    names = as_list(fig.get("joints"))
    which = "edited" if edited else "input"
    out = ground_line(fig, view, st, box)
    out.append('<g class="onion" opacity="0.22">')
    for frame in onion_frames(fig):
        out += bones(parents, pose(fig, view, which, frame), EDITED_POSE, st,
                     f"onion-{frame}", 1.6, dots=False)
    out.append("</g>")
    if edited:
        out += bones(parents, pose(fig, view, "input", t_c), INPUT_POSE, st, "input", 3.0,
                     names)
    out += bones(parents, pose(fig, view, which, t_c), EDITED_POSE, st, which, 3.0, names)
    out += contact_marks(fig, view, t_c, st)
    if labels:
        out += joint_labels(fig, view, t_c, st, placer or LabelPlacer(st))
    return out


def side_view(fig: dict, panel: Box, uid: str, frame: int | None = None,
              edited: bool = True) -> tuple[View | None, list[str]]:
    """The orthographic side panel: ground, the target's world path before/after, the input
    and edited poses at `frame` (t_c by default) with onion skins, and where the camera
    looks from. Returns the view (for a player) and the lines."""
    side = as_dict(fig.get("side"))
    t_c = frame_of(fig.get("t_c"))
    if t_c is None or not side:
        return None, []
    frame = t_c if frame is None else frame
    path_in = points(side.get("path_input"))
    path_out = points(side.get("path_edited"))
    box = fit_box([figure_bounds(fig, "side"), bounds_of(path_in + path_out)], 0.08,
                  0.2 * float(fig.get("height") or 1.0))
    if box is None:
        return None, []
    view = View(box, panel, uid)
    st = view.style
    parents = as_list(fig.get("parents"))
    names = as_list(fig.get("joints"))
    out = view.open("side-view")
    out += ground_line(fig, "side", st, box)
    out += [f'<polyline class="path-input" points="{pts_attr(r)}" fill="none" '
            f'stroke="{INPUT_POSE}" stroke-width="{num(st.px(1.8))}"/>'
            for r in runs(path_in) if len(r) >= 2]
    out += [f'<polyline class="path-edited" points="{pts_attr(r)}" fill="none" '
            f'stroke="{EDITED_POSE}" stroke-width="{num(st.px(1.8))}"/>'
            for r in runs(path_out) if len(r) >= 2]
    if edited:
        out += bones(parents, pose(fig, "side", "input", frame), INPUT_POSE, st, "input", 2.6,
                     names)
        out += bones(parents, pose(fig, "side", "edited", frame), EDITED_POSE, st, "edited",
                     2.6, names)
    else:  # a space not yet solved: the one pose the edit receives
        out += bones(parents, pose(fig, "side", "input", frame), EDITED_POSE, st, "input", 2.6,
                     names)
    out += ["</g>", "</g>"]
    x, y, w, h = panel
    axis = str(side.get("axis", "camera depth"))
    out.append(f'<text class="view-title" x="{num(x + 6)}" y="{num(y + 16)}" '
               f'font-size="12.5" fill="{TEXT}">side view (orthographic), camera on the left'
               '</text>')
    out.append(f'<text class="view-note" x="{num(x + 6)}" y="{num(y + h - 6)}" '
               f'font-size="12" fill="{MUTED_RING}">horizontal: {attr(axis)}</text>')
    return view, out


def camera_box(fig: dict, extra: list[list[Point | None]], min_side: float) -> Box | None:
    """The camera-view region a picture frames: the character at t_c and its onion skins,
    plus `extra` polylines (stroke, target paths), padded."""
    boxes = [figure_bounds(fig, "camera") if fig else None]
    boxes += [bounds_of(line) for line in extra]
    return fit_box(boxes, 0.08, min_side)


def image_border(width: float, height: float, st: Style) -> list[str]:
    """The camera image's background and border (where the framing shows it)."""
    return [f'<rect class="image" x="0" y="0" width="{dim(width)}" height="{dim(height)}" '
            f'fill="#f6f6f3" stroke="#7d7d7d" stroke-width="{num(st.px(1.5))}"/>']
