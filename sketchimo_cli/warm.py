"""`sketchimo warm`: compile the solver kernels a batch will need before it runs, so a fresh
machine or worker image does not pay the C compiler mid-batch.

Each clip is edited with each spec once, exactly as `sketchimo edit` would (nothing is
written), which builds and caches every kernel its edits use: in the process, and as shared
objects in the kernel cache on disk (`SKETCHIMO_CACHE`, default ~/.cache/sketchimo), where
every later process of the same user on that machine finds them.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterable

from .solve.jit import cache_dir


def _cached() -> set[str]:
    try:
        return {name for name in os.listdir(cache_dir()) if name.endswith(".so")}
    except OSError:
        return set()


@contextlib.contextmanager
def _compile_now():
    """warm is the one place that waits for the C compiler: edits elsewhere run a new layout
    on interpreted kernels while it compiles in the background (solve/jit.py)."""
    previous = os.environ.get("SKETCHIMO_BACKGROUND_JIT")
    os.environ["SKETCHIMO_BACKGROUND_JIT"] = "0"
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop("SKETCHIMO_BACKGROUND_JIT", None)
        else:
            os.environ["SKETCHIMO_BACKGROUND_JIT"] = previous


def warm(pairs: Iterable[tuple[str, str]],
         progress: Callable[[dict], None] | None = None) -> list[dict]:
    """Run each (clip, spec) edit once and discard it; per pair: the clip, the spec, how many
    kernel files it added to the cache and its seconds. Raises InputError for bad input."""
    from .api import edit_clip

    out = []
    for clip, spec in pairs:
        before = _cached()
        start = time.perf_counter()
        with _compile_now():
            edit_clip(clip, spec)
        item = {"clip": str(clip), "spec": str(spec), "new_kernels": len(_cached() - before),
                "seconds": time.perf_counter() - start, "cache": str(cache_dir())}
        out.append(item)
        if progress is not None:
            progress(item)
    return out
