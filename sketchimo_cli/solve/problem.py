"""One edit's solve problem (Sec. 6.2): the region of joints, the variables and the per-frame
parameters the IK kernels take, and composing a solved displacement onto the motion."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..brushes import brush
from ..motion.kinematics import local_rotations, local_translations, world_transforms
from ..motion.motion import Motion
from ..motion.profiles import bone_direction, displacement_axes, widened_limits
from ..motion.rotations import matrix_from_rotvec, rotvec_from_matrix
from ..sketch.plan import EditPlan
from ..spec.model import Settings
from . import ik
from .pins import Pin

if TYPE_CHECKING:
    from ..motion.contacts import Contact
    from ..motion.profiles import Profile

SWING_BLEND_S = 0.05     # seconds: a held effector's hold eases out of / into a contact
LIMB_JOINTS = 4          # at most this many joints above a contact effector move to hold it
NO_LIMIT = 1e3           # radians: an axis without limits


def _contact_limbs(skeleton, effectors: list[int], moving: set[int]) -> list[int]:
    """Joints above each contact effector (not already moving, not branch points) that may
    turn to keep the effector in place."""
    limbs: dict[int, None] = {}
    for e in effectors:
        for j in skeleton.ancestors(e)[:LIMB_JOINTS]:
            if j in moving or len(skeleton.children[j]) != 1:
                break
            limbs[j] = None
    return list(limbs)


def overlapping(contacts: list[Contact], first: int, last: int) -> list[Contact]:
    """The contacts with a frame in first..last: those an edit over that range holds."""
    return [c for c in contacts if c.last >= first and c.first <= last]


def hold_weights(frames: np.ndarray, runs: list[Contact], fps: float) -> np.ndarray:
    """A held effector's weight per frame: 1 on its contacts' frames, easing to 0 (cos^2)
    over SWING_BLEND_S on either side of each (at least 2 frames), 0 further off. Its limb's
    displacement so changes smoothly into and out of a contact (a step there would make the
    planted foot slip at the contact's edges), and a foot in flight moves with the body."""
    frames = np.asarray(frames)
    blend = max(SWING_BLEND_S * fps, 2.0) + 1.0
    out = np.zeros(len(frames))
    for c in runs:
        off = np.maximum(np.maximum(c.first - frames, frames - c.last), 0)
        near = off < blend
        out[near] = np.maximum(out[near], np.cos(0.5 * np.pi * off[near] / blend) ** 2)
    return out


def _below_drawn(skeleton, foot: int, joints, drawn: set[int], moving: set[int],
                 chain: bool) -> bool:
    """Whether a foot hangs below a drawn joint: for a chain of bones, right below one whose
    own rotation the stroke leaves free (the toe under a line's end foot; a limb with joints
    of its own, off the chain's end or inside, is held in the solve by those joints)."""
    if not chain:
        return any(skeleton.descends(foot, d) for d in drawn)
    between = []
    for j in skeleton.ancestors(foot):
        if j in joints:
            return j in drawn and j not in moving and not between
        if len(skeleton.joints[j].rotation_order) == 3:
            between.append(j)
    return False


def _inverse_right_jacobians(phi: np.ndarray) -> np.ndarray:
    """J_r^{-1}(phi) of SO(3) for n rotation vectors (n x 3 x 3):
    Log(Exp(phi) Exp(v)) ~ phi + J_r^{-1}(phi) v."""
    theta = np.linalg.norm(phi, axis=1)
    k = np.zeros((len(phi), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -phi[:, 2], phi[:, 1], -phi[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = phi[:, 2], -phi[:, 1], phi[:, 0]
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    sin = np.sin(safe)
    half_turn = np.abs(sin) < 1e-9  # at theta = pi the second term's limit is 0
    second = np.where(half_turn, 0.0, (1 + np.cos(safe)) / (2 * safe * np.where(half_turn, 1.0,
                                                                                  sin)))
    coef = np.where(small, 1.0 / 12.0, 1.0 / safe ** 2 - second)
    return np.eye(3) + 0.5 * k + coef[:, None, None] * (k @ k)


class EditProblem:
    """The region, variables and per-frame parameters of one edit."""

    def __init__(self, motion: Motion, plan: EditPlan, profile: Profile,
                 contacts: list[Contact], settings: Settings,
                 fk: tuple[np.ndarray, np.ndarray], pins: list[Pin] | None = None):
        sk = motion.skeleton
        self.hold_rotations = fk[1]
        # Contacts are held where the edit's input has them; abstract targets keep offsets
        # to the input's joint points.
        self.hold_positions = fk[0]
        self.motion, self.plan, self.profile, self.settings = motion, plan, profile, settings
        self.skeleton = sk
        top = plan.top_joint
        target = plan.target
        first, last = plan.frame_range
        self.first, self.last = first, last
        root = plan.translation_joint  # a root-path edit moves this joint's translation
        self.root_axes = tuple(sorted(sk.position_columns(root))) if root is not None else ()
        moving = {j for j in plan.moving if len(sk.joints[j].rotation_order) == 3}
        # A contact overlapping the range is held unless the foot is on the selected chain (a
        # drawn joint other than the top one: a root path and a body line through the root
        # hold feet); a foot whose contacts all lie outside the range is free. What a
        # point target's drawn joint carries below it follows it. A body line's limbs keep
        # their planted feet: those hanging from its inside in the solve, those below a drawn
        # joint (the toe under a line's end foot) after it, by the drawn joint's own turn
        # where the stroke placed it (end_contacts, solve.branches.hold_planted).
        drawn = {j for j in target.joints if j != root and j != top}
        affected = [j for j in range(len(sk))
                    if any(sk.descends(j, m) and j != m for m in moving)
                    or (root is not None and sk.descends(j, root))]
        chain = plan.target_kind.rigid
        contacts = overlapping(contacts, first, last)
        below = {c.joint for c in contacts if c.joint in affected and c.joint not in drawn
                 and _below_drawn(sk, c.joint, target.joints, drawn, moving, chain)}
        held = sorted({c.joint for c in contacts if c.joint in affected
                       and c.joint not in drawn and c.joint not in below})
        self.end_contacts = [c for c in contacts if chain and c.joint in below]
        # Pins at their input position on joints the edit moves are weighed against the
        # stroke in this solve too, their limbs free to hold them as a contact's are (a pin
        # at a point, maybe out of reach, only in the pins' own pass: solve.pins).
        self.pins = [p for p in pins or [] if p.at is None and p.joint in affected
                     and p.joint != top and sk.descends(p.joint, top)]
        pinned = sorted({p.joint for p in self.pins} - set(held))
        limbs = [j for j in _contact_limbs(sk, held + pinned, moving)
                 if len(sk.joints[j].rotation_order) == 3]
        self.moving = sorted(moving | set(limbs))
        self.contacts = [c for c in contacts if c.joint in held]
        frame_parent = plan.space.parent_joint
        needed = set(target.joints) | set(held) | set(self.moving) | {p.joint for p in self.pins}
        if frame_parent is not None and sk.descends(frame_parent, top):
            needed.add(frame_parent)
        self.region = sk.region_up_to(needed, top)
        ridx = {j: r for r, j in enumerate(self.region)}
        self.ridx = ridx
        self.anchor = int(sk.parents[top]) if sk.parents[top] >= 0 else None
        axes, rigidity, limited = [], [], []
        for pos, j in enumerate(self.moving):
            dof = profile.dof(j)
            axes.append(np.asarray(dof.axes, dtype=float).reshape(-1, 3))
            rigidity.append(float(dof.rigidity))
            if dof.limits_deg and len(dof.axes):
                limited.append(pos)
        self.axes, self.rigidity, self.limited = axes, rigidity, limited
        self.vertex_joints = self._vertex_joints()
        w = settings
        self.layout = ik.Layout(
            parents=tuple(ridx.get(int(sk.parents[j]), -1) if j != top else -1
                          for j in self.region),
            moving=tuple(ridx[j] for j in self.moving),
            dof_counts=tuple(len(a) for a in axes),
            root_axes=self.root_axes,
            frame_parent=ridx.get(frame_parent, -1) if frame_parent is not None else -1,
            vertices=tuple(ridx[j] for j in self.vertex_joints),
            contacts=tuple(ridx[c] for c in held) + tuple(ridx[p.joint] for p in self.pins),
            limited=tuple(limited),
            oriented=tuple(ridx[p.joint] for p in self.pins if p.orientation),
        )
        self.scales = [w.w_pose, w.w_sketch, self._depth_weight(), w.w_constraint, w.w_root,
                       sk.height()]
        self.held = held
        self.solve_frames = self._solve_frames()
        limited_joints = [j for j in self.moving if profile.dof(j).limits_deg]
        input_rot = local_rotations(sk, motion.values[first:last + 1], limited_joints)
        # over the edit's range (nothing outside it changes): row = frame - input_rotvec_first
        self.input_rotvecs = {j: rotvec_from_matrix(input_rot[:, k])
                              for k, j in enumerate(limited_joints)}
        self.input_rotvec_first = first
        self.brush = brush(plan.edit.brush.kind)
        self.goals = self.brush.goals(plan, motion.fps)
        self._prepare_original(*fk)

    def _depth_weight(self) -> float:
        """w_D for this edit, in units of the sketch term: a depth error costs w_depth times
        what the same distance across the view would cost in pixels (focal length x height
        / mean depth, per PIXEL_UNIT). The goals of re-timing and smoothing brushes are 3D
        points, weighted so at w_depth = 1; a line brush keeps the target's depth (E_D,
        Eq. 17) at the spec's w_depth (default 0.1: a depth error of d costs what a screen error
        of sqrt(0.1) d across the view does; 1 would hold it as firmly as the screen position)."""
        w = self.settings
        depth = float(np.mean(np.abs(self.plan.target.depths))) or 1.0
        px_per_height = self.plan.camera.pixels_per_unit(depth) * self.skeleton.height()
        factor = 1.0 if brush(self.plan.edit.brush.kind).goals_in_3d else w.w_depth
        return factor * w.w_sketch * (px_per_height / ik.PIXEL_UNIT) ** 2

    def _vertex_joints(self) -> list[int]:
        return list(self.plan.target.joints)

    def _solve_frames(self) -> np.ndarray:
        t_c = self.plan.edit.frame
        if self.plan.target_kind.static or self.last - self.first < 2:
            return np.array([t_c])
        return np.arange(self.first + 1, self.last)

    def vertex_targets(self, t: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per vertex at frame t: shown-space offset, stroke point c, depth d."""
        return self.plan.target_kind.vertex_targets(self, t)

    def _prepare_original(self, positions: np.ndarray, rotations: np.ndarray) -> None:
        """Shown-space points of vertex joints on the edit's input (for abstract targets)."""
        frames = np.arange(self.first, self.last + 1)
        space = self.plan.space
        self.original_shown, self.original_px, self.original_depth = {}, {}, {}
        for j in self.vertex_joints:
            pts = space.shown_joint(positions, rotations, j, frames)
            px, depth = space.camera.project(pts)
            self.original_shown[j], self.original_px[j], self.original_depth[j] = pts, px, depth

    def parameters(self, values: np.ndarray) -> np.ndarray:
        """Per-frame parameter rows for the solve frames, from the current motion."""
        sk, lay = self.skeleton, self.layout
        pl = ik.ParamLayout(lay)
        frames = self.solve_frames
        space, cam = self.plan.space, self.plan.camera
        # Only the joints the rows read: local rotations of the region and the moving
        # joints, world transforms of the anchor and the space's parent (and what is above
        # them); the same values as the whole skeleton's, bit for bit.
        world = sorted({a for j in (self.anchor, space.parent_joint) if j is not None
                        for a in [j, *sk.ancestors(j)]})
        local = sorted(set(world) | set(self.region) | set(self.moving))
        lrot = np.empty((len(frames), len(sk), 3, 3))
        lrot[:, local] = local_rotations(sk, values[frames], local)
        ltr = local_translations(sk, values[frames])
        pos, rot = world_transforms(sk, lrot, ltr, joints=world)
        out = np.zeros((len(frames), pl.size))
        out[:, pl.slice("scales")] = self.scales
        self.frame_axes = self._frame_axes(lrot)
        if self.frame_axes:
            out[:, pl.slice("axes")] = np.concatenate(
                [a.reshape(len(frames), -1) for a in self.frame_axes], axis=1)
        out[:, pl.slice("rigidity")] = self.rigidity
        out[:, pl.slice("anchor_R")] = (rot[:, self.anchor].reshape(-1, 9)
                                        if self.anchor is not None else np.eye(3).reshape(9))
        out[:, pl.slice("anchor_p")] = pos[:, self.anchor] if self.anchor is not None else 0.0
        out[:, pl.slice("local_R")] = lrot[:, self.region].reshape(len(frames), -1)
        out[:, pl.slice("local_t")] = ltr[:, self.region].reshape(len(frames), -1)
        out[:, pl.slice("frozen_R")] = space.frozen_rotation.reshape(9)
        out[:, pl.slice("frozen_p")] = space.frozen_position
        parent = space.parent_joint
        if parent is not None and lay.frame_parent < 0:
            out[:, pl.slice("outer_parent_R")] = rot[:, parent].reshape(-1, 9)
            out[:, pl.slice("outer_parent_p")] = pos[:, parent]
        else:
            out[:, pl.slice("outer_parent_R")] = np.eye(3).reshape(9)
        out[:, pl.slice("warp")] = space.warp[frames]
        out[:, pl.slice("cam_R")] = cam.world_from_camera[:3, :3].reshape(9)
        out[:, pl.slice("cam_p")] = cam.position
        out[:, pl.slice("intrinsics")] = [cam.fx, cam.fy, cam.cx, cam.cy, float(cam.orthographic)]
        offsets, px, depth = self._vertex_rows()
        out[:, pl.slice("vertex_offset")] = offsets
        out[:, pl.slice("vertex_px")] = px
        out[:, pl.slice("vertex_depth")] = depth
        out[:, pl.slice("vertex_weight")] = 1.0
        self._contact_params(out, pl, frames, pos)
        self._limit_params(out, pl, lrot)
        return out

    def _vertex_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per solve frame, the flattened vertex targets (offsets, px, depth): fixed for the
        edit (goals and the input's points), so gathered once and reused by every level."""
        if getattr(self, "_vertex_cache", None) is None:
            rows = [self.vertex_targets(int(t)) for t in self.solve_frames]
            self._vertex_cache = tuple(
                np.array([np.asarray(r[i], dtype=float).reshape(-1) for r in rows])
                for i in range(3))
        return self._vertex_cache

    def within_limits(self, joint: int, frames: np.ndarray,
                      rotations: np.ndarray) -> np.ndarray:
        """Rotation matrices (n x 3 x 3) clipped into the joint's limits (as a rotation vector
        in its local frame, per axis), the limits widened to wherever the edit's input
        already was: the solver's penalty keeps the solution inside, this makes sure of it,
        between solve frames too."""
        dof = self.profile.dof(joint)
        if not dof.limits_deg:
            return rotations
        base = self.input_rotvecs[joint][np.asarray(frames)
                                         - getattr(self, "input_rotvec_first", 0)]
        lo, hi = widened_limits(dof, base)
        return matrix_from_rotvec(np.clip(rotvec_from_matrix(rotations), lo, hi))

    def _frame_axes(self, lrot: np.ndarray) -> list[np.ndarray]:
        """Per moving joint, its allowed local axes at each solve frame (n x k x 3): a hinge's
        axis follows the twist the capture carries about the bone."""
        out = []
        for j, axes in zip(self.moving, self.axes):
            if len(axes) == 1:
                dof = self.profile.dof(j)
                out.append(displacement_axes(dof, lrot[:, j], bone_direction(self.skeleton, j)))
            else:
                out.append(np.broadcast_to(axes, (lrot.shape[0],) + axes.shape))
        return out

    def _contact_params(self, out, pl, frames, pos) -> None:
        """Held effectors stay where the input has them during their contacts, the hold
        easing out of and into each contact (hold_weights) and free in between."""
        targets = out[:, pl.slice("contact_target")].reshape(len(frames), -1, 3)
        active = out[:, pl.slice("contact_active")]
        for i, joint in enumerate(self.held):
            active[:, i] = hold_weights(frames, [c for c in self.contacts if c.joint == joint],
                                        self.motion.fps)
            targets[:, i] = self.hold_positions[frames, joint]
        oriented = [p for p in self.pins if p.orientation]
        for k, pin in enumerate(self.pins):
            i = len(self.held) + k
            on = (frames >= pin.first) & (frames <= pin.last)
            targets[:, i] = pin.targets(frames, self.hold_positions)
            active[:, i] = np.where(on, np.sqrt(pin.weight), 0.0)
        out[:, pl.slice("contact_target")] = targets.reshape(len(frames), -1)
        out[:, pl.slice("contact_active")] = active
        if oriented:
            orient = np.stack([self.hold_rotations[frames, p.joint].reshape(-1, 9)
                               for p in oriented], axis=1)
            out[:, pl.slice("orient_target")] = orient.reshape(len(frames), -1)
            out[:, pl.slice("orient_active")] = np.stack(
                [np.where((frames >= p.first) & (frames <= p.last), np.sqrt(p.weight), 0.0)
                 for p in oriented], axis=1)

    def _limit_params(self, out, pl, lrot) -> None:
        n = len(self.limited)
        if not n:
            return
        frames = lrot.shape[0]
        base = np.zeros((frames, n, 3))
        jinv = np.zeros((frames, n, 9))
        lo = np.full((frames, n, 3), -NO_LIMIT)
        hi = np.full((frames, n, 3), NO_LIMIT)
        for i, mpos in enumerate(self.limited):
            j = self.moving[mpos]
            phi = rotvec_from_matrix(lrot[:, j])
            base[:, i] = phi
            jinv[:, i] = _inverse_right_jacobians(phi).reshape(-1, 9)
            # Never demand more than the input already satisfies.
            lo[:, i], hi[:, i] = widened_limits(self.profile.dof(j), phi, NO_LIMIT)
        out[:, pl.slice("limit_base")] = base.reshape(frames, -1)
        out[:, pl.slice("limit_jinv")] = jinv.reshape(frames, -1)
        out[:, pl.slice("limit_lo")] = lo.reshape(frames, -1)
        out[:, pl.slice("limit_hi")] = hi.reshape(frames, -1)

    def axis_coordinates(self, disp: np.ndarray) -> np.ndarray:
        """The z (n x num_vars) whose displacement_vectors come nearest to `disp` (rows at
        the solve frames), on the axes set by the last `parameters`."""
        z = np.zeros((disp.shape[0], self.layout.num_vars))
        col = 0
        for m, axes in enumerate(self.frame_axes):
            k = axes.shape[1]
            if k:
                inverse = np.linalg.pinv(np.transpose(axes, (0, 2, 1)))   # n x k x 3
                z[:, col:col + k] = np.einsum("nka,na->nk", inverse, disp[:, 3 * m:3 * m + 3])
            col += k
        for axis in self.root_axes:
            z[:, col] = disp[:, len(self.moving) * 3 + axis]
            col += 1
        return z

    def displacement_vectors(self, z: np.ndarray) -> np.ndarray:
        """Rotation vectors (n x moving x 3) and root translation (n x 3), flattened per row,
        from the solution z at the solve frames (axes as set by the last `parameters`)."""
        rows = z.shape[0]
        out = np.zeros((rows, len(self.moving) * 3 + 3))
        col = 0
        for m, axes in enumerate(self.frame_axes):
            k = axes.shape[1]
            if k:
                out[:, 3 * m:3 * m + 3] = np.einsum("nk,nka->na", z[:, col:col + k], axes)
            col += k
        for axis in self.root_axes:
            out[:, len(self.moving) * 3 + axis] = z[:, col]
            col += 1
        return out


def apply_displacement(motion: Motion, problem: EditProblem, disp: np.ndarray,
                       frames: np.ndarray) -> None:
    """Compose displacements (rows over `frames`) onto the motion's channels in place."""
    sk = motion.skeleton
    lrot = local_rotations(sk, motion.values[frames], problem.moving)
    for m, j in enumerate(problem.moving):
        vec = disp[:, 3 * m:3 * m + 3]
        if not np.any(vec):
            continue
        new = lrot[:, m] @ matrix_from_rotvec(vec)
        motion.set_rotations(j, frames, problem.within_limits(j, frames, new))
    if problem.root_axes:
        root = problem.plan.translation_joint
        cols = sk.position_columns(root)
        u = disp[:, len(problem.moving) * 3:]
        for axis in problem.root_axes:
            motion.values[frames, cols[axis]] += u[:, axis]

