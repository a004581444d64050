"""SIGINT/SIGTERM/SIGHUP as an exception: a run stops at the next Python step, cleans up its
temporary files and exits 130/143/129 with one line (SIGPIPE stays ignored, as Python sets
it: a closed stdout is a write error, one line, exit 2). Commits of an output set defer the signal
so a set of renames is never cut in half."""

from __future__ import annotations

import contextlib
import signal
import sys
from collections.abc import Iterator

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)  # HUP: a closed terminal


class Interrupted(BaseException):
    """The run was asked to stop by a signal (not an Exception: `except Exception` lets it
    through to the CLI, which cleans up and exits 128 + signum)."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


_pending: list[int] = []
_defer_depth = 0


def _handler(signum: int, frame) -> None:
    if _pending:  # already stopping: a second Ctrl-C must not cut the clean-up short
        return
    _pending.append(signum)
    if _defer_depth == 0:
        raise Interrupted(signum)


def install() -> dict[int, object]:
    """Turn SIGINT, SIGTERM and SIGHUP into `Interrupted` in this process; returns the previous
    handlers for `restore` (nothing is changed outside the main thread)."""
    previous: dict[int, object] = {}
    _pending.clear()
    if sys.unraisablehook is not _unraisable:
        global _next_hook
        _next_hook, sys.unraisablehook = sys.unraisablehook, _unraisable
    with contextlib.suppress(ValueError):  # not the main thread: leave signals alone
        for signum in HANDLED:
            previous[signum] = signal.signal(signum, _handler)
    return previous


def _unraisable(unraisable) -> None:
    """`Interrupted` raised where Python cannot pass it on (a callback inside the import
    machinery, a __del__) is dropped and not printed ('Exception ignored in ...'): the signal
    stays pending, and the run stops where it next checks (`raise_pending`: after the
    start-up imports, before any output is committed). Anything else is reported as before."""
    if not isinstance(unraisable.exc_value, Interrupted):
        _next_hook(unraisable)


_next_hook = sys.unraisablehook


def restore(previous: dict[int, object]) -> None:
    """Put back the handlers `install` replaced and forget any pending signal."""
    for signum, handler in previous.items():
        signal.signal(signum, handler)
    _pending.clear()


def pending() -> int | None:
    """The signal received so far (a solver loop polls this), or None."""
    return _pending[0] if _pending else None


def stopped_by(exc: BaseException) -> Interrupted | None:
    """The interrupt behind `exc`: itself, or a signal received whose Interrupted Python
    turned into another exception (3.11 wraps one raised inside a class body's
    `__set_name__`, as a dataclass field's, in a RuntimeError) or dropped; else None."""
    if isinstance(exc, Interrupted):
        return exc
    return Interrupted(_pending[0]) if _pending else None


def raise_pending() -> None:
    """Raise `Interrupted` if a signal arrived (after code that swallowed the exception,
    such as casadi's IPOPT interface)."""
    if _pending and _defer_depth == 0:
        raise Interrupted(_pending[0])


@contextlib.contextmanager
def children_ignore_sigint() -> Iterator[None]:
    """Processes started inside begin with SIGINT blocked (the mask survives fork and exec),
    so a terminal's Ctrl-C to the process group cannot stop them (with a traceback) before
    they ignore it themselves: it is this process's to handle. Here SIGINT and SIGTERM are
    held meanwhile, whichever thread receives them, and raised when the block ends (never
    dropped: the disposition is not changed)."""
    with deferred():
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def start_fork_server() -> None:
    """Start multiprocessing's fork server (with the preload already set) and its resource
    tracker, SIGINT blocked in both from their first instruction (the server ignores it once
    it has imported its preload; the workers it forks inherit the mask until they set their
    own handlers) and SIGINT/SIGTERM held here until both run. Both start with a -W flag
    that keeps their warnings (semaphores cleaned up after a batch was stopped by a signal)
    off the terminal."""
    import sys
    from multiprocessing import forkserver, resource_tracker

    flag = "ignore:::multiprocessing.resource_tracker"
    sys.warnoptions.append(flag)
    try:
        with deferred():
            resource_tracker.ensure_running()  # blocks SIGINT for its child, then unblocks
            with children_ignore_sigint():
                forkserver.ensure_running()
    finally:
        sys.warnoptions.remove(flag)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A critical section: a signal arriving inside is raised only when it ends."""
    global _defer_depth
    _defer_depth += 1
    try:
        yield
    finally:
        _defer_depth -= 1
    raise_pending()
