"""The `sketchimo` console script: signal handling is in place before the heavy imports,
so a Ctrl-C during start-up is one line too, not a traceback."""

from __future__ import annotations

import os
import signal
import sys

from . import signals

INTERRUPTED_CODES = {128 + s for s in signals.HANDLED}


def run() -> None:
    """Install the SIGINT/SIGTERM handlers, then import and run the CLI."""
    signals.install()
    try:
        from .cli import main

        main()
    except signals.Interrupted as exc:  # during the imports
        sys.stderr.write(f"sketchimo: interrupted ({exc.args[0]})\n")
        _leave(exc.exit_code)
    except SystemExit as exc:
        if exc.code in INTERRUPTED_CODES:
            _leave(exc.code)
        # the run is over (outputs complete): a signal during the interpreter's shutdown
        # must not print a traceback
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        raise


def _leave(code: int) -> None:
    """Exit at once after an interrupt: the temporary files are gone and the output is
    flushed; waiting on threads of a stopped worker pool could hang the exit."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)
