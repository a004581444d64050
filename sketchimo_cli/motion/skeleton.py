"""The skeleton: joint names, parents, offsets, channel layout and End Sites, as read from a BVH."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
VALID_CHANNELS = POSITION_CHANNELS + ROTATION_CHANNELS


@dataclass
class Joint:
    """One joint: its name, parent index (-1 for a ROOT), OFFSET and channel list.

    `offset_text` keeps the OFFSET tokens exactly as written so the writer can reproduce them;
    `end_sites` holds the offsets (and their text) of End Site blocks directly under the joint.
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: list[str]
    offset_text: list[str] = field(default_factory=list)
    end_sites: list[tuple[np.ndarray, list[str]]] = field(default_factory=list)

    @property
    def rotation_order(self) -> str:
        """Rotation axes in the order listed, e.g. 'ZXY' for Zrotation Xrotation Yrotation."""
        return "".join(c[0] for c in self.channels if c in ROTATION_CHANNELS)


UNIT_METRES = {
    "metres": 1.0,
    "centimetres": 0.01,
    "millimetres": 0.001,
    "inches": 0.0254,
    "CMU/ASF units (about 5.6 cm)": 0.056,
}
"""The length units `Skeleton.units_guess` tells apart, in metres."""


class Skeleton:
    """Joints in file order (every parent precedes its children) and the motion's column layout."""

    def __init__(self, joints: list[Joint]):
        self.joints = joints
        self.names = [j.name for j in joints]
        self.parents = np.array([j.parent for j in joints], dtype=int)
        self.offsets = np.array([j.offset for j in joints], dtype=float).reshape(-1, 3)
        self.index = {name: i for i, name in enumerate(self.names)}
        starts = np.cumsum([0] + [len(j.channels) for j in joints])
        self.channel_start = starts[:-1]
        self.num_channels = int(starts[-1])
        self.children: list[list[int]] = [[] for _ in joints]
        for i, p in enumerate(self.parents):
            if p >= 0:
                self.children[p].append(i)
        # depth-first entry and exit counts: `descends` in constant time (walking the
        # ancestors made the edit of a 20000-joint chain take minutes)
        self._entry = [0] * len(joints)
        self._exit = [0] * len(joints)
        count = 0
        stack = [(r, False) for r in reversed(self.roots())]
        while stack:
            joint, done = stack.pop()
            if done:
                self._exit[joint] = count
                continue
            self._entry[joint] = count
            count += 1
            stack.append((joint, True))
            stack.extend((c, False) for c in reversed(self.children[joint]))

    def __len__(self) -> int:
        return len(self.joints)

    def channel_columns(self, joint: int) -> range:
        """Motion columns of a joint's channels, in the order listed."""
        start = int(self.channel_start[joint])
        return range(start, start + len(self.joints[joint].channels))

    def rotation_columns(self, joint: int) -> list[int]:
        cols = self.channel_columns(joint)
        return [c for c, ch in zip(cols, self.joints[joint].channels) if ch in ROTATION_CHANNELS]

    def position_columns(self, joint: int) -> dict[int, int]:
        """Axis index (0, 1, 2) -> motion column, for the joint's position channels."""
        cols = self.channel_columns(joint)
        return {
            POSITION_CHANNELS.index(ch): c
            for c, ch in zip(cols, self.joints[joint].channels)
            if ch in POSITION_CHANNELS
        }

    def roots(self) -> list[int]:
        return [i for i, p in enumerate(self.parents) if p < 0]

    def ancestors(self, joint: int) -> list[int]:
        """The joint's ancestors, nearest first (the joint itself excluded)."""
        out = []
        p = int(self.parents[joint])
        while p >= 0:
            out.append(p)
            p = int(self.parents[p])
        return out

    def region_up_to(self, joints, top: int) -> list[int]:
        """The joints on the chains from each of `joints` (each at or below `top`) up to
        `top`, sorted: the part of the tree a solve between them turns."""
        region: set[int] = set()
        for j in joints:
            chain = [j] + self.ancestors(j)
            region.update(chain[: chain.index(top) + 1])
        return sorted(region)

    def descends(self, joint: int, ancestor: int) -> bool:
        """Whether `joint` is `ancestor` or below it."""
        return self._entry[ancestor] <= self._entry[joint] < self._exit[ancestor]

    def common_ancestor(self, *joints: int) -> int | None:
        """The lowest joint every one of `joints` is or descends from (None across separate
        roots): the lowest common ancestor."""
        common: list[int] | None = None
        for j in joints:
            chain = [j] + self.ancestors(j)
            common = chain if common is None else [a for a in common if a in chain]
        return common[0] if common else None

    def depth_levels(self) -> list[np.ndarray]:
        """Joint indices grouped by tree depth (roots first), for level-by-level FK."""
        depth = np.zeros(len(self.joints), dtype=int)
        for i, p in enumerate(self.parents):
            if p >= 0:
                depth[i] = depth[p] + 1
        return [np.flatnonzero(depth == d) for d in range(int(depth.max(initial=0)) + 1)]

    def rest_positions(self) -> np.ndarray:
        """World positions of joints and End Sites in the rest pose (OFFSETs only)."""
        pos = np.zeros((len(self.joints), 3))
        ends = []
        for i, j in enumerate(self.joints):
            base = pos[j.parent] if j.parent >= 0 else np.zeros(3)
            pos[i] = base + j.offset
            ends.extend(pos[i] + off for off, _ in j.end_sites)
        return np.vstack([pos] + ([np.array(ends)] if ends else []))

    def height(self) -> float:
        """Skeleton size in file units: the largest axis extent of the rest pose.

        Used to scale every tolerance, so a clip in metres and one in centimetres behave alike.
        """
        rest = self.rest_positions()
        extent = float(np.max(rest.max(axis=0) - rest.min(axis=0))) if len(rest) else 0.0
        return extent if extent > 0 else 1.0

    def units_guess(self) -> str:
        """Guess the file's length unit by comparing the rest-pose size with a 1.7 m human."""
        scales = UNIT_METRES
        h = self.height()
        return min(scales, key=lambda unit: abs(np.log(h * scales[unit] / 1.7)))
