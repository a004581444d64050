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


if __name__ == "__main__":
    main()
