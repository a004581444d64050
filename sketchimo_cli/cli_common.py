"""What the command modules share: the API (imported on first use), one-line errors and
warnings, option checks and reading a manifest."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

import click

from .errors import printable


class _LazyAPI:
    """sketchimo_cli.api, imported on first use: --help and --version load no solver stack."""

    def __getattr__(self, name: str):
        from . import api as module

        return getattr(module, name)


api = _LazyAPI()


def error_line(message: str) -> None:
    """One `sketchimo: error:` line (a multi-line message is joined)."""
    text = printable(" ".join(str(message).split()))
    with contextlib.suppress(OSError):  # stderr full or gone: the exit code still says it
        click.echo(f"sketchimo: error: {text}", err=True)


def interrupted_line(name: str, what: str = "outputs not completed were not written") -> None:
    try:
        click.echo(f"sketchimo: interrupted ({name}): {what}", err=True)
    except OSError:
        pass


def residual_limit(param, value: float) -> float:
    """A residual limit: a finite number > 0, the rule of a batch manifest's max_residual_px
    too (NaN would silently turn the check off; 0 px fails every edit, as no solve lands on
    a stroke exactly)."""
    if value is None or not (value > 0.0) or value == float("inf"):
        raise click.BadParameter(f"must be a finite number > 0, got {value}")
    return value


def note(text: str, nl: bool = True) -> None:
    """Text for the user on stderr (a summary, a status line, a warning); a full or broken
    stderr drops it: the exit code and the outputs still say what happened (a full stderr
    turned a complete edit into exit 2, a batch's lost table its JSON summary too)."""
    with contextlib.suppress(OSError):
        click.echo(text, err=True, nl=nl)


QUIET = "sketchimo.quiet"
"""Set in the click context's meta by the -q that commands without their own get: no
warnings on stderr."""


def warn_lines(lines: list[str]) -> None:
    """One `sketchimo: warning:` line per warning on stderr (none under such a -q)."""
    context = click.get_current_context(silent=True)
    if context is not None and context.meta.get(QUIET):
        return
    for line in lines:
        note(f"sketchimo: warning: {printable(' '.join(line.split()))}")


def manifest_or_exit(path: str):
    """The batch manifest at `path`; every problem one `sketchimo: error:` line, exit 2."""
    from .spec.manifest import load_manifest

    with manifest_errors():
        return load_manifest(path)


@contextlib.contextmanager
def manifest_errors() -> Iterator[None]:
    """A ManifestError in the block: every problem one `sketchimo: error:` line, exit 2."""
    from .spec.manifest import ManifestError

    try:
        yield
    except ManifestError as exc:
        for line in exc.lines():
            click.echo(f"sketchimo: error: {line}", err=True)
        sys.exit(2)
