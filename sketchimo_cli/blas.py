"""BLAS single-threaded in a process that loaded numpy before sketchimo_cli could say so.

`import sketchimo_cli` sets OPENBLAS_NUM_THREADS (and OMP/MKL) before numpy loads; where
something else imported numpy first (`dask worker`: distributed loads numpy before its
preload, sketchimo_cli.dask_worker, runs), the OpenBLAS that numpy loaded is told at run
time instead, through its own set_num_threads (Linux: found among the process's mapped
libraries). Nothing happens where no OpenBLAS is loaded or none is found."""

from __future__ import annotations

import os

SETTERS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
           "openblas_set_num_threads64_", "openblas_set_num_threads")


def loaded_openblas() -> list[str]:
    """Paths of the OpenBLAS libraries mapped into this process (Linux), or none."""
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split(None, 5)[-1].strip() for line in maps if "openblas" in line}
    except OSError:
        return []
    return sorted(p for p in paths if p.startswith("/"))


def limit_threads(count: int | None = None) -> int:
    """Tell every loaded OpenBLAS to use `count` threads (default: SKETCHIMO_BLAS_THREADS,
    else OPENBLAS_NUM_THREADS as sketchimo_cli set it, else 1); how many were told."""
    if count is None:
        text = os.environ.get("SKETCHIMO_BLAS_THREADS") or \
            os.environ.get("OPENBLAS_NUM_THREADS") or "1"
        count = int(text) if text.isdigit() and int(text) > 0 else 1
    import ctypes

    told = 0
    for path in loaded_openblas():
        try:
            library = ctypes.CDLL(path)
        except OSError:
            continue
        for name in SETTERS:
            setter = getattr(library, name, None)
            if setter is not None:
                setter.argtypes = [ctypes.c_int]
                setter(count)
                told += 1
                break
    return told
