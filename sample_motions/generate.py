"""Generate the project's sample BVH clips: `walk.bvh`, `wave.bvh` and `jump.bvh`.

All three clips share one 22-joint humanoid (Y up, centimetres, 175 cm tall, T-pose rest,
facing +Z) and run at 60 frames per second. They are synthesised, not captured, so they are
small, license-free, reproducible and shaped to exercise the editor: clean foot contacts, a
travelling root, an arm gesture and a ballistic flight phase.

How the motion is built, and why:

* Every time-varying quantity (pelvis path, foot paths, pitch angles, blend weights) is a
  piecewise quintic Hermite curve through keys holding position, velocity and acceleration,
  or a sum of sinusoids. Both are C2, except at a few keys that deliberately switch the
  acceleration (a toe leaving or striking the floor, the pelvis at landing impact), which
  stay C1: no pops and no velocity jumps anywhere.
* Each foot is driven by its toe tip and two pitches (foot and toes). While the tip is held
  still with both pitches zero, the ankle cannot move: that is a planted foot. Raising the
  foot's pitch rolls it over the ball of the foot (heel rise); raising the toes' pitch too
  rolls it over the toe tip (toe-off).
* The legs are solved with analytic two-bone IK from the hip to the planned ankle, with the
  knee pushed toward the foot's forward direction, so knees always bend forward and the
  planted ankles stay exactly where they were planned.
* Rotations are composed as matrices and converted to the file's Euler channels
  (Zrotation Xrotation Yrotation) only at the end, through `Motion.set_rotations`, which
  keeps every channel continuous (no 360-degree flips). Poses keep the middle (X) angle well
  away from +-90 degrees, the gimbal lock of that order (at most about 85).

Nothing is random, so every run writes the same bytes. Run it with `make samples`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from sketchimo_cli.motion.bvh import write_bvh
from sketchimo_cli.motion.motion import Motion
from sketchimo_cli.motion.skeleton import Joint, Skeleton

OUT_DIR = Path(__file__).resolve().parent
FPS = 60
FRAME_TIME = 1.0 / FPS
GRAVITY = 981.0  # cm/s^2

ROOT_CHANNELS = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
JOINT_CHANNELS = ["Zrotation", "Xrotation", "Yrotation"]

# ---------------------------------------------------------------------------------------------
# Skeleton
# ---------------------------------------------------------------------------------------------

# Rest-pose proportions (cm). The hips sit so that the toe End Sites touch y = 0 at rest:
# hip joint 5 below the root, thigh 40, shin 43, ankle 7 above the floor, ball of the foot 2
# above it and the toe tip on it.
HIPS_HEIGHT = 95.0
UPLEG_OFFSET = (9.0, -5.0, 0.0)
THIGH = 40.0
SHIN = 43.0
ANKLE_TO_BALL = np.array([0.0, -5.0, 13.0])
BALL_TO_TIP = np.array([0.0, -2.0, 7.0])
ANKLE_HEIGHT = HIPS_HEIGHT + UPLEG_OFFSET[1] - THIGH - SHIN  # 7.0
UPPER_ARM = 30.0
FOREARM = 25.0

# (name, parent, offset, End Site offset or None). Parents precede children, depth first.
_TABLE: list[tuple[str, str | None, tuple[float, float, float], tuple[float, ...] | None]] = [
    ("Hips", None, (0.0, HIPS_HEIGHT, 0.0), None),
    ("Spine", "Hips", (0.0, 10.0, 0.0), None),
    ("Spine1", "Spine", (0.0, 11.0, 0.0), None),
    ("Spine2", "Spine1", (0.0, 12.0, 0.0), None),
    ("Neck", "Spine2", (0.0, 19.0, 0.0), None),
    ("Head", "Neck", (0.0, 9.0, 0.0), (0.0, 19.0, 0.0)),
    ("LeftShoulder", "Spine2", (3.0, 15.0, 0.0), None),
    ("LeftArm", "LeftShoulder", (15.0, 0.0, 0.0), None),
    ("LeftForeArm", "LeftArm", (UPPER_ARM, 0.0, 0.0), None),
    ("LeftHand", "LeftForeArm", (FOREARM, 0.0, 0.0), (16.0, 0.0, 0.0)),
    ("RightShoulder", "Spine2", (-3.0, 15.0, 0.0), None),
    ("RightArm", "RightShoulder", (-15.0, 0.0, 0.0), None),
    ("RightForeArm", "RightArm", (-UPPER_ARM, 0.0, 0.0), None),
    ("RightHand", "RightForeArm", (-FOREARM, 0.0, 0.0), (-16.0, 0.0, 0.0)),
    ("LeftUpLeg", "Hips", UPLEG_OFFSET, None),
    ("LeftLeg", "LeftUpLeg", (0.0, -THIGH, 0.0), None),
    ("LeftFoot", "LeftLeg", (0.0, -SHIN, 0.0), None),
    ("LeftToeBase", "LeftFoot", tuple(ANKLE_TO_BALL), tuple(BALL_TO_TIP)),
    ("RightUpLeg", "Hips", (-UPLEG_OFFSET[0], UPLEG_OFFSET[1], UPLEG_OFFSET[2]), None),
    ("RightLeg", "RightUpLeg", (0.0, -THIGH, 0.0), None),
    ("RightFoot", "RightLeg", (0.0, -SHIN, 0.0), None),
    ("RightToeBase", "RightFoot", tuple(ANKLE_TO_BALL), tuple(BALL_TO_TIP)),
]


def build_skeleton() -> Skeleton:
    """The shared humanoid: 22 joints in depth-first file order, End Sites on the 5 leaves."""
    names = [row[0] for row in _TABLE]
    joints = []
    for name, parent, offset, end in _TABLE:
        joints.append(Joint(
            name=name,
            parent=-1 if parent is None else names.index(parent),
            offset=np.array(offset, dtype=float),
            channels=list(ROOT_CHANNELS if parent is None else JOINT_CHANNELS),
            end_sites=[] if end is None else [(np.array(end, dtype=float), [])],
        ))
    return Skeleton(joints)


# ---------------------------------------------------------------------------------------------
# Curves
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Key:
    """A curve key: time (s), value, velocity (per s) and acceleration (per s^2).

    `a_out`, when given, is the acceleration leaving the key (`a` is then only the one
    arriving): the curve stays C1 there but not C2, as at a foot's take-off or impact, where
    the ground force, hence the acceleration, switches on or off at once.
    """

    t: float
    p: float | Sequence[float]
    v: float | Sequence[float] = 0.0
    a: float | Sequence[float] = 0.0
    a_out: float | Sequence[float] | None = None


def quintic(u: np.ndarray, duration: float, k0: Key, k1: Key) -> np.ndarray:
    """Quintic Hermite between two keys at normalised times u in [0, 1] (rows: times)."""
    u = u[:, None]
    h0 = 1 - 10 * u**3 + 15 * u**4 - 6 * u**5
    h1 = u - 6 * u**3 + 8 * u**4 - 3 * u**5
    h2 = 0.5 * u**2 - 1.5 * u**3 + 1.5 * u**4 - 0.5 * u**5
    h3 = 0.5 * u**3 - u**4 + 0.5 * u**5
    h4 = -4 * u**3 + 7 * u**4 - 3 * u**5
    h5 = 10 * u**3 - 15 * u**4 + 6 * u**5
    a_start = k0.a if k0.a_out is None else k0.a_out
    p0, v0, a0 = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (k0.p, k0.v, a_start))
    p1, v1, a1 = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (k1.p, k1.v, k1.a))
    d = duration
    return (h0 * p0 + h1 * d * v0 + h2 * d * d * a0
            + h3 * d * d * a1 + h4 * d * v1 + h5 * p1)


def spline(times: np.ndarray, keys: Sequence[Key]) -> np.ndarray:
    """Piecewise quintic through `keys` (sorted by time), C2 wherever keys are shared.

    Returns F x D (D = size of a key value); before the first key and after the last one the
    end value is held, so end keys should have zero velocity and acceleration.
    """
    dims = np.atleast_1d(np.asarray(keys[0].p, dtype=float)).size
    out = np.empty((len(times), dims))
    out[times < keys[0].t] = np.atleast_1d(keys[0].p)
    out[times >= keys[-1].t] = np.atleast_1d(keys[-1].p)
    for k0, k1 in zip(keys[:-1], keys[1:]):
        if k1.t <= k0.t:
            raise ValueError(f"keys out of order at t={k1.t}")
        mask = (times >= k0.t) & (times < k1.t)
        if mask.any():
            out[mask] = quintic((times[mask] - k0.t) / (k1.t - k0.t), k1.t - k0.t, k0, k1)
    return out


def smoothstep(x: np.ndarray) -> np.ndarray:
    """0 -> 1 over x in [0, 1] with zero first and second derivatives at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2)


def ramp(times: np.ndarray, start: float, end: float) -> np.ndarray:
    """`smoothstep` from 0 at `start` to 1 at `end` (seconds)."""
    return smoothstep((times - start) / (end - start))


def window(times: np.ndarray, up: tuple[float, float], down: tuple[float, float]) -> np.ndarray:
    """Smoothly 0 -> 1 over the `up` interval and back to 0 over the `down` interval."""
    return ramp(times, *up) * (1.0 - ramp(times, *down))


def bump(x: np.ndarray) -> np.ndarray:
    """A C2 bump: 0 outside (0, 1), peak 1 at x = 0.5, flat to second order at the ends."""
    x = np.clip(x, 0.0, 1.0)
    return 64.0 * (x * (1.0 - x)) ** 3


# ---------------------------------------------------------------------------------------------
# Rotations (all arrays are per frame: F x 3 x 3; angles in radians)
# ---------------------------------------------------------------------------------------------


def rot(axis: str, angle: np.ndarray | float, frames: int | None = None) -> np.ndarray:
    """Rotation matrices about a principal axis ('X', 'Y' or 'Z') by `angle` (radians)."""
    angle = np.asarray(angle, dtype=float)
    if angle.ndim == 0:
        angle = np.full(frames or 1, float(angle))
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    rows = {
        "X": [[one, zero, zero], [zero, c, -s], [zero, s, c]],
        "Y": [[c, zero, s], [zero, one, zero], [-s, zero, c]],
        "Z": [[c, -s, zero], [s, c, zero], [zero, zero, one]],
    }[axis]
    return np.moveaxis(np.array(rows), [0, 1], [-2, -1])


def deg(x: np.ndarray | float) -> np.ndarray:
    """Degrees to radians (the keys and amplitudes below are written in degrees)."""
    return np.radians(np.asarray(x, dtype=float))


def mul(*mats: np.ndarray) -> np.ndarray:
    """Matrix product of per-frame rotations, left to right."""
    out = mats[0]
    for m in mats[1:]:
        out = out @ m
    return out


def tr(m: np.ndarray) -> np.ndarray:
    """Transpose (= inverse) of per-frame rotations."""
    return np.swapaxes(m, -1, -2)


def apply(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors: m (F x 3 x 3) times v (3 or F x 3)."""
    return np.einsum("fab,fb->fa", m, np.broadcast_to(v, (m.shape[0], 3)))


def unit(v: np.ndarray) -> np.ndarray:
    """Vectors scaled to length 1 (along the last axis)."""
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def columns(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Rotation whose columns (images of the local X, Y, Z axes) are the given unit vectors."""
    return np.stack([x, y, z], axis=-1)


def power(m: np.ndarray, fraction: float | np.ndarray) -> np.ndarray:
    """A fraction of each rotation (same axis, scaled angle)."""
    rotvec = Rotation.from_matrix(m).as_rotvec()
    return Rotation.from_rotvec(rotvec * np.reshape(fraction, (-1, 1))).as_matrix()


def blend(a: np.ndarray, b: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Per-frame slerp from rotation `a` (weight 0) to rotation `b` (weight 1)."""
    return a @ power(tr(a) @ b, weight)


# ---------------------------------------------------------------------------------------------
# Body parts
# ---------------------------------------------------------------------------------------------


@dataclass
class Leg:
    """World results of one leg's IK for every frame."""

    thigh: np.ndarray
    shin: np.ndarray
    foot: np.ndarray
    toe_local: np.ndarray
    reach: np.ndarray  # hip-to-ankle distance / (thigh + shin), before any clamping


def foot_rotation(yaw: float, pitch: np.ndarray) -> np.ndarray:
    """World rotation of a foot turned out by `yaw` and pitched heel-up by `pitch` (radians)."""
    return rot("Y", yaw, len(pitch)) @ rot("X", pitch)


def solve_leg(hip: np.ndarray, ankle: np.ndarray, pole: np.ndarray, foot: np.ndarray,
              toe_local: np.ndarray) -> Leg:
    """Analytic two-bone IK: thigh and shin world rotations that put the ankle on target.

    The knee lies in the plane of the hip-ankle line and `pole`, on the pole's side, so it
    always bends forward; the knee hinge is the thigh's and shin's local X axis, so the knee's
    local rotation is a pure X rotation (positive = flexion). Targets out of reach are clamped
    to a straight leg; `reach` records how close each frame came.
    """
    span = ankle - hip
    dist = np.linalg.norm(span, axis=1)
    reach = dist / (THIGH + SHIN)
    d = np.clip(dist, abs(THIGH - SHIN) + 1e-3, (THIGH + SHIN) * (1 - 1e-9))
    u = span / dist[:, None]
    n = unit(pole - np.sum(pole * u, axis=1, keepdims=True) * u)
    along = (THIGH**2 - SHIN**2 + d**2) / (2 * d)
    height = np.sqrt(np.maximum(THIGH**2 - along**2, 0.0))
    knee = hip + along[:, None] * u + height[:, None] * n
    thigh_dir = (knee - hip) / THIGH
    shin_dir = unit(hip + d[:, None] * u - knee)
    hinge = unit(np.cross(n, u))
    thigh = columns(hinge, -thigh_dir, np.cross(hinge, -thigh_dir))
    shin = columns(hinge, -shin_dir, np.cross(hinge, -shin_dir))
    return Leg(thigh, shin, foot, toe_local, reach)


def arm_frame(side: str, upper: np.ndarray, bend: np.ndarray) -> np.ndarray:
    """Upper-arm rotation (in its parent's axes) pointing the arm along `upper`.

    `bend` (perpendicular to `upper`) is the way the elbow folds the forearm; the local Y
    axis, the back of the hand in the T-pose, ends up perpendicular to both.
    """
    upper, bend = unit(upper), unit(bend)
    if side == "Left":
        return columns(upper, np.cross(bend, upper), bend)
    return columns(-upper, np.cross(upper, bend), bend)


def elbow(side: str, flexion: np.ndarray) -> np.ndarray:
    """Forearm local rotation folding the elbow by `flexion` (radians) toward `bend`."""
    return rot("Y", -flexion if side == "Left" else flexion)


def wrist(side: str, flexion: np.ndarray, deviation: np.ndarray) -> np.ndarray:
    """Hand local rotation: flexion toward the palm, deviation toward the thumb/little finger."""
    sign = -1.0 if side == "Left" else 1.0
    return rot("Z", sign * flexion) @ rot("Y", sign * deviation)


def hanging_arm(side: str, frames: int, abduction: np.ndarray | float,
                swing: np.ndarray | float) -> np.ndarray:
    """An arm hanging at the side, out by `abduction` and swung forward by `swing` (radians)."""
    sx = 1.0 if side == "Left" else -1.0
    abduction = np.broadcast_to(np.asarray(abduction, dtype=float), (frames,))
    down = np.stack([sx * np.sin(abduction), -np.cos(abduction), np.zeros(frames)], axis=1)
    hang = arm_frame(side, down, np.broadcast_to([0.0, 0.0, 1.0], (frames, 3)).copy())
    return rot("X", np.broadcast_to(-np.asarray(swing, dtype=float), (frames,))) @ hang


@dataclass
class Pose:
    """A clip under construction: root positions and local rotations by joint name."""

    root: np.ndarray
    local: dict[str, np.ndarray]


def head_and_neck(pose: Pose, thorax: np.ndarray, head_world: np.ndarray) -> None:
    """Split the rotation from the thorax to the wanted head orientation: 40% neck, 60% head."""
    need = tr(thorax) @ head_world
    neck = power(need, 0.4)
    pose.local["Neck"] = neck
    pose.local["Head"] = tr(neck) @ need


MAX_REACH = 0.999  # of thigh + shin; beyond this the knee is locked and the IK would clamp


def set_legs(pose: Pose, pelvis: np.ndarray, legs: dict[str, Leg]) -> None:
    """Store the legs' IK results as local rotations under the pelvis.

    Refuses a plan that asks a leg to reach further than it can: the IK would clamp it and the
    planted foot would slide, which is exactly what these clips must not do.
    """
    for side, leg in legs.items():
        worst = int(np.argmax(leg.reach))
        if leg.reach[worst] > MAX_REACH:
            raise ValueError(f"{side} leg asked to reach {leg.reach[worst]:.4f} of its length "
                             f"at frame {worst}; adjust the pelvis or foot plan")
        pose.local[f"{side}UpLeg"] = tr(pelvis) @ leg.thigh
        pose.local[f"{side}Leg"] = tr(leg.thigh) @ leg.shin
        pose.local[f"{side}Foot"] = tr(leg.shin) @ leg.foot
        pose.local[f"{side}ToeBase"] = leg.toe_local


def hip_positions(root: np.ndarray, pelvis: np.ndarray) -> dict[str, np.ndarray]:
    """World positions of the two hip joints."""
    off = np.array(UPLEG_OFFSET)
    mirrored = off * [-1.0, 1.0, 1.0]
    return {"Left": root + apply(pelvis, off), "Right": root + apply(pelvis, mirrored)}


def to_motion(skeleton: Skeleton, pose: Pose) -> Motion:
    """Convert a pose to channel values; Euler angles stay continuous frame to frame."""
    frames = pose.root.shape[0]
    values = np.zeros((frames, skeleton.num_channels))
    for axis, col in skeleton.position_columns(0).items():
        values[:, col] = pose.root[:, axis]
    motion = Motion(skeleton, values, FRAME_TIME)
    every = np.arange(frames)
    for j, name in enumerate(skeleton.names):
        motion.set_rotations(j, every, Rotation.from_matrix(pose.local[name]))
    return motion


# ---------------------------------------------------------------------------------------------
# Feet
# ---------------------------------------------------------------------------------------------


@dataclass
class FootPlan:
    """A foot's plan, driven from the toe tip (the End Site under ToeBase).

    `tip` is the toe tip's world position, `pitch` the heel-up pitch of the foot (Foot joint)
    and `toe_pitch` the world pitch of the toes (ToeBase joint), both about the foot's
    turned-out X axis. Holding the tip with both pitches zero plants the whole foot; raising
    only `pitch` rolls the foot over the ball (the toes stay flat, the ball stays put);
    raising `toe_pitch` as well rolls it over the toe tip.
    """

    tip: np.ndarray
    pitch: np.ndarray
    toe_pitch: np.ndarray
    yaw: float

    def solve(self, hip: np.ndarray, pole_hint: np.ndarray) -> Leg:
        """Leg IK for this foot, the knee pointing between the foot and `pole_hint`."""
        foot = foot_rotation(self.yaw, self.pitch)
        toes = foot_rotation(self.yaw, self.toe_pitch)
        ball = self.tip - apply(toes, BALL_TO_TIP)
        ankle = ball - apply(foot, ANKLE_TO_BALL)
        forward = apply(rot("Y", self.yaw, len(self.pitch)), np.array([0.0, 0.0, 1.0]))
        pole = unit(forward + pole_hint)
        return solve_leg(hip, ankle, pole, foot, rot("X", self.toe_pitch - self.pitch))


def flat_tip(yaw: float, ankle: np.ndarray) -> np.ndarray:
    """Toe-tip position of a flat foot whose ankle is at `ankle`."""
    flat = foot_rotation(yaw, np.zeros(1))[0]
    return ankle + flat @ (ANKLE_TO_BALL + BALL_TO_TIP)


# ---------------------------------------------------------------------------------------------
# walk.bvh
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Gait:
    """The walk's parameters. Phases are fractions of the gait cycle, 0 = this foot flat."""

    cycle: float = 1.0  # s per gait cycle (two steps)
    stride: float = 110.0  # cm per gait cycle
    foot_x: float = 7.5  # half the step width
    toe_out: float = 5.0  # degrees
    over_ankle: float = 0.16  # the hip passes over the planted ankle
    heel_off: float = 0.32  # heel starts to rise (roll over the ball)
    ball_off: float = 0.50  # ball leaves the floor (roll over the toe tip)
    toe_off: float = 0.62  # toe tip leaves the floor
    level: float = 0.84  # the swinging foot is level (slightly toe-up) here
    heel_pitch: tuple[float, float] = (30.0, 190.0)  # foot pitch, rate at ball-off (deg, deg/s)
    off_pitch: tuple[float, float] = (55.0, 280.0)  # foot pitch, rate at toe-off
    off_toes: tuple[float, float] = (25.0, 250.0)  # toe pitch, rate at toe-off
    level_pitch: tuple[float, float] = (-4.0, -60.0)
    level_toes: tuple[float, float] = (-6.0, -50.0)
    lift: float = 7.0  # toe-tip lift in swing, cm
    kick: tuple[float, float] = (1500.0, 2500.0)  # tip acceleration up, forward after toe-off
    pelvis_height: float = 92.0
    bob: float = 1.6
    bob_peak: float = 0.20  # phase of the pelvis's highest point (one per step)
    sway: float = 2.2
    pelvis_yaw: float = 5.0
    pelvis_roll: float = 3.0
    pelvis_tilt: float = 6.0
    arm_swing: float = 17.0

    @property
    def speed(self) -> float:
        return self.stride / self.cycle


GAIT = Gait()
WALK_FRAMES = 300


def walk_foot(times: np.ndarray, side: str, phase0: float, gait: Gait = GAIT) -> FootPlan:
    """One foot of the walk: flat, heel rise over the ball, roll over the toe tip, swing.

    Plants are one stride apart and placed so the hip passes over the ankle at
    `gait.over_ankle` of each cycle. The swing lifts the toe tip with a C2 bump and levels the
    foot, slightly toe-up, before setting it down flat with zero velocity.
    """
    sx = 1.0 if side == "Left" else -1.0
    yaw = sx * np.radians(gait.toe_out)
    period = gait.cycle
    t0 = -phase0 * period
    first = int(np.floor((times[0] - t0) / period)) - 1
    last = int(np.ceil((times[-1] - t0) / period)) + 1
    tip_keys: list[Key] = []
    pitch_keys: list[Key] = []
    toe_keys: list[Key] = []
    lift = np.zeros(len(times))
    zero3 = [0.0, 0.0, 0.0]
    r = np.radians
    for k in range(first, last + 1):
        start = t0 + k * period
        ankle = np.array([sx * gait.foot_x, ANKLE_HEIGHT,
                          gait.speed * (start + gait.over_ankle * period)])
        tip = flat_tip(yaw, ankle)

        def at(phase: float, start: float = start) -> float:
            return start + phase * period

        kick = [0.0, gait.kick[0], gait.kick[1]]
        tip_keys += [Key(start, tip, zero3, zero3),
                     Key(at(gait.toe_off), tip, zero3, zero3, a_out=kick)]
        pitch_keys += [Key(start, 0.0), Key(at(gait.heel_off), 0.0),
                       Key(at(gait.ball_off), r(gait.heel_pitch[0]), r(gait.heel_pitch[1])),
                       Key(at(gait.toe_off), r(gait.off_pitch[0]), r(gait.off_pitch[1])),
                       Key(at(gait.level), r(gait.level_pitch[0]), r(gait.level_pitch[1]))]
        toe_keys += [Key(start, 0.0), Key(at(gait.ball_off), 0.0),
                     Key(at(gait.toe_off), r(gait.off_toes[0]), r(gait.off_toes[1])),
                     Key(at(gait.level), r(gait.level_toes[0]), r(gait.level_toes[1]))]
        lift += gait.lift * bump((times - at(gait.toe_off)) / ((1 - gait.toe_off) * period))
    end = t0 + (last + 1) * period
    pitch_keys.append(Key(end, 0.0))
    toe_keys.append(Key(end, 0.0))
    tip_path = spline(times, tip_keys)
    tip_path[:, 1] += lift
    return FootPlan(tip_path, spline(times, pitch_keys)[:, 0], spline(times, toe_keys)[:, 0],
                    yaw)


def make_walk(skeleton: Skeleton, gait: Gait = GAIT) -> Motion:
    """A straight walk along +Z: 5 gait cycles at 1.1 m/s, starting and ending mid-stride."""
    frames = WALK_FRAMES
    t = np.arange(frames) * FRAME_TIME
    phase = 2 * np.pi * t / gait.cycle  # the right foot is flat at phase 0
    # Pelvis: up at each mid-stance, down at each double support; swayed over the stance foot.
    root = np.stack([
        -gait.sway * np.sin(phase - 2 * np.pi * 0.05),
        gait.pelvis_height + gait.bob * np.cos(2 * (phase - 2 * np.pi * gait.bob_peak)),
        gait.speed * t + 0.8 * np.sin(2 * (phase - 2 * np.pi * 0.1)),
    ], axis=1)
    yaw = deg(gait.pelvis_yaw) * np.cos(phase - deg(20.0))
    roll = -deg(gait.pelvis_roll) * np.sin(phase - 2 * np.pi * 0.05)
    tilt = deg(gait.pelvis_tilt) + deg(1.2) * np.cos(2 * phase)
    pelvis = mul(rot("Y", yaw), rot("X", tilt), rot("Z", roll))
    pose = Pose(root, {"Hips": pelvis})

    # Spine: counter-rotate the thorax against the pelvis, level the shoulders, lean a little.
    thorax = pelvis
    for name, share in (("Spine", 0.3), ("Spine1", 0.35), ("Spine2", 0.35)):
        local = mul(rot("Y", -1.7 * share * yaw), rot("X", share * (deg(3.0) - tilt)),
                    rot("Z", -0.9 * share * roll))
        pose.local[name] = local
        thorax = thorax @ local
    head_world = mul(rot("Y", deg(1.5) * np.sin(phase)), rot("X", deg(4.0)))
    head_and_neck(pose, thorax, head_world)

    # Arms swing opposite to the legs: the left arm is forward when the right foot lands.
    swing = np.cos(phase - deg(25.0))
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        forward = sign * swing  # +1 with the arm fully forward, -1 fully back
        arm_swing = deg(gait.arm_swing) * forward - deg(2.0)
        pose.local[f"{side}Shoulder"] = rot("Z", sign * deg(-3.0), frames)
        pose.local[f"{side}Arm"] = hanging_arm(side, frames, deg(7.0), arm_swing)
        pose.local[f"{side}ForeArm"] = elbow(side, deg(22.0) + deg(10.0) * forward)
        pose.local[f"{side}Hand"] = wrist(side, deg(8.0) + deg(3.0) * forward,
                                          np.full(frames, deg(4.0)))

    hips = hip_positions(root, pelvis)
    forward = apply(rot("Y", yaw), np.array([0.0, 0.0, 1.0]))
    legs = {side: walk_foot(t, side, 0.0 if side == "Right" else 0.5, gait).solve(
        hips[side], forward) for side in ("Left", "Right")}
    set_legs(pose, pelvis, legs)
    return to_motion(skeleton, pose)


# ---------------------------------------------------------------------------------------------
# Standing helpers (wave, jump)
# ---------------------------------------------------------------------------------------------

STANCE_X = 11.0
STANCE_TOE_OUT = np.radians(8.0)


def standing_foot(times: np.ndarray, side: str, z: float = 0.0) -> FootPlan:
    """A foot flat on the floor, ankle at height ANKLE_HEIGHT and depth `z`, for the whole clip."""
    sx = 1.0 if side == "Left" else -1.0
    yaw = sx * STANCE_TOE_OUT
    tip = flat_tip(yaw, np.array([sx * STANCE_X, ANKLE_HEIGHT, z]))
    n = len(times)
    return FootPlan(np.tile(tip, (n, 1)), np.zeros(n), np.zeros(n), yaw)


# ---------------------------------------------------------------------------------------------
# wave.bvh
# ---------------------------------------------------------------------------------------------

WAVE_FRAMES = 240


def make_wave(skeleton: Skeleton) -> Motion:
    """Standing idle; the right hand comes up beside the head, waves four times, goes down.

    The wave is the forearm swinging side to side about the elbow (elbow flexion oscillating
    around 95 degrees, with a little upper-arm twist), palm forward. Weight drifts onto the
    left leg while the right arm is up; the feet never move.
    """
    frames = WAVE_FRAMES
    t = np.arange(frames) * FRAME_TIME
    up = window(t, (0.2, 1.1), (3.1, 3.95))  # arm raised
    waving = window(t, (1.0, 1.3), (2.9, 3.15))  # amplitude envelope of the wave
    wave_phase = 2 * np.pi * 1.9 * (t - 1.1)
    osc = np.sin(wave_phase)
    breathe = np.sin(2 * np.pi * 0.27 * t)

    root = np.stack([
        2.0 * up + 0.5 * np.sin(2 * np.pi * 0.21 * t),
        94.4 - 0.3 * up + 0.15 * breathe,
        0.6 * np.sin(2 * np.pi * 0.17 * t + 0.5),
    ], axis=1)
    roll = deg(1.5) * up + deg(0.6) * np.sin(2 * np.pi * 0.21 * t)
    yaw = deg(3.0) * up + deg(1.0) * np.sin(2 * np.pi * 0.13 * t)
    tilt = deg(4.0) + deg(0.4) * breathe
    pelvis = mul(rot("Y", yaw), rot("X", tilt), rot("Z", roll))
    pose = Pose(root, {"Hips": pelvis})

    thorax = pelvis
    for name, share in (("Spine", 0.3), ("Spine1", 0.35), ("Spine2", 0.35)):
        local = mul(rot("Y", -share * (yaw + deg(4.0) * up)),
                    rot("X", share * (deg(2.0) - tilt - deg(1.2) * breathe)),
                    rot("Z", -share * (1.4 * roll - deg(2.0) * up)))
        pose.local[name] = local
        thorax = thorax @ local
    # The head looks slightly toward the raised hand and tilts a little with the wave.
    head_world = mul(rot("Y", -deg(12.0) * up + deg(3.0) * np.sin(2 * np.pi * 0.11 * t)),
                     rot("X", deg(2.0) - deg(3.0) * up),
                     rot("Z", deg(1.0) * waving * osc))
    head_and_neck(pose, thorax, head_world)

    # Left arm: relaxed at the side.
    pose.local["LeftShoulder"] = rot("Z", deg(-3.0), frames)
    pose.local["LeftArm"] = hanging_arm("Left", frames, deg(6.0) + deg(1.0) * up,
                                        deg(2.0) + deg(1.0) * breathe)
    pose.local["LeftForeArm"] = elbow("Left", np.full(frames, deg(15.0)))
    pose.local["LeftHand"] = wrist("Left", np.full(frames, deg(8.0)), np.full(frames, deg(3.0)))

    # Right arm: from hanging to raised (upper arm out to the side and forward, forearm up).
    hang = hanging_arm("Right", frames, deg(6.0), deg(2.0))
    upper = np.broadcast_to(unit(np.array([-0.72, 0.22, 0.62])), (frames, 3)).copy()
    vertical = np.array([0.0, 1.0, 0.0])
    bend = unit(vertical - np.sum(upper * vertical, axis=1, keepdims=True) * upper)
    raised = arm_frame("Right", upper, bend)
    twist = rot("X", deg(-8.0) * waving * np.sin(wave_phase - 0.6))  # about the upper arm
    pose.local["RightShoulder"] = rot("Z", -deg(12.0) * up - deg(3.0) * (1 - up))
    pose.local["RightArm"] = blend(hang, raised, up) @ twist
    flex = deg(15.0) + up * (deg(80.0) + waving * deg(24.0) * osc)
    pose.local["RightForeArm"] = elbow("Right", flex)
    pose.local["RightHand"] = wrist("Right", deg(8.0) * (1 - up) - deg(12.0) * up,
                                    deg(3.0) + deg(6.0) * waving * osc)

    hips = hip_positions(root, pelvis)
    forward = np.broadcast_to([0.0, 0.0, 1.0], (frames, 3))
    legs = {side: standing_foot(t, side).solve(hips[side], forward)
            for side in ("Left", "Right")}
    set_legs(pose, pelvis, legs)
    return to_motion(skeleton, pose)


# ---------------------------------------------------------------------------------------------
# jump.bvh
# ---------------------------------------------------------------------------------------------

JUMP_FRAMES = 210
JUMP_DISTANCE = 35.0  # cm forward from take-off stance to landing stance
STAND_HEIGHT = 94.4  # pelvis height standing on the sample's slightly soft knees
T_CROUCH = (0.40, 1.05)  # counter-movement: down to the lowest point
T_HEEL = 1.10  # heels start to rise (roll over the balls of the feet)
T_BALL_OFF = 1.26  # balls leave the floor (roll over the toe tips)
T_TAKEOFF = 1.33  # toe tips leave the floor
T_TOUCHDOWN = 1.79  # balls and toe tips meet the floor again
T_HEEL_DOWN = 1.90  # heels back on the floor
T_ABSORB = 2.07  # lowest point of the landing
T_STAND = 2.80  # standing again
Y_TAKEOFF = 103.5  # pelvis height at take-off (legs long, feet pointed)
Y_TOUCHDOWN = 96.5  # and at touchdown (knees already giving)
FLIGHT = T_TOUCHDOWN - T_TAKEOFF
VY_TAKEOFF = (Y_TOUCHDOWN - Y_TAKEOFF) / FLIGHT + 0.5 * GRAVITY * FLIGHT
T_APEX = T_TAKEOFF + VY_TAKEOFF / GRAVITY
Y_APEX = Y_TAKEOFF + VY_TAKEOFF**2 / (2 * GRAVITY)
Z_TAKEOFF, Z_TOUCHDOWN = 6.0, JUMP_DISTANCE - 5.0
VZ_FLIGHT = (Z_TOUCHDOWN - Z_TAKEOFF) / FLIGHT
SNAP = 0.03  # s for a toe tip to reach the hip's velocity after take-off (and back at landing)


def jump_pelvis(times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pelvis position, rotation and trunk-lean weight (0 upright, 1 deepest) at `times`.

    Between take-off and touchdown the pelvis is on a true parabola under gravity: the keys
    there lie on it, and a quintic through such keys is the parabola itself.
    """
    end = max(float(times[-1]), T_STAND) + 1.0
    g = GRAVITY
    vy_touchdown = VY_TAKEOFF - g * FLIGHT
    y_keys = [Key(0.0, STAND_HEIGHT), Key(T_CROUCH[0], STAND_HEIGHT),
              Key(T_CROUCH[1], 72.5, 0.0, 650.0),
              Key(T_TAKEOFF, Y_TAKEOFF, VY_TAKEOFF, -g),
              Key(T_APEX, Y_APEX, 0.0, -g),
              Key(T_TOUCHDOWN, Y_TOUCHDOWN, vy_touchdown, -g, a_out=1200.0),
              Key(T_ABSORB, 76.0, 0.0, 350.0), Key(T_STAND, STAND_HEIGHT), Key(end, STAND_HEIGHT)]
    z_mid = 0.5 * (Z_TAKEOFF + Z_TOUCHDOWN)
    z_keys = [Key(0.0, 0.0), Key(T_CROUCH[0], 0.0), Key(T_CROUCH[1], -9.0, 0.0, 150.0),
              Key(T_TAKEOFF, Z_TAKEOFF, VZ_FLIGHT), Key(T_APEX, z_mid, VZ_FLIGHT),
              Key(T_TOUCHDOWN, Z_TOUCHDOWN, VZ_FLIGHT, 0.0, a_out=-150.0),
              Key(T_ABSORB, JUMP_DISTANCE - 1.0, 4.0), Key(T_STAND, JUMP_DISTANCE),
              Key(end, JUMP_DISTANCE)]
    lean_keys = [Key(0.0, 0.0), Key(T_CROUCH[0], 0.0), Key(T_CROUCH[1], 1.0),
                 Key(T_TAKEOFF, 0.1, -2.0), Key(T_APEX, -0.05), Key(T_TOUCHDOWN, 0.2, 2.0),
                 Key(T_ABSORB, 0.7), Key(T_STAND, 0.0), Key(end, 0.0)]
    root = np.stack([np.zeros(len(times)), spline(times, y_keys)[:, 0],
                     spline(times, z_keys)[:, 0]], axis=1)
    lean = spline(times, lean_keys)[:, 0]
    return root, rot("X", deg(4.0) + deg(14.0) * lean), lean


def jump_hip(side: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A hip joint's position, velocity and acceleration at time `t` (central differences)."""
    h = 1e-3
    root, pelvis, _ = jump_pelvis(np.array([t - h, t, t + h]))
    p = hip_positions(root, pelvis)[side]
    return p[1], (p[2] - p[0]) / (2 * h), (p[2] - 2 * p[1] + p[0]) / h**2


def jump_foot(times: np.ndarray, side: str) -> FootPlan:
    """One foot of the jump: planted, heel rise, toe roll, flight, ball-first landing.

    In the air the toe tip is planned relative to the hip, from its take-off state to its
    touchdown state through an apex pose with the leg nearly straight, so the leg never has
    to reach further than it can; world position, velocity and the chosen accelerations match
    at both ends.
    """
    start, end = standing_foot(times, side, 0.0), standing_foot(times, side, JUMP_DISTANCE)
    tip0, tip1 = start.tip[0], end.tip[0]
    hip0, dhip0, ddhip0 = jump_hip(side, T_TAKEOFF)
    hip1, dhip1, ddhip1 = jump_hip(side, T_TOUCHDOWN)
    hip_apex = jump_hip(side, T_APEX)[0]
    # Just after take-off the tip catches up with the hip within SNAP seconds (leg extending),
    # and just before touchdown it slows from the hip's velocity to rest (leg giving).
    lift_hip = jump_hip(side, T_TAKEOFF + SNAP)[0]
    land_hip = jump_hip(side, T_TOUCHDOWN - SNAP)[0]
    apex_rel = np.array([0.5 * (tip0[0] + tip1[0]) - hip_apex[0], -95.0, 12.0])
    zero3 = [0.0, 0.0, 0.0]
    rel_keys = [Key(T_TAKEOFF, tip0 - hip0, -dhip0, zero3, a_out=dhip0 / SNAP - ddhip0),
                Key(T_TAKEOFF + SNAP, tip0 - 0.5 * (hip0 + lift_hip), zero3, zero3),
                Key(T_APEX, apex_rel, zero3),
                Key(T_TOUCHDOWN - SNAP, tip1 - 0.5 * (hip1 + land_hip), zero3, zero3),
                Key(T_TOUCHDOWN, tip1 - hip1, -dhip1, -dhip1 / SNAP - ddhip1)]
    root, pelvis, _ = jump_pelvis(times)
    hip = hip_positions(root, pelvis)[side]
    rel = spline(times, rel_keys)
    air = (times > T_TAKEOFF) & (times < T_TOUCHDOWN)
    tip = np.where(air[:, None], hip + rel, np.where((times <= T_TAKEOFF)[:, None], tip0, tip1))
    r = np.radians
    far = float(times[-1]) + 1.0
    pitch_keys = [Key(0.0, 0.0), Key(T_HEEL, 0.0), Key(T_BALL_OFF, r(35.0), r(300.0)),
                  Key(T_TAKEOFF, r(60.0), r(250.0)), Key(T_APEX, r(40.0), r(-60.0)),
                  Key(T_TOUCHDOWN, r(45.0), r(-250.0)), Key(T_HEEL_DOWN, 0.0), Key(far, 0.0)]
    toe_keys = [Key(0.0, 0.0), Key(T_BALL_OFF, 0.0), Key(T_TAKEOFF, r(28.0), r(250.0)),
                Key(T_APEX, r(20.0), r(-40.0)), Key(T_TOUCHDOWN, 0.0), Key(far, 0.0)]
    return FootPlan(tip, spline(times, pitch_keys)[:, 0], spline(times, toe_keys)[:, 0],
                    start.yaw)


def make_jump(skeleton: Skeleton) -> Motion:
    """Crouch, jump forward 35 cm, land, recover.

    The feet push off by rolling onto the balls of the feet and then the toe tips, fly with
    the legs nearly straight, and land ball-first before the heels come down. The trunk leans
    in the crouch and the landing; the arms swing back in the crouch and forward-up through
    take-off.
    """
    frames = JUMP_FRAMES
    t = np.arange(frames) * FRAME_TIME
    root, pelvis, lean = jump_pelvis(t)
    pose = Pose(root, {"Hips": pelvis})
    breathe = np.sin(2 * np.pi * 0.27 * t)
    thorax = pelvis
    for name, share in (("Spine", 0.35), ("Spine1", 0.35), ("Spine2", 0.3)):
        local = rot("X", share * (deg(-2.0) + deg(26.0) * lean - deg(1.0) * breathe))
        pose.local[name] = local
        thorax = thorax @ local
    # Eyes forward: the head rises against the trunk lean (but not all the way).
    head_and_neck(pose, thorax, rot("X", deg(2.0) + deg(18.0) * lean))

    # Arms: shoulder swing (+ forward), back in the crouch, forward-up through take-off.
    far = float(t[-1]) + 1.0
    arm_keys = [Key(0.0, 2.0), Key(T_CROUCH[0], 2.0), Key(T_CROUCH[1], -40.0),
                Key(T_TAKEOFF, 85.0, 320.0), Key(T_APEX, 110.0), Key(T_TOUCHDOWN, 60.0, -250.0),
                Key(T_ABSORB, 20.0, -100.0), Key(T_STAND, 2.0), Key(far, 2.0)]
    arm = deg(spline(t, arm_keys)[:, 0])
    raised = smoothstep(arm / deg(110.0))  # smooth weights: no kinks where the arm passes 0
    back = smoothstep(-arm / deg(40.0))
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        pose.local[f"{side}Shoulder"] = rot("Z", sign * (deg(-3.0) + deg(10.0) * raised))
        pose.local[f"{side}Arm"] = hanging_arm(side, frames, deg(8.0) + deg(8.0) * raised, arm)
        pose.local[f"{side}ForeArm"] = elbow(side, deg(18.0) + deg(20.0) * raised
                                             + deg(8.0) * back)
        pose.local[f"{side}Hand"] = wrist(side, np.full(frames, deg(8.0)),
                                          np.full(frames, deg(3.0)))

    hips = hip_positions(root, pelvis)
    forward = np.broadcast_to([0.0, 0.0, 1.0], (frames, 3))
    legs = {side: jump_foot(t, side).solve(hips[side], forward) for side in ("Left", "Right")}
    set_legs(pose, pelvis, legs)
    return to_motion(skeleton, pose)


# ---------------------------------------------------------------------------------------------

CLIPS: dict[str, Callable[[Skeleton], Motion]] = {
    "walk.bvh": make_walk,
    "wave.bvh": make_wave,
    "jump.bvh": make_jump,
}


def main() -> None:
    """Write every sample clip next to this script."""
    skeleton = build_skeleton()
    for filename, make in CLIPS.items():
        motion = make(skeleton)
        write_bvh(motion, OUT_DIR / filename)
        print(f"wrote {OUT_DIR / filename}: {motion.num_frames} frames, "
              f"{len(skeleton)} joints")


if __name__ == "__main__":
    main()
