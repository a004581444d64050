"""The HTML report of a run (`html_report`) and the index page of a batch (`index_page`).

A report is one self-contained file: styles, pictures (inline SVG), player data and its script
all inline, nothing fetched, so it can be archived or mailed on its own. Without script it
still reads: the summary, the still pictures and the figures are plain HTML and SVG.
"""

from __future__ import annotations

import html as _html
import math
from typing import TYPE_CHECKING

from .. import __version__
from ..solve.result import CONTACT_STAY_TOL
from .edit_picture import edit_svg
from .player import PLAYER_JS, player_html
from .report import EXIT_CODES, edit_passed, gate_text, gate_words
from .space_picture import (
    chosen_candidate,
    contact_words,
    is_warped,
    range_label,
    resolution,
    space_explanation,
    space_name,
)
from .svg import as_dict, as_list, finite, joints_label, num

if TYPE_CHECKING:
    from ..solve.result import EditFigures
    from .edit_picture import EditPicture
    from .report import EditReport, RunReport

CSS = """
body { font-family: DejaVu Sans, Helvetica, Arial, sans-serif; margin: 24px; color: #1e1e1e;
       background: #ffffff; font-size: 15px; }
h1 { font-size: 22px; margin: 0 0 12px 0; }
h2 { font-size: 18px; margin: 28px 0 8px 0; }
p.note { margin: 4px 0; }
p.gate.pass { color: #17742b; }
p.gate.fail { color: #c0141c; font-weight: bold; }
table { border-collapse: collapse; margin: 8px 0 16px 0; font-size: 14px; }
th, td { border: 1px solid #c8c8c8; padding: 4px 8px; text-align: left; vertical-align: top; }
th { background: #efefef; }
td.num { text-align: right; font-family: DejaVu Sans Mono, Menlo, Consolas, monospace; }
tr.fail td { background: #fde3e3; }
td.fail { color: #c0141c; font-weight: bold; }
td.pass, td.ok { color: #17742b; font-weight: bold; }
dl.inputs { display: grid; grid-template-columns: max-content auto; gap: 2px 14px;
            font-size: 14px; }
dl.inputs dt { font-weight: bold; }
dl.inputs dd { margin: 0; font-family: DejaVu Sans Mono, Menlo, Consolas, monospace;
               word-break: break-all; }
.figure svg { max-width: 100%; height: auto; border: 1px solid #d0d0d0; }
.player { margin: 8px 0 16px 0; }
.player svg { max-width: 100%; height: auto; border: 1px solid #d0d0d0; }
.controls { display: flex; gap: 14px; align-items: center; font-size: 14px; margin: 6px 0; }
.controls input.frame { width: 420px; }
table.figures td:first-child { font-weight: bold; white-space: nowrap; }
img.thumb { width: 240px; border: 1px solid #d0d0d0; }
"""

SKIP_FIGURES = ("per_vertex_after", "edited_px", "per_frame")


def residual_figures(edit: EditReport) -> list[float | None]:
    """[before mean, before max, after mean, after max] (figures, not the verdict: an edit
    passes or fails by its gate, `edit_passed`)."""
    res = edit.figures.residual_px
    return [finite(v) for v in (res.before.mean, res.before.max, res.after.mean, res.after.max)]


def esc(value: object) -> str:
    return _html.escape(str(value), quote=True)


def compact(value: object, depth: int = 0) -> str:
    """A short readable text for a figure of any JSON shape (floats with two decimals, long
    numeric lists summarised)."""
    if isinstance(value, bool) or value is None:
        return str(value).lower() if value is not None else "-"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return num(value) if math.isfinite(value) else str(value)
    if isinstance(value, dict):
        if not value:
            return "-"
        inner = ", ".join(f"{k}: {compact(v, depth + 1)}" for k, v in value.items()
                          if k not in SKIP_FIGURES)
        return f"{{{inner}}}" if depth else inner
    if isinstance(value, (list, tuple)):
        if not value:
            return "none"
        nums = [finite(v) for v in value if not isinstance(v, bool)]
        if len(value) > 8 and all(v is not None for v in nums) and len(nums) == len(value):
            return f"{len(value)} values, {num(min(nums))}..{num(max(nums))}"  # type: ignore[type-var]
        items = [compact(v, depth + 1) for v in value[:8]]
        more = f", ... ({len(value)} in all)" if len(value) > 8 else ""
        flat = all(not isinstance(v, (dict, list, tuple)) for v in value)
        joined = (", " if flat else "; ").join(items) + more
        return joined if depth == 0 else f"[{joined}]"
    return str(value)


def held_in_range(figures: EditFigures) -> str:
    """The held contacts that overlap the edit's range (of how many held over the clip)."""
    held, (first, last) = figures.held_contacts, figures.range
    inside = [c for c in held if c.first <= last and c.last >= first]
    runs = "; ".join(f"{c.joint} {c.first}-{c.last}" for c in inside) or "none"
    return f"{len(inside)} overlap the range (of {len(held)} held over the clip): {runs}"


def target_text(edit: EditReport | None) -> str:
    if edit is None:
        return f"? {joints_label(None)}"
    target = edit.figures.target
    return f"{target.kind} {joints_label(target.joints)}"


def _space(edit: EditReport | None) -> dict:
    """The edit's space and range, as the space picture's helpers read them."""
    return {"space": edit.space, "range": edit.figures.range} if edit is not None else {}


def _head(title: str) -> list[str]:
    return ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8"/>',
            f"<title>{esc(title)}</title>", f"<style>{CSS}</style>", "</head>", "<body>",
            f"<h1>{esc(title)}</h1>"]


def _summary(edits: list[EditReport], pictures: list[EditPicture]) -> tuple[list[str], int]:
    """The summary table, each edit judged as the exit code judges it: by its status (its
    gate, the figure the gate names against the limit; the solver; the pins), never by a
    residual re-judged here."""
    n_fail = 0
    table = ['<table class="summary">', "<thead><tr><th>edit</th><th>target</th>"
             "<th>range</th><th>space</th><th>solved on</th><th>before mean px</th>"
             "<th>before max px</th><th>after mean px</th><th>after max px</th>"
             "<th>gated figure</th><th>gated px</th><th>limit px</th>"
             "<th>solver</th><th>status</th><th>result</th></tr></thead>", "<tbody>"]
    for i, edit in enumerate(edits):
        vals = residual_figures(edit)
        ok = edit_passed(edit.status)
        n_fail += 0 if ok else 1
        rng = edit.figures.range
        rng_text = f"{rng[0]}-{rng[1]}"
        cells = "".join(f'<td class="num">{num(v) if v is not None else "-"}</td>'
                        for v in vals)
        gate = edit.gate
        gate_cells = (f'<td class="gate" title="{esc(gate.figure)}">'
                      f"{esc(gate_words(gate.figure))} ({esc(gate.figure)})</td>"
                      + "".join(f'<td class="num">{num(v) if v is not None else "-"}</td>'
                                for v in (finite(gate.value), finite(gate.limit))))
        verdict = "pass" if ok else "fail"
        table.append(f'<tr class="{verdict}"><td><a href="#edit-{i}">'
                     f'{esc(edit.edit)}</a></td><td>{esc(target_text(edit))}</td>'
                     f"<td>{esc(rng_text)}</td><td>{esc(space_name(_space(edit)))}</td>"
                     f"<td>{esc(_solved_on(pictures, i))}</td>{cells}{gate_cells}"
                     f"<td>{esc(edit.figures.solver.status)}</td>"
                     f"<td>{esc(edit.status.replace('_', ' '))}</td>"
                     f'<td class="{verdict}">{verdict.upper()}</td></tr>')
    return table + ["</tbody>", "</table>"], n_fail


def gate_line(edit: EditReport) -> str:
    """An edit's verdict in one sentence: the gated figure, its value against the limit and
    the edit's status (what its exit code says)."""
    verdict = "pass" if edit_passed(edit.status) else "FAIL"
    where = f"; worst {edit.gate.worst}" if getattr(edit.gate, "worst", None) else ""
    return (f"gate: {gate_text(edit.gate)} ({edit.gate.figure}){where}; status "
            f"{edit.status.replace('_', ' ')}: {verdict}")


def _solved_on(pictures: list[EditPicture], i: int) -> str:
    if i < len(pictures):
        return pictures[i].solved_on
    return "the input clip" if i == 0 else f"the result of edit {i - 1}"


def _contacts_table(fig: dict) -> list[str]:
    kept = [as_dict(c) for c in as_list(fig.get("contacts"))]
    if not fig:
        return []
    if not kept:
        return ['<p class="note">No foot contact overlaps this edit\'s range.</p>']
    out = ['<table class="contacts"><thead><tr><th>contact joint</th><th>frames</th>'
           "<th>during the edit</th><th>drift</th><th>stayed</th></tr></thead><tbody>"]
    for c in kept:
        held = bool(c.get("held"))
        stayed = c.get("stayed")
        slid = held and stayed is False
        drift = finite(c.get("drift_of_height"))
        drift_cell = (f"{c.get('drift_text')} ({100 * drift:.2f}% of height)"
                      if drift is not None else "-")
        stay_cell = ("-" if stayed is None else "yes" if stayed else
                     f"no: slid over {100 * CONTACT_STAY_TOL:g}% of height while held" if held
                     else f"no: moved over {100 * CONTACT_STAY_TOL:g}% of height")
        words = ("held (constrained) by the solve, but it did not stay" if slid
                 else contact_words(c))
        out.append(f'<tr class="{"fail" if slid else ""}"><td>{esc(c.get("joint"))}</td>'
                   f"<td>{esc(c.get('first'))}-{esc(c.get('last'))}</td>"
                   f"<td class=\"{'ok' if held and not slid else ''}\">"
                   f"{esc(words)}</td><td>{esc(drift_cell)}</td>"
                   f'<td class="{"fail" if slid else ""}">{esc(stay_cell)}</td></tr>')
    return out + ["</tbody></table>"]


def _edit_player(picture: EditPicture, i: int) -> str:
    fig = as_dict(picture.figure)
    if not fig:
        return ""
    space = picture.space
    cand = chosen_candidate(space)
    before, after = cand.get("points_px"), picture.edit.figures.edited_px
    where = ""
    if is_warped(space):  # the figure moves in the world: show the target's world path
        cam = as_dict(fig.get("camera"))
        before, after = cam.get("world_input"), cam.get("world_edited")
        where = f" in the world (the stroke was drawn in the {space_name(space)})"
    return player_html(fig, f"edit-{i}", space.get("stroke_px"), before, after,
                       resolution(space),
                       f"Edit {space.get('edit', i)} played back: input (grey) and edited "
                       "(blue) poses; stroke as drawn in red (the picture below also draws the "
                       "conditioned stroke, purple), target path before (grey-blue) and after "
                       f"(blue){where}")


def html_report(report: RunReport, pictures: list[EditPicture],
                result: dict | None = None) -> str:
    """One self-contained HTML page for a run: inputs with their sha256, a summary table
    (one row per edit: target, range, space, what it was solved on, residuals, the gated
    figure with its value and limit, solver status, the edit's status and pass/fail as the
    exit code judges it), for several edits the final result against the
    input played back, then per edit what it was solved on, its space explained, the contacts
    that touch its range, a player, its still picture and a table of its figures.

    `report` is the typed report (`report.report.RunReport`); `pictures[i]` is what
    `edit_svg` draws for `report.edits[i]` (with its `figure` when the character is known);
    `result` the figure of the whole run (input vs final).
    """
    threshold = finite(report.max_residual_px)
    threshold = 3.0 if threshold is None else threshold
    inputs = report.inputs
    edits = report.edits
    clip = inputs.get("clip")
    out = _head(f"SketchiMo edit report{': ' + str(clip) if clip else ''}")
    out.append('<dl class="inputs">')
    rows = [("tool version", __version__), ("clip", clip),
            ("clip sha256", inputs.get("clip_sha256")), ("spec", inputs.get("spec")),
            ("spec sha256", inputs.get("spec_sha256")),
            ("gate limit (--max-residual-px)", f"{num(threshold)} px")]
    for key, value in rows:
        if value is not None and value != "":
            out.append(f"<dt>{esc(key)}</dt><dd>{esc(value)}</dd>")
    out.append("</dl>")
    table, n_fail = _summary(edits, pictures)
    gated = sorted({gate_words(e.gate.figure) for e in edits})
    out.append(f'<p class="verdict">{len(edits)} edit{"s" if len(edits) != 1 else ""}, '
               f"{n_fail} failing (each edit judged by its gate: "
               f"{esc(', '.join(gated) or 'no figure')} against {num(threshold)} px; the "
               f"solver; its pins). Run status {esc(report.status.replace('_', ' '))}, exit "
               f"{EXIT_CODES.get(report.status, 3)}.</p>")
    out += table
    players = []
    if result and len(edits) > 1:
        out.append('<section id="result"><h2>Result: the final clip against the input</h2>')
        out.append('<p class="note">The edits were applied in order, each solved on the '
                   "result of the one before: "
                   + "; ".join(f"edit {e.edit} on {_solved_on(pictures, k)}"
                               for k, e in enumerate(edits)) + ".</p>")
        player = player_html(result, "result", title="The whole run played back: input clip "
                             "(grey) and final result (blue)")
        players.append(player)
        out += [player, "</section>"]
    for i in range(max(len(edits), len(pictures))):
        edit = edits[i] if i < len(edits) else None
        picture = pictures[i] if i < len(pictures) else None
        index = edit.edit if edit is not None else i
        out.append(f'<section id="edit-{i}">')
        out.append(f"<h2>Edit {esc(index)}: {esc(target_text(edit))}, "
                   f"{esc(range_label(_space(edit)))}</h2>")
        out.append(f'<p class="note"><b>Solved on</b> '
                   f"{esc(_solved_on(pictures, i))}"
                   f". <b>{esc(space_name(picture.space if picture else _space(edit)))}</b>: "
                   f"{esc(space_explanation(picture.space if picture else _space(edit)))}</p>")
        if edit is not None:
            verdict = "pass" if edit_passed(edit.status) else "fail"
            out.append(f'<p class="note gate {verdict}">{esc(gate_line(edit))}</p>')
        out += _contacts_table(as_dict(picture.figure) if picture else {})
        player = _edit_player(picture, i) if picture else ""
        players.append(player)
        out.append(player)
        svg = edit_svg(picture) if picture else ""
        out.append(f'<div class="figure">{svg.strip()}</div>' if svg else "<p>no figure</p>")
        if edit is not None:
            out.append('<table class="figures"><tbody>')
            for key, value in edit.to_json().items():
                if key == "held_contacts":
                    value = held_in_range(edit.figures)
                if key not in SKIP_FIGURES:
                    out.append(f"<tr><td>{esc(key)}</td><td>{esc(compact(value))}</td></tr>")
            out.append("</tbody></table>")
        out.append("</section>")
    if any(players):
        # CDATA in comments: plain script to HTML, and the page still parses as XML
        out.append(f"<script>//<![CDATA[{PLAYER_JS}//]]></script>")
    out += ["</body>", "</html>"]
    return "\n".join(out) + "\n"


def index_page(rows: list[dict], title: str = "SketchiMo batch") -> str:
    """The index of a batch: one row per job with a thumbnail (inline SVG of its first edit,
    or none), status (the job's, as its exit code), the largest residual before, the largest
    gated figure after, each edit's gate in words, time and a link to its report.

    Each row is a dict: name, status, report (relative link or None), thumbnail (SVG text or
    ""), residual_before, residual_after (the largest gated value, px, or None), gate (text
    or None), seconds (or None), error."""
    out = _head(title)
    ok = sum(1 for r in rows if r.get("status") == "ok")
    out.append(f"<p>{len(rows)} job{'s' if len(rows) != 1 else ''}, {ok} ok, "
               f"{len(rows) - ok} not ok.</p>")
    out.append('<table class="jobs"><thead><tr><th>job</th><th>picture</th><th>status</th>'
               "<th>max residual before px</th><th>largest gated figure after px</th>"
               "<th>gate per edit</th><th>time s</th><th>report</th></tr></thead><tbody>")
    for r in rows:
        status = str(r.get("status", "?"))
        cls = "pass" if status == "ok" else "fail"
        thumb = r.get("thumbnail") or ""
        link = r.get("report")
        cells = [f"<td>{esc(r.get('name', '?'))}</td>",
                 f'<td class="thumb">{thumb if thumb else "-"}</td>',
                 f'<td class="{cls}">{esc(status)}'
                 + (f"<br/>{esc(r['error'])}" if r.get("error") else "") + "</td>"]
        for key in ("residual_before", "residual_after", "gate", "seconds"):
            if key == "gate":  # each edit's gated figure against its limit, as it was judged
                cells.append(f'<td class="gate">{esc(r.get("gate") or "-")}</td>')
                continue
            v = finite(r.get(key))
            cells.append(f'<td class="num">{num(v) if v is not None else "-"}</td>')
        cells.append(f'<td><a class="report" href="{esc(link)}">{esc(link)}</a></td>' if link
                     else "<td>-</td>")
        out.append(f'<tr class="{"" if status == "ok" else "fail"}">{"".join(cells)}</tr>')
    out += ["</tbody></table>", "</body>", "</html>"]
    return "\n".join(out) + "\n"
