"""sketchimo: batch sketch-based motion editing of BVH clips."""

import os as _os

# The editor's linear algebra is many tiny solves: BLAS threads only contend for the cores
# (on a loaded 2-core machine a 10 ms fit took 260-560 ms). So BLAS runs single-threaded in
# the editor and its batch workers; this must happen before numpy loads. An explicit
# OPENBLAS/OMP/MKL_NUM_THREADS is respected; SKETCHIMO_BLAS_THREADS=N sets all three.
_threads = _os.environ.get("SKETCHIMO_BLAS_THREADS")
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    if _threads:
        _os.environ[_name] = _threads
    else:
        _os.environ.setdefault(_name, "1")

__version__ = "0.1.0"
