"""Numerical warnings stay off stderr: numpy's floating-point warnings and Python
RuntimeWarnings are silenced for a run (what matters is reported as a sketchimo warning or
refused as bad input by the code that knows what it means)."""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterator


@contextlib.contextmanager
def quiet_numerics() -> Iterator[None]:
    """Drop numpy/runtime warnings for the block (SKETCHIMO_WARNINGS=1 shows them)."""
    if os.environ.get("SKETCHIMO_WARNINGS"):
        yield
        return
    # numpy reports floating-point errors as RuntimeWarnings by default, which the filter
    # drops; numpy is not imported here, so --help and --version stay light (issue 16).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", DeprecationWarning)
        yield


@contextlib.contextmanager
def solver_output_dropped() -> Iterator[None]:
    """Keep casadi's warning lines (printed through sys.stdout/stderr) off the terminal
    during a solve; SKETCHIMO_WARNINGS=1 lets them through."""
    if os.environ.get("SKETCHIMO_WARNINGS"):
        yield
        return
    import io
    import sys

    saved = sys.stdout, sys.stderr
    sys.stdout = sys.stderr = io.StringIO()
    try:
        yield
    finally:
        sys.stdout, sys.stderr = saved
