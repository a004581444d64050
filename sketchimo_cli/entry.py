"""The `sketchimo` console script: signal handling is in place before the heavy imports,
so a Ctrl-C during start-up is one line too, not a traceback. `make` installs the script
with SIGINT/SIGTERM/SIGHUP blocked from before Python starts (env --block-signal, see the
Makefile): a signal during the interpreter's own start-up waits until `run` handles it."""

from __future__ import annotations

import contextlib
import os
import signal
import sys

from . import signals

INTERRUPTED_CODES = {128 + s for s in signals.HANDLED}


def run() -> None:
    """Install the SIGINT/SIGTERM/SIGHUP handlers, then import and run the CLI."""
    signals.install()
    _standard_streams()
    try:
        # held by the launcher until now (a signal already sent is raised here)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, signals.HANDLED)
        from .backends import start_early

        with contextlib.suppress(OSError):  # a guess: where it cannot (no fd or process
            # left, `ulimit -n`/`-u`), the batch starts them itself and says what failed
            start_early(sys.argv[1:])  # `batch --jobs N`: the workers start before the CLI
        from .cli import main

        signals.raise_pending()  # one lost inside the import machinery (signals._unraisable)
        main()
    except (signals.Interrupted, Exception) as exc:  # during the imports
        stopped = signals.stopped_by(exc)  # or wrapped by Python (a RuntimeError)
        if stopped is None:
            raise
        sys.stderr.write(f"sketchimo: interrupted ({stopped.args[0]})\n")
        _leave(stopped.exit_code)
    except SystemExit as exc:
        if exc.code in INTERRUPTED_CODES:
            _leave(exc.code)
        # the run is over (outputs complete): a signal during the interpreter's shutdown
        # must not print a traceback
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        if exc.code is None or isinstance(exc.code, int):
            code = _flush_streams(exc.code or 0)
            _finish(code)
            raise SystemExit(code) from None
        raise


def _end_early_workers() -> None:
    """The pool's workers started from the command line's words (`start_early`) that no
    batch took end with this process, before it exits: reaped, not left to end on their own
    when they see the closed pipe (after their editor import, ~0.15 s) and then wait as
    zombies for init."""
    backends = sys.modules.get("sketchimo_cli.backends")
    if backends is not None:
        with contextlib.suppress(Exception):
            backends.release_early()


def _flush_streams(code: int) -> int:
    """Flush stdout and stderr; what stdout did not take (full, closed) makes a successful
    run exit 2 with one line. A stream that failed is pointed at /dev/null, so the
    interpreter's own flush at exit has nothing to report ('Exception ignored ...', exit
    120)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError) as exc:
            if stream is sys.stdout and code == 0:
                code = 2
                reason = getattr(exc, "strerror", None) or str(exc)
                with contextlib.suppress(OSError, ValueError):
                    sys.stderr.write(f"sketchimo: error: stdout: cannot write: {reason}\n")
            with contextlib.suppress(OSError, ValueError):
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, stream.fileno())
                os.close(devnull)
                stream.flush()
    return code


def _standard_streams() -> None:
    """A standard stream closed at start (`>&-`) is opened on /dev/null so that no file this
    run opens takes its number (a child process would write into it): stdin write-only and
    stdout read-only, so reading or writing them fails (EBADF: one line, exit 2); stderr
    write-only, so the messages are dropped and the exit code still says what happened."""
    for fd, name, flags, mode in ((0, "stdin", os.O_WRONLY, "r"), (1, "stdout", os.O_RDONLY, "w"),
                                  (2, "stderr", os.O_WRONLY, "w")):
        try:
            os.fstat(fd)
            continue
        except OSError:
            pass
        opened = os.open(os.devnull, flags)  # the lowest free number: fd itself
        if opened != fd:
            os.dup2(opened, fd)
            os.close(opened)
        setattr(sys, name, open(fd, mode, closefd=False))


def _finish(code: int) -> None:
    """End a completed run without the interpreter's teardown of every module and object
    (casadi, numpy, scipy: 30-50 ms of CPU after the outputs are written): the exit
    handlers run, the output is flushed, then the process exits. Only when nothing else
    runs (one thread, no multiprocessing child) and stdout flushes cleanly; otherwise the
    normal shutdown reports or waits as it always did."""
    import atexit
    import threading

    multiprocessing = sys.modules.get("multiprocessing")
    if threading.active_count() > 1 or (multiprocessing is not None
                                        and multiprocessing.active_children()):
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            return
    shutdown = getattr(threading, "_shutdown", None)
    run_exit_handlers = getattr(atexit, "_run_exitfuncs", None)
    if shutdown is None or run_exit_handlers is None:
        return
    shutdown()
    run_exit_handlers()
    _leave(code)


def _leave(code: int) -> None:
    """Exit at once after an interrupt: the temporary files are gone and the output is
    flushed; waiting on threads of a stopped worker pool could hang the exit."""
    _end_early_workers()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)
