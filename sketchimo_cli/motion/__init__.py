"""Motion data: BVH, skeleton, FK, contacts.

Importing it tunes glibc's malloc for the editor's work (issue 16): numpy's arrays over a
clip (0.1-8 MB each: FK, solver rows, report figures) are otherwise mmap'd fresh and
unmapped on free, so each one's pages fault in again (13000 page faults in a 600-frame
edit, 36000 -> 23000 with this: 50 ms of system time, and 4000 in a 2752-frame parse +
FK). Arrays up to 32 MB come from the heap, which keeps up to 64 MB free before trimming.
Only where the C library has mallopt (glibc), and not when MALLOC_MMAP_THRESHOLD_ or
MALLOC_TRIM_THRESHOLD_ is set (the user's choice) or SKETCHIMO_MALLOC=0.
"""

import os as _os


def _tune_malloc() -> None:
    if _os.environ.get("SKETCHIMO_MALLOC") == "0" or any(
            name in _os.environ for name in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")):
        return
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):   # not glibc (macOS, Windows)
        return
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt(-3, 32 << 20)   # M_MMAP_THRESHOLD
    mallopt(-1, 64 << 20)   # M_TRIM_THRESHOLD


_tune_malloc()
