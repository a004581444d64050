"""Imported by the local pool's fork server before it forks workers: the editor and what a
job loads on first use (the solver stack, scipy's spatial and interpolate, the joint
profiles), so a worker's first job costs what its later ones do."""

from __future__ import annotations

import contextlib

import scipy.interpolate  # noqa: F401
import scipy.spatial  # noqa: F401

import sketchimo_cli.api  # noqa: F401
import sketchimo_cli.batch_jobs  # noqa: F401
import sketchimo_cli.pipeline  # noqa: F401
from sketchimo_cli.motion import profiles

with contextlib.suppress(Exception):  # a cache only: a job reads them itself otherwise
    profiles.preload()
