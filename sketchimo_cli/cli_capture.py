"""`sketchimo capture svg|blender` (strokes drawn elsewhere into a spec) and `sketchimo
blender-addon`."""

from __future__ import annotations

import click

from .cli_common import api


@click.command("svg")
@click.argument("drawing", type=click.Path(dir_okay=True, readable=False))
@click.option("-o", "--output", required=True, help="SPEC.yaml to write.")
@click.option("--into", default=None, help="BASE.yaml: replace one of its edits' stroke.")
@click.option("--edit", "edit_index", type=int, default=None, help="With --into: that edit.")
@click.option("--camera", default=None, help="With --into: the base's camera the SVG shows.")
def capture_svg(drawing: str, output: str, into: str | None, edit_index: int | None,
                camera: str | None) -> None:
    """Read the stroke of DRAWING.svg (a `space --svg` template, or a plain SVG over a
    rendered frame with --into/--camera) and write the spec."""
    from .capture.specdoc import write_spec
    from .capture.svg import svg_spec

    api.check_output_path(output, [drawing] + ([into] if into else []))
    write_spec(svg_spec(drawing, into, edit_index, camera), output)


@click.command("blender")
@click.argument("blend", type=click.Path(dir_okay=True, readable=False))
@click.option("-o", "--output", required=True, help="SPEC.yaml to write.")
@click.option("--blender", "blender_path", default=None,
              help="Blender executable, or a Python with the bpy module (pip install bpy).")
@click.option("--armature", default=None, help="Only the edits recorded on this armature.")
def capture_blender(blend: str, output: str, blender_path: str | None,
                    armature: str | None) -> None:
    """Export the edits recorded in SCENE.blend by the add-on (headless Blender)."""
    from .capture.blender import blender_spec
    from .capture.specdoc import write_spec

    api.check_output_path(output, [blend])
    write_spec(blender_spec(blend, blender_path, armature), output)


@click.command("blender-addon")
@click.option("-o", "--output", default="sketchimo_blender.zip", show_default=True,
              help="The add-on zip to write (install it in Blender > Preferences > Add-ons).")
def blender_addon(output: str) -> None:
    """Write the Blender add-on that records sketch edits (a zip Blender installs)."""
    from .capture.blender import addon_zip
    from .fileio import atomic_write_bytes

    api.check_output_path(output, [])
    atomic_write_bytes(output, addon_zip())
