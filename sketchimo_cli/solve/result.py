"""What solving one edit returns: the edited motion, its figures for the report, its warnings
and where the time went (kept apart, so nothing downstream pops it out of the figures)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..motion.motion import Motion


@dataclass
class EditTimings:
    """Seconds spent compiling the solver's kernels, in IK and in fitting the maps."""

    compile_s: float = 0.0
    ik_s: float = 0.0
    fit_s: float = 0.0
    kernel: str | None = None   # compiled, or interpreted while compiling in the background

    def to_json(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}


@dataclass
class EditResult:
    """One solved edit. `report` holds the edit's figures as report_v1.schema.json's `edit`
    entries name them (without the header fields the run report adds: edit, frame, camera,
    space, status); `timings` is not part of them."""

    motion: Motion
    report: dict
    warnings: list[str] = field(default_factory=list)
    timings: EditTimings = field(default_factory=EditTimings)
    fk: tuple[np.ndarray, np.ndarray] | None = None   # world FK of the edited motion
