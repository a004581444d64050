"""The `sketchimo` console script: signal handling is in place before the heavy imports,
so a Ctrl-C during start-up is one line too, not a traceback."""

from __future__ import annotations

import sys

from . import signals


def run() -> None:
    """Install the SIGINT/SIGTERM handlers, then import and run the CLI."""
    signals.install()
    try:
        from .cli import main
    except signals.Interrupted as exc:
        sys.stderr.write(f"sketchimo: interrupted ({exc.args[0]})\n")
        sys.exit(exc.exit_code)
    main()
