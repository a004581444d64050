"""The `sketchimo` command line: a thin layer over sketchimo_cli.api."""

from __future__ import annotations

import contextlib
import functools
import gc
import os
import sys

import click

from . import __version__, signals
from .cli_common import QUIET, api, error_line, interrupted_line, note, residual_limit, warn_lines
from .errors import InputError
from .fileio import (
    STDOUT,
    forget_inputs,
    output_set,
    remove_live_temps,
    stdout_write_error,
    write_stdout,
)
from .jsonout import strict_json
from .numerics import quiet_numerics


def _quiet(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    if value:
        ctx.meta[QUIET] = True


def _print_version(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    if value and not ctx.resilient_parsing:
        click.echo(f"sketchimo, version {__version__}")
        ctx.exit()


def _conventions(command: click.Command, prefix: str) -> None:
    """--version, -q where a command has no -q of its own (`cli_common.QUIET`), and every
    option also read from the environment as PREFIX_<OPTION> (the option's long name, not its
    Python variable), shown in --help."""
    if not isinstance(command, click.Group) and \
            not any("-q" in getattr(p, "opts", ()) for p in command.params):
        command.params.append(click.Option(
            ["-q", "--quiet"], is_flag=True, expose_value=False, callback=_quiet,
            help="No warnings on stderr (errors only)."))
    for param in command.params:
        if isinstance(param, click.Option) and "--version" not in param.opts:
            option = max(param.opts, key=len).lstrip("-").replace("-", "_").upper()
            param.envvar = f"{prefix}_{option}"
            param.show_envvar = True
    if not any("--version" in getattr(p, "opts", ()) for p in command.params):
        command.params.append(click.Option(
            ["--version"], is_flag=True, expose_value=False, is_eager=True,
            allow_from_autoenv=False, callback=_print_version, help="Show the version and exit."))


class SketchimoGroup(click.Group):
    """Every InputError and click usage error is one line on stderr with exit code 2; a
    SIGINT/SIGTERM/SIGHUP removes the run's temporary files and exits 130/143/129 with one
    line.
    Every (sub)command gets -h, --version and SKETCHIMO_<COMMAND>_<OPTION> variables."""

    group_class = type  # subgroups are SketchimoGroups too
    envvar_prefix = "SKETCHIMO"

    def add_command(self, cmd: click.Command, name: str | None = None) -> None:
        super().add_command(cmd, name)
        prefix = f"{self.envvar_prefix}_{(name or cmd.name).upper().replace('-', '_')}"
        if isinstance(cmd, SketchimoGroup):
            cmd.envvar_prefix = prefix
        _conventions(cmd, prefix)

    def invoke(self, ctx: click.Context):
        try:
            with _broken_pipe_is_one_line():
                return super().invoke(ctx)
        except InputError as exc:
            error_line(exc.one_line())
            ctx.exit(2)

    def make_context(self, *args, **kwargs) -> click.Context:
        with _broken_pipe_is_one_line():  # --help, --version
            return super().make_context(*args, **kwargs)

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True,
             **extra):
        previous = signals.install()
        forget_inputs()
        for stream in (sys.stdout, sys.stderr):  # names read as bytes are printed as bytes
            with contextlib.suppress(AttributeError, ValueError):
                stream.reconfigure(errors="surrogateescape")
        try:
            with quiet_numerics():
                code = super().main(args, prog_name or "sketchimo", complete_var,
                                    standalone_mode=False, **extra)
        except click.ClickException as exc:  # usage errors, bad option values
            ctx = getattr(exc, "ctx", None)
            error_line(f"{ctx.command_path}: {exc.format_message()}" if ctx
                        else exc.format_message())
            code = 2
        except InputError as exc:  # raised while parsing, before a command runs
            error_line(exc.one_line())
            code = 2
        except OSError as exc:  # an input that cannot be read (outputs raise OutputError)
            remove_live_temps()  # or a printed line that stdout (full, closed) did not take
            unwritten = stdout_write_error(exc)
            if unwritten is not None:
                error_line(unwritten.one_line())
            else:
                where = f"{exc.filename}: " if exc.filename else ""
                error_line(f"{where}{exc.strerror or exc}")
            code = 2
        except MemoryError:
            remove_live_temps()
            error_line("out of memory (an input is far too large)")
            code = 2
        except (signals.Interrupted, click.Abort, KeyboardInterrupt, EOFError) as exc:
            remove_live_temps()
            code = getattr(exc, "exit_code", 130)
            name = exc.args[0] if isinstance(exc, signals.Interrupted) else "SIGINT"
            interrupted_line(name)
        except Exception as exc:  # a bug: still one line (the traceback on request)
            remove_live_temps()
            stopped = signals.stopped_by(exc)  # a signal's exception Python wrapped
            if stopped is not None:
                interrupted_line(stopped.args[0])
                sys.exit(stopped.exit_code)
            if isinstance(exc, ValueError) and "null byte" in str(exc):  # os.stat("a\0b")
                error_line("a file name cannot hold a NUL byte")
                sys.exit(2)
            if os.environ.get("SKETCHIMO_TRACEBACK"):
                raise
            text = " ".join(str(exc).split())[:300]
            click.echo(f"sketchimo: internal error: {type(exc).__name__}: {text} (a bug; "
                       "SKETCHIMO_TRACEBACK=1 shows where)", err=True)
            code = 1
        finally:
            signals.restore(previous)
        sys.exit(code if isinstance(code, int) else 0)


@contextlib.contextmanager
def _broken_pipe_is_one_line():
    """A printed line a closed pipe did not take (`info CLIP | head -1`) is one line, exit 2,
    as any other write error: click's own main made it a silent exit 1."""
    try:
        yield
    except BrokenPipeError as exc:
        unwritten = stdout_write_error(exc)
        if unwritten is None:
            raise
        error_line(unwritten.one_line())
        raise click.exceptions.Exit(2) from None


@click.group(cls=SketchimoGroup, context_settings={"help_option_names": ["-h", "--help"],
                                                   "auto_envvar_prefix": "SKETCHIMO"})
@click.version_option(__version__, prog_name="sketchimo", allow_from_autoenv=False)
def main() -> None:
    """Batch sketch-based motion editing of BVH clips (SketchiMo, SIGGRAPH 2016).

    Every option can also be set in the environment as SKETCHIMO_<COMMAND>_<OPTION>
    (e.g. SKETCHIMO_BATCH_JOBS=4); shell completion: see the README.
    """


def _warn(motion) -> None:
    warn_lines(motion.warnings)


MAX_INDENT = 40
"""How deep `info` indents the joint tree; deeper joints say their depth."""


@main.command()
@click.argument("clip", type=click.Path(dir_okay=True, readable=False))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("--lenient", is_flag=True, help="Read the data lines when Frames: disagrees.")
def info(clip: str, as_json: bool, lenient: bool) -> None:
    """Joint tree with channels and orders, frame count, fps, size and a units guess."""
    motion = api.load_motion(clip, lenient=lenient)
    _warn(motion)
    summary = api.clip_info(motion, clip)
    if as_json:
        write_stdout(strict_json(summary, indent=2) + "\n")
        return
    click.echo(f"{clip}: {summary['num_joints']} joints, {summary['num_channels']} channels, "
               f"{summary['frames']} frames at {summary['fps']:.6g} fps "
               f"(Frame Time {summary['frame_time']:.7g} s)")
    click.echo(f"height {summary['height']:.6g} file units; units guess: "
               f"{summary['units_guess']}")
    for joint in summary["joints"]:
        channels = " ".join(joint["channels"]) or "no channels"
        ends = f", {joint['end_sites']} End Site" if joint["end_sites"] else ""
        depth = joint["depth"]  # indented up to MAX_INDENT (a 20000-joint chain: 400 MB)
        indent = "  " * min(depth, MAX_INDENT) + (f"[depth {depth}] " if depth > MAX_INDENT
                                                  else "")
        click.echo(f"{indent}{joint['name']}  [{channels}]{ends}")


@main.command()
@click.argument("clip", type=click.Path(dir_okay=True, readable=False))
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
    if output != STDOUT:
        api.check_output_path(output, [clip])
    with output_set() as out:
        out.add(output, text)


def _looks_like_bvh(path: str) -> bool:
    if path.lower().endswith(".bvh"):
        return True
    try:
        with open(path, "rb") as f:
            return f.read(64).lstrip(b"\xef\xbb\xbf \t\r\n").upper().startswith(b"HIERARCHY")
    except OSError:
        return False


def _spec_and_clip(first: str, second: str, clip: str | None) -> tuple[str, str]:
    """`validate CLIP SPEC` (edit's order) or `validate SPEC CLIP`: the BVH one is the clip."""
    if clip is not None:
        raise click.UsageError("give the clip once: as --motion CLIP or as an argument")
    if _looks_like_bvh(first) and not _looks_like_bvh(second):
        return second, first
    if _looks_like_bvh(second) and not _looks_like_bvh(first):
        return first, second
    return second, first   # as `edit CLIP SPEC`


@main.command()
@click.argument("spec", type=click.Path(dir_okay=True, readable=False))
@click.argument("second", required=False, default=None, metavar="[CLIP]",
                type=click.Path(dir_okay=True, readable=False))
@click.option("--motion", "clip", default=None, type=click.Path(dir_okay=True, readable=False),
              help="Also check joints, frames and strokes against this clip (or give the "
                   "clip as an argument: `validate CLIP SPEC`, as `edit` takes them).")
@click.option("--json", "as_json", is_flag=True,
              help="Print every error and warning as JSON on stdout.")
@click.option("--strict", is_flag=True, help="Any warning is a failure (exit 4).")
@click.option("-q", "--quiet", is_flag=True,
              help="Only a failed check's lines on stderr: no 'valid' line, no warnings "
                   "unless they fail it (an error, or --strict).")
def validate(spec: str, second: str | None, clip: str | None, as_json: bool,
             strict: bool, quiet: bool) -> None:
    """Check a stroke spec against its schema (and against a clip), reporting every problem,
    one line each. Exit 0: valid; 2: a problem; 4: a warning under --strict."""
    if second is not None:
        spec, clip = _spec_and_clip(spec, second, clip)
    result = api.validation_report(spec, clip)
    if as_json:
        write_stdout(strict_json(result, indent=2) + "\n")
    for error in result["errors"]:
        error_line(error["text"])
    if not quiet or result["errors"] or strict:  # (--strict: they are the failure)
        warn_lines(result["warnings"])
    if result["errors"]:
        sys.exit(2)
    if strict and result["warnings"]:
        error_line(f"{spec}: {len(result['warnings'])} warning(s), a failure under --strict")
        sys.exit(4)
    if not as_json and not quiet:
        click.echo(f"{spec}: valid (sketchimo spec {result['version']}, {result['cameras']} "
                   f"cameras, {result['edits']} edits)")


@main.command()
@click.argument("clip", type=click.Path(dir_okay=True, readable=False))
@click.argument("spec", type=click.Path(dir_okay=True, readable=False))
@click.option("--edit", "edit_index", type=int, default=None,
              help="Only this edit (0-based); earlier edits are solved first.")
@click.option("-o", "--output", required=True, help="OUT.json ('-' prints it).")
@click.option("--svg", default=None,
              help="OUT.svg: the camera's view of the space, a drawing template for "
                   "`capture svg` (one file per edit: OUT-N.svg when several are shown).")
@click.option("--lenient", is_flag=True, help="Read the data lines when Frames: disagrees.")
def space(clip: str, spec: str, edit_index: int | None, output: str, svg: str | None,
          lenient: bool) -> None:
    """Rebuild each edit's sketch space: range, candidates, choice, stroke constraints."""
    outputs, warnings = api.space_outputs(clip, spec, output, svg, edit_index, lenient)
    warn_lines(warnings)
    with output_set() as out:
        for path, data in outputs:
            out.add(path, data)


def _collector_paused(command):
    """Run a one-job command with Python's cyclic collector off: it would only traverse the
    editor's objects (numpy, casadi, the spec) again and again, 50-80 ms of a 600-frame
    edit, to free nothing that matters before the process ends (issue 16). Afterwards the
    collector is back as it was; in the console script's own process, which ends now,
    what is allocated is frozen first (else re-enabling it traverses all of that once
    more, 25 ms); a process that goes on, as under a test runner, collects it later."""
    @functools.wraps(command)
    def run(*args, **kwargs):
        enabled = gc.isenabled()
        gc.disable()
        try:
            return command(*args, **kwargs)
        finally:
            if enabled:
                entry = sys.modules.get("sketchimo_cli.entry")
                if entry is not None and \
                        getattr(sys.modules.get("__main__"), "run", None) is entry.run:
                    gc.freeze()
                gc.enable()
    return run


@main.command()
@click.argument("clip", type=click.Path(dir_okay=True, readable=False))
@click.argument("spec", type=click.Path(dir_okay=True, readable=False))
@click.option("-o", "--output", default=None, help="The edited BVH (required unless --dry-run).")
@click.option("--report", "report_path", default=None, help="REPORT.json ('-' is stdout).")
@click.option("--html", "html_path", default=None,
              help="REPORT.html: one self-contained page with a picture of each edit.")
@click.option("--svg-dir", default=None, help="Folder for one SVG picture per edit.")
@click.option("--check", "golden", default=None,
              help="GOLDEN.bvh: compare the result's world positions with it (exit 1 over "
                   "--tol).")
@click.option("--tol", type=float, default=None,
              help="Tolerance of --check, a world-position distance in the clip's units.")
@click.option("--max-residual-px", type=float, default=3.0, show_default=True,
              callback=lambda ctx, param, value: residual_limit(param, value),
              help="Exit 3 when an edit's stroke residual stays over this (> 0): the figure the "
                   "report's `gate` names (Hausdorff distance for a line-brush path of 8+ "
                   "full-weight frames, body lines and relational lines of 3+ joints, "
                   "largest per-frame residual for a shorter path, per-vertex max for "
                   "two-joint relational lines and path brushes).")
@click.option("--strict", is_flag=True,
              help="Any warning fails the edit (status warned, exit 4); no BVH unless ok.")
@click.option("--dry-run", is_flag=True,
              help="Validate everything and build the sketch spaces; write nothing.")
@click.option("--overwrite", is_flag=True, help="Allow the output to replace an input.")
@click.option("--lenient", is_flag=True, help="Read the data lines when Frames: disagrees.")
@click.option("-q", "--quiet", is_flag=True,
              help="Only errors on stderr (a failed edit's warnings and status line); the "
                   "report keeps every warning.")
@click.option("-v", "--verbose", is_flag=True, help="Per-edit solver details on stderr.")
@_collector_paused
def edit(clip: str, spec: str, output: str | None, report_path: str | None,
         html_path: str | None, svg_dir: str | None, golden: str | None, tol: float | None,
         max_residual_px: float, strict: bool, dry_run: bool, overwrite: bool, lenient: bool,
         quiet: bool, verbose: bool) -> None:
    """Apply a spec's sketch edits to a clip and write the edited BVH.

    Exit 0: every edit landed; 3: an edit missed its stroke or a pin, or the solver failed; 1: the
    result differs from --check GOLDEN by more than --tol; 2: bad input; 4: a warning under
    --strict.
    """
    if golden is not None and tol is None:
        raise InputError("--check", "needs --tol (a distance in the clip's units)")
    if dry_run:
        spaces, warnings = api.dry_run(clip, spec, lenient)
        if not quiet:
            warn_lines(warnings)
            note(f"{spec}: valid against {clip}; {len(spaces)} sketch spaces built "
                 "(dry run: nothing written)")
        return
    if output is None:
        raise InputError("-o", "an output BVH is required (or use --dry-run)")
    request = api.JobRequest(clip, spec, output, report_path, html_path, svg_dir, golden, tol,
                             max_residual_px, strict, lenient, overwrite=overwrite)
    api.check_outputs(request)
    with click.progressbar(length=1, label="editing", file=sys.stderr,
                           hidden=quiet or not sys.stderr.isatty()) as bar:
        def progress(done: int, total: int) -> None:
            bar.length = total
            bar.update(1)

        outcome = api.run_job(request, progress=progress)
    failed = outcome.exit_code != 0  # 1 regression, 3 missed, 4 warned (strict)
    if not quiet or failed:  # -q: a failed edit's warnings and status line say why
        warn_lines(outcome.warnings)
    if not quiet:
        _summarise(outcome, verbose)
        if outcome.check is not None:
            from .report.diff import format_diff
            note(format_diff(outcome.check).rstrip())
    if failed:
        why = outcome.message
        note(f"sketchimo: {outcome.status.replace('_', ' ')}" + (f": {why}" if why else "")
             + (" (no BVH written: --strict)" if strict else ""))
    sys.exit(outcome.exit_code)


def _summarise(outcome, verbose: bool) -> None:
    from .report.report import gate_text

    for e in outcome.report["edits"]:
        r = e["residual_px"]["after"]
        shape = e.get("shape_px")
        shape_text = (f", Hausdorff {shape['hausdorff']:.3f} px (mean {shape['mean']:.3f})"
                      if shape else "")
        note(f"edit {e['edit']}: {e['target']['kind']} {','.join(e['target']['joints'])}"
             f" frames {e['range'][0]}-{e['range'][1]}: residual mean {r['mean']:.3f} px,"
             f" max {r['max']:.3f} px{shape_text}; gate {gate_text(e['gate'])},"
             f" {e['status']}")
        if verbose:
            solver = e["solver"]
            times = outcome.report["timings"]["edits"][e["edit"]]
            note(f"  solver {solver['status']} ({solver['iterations']} iterations, "
                 f"{solver['levels']} levels); moving {', '.join(e['moving_joints'])}; "
                 f"contact drift {e['contact_drift']['max']:.4g}; ik {times['ik_s']:.3f}"
                 f" s, fit {times['fit_s']:.3f} s, compile {times['compile_s']:.3f} s")


@main.command()
@click.argument("a", type=click.Path(dir_okay=True, readable=False))
@click.argument("b", type=click.Path(dir_okay=True, readable=False))
@click.option("--tol", type=float, default=None,
              help="World-position tolerance in the clip's units (default 1e-4 of the "
                   "skeleton height).")
@click.option("--json", "as_json", is_flag=True, help="Print the comparison as JSON.")
@click.option("--lenient", is_flag=True, help="Read the data lines when Frames: disagrees.")
@click.option("-q", "--quiet", is_flag=True,
              help="Print no comparison: the exit code says it (clips that are not "
                   "comparable still get their one error line).")
def diff(a: str, b: str, tol: float | None, as_json: bool, lenient: bool,
         quiet: bool) -> None:
    """Compare two clips' world joint positions (exit 0 within --tol, 1 over it, 2 when the
    clips are not comparable)."""
    from .report.diff import NotComparable, exit_code, format_diff

    try:
        result = api.diff_clips(a, b, tol, lenient)
    except NotComparable as exc:
        if as_json and not quiet:
            write_stdout(strict_json(exc.as_dict(), indent=2) + "\n")
        raise
    if not quiet:
        write_stdout((strict_json(result, indent=2) if as_json
                      else format_diff(result).rstrip()) + "\n")
    sys.exit(exit_code(result))


from .cli_batch import batch_command, warm  # noqa: E402  (the commands of other modules)
from .cli_capture import blender_addon, capture_blender, capture_svg  # noqa: E402

for _command in (batch_command, warm, blender_addon):
    main.add_command(_command)


@main.group()
def capture() -> None:
    """Turn strokes drawn elsewhere (an SVG, a Blender scene) into a stroke spec."""


for _command in (capture_svg, capture_blender):
    capture.add_command(_command)

if __name__ == "__main__":
    main()
