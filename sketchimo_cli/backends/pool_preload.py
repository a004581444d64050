"""Imported by the local pool's fork server (where workers are not forked from the batch's
own process) before it forks workers: the editor and the joint profiles, so a worker's first
job costs about what its later ones do."""

from __future__ import annotations

import contextlib

import sketchimo_cli.api  # noqa: F401
import sketchimo_cli.batch_jobs  # noqa: F401
import sketchimo_cli.job  # noqa: F401
import sketchimo_cli.pipeline  # noqa: F401
from sketchimo_cli.motion import profiles

with contextlib.suppress(Exception):  # a cache only: a job reads them itself otherwise
    profiles.preload()
