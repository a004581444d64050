"""Environment contacts of the input motion (Le Callennec and Boulic 2006 style).

An effector (a foot, toe or ankle joint by default) is in contact on the frames where it is
both low (near the floor) and slow. Each test has hysteresis: a contact starts only when the
stricter *enter* thresholds hold and ends only when a looser *exit* threshold is crossed, so a
noisy signal near a threshold does not chatter. Gaps of a frame or two inside a contact are
then filled and contacts shorter than about 0.1 s dropped.

Units: every length threshold is a fraction of `Skeleton.height()` and every speed threshold a
fraction of that height per second (the clip's frame time turns it into a per-frame step), so
clips in metres, centimetres or CMU units, at 30 or 120 fps, are treated alike.

The up axis is estimated from the data (`estimate_up`): over the whole clip, the mean vector
from the effectors' centroid to the centroid of all joints points up for anything that stands
on its feet, whatever its rest pose. The world axis (+-X, +-Y, +-Z) with the largest component
of that vector is taken as up. (The rest-pose extent is not used: LaFAN1 and Bandai-Namco
rest poses lie along X.) All the shared clips come out +Y; Z-up data works the same way.

The floor is local: at each frame, a low percentile of all effector heights over a window
of `floor_window` seconds around it (a clip whose floor rises some centimetres over a long
walk, or a capture volume that is not level, keeps its contacts). Each effector's own ground
level is a low percentile of its height above that floor, but at most a few percent of the
skeleton height: an ankle joint rests some centimetres above the sole, a toe joint on it,
and a foot that never comes down does not get a ground level of its own.

Feet (`default_effectors`) come from the names (foot/toe/ankle/heel chains) and from the
skeleton and its motion: every leaf joint, and its parent, that comes down to the floor
(within `foot_reach` of the skeleton height over the clip): the four feet of a quadruped
whose front feet are named hands, the six of a crab. Every threshold is a field of
`ContactParams`, overridable under the spec's `settings.contacts`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..quantiles import median, percentile
from .frames import true_runs
from .kinematics import joint_positions
from .motion import Motion
from .speed import joint_speed

FOOT_NAME = re.compile(r"(?i)(foot|toe|ankle|heel)")


@dataclass
class Contact:
    """An effector held in place over frames first..last (inclusive) at `position`."""

    joint: int
    first: int
    last: int
    position: np.ndarray

    @property
    def frames(self) -> np.ndarray:
        return np.arange(self.first, self.last + 1)

    def __len__(self) -> int:
        return self.last - self.first + 1


@dataclass(frozen=True)
class ContactParams:
    """Detection thresholds. Heights are fractions of the skeleton height above the effector's
    ground level; speeds fractions of the skeleton height per second; times in seconds.

    For a human whose `Skeleton.height()` is about 1.8 m: a contact starts below 3.6 cm and
    14 cm/s and ends above 6.3 cm or 27 cm/s. Tuned on the shared clips and the sample walk
    (whose planted toes are exactly still): looser exits let contacts run into the push-off
    and lift (the sample walk's toe contacts then drift 1.2 cm instead of 0.2 cm), stricter
    enters break up Mixamo's slightly sliding stance feet.
    """

    height_enter: float = 0.02
    height_exit: float = 0.035
    speed_enter: float = 0.08
    speed_exit: float = 0.15
    min_duration: float = 0.1   # shorter contacts are dropped (never fewer than min_frames)
    min_frames: int = 3
    max_gap: float = 0.07       # gaps up to this long are filled (at least 1; 2 frames at 30 fps)
    floor_percentile: float = 2.0
    floor_window: float = 4.0   # seconds around each frame the floor is estimated over (0: all)
    foot_reach: float = 0.1     # a leaf that comes this close to the floor is a foot
    ground_percentile: float = 5.0
    ground_cap: float = 0.08    # an effector's ground level is at most this far above the floor
    smooth_time: float = 0.03   # half-width of the speed moving average (0 frames at 30 fps)

    # Frame times are written rounded (0.0333333), hence the 1e-3 frame slack below.
    def frames_min(self, frame_time: float) -> int:
        return max(self.min_frames, int(np.ceil(self.min_duration / frame_time - 1e-3)))

    def frames_gap(self, frame_time: float) -> int:
        return max(1, int(np.floor(self.max_gap / frame_time + 1e-3)))


DEFAULT_PARAMS = ContactParams()


def _short(name: str) -> str:
    return name.rsplit(":", 1)[-1]


def default_effectors(skeleton, positions: np.ndarray | None = None,
                      params: ContactParams | None = None) -> list[int]:
    """Foot joints to test: in each chain of joints named like foot/toe/ankle/heel, its top
    joint (the ankle) and its leaf-most joint(s) (the toe tip, e.g. ``LeftToe_End``); and,
    given the clip's world positions (F x J x 3), every leaf joint and its parent that come
    down to the floor (`leg_ends`), whatever their names."""
    named = named_effectors(skeleton)
    if positions is None:
        return named
    return sorted(set(named) | set(leg_ends(skeleton, positions, named, params
                                            or DEFAULT_PARAMS)))


def leg_ends(skeleton, positions: np.ndarray, named: list[int],
             params: ContactParams) -> list[int]:
    """Leaf joints (and their parents) whose median height comes within foot_reach of the
    skeleton height of the floor: the ends of the legs, for any number of legs."""
    leaves = [j for j in range(len(skeleton)) if not skeleton.children[j]
              and skeleton.parents[j] >= 0]
    if not leaves or positions.shape[0] == 0:
        return []
    up = estimate_up(positions, named or leaves)
    height = positions @ up                                   # F x J
    floor = float(percentile(height[:, leaves], params.floor_percentile))
    # The median: a leg end is near the floor most of the time (a hand that touches the
    # floor once is not a foot).
    low = median(height[:, leaves], axis=0) - floor
    size = skeleton.height()
    parents = [int(skeleton.parents[j]) for j in leaves]
    low_parent = percentile(height[:, parents], params.ground_percentile, axis=0) - floor
    out = []
    for j, parent, h, hp in zip(leaves, parents, low, low_parent):
        if j in named or h > params.foot_reach * size:
            continue
        out.append(j)
        # The joint above a toe tip (the ankle) rests near the floor too; above an ankle
        # leaf is a knee, which does not.
        if skeleton.parents[parent] >= 0 and len(skeleton.children[parent]) == 1 \
                and hp <= params.ground_cap * size and parent not in named:
            out.append(parent)
    return out


def named_effectors(skeleton) -> list[int]:
    """The joints of foot/toe/ankle/heel chains: each chain's top joint and its leaf-most."""
    cand = [i for i, n in enumerate(skeleton.names) if FOOT_NAME.search(_short(n))]
    in_set = set(cand)
    out = []
    for i in cand:
        top = int(skeleton.parents[i]) not in in_set
        leaf = not any(c in in_set for c in _descendants(skeleton, i))
        if top or leaf:
            out.append(i)
    return out


def _descendants(skeleton, joint: int) -> list[int]:
    out, stack = [], list(skeleton.children[joint])
    while stack:
        j = stack.pop()
        out.append(j)
        stack.extend(skeleton.children[j])
    return out


def resolve_effectors(skeleton, effectors: list[str] | None,
                      positions: np.ndarray | None = None,
                      params: ContactParams | None = None) -> list[int]:
    """Joint indices for effector names (exact, or without a ``namespace:``); None -> default
    (from the names, and from the motion when its positions are given)."""
    if effectors is None:
        return default_effectors(skeleton, positions, params)
    short = {}
    for i, n in enumerate(skeleton.names):
        short.setdefault(_short(n), i)
    out = []
    for name in effectors:
        if name in skeleton.index:
            out.append(skeleton.index[name])
        elif _short(name) in short:
            out.append(short[_short(name)])
        else:
            raise KeyError(f"no joint named {name!r} in the skeleton")
    return sorted(set(out))


def estimate_up(positions: np.ndarray, effectors: list[int]) -> np.ndarray:
    """The world up axis (a signed unit coordinate vector) from F x J x 3 joint positions.

    Mean over frames of (centroid of all joints - centroid of the effectors); its largest
    component names the axis and its sign the direction. Without effectors, +Y.
    """
    up = np.zeros(3)
    if not effectors:
        up[1] = 1.0
        return up
    d = (positions.mean(axis=1) - positions[:, effectors].mean(axis=1)).mean(axis=0)
    k = int(np.argmax(np.abs(d)))
    up[k] = 1.0 if d[k] >= 0 else -1.0
    return up


def hysteresis(enter: np.ndarray, stay: np.ndarray) -> np.ndarray:
    """Boolean state per frame: switches on where `enter` holds, stays on while `stay` holds."""
    state = np.zeros(enter.shape[0], dtype=bool)
    on = False
    for f in range(enter.shape[0]):
        on = bool(stay[f]) if on else bool(enter[f])
        state[f] = on
    return state


def clean_runs(mask: np.ndarray, max_gap: int, min_len: int) -> list[tuple[int, int]]:
    """Fill gaps of at most `max_gap` frames between runs, then drop runs under `min_len`."""
    merged: list[list[int]] = []
    for a, b in true_runs(mask):
        if merged and a - merged[-1][1] - 1 <= max_gap:
            merged[-1][1] = b
        else:
            merged.append([a, b])
    return [(a, b) for a, b in merged if b - a + 1 >= min_len]


def detect_contacts(motion: Motion, effectors: list[str] | None = None,
                    positions: np.ndarray | None = None,
                    params: ContactParams = DEFAULT_PARAMS,
                    up: np.ndarray | None = None) -> list[Contact]:
    """Contacts of the effectors over the clip, sorted by (joint, first).

    `positions` (F x J x 3 world positions) saves the FK when the caller already has them;
    `up` (a world vector) overrides the estimated up axis.
    """
    skeleton = motion.skeleton
    if motion.num_frames == 0:
        return []
    if positions is None:
        positions = joint_positions(skeleton, motion.values)
    positions = np.asarray(positions, dtype=float)
    idx = resolve_effectors(skeleton, effectors, positions, params)
    if not idx:
        return []
    if up is None:
        named = named_effectors(skeleton) if effectors is None else idx
        up = estimate_up(positions, named or idx)
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    size = skeleton.height()
    dt = motion.frame_time if motion.frame_time > 0 else 1.0 / 30.0

    eff = positions[:, idx]                                   # F x E x 3
    height = eff @ up                                         # F x E
    floor = local_floor(height, dt, params)                    # F
    own = percentile(height - floor[:, None], params.ground_percentile, axis=0)
    ground = floor[:, None] + np.clip(own, 0.0, params.ground_cap * size)
    above = (height - ground) / size
    speed = joint_speed(eff, dt, params.smooth_time) / size

    min_len = params.frames_min(dt)
    max_gap = params.frames_gap(dt)
    out = []
    for e, j in enumerate(idx):
        enter = (above[:, e] <= params.height_enter) & (speed[:, e] <= params.speed_enter)
        stay = (above[:, e] <= params.height_exit) & (speed[:, e] <= params.speed_exit)
        for a, b in clean_runs(hysteresis(enter, stay), max_gap, min_len):
            out.append(Contact(joint=int(j), first=a, last=b,
                               position=positions[a:b + 1, j].mean(axis=0)))
    out.sort(key=lambda c: (c.joint, c.first))
    return out


def local_floor(height: np.ndarray, frame_time: float, params: ContactParams) -> np.ndarray:
    """Floor height per frame (F) from effector heights (F x E): a low percentile of all of
    them over floor_window seconds around the frame (the whole clip when that is 0 or
    longer than the clip)."""
    frames = height.shape[0]
    size = int(round(params.floor_window / frame_time)) | 1 if params.floor_window > 0 else 0
    if size <= 1 or size >= frames:
        return np.full(frames, float(percentile(height, params.floor_percentile)))
    from numpy.lib.stride_tricks import sliding_window_view

    half = size // 2
    padded = np.pad(height, ((half, half), (0, 0)), mode="edge")
    windows = sliding_window_view(padded, size, axis=0)       # F x E x size
    # A coarse grid of frames is enough (the floor changes slowly); interpolate between.
    step = max(1, half // 8)
    grid = np.arange(0, frames, step)
    if grid[-1] != frames - 1:
        grid = np.append(grid, frames - 1)
    values = percentile(windows[grid].reshape(len(grid), -1), params.floor_percentile,
                           axis=1)
    return np.interp(np.arange(frames), grid, values)


def contact_params(overrides: dict | None) -> ContactParams:
    """The default detection parameters with the spec's settings.contacts overrides."""
    if not overrides:
        return DEFAULT_PARAMS
    from dataclasses import replace

    return replace(DEFAULT_PARAMS, **overrides)


def contact_drift(contacts: list[Contact], positions: np.ndarray) -> float:
    """Largest distance (file units) of a contacted joint from its Contact.position over the
    contact's frames; 0 without contacts."""
    worst = 0.0
    for c in contacts:
        d = np.linalg.norm(positions[c.first:c.last + 1, c.joint] - c.position, axis=-1)
        if d.size:
            worst = max(worst, float(d.max()))
    return worst
