"""Batch backend `inprocess`: the jobs one after another in this process (`--jobs 1`)."""

from __future__ import annotations

from ..batch_jobs import run_here
from . import BatchRun, Finish


def run_jobs(jobs: list, run: BatchRun, finish: Finish) -> int:
    """Run each job here in manifest order; stop after a failure when asked."""
    for job in jobs:
        if finish(job, run_here(job, run.dry_run)) and run.stop_on_failure:
            break
    return 1
