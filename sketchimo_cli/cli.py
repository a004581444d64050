"""The `sketchimo` command line: a thin layer over sketchimo_cli.api."""

from __future__ import annotations

import json
import sys

import click

from . import __version__, api
from .errors import InputError


class SketchimoGroup(click.Group):
    """Turns every InputError into one line on stderr and exit code 2, with no traceback."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except InputError as exc:
            click.echo(f"sketchimo: error: {exc.one_line()}", err=True)
            ctx.exit(2)


@click.group(cls=SketchimoGroup)
@click.version_option(__version__, prog_name="sketchimo")
def main() -> None:
    """Batch sketch-based motion editing of BVH clips (SketchiMo, SIGGRAPH 2016)."""


def _warn(motion) -> None:
    for line in motion.warnings:
        click.echo(f"sketchimo: warning: {line}", err=True)


@main.command()
@click.argument("clip", type=click.Path(dir_okay=True))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("--lenient", is_flag=True, help="Read the data lines when Frames: disagrees.")
def info(clip: str, as_json: bool, lenient: bool) -> None:
    """Joint tree with channels and orders, frame count, fps, size and a units guess."""
    motion = api.load_motion(clip, lenient=lenient)
    _warn(motion)
    summary = api.clip_info(motion, clip)
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    click.echo(f"{clip}: {summary['num_joints']} joints, {summary['num_channels']} channels, "
               f"{summary['frames']} frames at {summary['fps']:.6g} fps "
               f"(Frame Time {summary['frame_time']:.7g} s)")
    click.echo(f"height {summary['height']:.6g} file units; units guess: "
               f"{summary['units_guess']}")
    for joint in summary["joints"]:
        channels = " ".join(joint["channels"]) or "no channels"
        ends = f", {joint['end_sites']} End Site" if joint["end_sites"] else ""
        click.echo(f"{'  ' * joint['depth']}{joint['name']}  [{channels}]{ends}")


@main.command()
@click.argument("clip", type=click.Path(dir_okay=True))
@click.option("--frames", default=None, help="Frames like 0-99,120 (0-based; default all).")
@click.option("--joints", default=None, help="Comma-separated joint names (default all).")
@click.option("-o", "--output", default="-", help="OUT.json or OUT.csv; '-' prints JSON.")
@click.option("--lenient", is_flag=True, help="Read the data lines when Frames: disagrees.")
def positions(clip: str, frames: str | None, joints: str | None, output: str,
              lenient: bool) -> None:
    """World joint positions per frame, in the file's own axes and units."""
    motion = api.load_motion(clip, lenient=lenient)
    _warn(motion)
    names = [n for n in joints.split(",")] if joints else None
    result = api.positions(motion, frames, names)
    fmt = "csv" if output.lower().endswith(".csv") else "json"
    text = api.format_positions(result, fmt)
    if output == "-":
        sys.stdout.write(text)
        return
    api.check_output_path(output, [clip])
    api.write_text_output(text, output)


@main.command()
@click.argument("spec", type=click.Path(dir_okay=True))
@click.option("--motion", "clip", default=None, type=click.Path(dir_okay=True),
              help="Also check joints, frames and strokes against this clip.")
def validate(spec: str, clip: str | None) -> None:
    """Check a stroke spec against its schema (and against a clip)."""
    parsed, warnings = api.validate(spec, clip)
    for line in warnings:
        click.echo(f"sketchimo: warning: {line}", err=True)
    click.echo(f"{spec}: valid (sketchimo spec {parsed.version}, {len(parsed.cameras)} "
               f"cameras, {len(parsed.edits)} edits)")


@main.command()
@click.argument("clip", type=click.Path(dir_okay=True))
@click.argument("spec", type=click.Path(dir_okay=True))
@click.option("--edit", "edit_index", type=int, default=None,
              help="Only this edit (0-based); earlier edits are solved first.")
@click.option("-o", "--output", required=True, help="OUT.json ('-' prints it).")
@click.option("--svg", default=None,
              help="OUT.svg: the camera's view of the space (one file per edit: OUT-N.svg "
                   "when several edits are shown).")
@click.option("--lenient", is_flag=True, help="Read the data lines when Frames: disagrees.")
def space(clip: str, spec: str, edit_index: int | None, output: str, svg: str | None,
          lenient: bool) -> None:
    """Rebuild each edit's sketch space: range, candidates, choice, stroke constraints."""
    for path in [p for p in (output, svg) if p and p != "-"]:
        api.check_output_path(path, [clip, spec])
    spaces, warnings = api.sketch_spaces(clip, spec, edit_index, lenient)
    for line in warnings:
        click.echo(f"sketchimo: warning: {line}", err=True)
    text = json.dumps(spaces, indent=2) + "\n"
    if svg:
        from .report.pictures import space_svg
        for item in spaces:
            path = svg if len(spaces) == 1 else svg_numbered(svg, item["edit"])
            api.write_text_output(space_svg(item), path)
    if output == "-":
        sys.stdout.write(text)
    else:
        api.write_text_output(text, output)


def svg_numbered(path: str, index: int) -> str:
    stem, dot, ext = path.rpartition(".")
    return f"{stem}-{index}.{ext}" if dot else f"{path}-{index}"


@main.command()
@click.argument("clip", type=click.Path(dir_okay=True))
@click.argument("spec", type=click.Path(dir_okay=True))
@click.option("-o", "--output", required=True, help="The edited BVH.")
@click.option("--report", "report_path", default=None, help="REPORT.json ('-' is stdout).")
@click.option("--max-residual-px", type=float, default=3.0, show_default=True,
              help="Exit 3 when an edit's max stroke residual stays over this.")
@click.option("--strict", is_flag=True, help="Write no BVH when the exit code would be 3.")
@click.option("--overwrite", is_flag=True, help="Allow the output to replace an input.")
@click.option("--lenient", is_flag=True, help="Read the data lines when Frames: disagrees.")
@click.option("-q", "--quiet", is_flag=True, help="No progress or summary on stderr.")
def edit(clip: str, spec: str, output: str, report_path: str | None, max_residual_px: float,
         strict: bool, overwrite: bool, lenient: bool, quiet: bool) -> None:
    """Apply a spec's sketch edits to a clip and write the edited BVH (exit 3: an edit
    missed its stroke or the solver failed)."""
    outputs = [output] + ([report_path] if report_path and report_path != "-" else [])
    for path in outputs:
        api.check_output_path(path, [clip, spec], overwrite=overwrite)
    if len(set(outputs)) != len(outputs):
        raise InputError(output, "the BVH and the report would be the same file")
    with click.progressbar(length=1, label="editing", file=sys.stderr,
                           hidden=quiet) as bar:
        def progress(done: int, total: int) -> None:
            bar.length = total
            bar.update(1)

        outcome = api.edit_clip(clip, spec, None, max_residual_px, lenient, progress)
    failed = outcome.status != "ok"
    if not (failed and strict):
        api.write_text_output(outcome.bvh_text, output)
    if report_path:
        text = api.report_text(outcome.report)
        if report_path == "-":
            sys.stdout.write(text)
        else:
            api.write_text_output(text, report_path)
    for line in outcome.warnings:
        click.echo(f"sketchimo: warning: {line}", err=True)
    if not quiet:
        for e in outcome.report["edits"]:
            r = e["residual_px"]["after"]
            click.echo(f"edit {e['edit']}: {e['target']['kind']} "
                       f"{','.join(e['target']['joints'])} frames {e['range'][0]}-"
                       f"{e['range'][1]}: residual mean {r['mean']:.3f} px, max "
                       f"{r['max']:.3f} px, {e['status']}", err=True)
    if failed:
        click.echo(f"sketchimo: {outcome.status.replace('_', ' ')}"
                   + (" (no BVH written: --strict)" if strict else ""), err=True)
        sys.exit(3)


if __name__ == "__main__":
    main()
