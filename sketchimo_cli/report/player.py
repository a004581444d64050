"""A self-contained motion player for the HTML report: the input and edited poses over an
edit's range plus a margin, in the camera view and the orthographic side view, with play /
pause, a frame slider, speed and loop. The stroke and the target paths lie under the figure.

Everything is inline (one `<script>` shared by all players on the page, each player's data
in a `<script type="application/json">`), nothing is fetched. The poses are quantised: each
coordinate is an unsigned 16-bit step from the view's minimum, step = extent / 65534 (at
least 0.01 px or 1e-4 file units), little-endian, base64; 65535 marks a point behind the
camera. A 600-frame, 60-joint edit thus carries 4 x 600 x 60 x 2 x 2 bytes = 576 kB of
poses (768 kB in base64). The player is hidden until the script shows it, so without script
the page still reads (the still pictures are drawn without it).
"""

from __future__ import annotations

import base64
import json

from .figure import View, frame_index, ground_line, image_border
from .svg import (
    CHOSEN,
    EDITED_POSE,
    INPUT_POSE,
    MUTED,
    Point,
    Style,
    as_dict,
    as_list,
    attr,
    bounds_of,
    finite,
    fit_box,
    frame_of,
    num,
    points,
    pts_attr,
    runs,
    stroke_lines,
    text,
)

MISSING = 65535
PLAYER_W = 980.0
SIDE_W = 330.0
VIEW_H = 460.0
GAP = 10.0


def _all_points(fig: dict, view: str) -> list[Point | None]:
    data = as_dict(fig.get(view))
    out: list[Point | None] = []
    for which in ("input", "edited"):
        for frame in as_list(data.get(which)):
            out += points(frame)
    return out


def quantise(frames: list, box_min: Point, step: float) -> str:
    """Poses (frames x joints x [x, y] or None) as base64 of little-endian uint16 steps."""
    out = bytearray()
    for frame in frames:
        for p in points(frame):
            if p is None:
                qx = qy = MISSING
            else:
                qx = min(MISSING - 1, max(0, round((p[0] - box_min[0]) / step)))
                qy = min(MISSING - 1, max(0, round((p[1] - box_min[1]) / step)))
            out += qx.to_bytes(2, "little") + qy.to_bytes(2, "little")
    return base64.b64encode(bytes(out)).decode("ascii")


def _encoding(fig: dict, view: str, min_step: float) -> dict | None:
    data = as_dict(fig.get(view))
    box = bounds_of(_all_points(fig, view))
    if box is None:
        return None
    step = max(min_step, max(box[2], box[3]) / (MISSING - 1))
    step = float(f"{step:.6g}")
    while max(box[2], box[3]) / step > MISSING - 1:  # rounding the step must not overflow
        step *= 1.0001
        step = float(f"{step:.6g}")
    origin = (box[0], box[1])
    return {"origin": [round(origin[0], 6), round(origin[1], 6)], "step": step,
            "input": quantise(as_list(data.get("input")), origin, step),
            "edited": quantise(as_list(data.get("edited")), origin, step)}


def _pose_group(parents: list, pose: list[Point | None], colour: str, st: Style,
                which: str, width: float) -> list[str]:
    """Every bone and joint of a pose (hidden where missing), for the script to move."""
    out = [f'<g class="pose {which}" stroke="{colour}" fill="{colour}" '
           f'stroke-width="{num(st.px(width))}" stroke-linecap="round">']
    for j, parent in enumerate(parents):
        if not isinstance(parent, int) or parent < 0:
            continue
        p = pose[j] if j < len(pose) else None
        q = pose[parent] if parent < len(pose) else None
        if p is None or q is None:
            out.append(f'<line data-joint="{j}" x1="0" y1="0" x2="0" y2="0" display="none"/>')
        else:
            out.append(f'<line data-joint="{j}" x1="{num(p[0])}" y1="{num(p[1])}" '
                       f'x2="{num(q[0])}" y2="{num(q[1])}"/>')
    for j in range(len(parents)):
        p = pose[j] if j < len(pose) else None
        where = f'cx="{num(p[0])}" cy="{num(p[1])}"' if p else 'cx="0" cy="0" display="none"'
        out.append(f'<circle data-joint="{j}" {where} r="{num(st.px(width * 0.9))}" '
                   'stroke="none"/>')
    out.append("</g>")
    return out


def _poses_at(fig: dict, view: str, which: str, frame: int) -> list[Point | None]:
    i = frame_index(fig, frame)
    poses = as_list(as_dict(fig.get(view)).get(which))
    return points(poses[i]) if i is not None and i < len(poses) else []


def _view_svg(fig: dict, view_name: str, view: View, under: list[str]) -> list[str]:
    parents = as_list(fig.get("parents"))
    t_c = frame_of(fig.get("t_c")) or 0
    st = view.style
    out = view.open(f"view-{view_name}", "#e9e9e4" if view_name == "camera" else "#ffffff")
    out += under
    out += ground_line(fig, view_name, st, view.box)
    out += _pose_group(parents, _poses_at(fig, view_name, "input", t_c), INPUT_POSE, st,
                       "input", 2.6)
    out += _pose_group(parents, _poses_at(fig, view_name, "edited", t_c), EDITED_POSE, st,
                       "edited", 2.6)
    out += ["</g>", "</g>"]
    return out


def _paths(lines: list[tuple[list[Point | None], str, str]], st: Style) -> list[str]:
    out = []
    for pts, colour, cls in lines:
        out += [f'<polyline class="{cls}" points="{pts_attr(r)}" fill="none" '
                f'stroke="{colour}" stroke-width="{num(st.px(2.0))}"/>'
                for r in runs(pts) if len(r) >= 2]
    return out


def player_html(fig: dict, uid: str, stroke: list | None = None,
                target_input: list | None = None, target_edited: list | None = None,
                resolution: tuple[float, float] | None = None, title: str = "") -> str:
    """The player of one figure (report/scene.py) as an HTML fragment; `stroke` and the
    target paths (pixel polylines) are drawn under the camera view's figure."""
    cam_enc = _encoding(fig, "camera", 0.01)
    side_enc = _encoding(fig, "side", 1e-4)
    frames = as_list(fig.get("frames"))
    if cam_enc is None or len(frames) != 2 or any(frame_of(f) is None for f in frames):
        return ""
    t_c = frame_of(fig.get("t_c"))
    t_c = t_c if t_c is not None and frames[0] <= t_c <= frames[1] else frames[0]
    stroke_pts = points(stroke)
    t_in, t_out = points(target_input), points(target_edited)
    cam_box = fit_box([bounds_of(_all_points(fig, "camera")), bounds_of(stroke_pts),
                       bounds_of(t_in + t_out)], 0.05, 40.0)
    side_box = fit_box([bounds_of(_all_points(fig, "side"))], 0.05,
                       0.2 * float(fig.get("height") or 1.0))
    cam_w = PLAYER_W - SIDE_W - GAP if side_box else PLAYER_W
    assert cam_box is not None
    cam_h = min(VIEW_H, max(300.0, cam_w * cam_box[3] / cam_box[2]))
    cam_view = View(cam_box, (0.0, 0.0, cam_w, cam_h), f"{uid}-pcam")
    st = cam_view.style
    under = []
    if resolution:
        under += image_border(resolution[0], resolution[1], st)
    under += _paths([(t_in, MUTED, "target-input"), (t_out, CHOSEN, "target-edited")], st)
    under += stroke_lines(stroke_pts, st, 0.8) if stroke_pts else []
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" class="player-svg" '
           f'width="{num(PLAYER_W, 0)}" height="{num(cam_h, 0)}" '
           f'viewBox="0 0 {num(PLAYER_W, 0)} {num(cam_h, 0)}">']
    svg += _view_svg(fig, "camera", cam_view, under)
    if side_box:
        side_view = View(side_box, (PLAYER_W - SIDE_W, 0.0, SIDE_W, cam_h), f"{uid}-pside")
        side = as_dict(fig.get("side"))
        side_under = _paths([(points(side.get("path_input")), INPUT_POSE, "target-input"),
                             (points(side.get("path_edited")), EDITED_POSE, "target-edited")],
                            side_view.style)
        svg += _view_svg(fig, "side", side_view, side_under)
        svg.append(f'<text x="{num(PLAYER_W - SIDE_W + 6)}" y="16" font-size="12.5" '
                   'fill="#1e1e1e">side view (orthographic), camera on the left</text>')
    svg.append(f'<text x="6" y="16" font-size="12.5" fill="#1e1e1e">camera '
               f'{attr(as_dict(fig.get("camera")).get("name", ""))}</text>')
    svg.append("</svg>")
    rng = as_list(fig.get("range"))
    rng = rng if len(rng) == 2 and all(frame_of(r) is not None for r in rng) else None
    data = {"first": frames[0], "last": frames[1], "t_c": t_c, "range": rng,
            "fps": finite(fig.get("fps")) or 30.0,
            "parents": as_list(fig.get("parents")),
            "views": {"camera": cam_enc, **({"side": side_enc} if side_box else {})}}
    payload = json.dumps(data, sort_keys=True, separators=(",", ":"),
                         allow_nan=False).replace("</", "<\\/")
    chosen = ' selected="selected"'
    speed = "".join(f'<option value="{v}"{chosen if v == "1" else ""}>{v}x</option>'
                    for v in ("0.25", "0.5", "1", "2"))
    return "\n".join([
        f'<div class="player" id="player-{attr(uid)}" hidden="hidden">',
        f'<div class="player-title">{text(title)}</div>' if title else "",
        *svg,
        '<div class="controls">',
        '<button type="button" class="play">play</button>',
        f'<input type="range" class="frame" min="{frames[0]}" max="{frames[1]}" step="1" '
        f'value="{t_c}" aria-label="frame"/>',
        f'<span class="frame-label">frame {t_c}</span>',
        f'<label>speed <select class="speed">{speed}</select></label>',
        '<label><input type="checkbox" class="loop" checked="checked"/> loop</label>',
        '<span class="key"><span style="color:#8a8a8a">&#9632; input</span> '
        '<span style="color:#1450a8">&#9632; edited</span>'
        + (f" &#183; range {rng[0]}-{rng[1]}, margin outside" if rng else "")
        + "</span>",
        "</div>",
        f'<script type="application/json" class="player-data">{payload}</script>',
        "</div>",
        '<noscript><p class="note">The player needs script; the still pictures below show '
        "the same edit at t_c.</p></noscript>",
    ]) + "\n"


PLAYER_JS = r"""
(function () {
  function decode(b64) {
    var s = atob(b64), n = s.length >> 1, out = new Uint16Array(n);
    for (var i = 0; i < n; i++) out[i] = s.charCodeAt(2 * i) | (s.charCodeAt(2 * i + 1) << 8);
    return out;
  }
  function setup(root) {
    var data = JSON.parse(root.querySelector("script.player-data").textContent);
    var J = data.parents.length, views = [];
    Object.keys(data.views).sort().forEach(function (name) {
      var v = data.views[name];
      ["input", "edited"].forEach(function (which) {
        var g = root.querySelector("g.view-" + name + " g.pose." + which);
        views.push({v: v, q: decode(v[which]), lines: g.querySelectorAll("line"),
                    dots: g.querySelectorAll("circle")});
      });
    });
    var slider = root.querySelector("input.frame"), label = root.querySelector(".frame-label");
    var button = root.querySelector("button.play"), speed = root.querySelector("select.speed");
    var loop = root.querySelector("input.loop");
    var frame = data.t_c, playing = false, last = null, acc = 0;
    function place(V, i) {
      var pos = new Array(J);
      for (var j = 0; j < J; j++) {
        var k = (i * J + j) * 2, qx = V.q[k], qy = V.q[k + 1];
        pos[j] = qx === 65535 ? null : [V.v.origin[0] + qx * V.v.step,
                                        V.v.origin[1] + qy * V.v.step];
      }
      V.dots.forEach(function (c) {
        var p = pos[+c.getAttribute("data-joint")];
        if (p) { c.setAttribute("cx", p[0].toFixed(2)); c.setAttribute("cy", p[1].toFixed(2));
                 c.removeAttribute("display"); } else c.setAttribute("display", "none");
      });
      V.lines.forEach(function (l) {
        var j = +l.getAttribute("data-joint"), p = pos[j], q = pos[data.parents[j]];
        if (p && q) {
          l.setAttribute("x1", p[0].toFixed(2)); l.setAttribute("y1", p[1].toFixed(2));
          l.setAttribute("x2", q[0].toFixed(2)); l.setAttribute("y2", q[1].toFixed(2));
          l.removeAttribute("display");
        } else l.setAttribute("display", "none");
      });
    }
    function draw() {
      var i = frame - data.first;
      views.forEach(function (V) { place(V, i); });
      slider.value = frame;
      var inside = data.range && frame >= data.range[0] && frame <= data.range[1];
      label.textContent = "frame " + frame + (frame === data.t_c ? " (t_c)" : "") +
                          (inside ? "" : " (margin)");
      root.setAttribute("data-frame", frame);
    }
    function tick(ts) {
      if (!playing) return;
      if (last !== null) acc += (ts - last) / 1000 * data.fps * parseFloat(speed.value);
      last = ts;
      while (acc >= 1) {
        acc -= 1; frame += 1;
        if (frame > data.last) {
          if (loop.checked) frame = data.first;
          else { frame = data.last; stop(); break; }
        }
      }
      draw();
      if (playing) window.requestAnimationFrame(tick);
    }
    function stop() { playing = false; button.textContent = "play"; }
    button.addEventListener("click", function () {
      if (playing) { stop(); return; }
      if (frame >= data.last && !loop.checked) frame = data.first;
      playing = true; last = null; acc = 0; button.textContent = "pause";
      window.requestAnimationFrame(tick);
    });
    slider.addEventListener("input", function () { stop(); frame = +slider.value; draw(); });
    root.tabIndex = 0;  // focused, the player takes space (play/pause) and arrows (step)
    root.addEventListener("keydown", function (e) {
      if (e.key === " ") { button.click(); e.preventDefault(); return; }
      var step = e.key === "ArrowRight" ? 1 : e.key === "ArrowLeft" ? -1 : 0;
      if (!step || e.target === slider) return;
      stop(); frame = Math.min(data.last, Math.max(data.first, frame + step)); draw();
      e.preventDefault();
    });
    root.hidden = false;
    draw();
  }
  document.querySelectorAll("div.player").forEach(setup);
})();
"""

