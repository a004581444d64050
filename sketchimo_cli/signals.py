"""SIGINT/SIGTERM as an exception: a run stops at the next Python step, cleans up its
temporary files and exits 130/143 with one line. Commits of an output set defer the signal
so a set of renames is never cut in half."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

HANDLED = (signal.SIGINT, signal.SIGTERM)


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
    """Turn SIGINT and SIGTERM into `Interrupted` in this process; returns the previous
    handlers for `restore` (nothing is changed outside the main thread)."""
    previous: dict[int, object] = {}
    _pending.clear()
    with contextlib.suppress(ValueError):  # not the main thread: leave signals alone
        for signum in HANDLED:
            previous[signum] = signal.signal(signum, _handler)
    return previous


def restore(previous: dict[int, object]) -> None:
    """Put back the handlers `install` replaced and forget any pending signal."""
    for signum, handler in previous.items():
        signal.signal(signum, handler)
    _pending.clear()


def pending() -> int | None:
    """The signal received so far (a solver loop polls this), or None."""
    return _pending[0] if _pending else None


def raise_pending() -> None:
    """Raise `Interrupted` if a signal arrived (after code that swallowed the exception,
    such as casadi's IPOPT interface)."""
    if _pending and _defer_depth == 0:
        raise Interrupted(_pending[0])


@contextlib.contextmanager
def children_ignore_sigint() -> Iterator[None]:
    """Processes started inside ignore SIGINT (the disposition survives exec; Python then
    installs no KeyboardInterrupt handler), so a terminal's Ctrl-C reaches only this process,
    which stops them. SIGINT arriving meanwhile is held, not lost."""
    try:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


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
