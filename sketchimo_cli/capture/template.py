"""SVG drawing templates: `sketchimo space --svg` pictures that carry what a capture needs.

The template is the space picture plus, in `<metadata>`, one `<sketchimo:template>` element
whose text is JSON: format version, the clip's sha256, the edit's index and its spec fields
but the stroke (frame = t_c, select, space, target, range, brush and any others), the camera
(matrix form) and its resolution, and the pixel frame (the image's box in SVG user units).
An empty layer `strokes` (Inkscape layer) is added on top for the artist to draw in.
"""

from __future__ import annotations

import json
from xml.sax.saxutils import escape

TEMPLATE_NS = "https://sketchimo.invalid/svg/template/1"
TEMPLATE_VERSION = 1
INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
STROKE_LAYER = "strokes"
STROKE_CLASS = "sketchimo-stroke"


def camera_spec(camera) -> dict:
    """A Camera in the spec's matrix form (name left out)."""
    out = camera.to_dict()
    out.pop("name")
    return out


def template_metadata(clip_sha256: str, edit_index: int, raw_edit: dict, camera) -> dict:
    """The JSON a template carries for one edit."""
    edit = {k: v for k, v in raw_edit.items() if k != "stroke"}  # pins, twist... kept too
    return {"sketchimo_template": TEMPLATE_VERSION, "clip_sha256": clip_sha256,
            "edit": edit_index, "t_c": raw_edit["frame"], "selection": raw_edit.get(
                "select", [raw_edit.get("twist", {}).get("joint")]),
            "spec_edit": edit, "camera": camera_spec(camera),
            "resolution": [camera.width, camera.height],
            "pixel_frame": [0, 0, camera.width, camera.height]}


def drawing_template(svg: str, meta: dict) -> str:
    """The picture `svg` with the metadata after its <title> (or its root tag) and an empty
    `strokes` layer as the last child of the root."""
    payload = escape(json.dumps(meta, allow_nan=False))
    block = (f'<metadata id="sketchimo-metadata"><sketchimo:template xmlns:sketchimo='
             f'"{TEMPLATE_NS}">{payload}</sketchimo:template></metadata>')
    layer = (f'<g id="{STROKE_LAYER}" xmlns:inkscape="{INKSCAPE_NS}" '
             f'inkscape:groupmode="layer" inkscape:label="{STROKE_LAYER}"/>')
    head_end = svg.find("</title>")
    if head_end >= 0:
        head_end += len("</title>")
    else:
        head_end = svg.index(">", svg.index("<svg")) + 1
    tail = svg.rindex("</svg>")
    return svg[:head_end] + "\n" + block + svg[head_end:tail] + layer + "\n" + svg[tail:]


def space_templates(clip_sha256: str, spec_data: bytes, source: str,
                    spaces: list[dict]) -> list[str]:
    """The drawing template (space picture with metadata and a strokes layer) of each
    sketch space `sketchimo space` built from a clip (its sha256) and a spec (its bytes, as
    read once: stdin or a pipe cannot be read again; `source` names it)."""
    from ..report.pictures import space_svg
    from ..spec.schema import parse_spec
    from ..spec.yaml_lines import decode_text, read_yaml

    spec = parse_spec(spec_data, source)  # already checked by the caller: the typed cameras
    raw = read_yaml(decode_text(spec_data, source), source)[0]
    out = []
    for item in spaces:
        raw_edit = raw["edits"][item["edit"]]
        meta = template_metadata(clip_sha256, item["edit"], raw_edit,
                                 spec.cameras[raw_edit["camera"]])
        out.append(drawing_template(space_svg(item), meta))
    return out
