"""What a profile is: per-joint degrees of freedom, limits and rigidity (see the package)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

PROFILE_DIR = Path(__file__).resolve().parent
DOF_TYPES = ("ball", "hinge", "two_dof", "fixed")
AXIS_NAMES = ("x", "y", "z")
GENERIC = "generic"

SCHEMA_FILE = "profile_v1.schema.json"


@dataclass(frozen=True, eq=False)
class JointDoF:
    """One joint's editable rotation axes (k x 3 unit rows, local frame), limits and rigidity."""

    axes: np.ndarray
    limits_deg: dict[int, tuple[float, float]] = field(default_factory=dict)
    rigidity: float = 1.0
    kind: str = "ball"

    @property
    def num_dof(self) -> int:
        return int(self.axes.shape[0])


BALL = JointDoF(axes=np.eye(3), limits_deg={}, rigidity=1.0, kind="ball")
BALL.axes.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Profile:
    """Per-joint DoF of one skeleton; joints absent from `joints` are free balls, rigidity 1."""

    name: str
    joints: dict[int, JointDoF]
    source: str = ""

    def dof(self, joint: int) -> JointDoF:
        return self.joints.get(int(joint), BALL)


def strip_namespace(name: str) -> str:
    """The joint name without a ``namespace:`` prefix (``mixamorig7:Hips`` -> ``Hips``)."""
    return name.rsplit(":", 1)[-1]
