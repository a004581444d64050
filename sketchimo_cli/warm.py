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

from .errors import InputError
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


def warm_pairs(clips: Iterable[str], specs: Iterable[str],
               manifest_path: str | os.PathLike | None = None) -> list[tuple[str, str]]:
    """The (clip, spec) pairs to warm: each clip with each spec, then each distinct clip +
    spec of the manifest's jobs. Raises InputError when clips and specs do not pair up or
    nothing is given, ManifestError for a bad manifest."""
    clips, specs = list(clips), list(specs)
    if clips and not specs:
        raise InputError("--spec", "warm needs the spec(s) the clips will be edited with "
                         "(--spec SPEC, or --manifest MANIFEST)")
    if specs and not clips:
        raise InputError("CLIP", "--spec needs at least one CLIP")
    if not clips and manifest_path is None:
        raise InputError("warm", "nothing to warm: give CLIP... --spec SPEC or --manifest")
    pairs = [(c, s) for c in clips for s in specs]
    if manifest_path is not None:
        from .spec.manifest import load_manifest

        manifest = load_manifest(manifest_path)
        pairs += list(dict.fromkeys((j.clip, j.spec) for j in manifest.jobs))
    return pairs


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
