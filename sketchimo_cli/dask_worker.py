"""Preload of the Dask worker processes sketchimo starts (`dask worker --preload
sketchimo_cli.dask_worker` does the same on a cluster of your own): Ctrl-C belongs to the
batch client, which cancels the jobs and closes the cluster, so a worker ignores SIGINT
(a terminal sends it to the whole process group); the editor is imported while the worker
starts, not in its first job."""

from __future__ import annotations

import contextlib
import signal


def dask_setup(worker) -> None:
    """Called by Dask in each worker process as it starts."""
    with contextlib.suppress(ValueError):  # only possible in the main thread
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    import sketchimo_cli.api  # noqa: F401
    import sketchimo_cli.batch_jobs  # noqa: F401
    from sketchimo_cli.blas import limit_threads

    limit_threads()  # `dask worker` loaded numpy (and its BLAS threads) before this preload
