"""Sketch-based IK (paper Eq. 13-19) with casadi/IPOPT, one NLP over all constrained frames.

Unknowns per frame are displacements of the current pose: exp-map rotation offsets along
each moving joint's allowed axes (q_i = q_i^b exp(A_i^T z_i)) and, for a root-path edit, the
root translation u. The per-frame objective is a sum of squares

    w_P * sum_i alpha_i |z_i|^2 + w_root |u / H|^2
  + w_S * sum_v |(proj(s_v) - c_v) / PIXEL_UNIT|^2 + w_D * sum_v ((depth(s_v) - d_v) / H)^2
  + w_C * (sum_e |(r_e - c_e) / CONTACT_UNIT|^2 + sum_l |g_l / LIMIT_UNIT|^2)

with H the skeleton height and s_v a target vertex as shown in the sketch space (local
transform and warp, Eq. 16-18). The normalisations make the paper's default weights behave:
1 px of stroke error costs as much as 1 radian of rotation offset, and a 0.1%-of-H contact
slip or a 0.1-degree limit excess as much as 10 px.
The symbolic kernel is built once per layout (region, target kind, space) and cached.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from .. import signals
from ..numerics import solver_output_dropped
from . import newton
from .jit import compile_function, compile_later, load_cached

PIXEL_UNIT = 100.0          # px
CONTACT_UNIT_OF_HEIGHT = 1e-3
LIMIT_UNIT = np.radians(0.1)
SMOOTH_MAX_EPS = np.radians(0.5)
NEAR_OF_HEIGHT = 1e-3       # projections divide by at least this depth (of skeleton height)
GAUSS_NEWTON_MAX_ITER = 30  # IPOPT fallback: Gauss-Newton iterations before the exact Hessian
TAYLOR_BELOW = 1e-8         # theta^2 under which the exp map uses its Taylor series

IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.mumps_pivot_order": 0,
    "ipopt.linear_solver": "mumps",
    "ipopt.max_iter": 200,
    "ipopt.tol": 1e-6,
    "ipopt.acceptable_tol": 1e-6,
    "ipopt.hessian_approximation": "exact",
}


@dataclass(frozen=True)
class Layout:
    """The structure of one IK problem; everything numeric arrives as per-frame parameters.

    `parents[r]` is the region index of region joint r's parent, or -1 for the anchor (the
    fixed world transform of the region's top joint's parent, identity for a root).
    """

    parents: tuple[int, ...]
    moving: tuple[int, ...]                 # region indices with rotation variables
    dof_counts: tuple[int, ...]             # per moving joint: number of allowed axes
    root_axes: tuple[int, ...]              # world axes of root translation variables
    frame_parent: int                       # region index of k's parent, -1 if outside
    vertices: tuple[int, ...]               # region index of each target vertex's joint
    contacts: tuple[int, ...]               # region indices of contact effectors
    limited: tuple[int, ...]                # positions in `moving` that have limits
    oriented: tuple[int, ...] = ()          # region indices whose world rotation is pinned

    @property
    def num_vars(self) -> int:
        return sum(self.dof_counts) + len(self.root_axes)


def _exp_map(v):
    """Rotation matrix of a rotation vector, with a Taylor branch at 0 (Hessians stay finite)."""
    theta2 = ca.dot(v, v)
    small = theta2 < TAYLOR_BELOW
    safe2 = ca.if_else(small, 1.0, theta2)
    theta = ca.sqrt(safe2)
    a = ca.if_else(small, 1 - theta2 / 6 + theta2 ** 2 / 120, ca.sin(theta) / theta)
    b = ca.if_else(small, 0.5 - theta2 / 24 + theta2 ** 2 / 720, (1 - ca.cos(theta)) / safe2)
    k = ca.skew(v)
    return ca.SX.eye(3) + a * k + b * (k @ k)


class ParamLayout:
    """Offsets of each named block inside the per-frame parameter vector."""

    def __init__(self, layout: Layout):
        n = len(layout.parents)
        self.blocks: dict[str, tuple[int, int]] = {}
        size = 0

        def add(name: str, length: int) -> None:
            nonlocal size
            self.blocks[name] = (size, length)
            size += length

        add("scales", 6)       # w_P, w_S, w_D, w_C, w_root, skeleton height
        add("axes", 3 * sum(layout.dof_counts))
        add("rigidity", len(layout.moving))
        add("anchor_R", 9)
        add("anchor_p", 3)
        add("local_R", 9 * n)
        add("local_t", 3 * n)
        add("frozen_R", 9)
        add("frozen_p", 3)
        add("outer_parent_R", 9)
        add("outer_parent_p", 3)
        add("warp", 3)
        add("cam_R", 9)
        add("cam_p", 3)
        add("intrinsics", 5)   # fx, fy, cx, cy, 1 if orthographic else 0
        nv = len(layout.vertices)
        add("vertex_offset", 3 * nv)
        add("vertex_px", 2 * nv)
        add("vertex_depth", nv)
        add("vertex_weight", nv)
        nc = len(layout.contacts)
        add("contact_target", 3 * nc)
        add("contact_active", nc)
        nl = len(layout.limited)
        add("limit_base", 3 * nl)
        add("limit_jinv", 9 * nl)
        add("limit_lo", 3 * nl)
        add("limit_hi", 3 * nl)
        no = len(layout.oriented)
        add("orient_target", 9 * no)
        add("orient_active", no)
        self.size = size

    def slice(self, name: str) -> slice:
        start, length = self.blocks[name]
        return slice(start, start + length)


def _mat(p, start: int):
    """3x3 matrix from 9 row-major entries of a column vector."""
    return ca.reshape(p[start:start + 9], 3, 3).T


def _smooth_excess(x):
    """A smooth max(0, x) that is exactly 0 inside the limits (a modified smooth max after
    Tassa et al. 2012): 0 for x <= 0, x^2 / (2 eps) up to eps, then x - eps / 2 (C1), so a
    joint resting on its limit feels no push and an excess is penalised about linearly."""
    quad = x * x / (2 * SMOOTH_MAX_EPS)
    return ca.if_else(x <= 0, 0, ca.if_else(x < SMOOTH_MAX_EPS, quad, x - 0.5 * SMOOTH_MAX_EPS))


def build_residuals(layout: Layout):
    """The per-frame residual vector r(z, p) whose squared norm is the objective."""
    pl = ParamLayout(layout)
    z = ca.SX.sym("z", layout.num_vars)
    p = ca.SX.sym("p", pl.size)
    sc = pl.slice("scales").start
    w_p, w_s, w_d, w_c, w_root, height = (p[sc + i] for i in range(6))
    res = []
    offset = 0
    rot_disp = {}
    ax0 = pl.slice("axes").start
    for m, k in zip(layout.moving, layout.dof_counts):
        zi = z[offset:offset + k]
        axes = ca.reshape(p[ax0 + 3 * offset: ax0 + 3 * (offset + k)], 3, k)  # columns
        offset += k
        v = axes @ zi if k else ca.SX.zeros(3)
        rot_disp[m] = (v, zi)
    u = ca.SX.zeros(3)
    for axis in layout.root_axes:
        u[axis] = z[offset]
        offset += 1

    anchor_r = _mat(p, pl.slice("anchor_R").start)
    anchor_p = p[pl.slice("anchor_p")]
    lr0, lt0 = pl.slice("local_R").start, pl.slice("local_t").start
    world_r, world_p = [], []
    for r, parent in enumerate(layout.parents):
        rot = _mat(p, lr0 + 9 * r)
        trans = p[lt0 + 3 * r: lt0 + 3 * r + 3]
        if r in rot_disp:
            rot = rot @ _exp_map(rot_disp[r][0])
        if parent < 0:
            if r == 0 and layout.root_axes:
                trans = trans + u
            world_p.append(anchor_p + anchor_r @ trans)
            world_r.append(anchor_r @ rot)
        else:
            world_p.append(world_p[parent] + world_r[parent] @ trans)
            world_r.append(world_r[parent] @ rot)

    frozen_r = _mat(p, pl.slice("frozen_R").start)
    frozen_p = p[pl.slice("frozen_p")]
    if layout.frame_parent >= 0:
        par_r, par_p = world_r[layout.frame_parent], world_p[layout.frame_parent]
    else:
        par_r = _mat(p, pl.slice("outer_parent_R").start)
        par_p = p[pl.slice("outer_parent_p")]
    warp = p[pl.slice("warp")]
    cam_r = _mat(p, pl.slice("cam_R").start)
    cam_p = p[pl.slice("cam_p")]
    fx, fy, cx, cy, ortho = (p[pl.slice("intrinsics").start + i] for i in range(5))
    vo, vpx = pl.slice("vertex_offset").start, pl.slice("vertex_px").start
    vd, vw = pl.slice("vertex_depth").start, pl.slice("vertex_weight").start
    sqrt_s, sqrt_d = ca.sqrt(w_s), ca.sqrt(w_d)
    for i, r in enumerate(layout.vertices):
        shown = frozen_r @ (par_r.T @ (world_p[r] - par_p)) + frozen_p + warp
        shown = shown + p[vo + 3 * i: vo + 3 * i + 3]
        cam = cam_r.T @ (shown - cam_p)
        depth = -cam[2]
        # A point at (or behind) the camera plane has no projection: divide by a floor.
        # An orthographic camera divides by 1 (fx, fy are then pixels per unit).
        seen = ortho + (1 - ortho) * ca.fmax(depth, NEAR_OF_HEIGHT * height)
        x = cx + fx * cam[0] / seen
        y = cy - fy * cam[1] / seen
        weight = ca.sqrt(p[vw + i])
        res.append(weight * sqrt_s * (x - p[vpx + 2 * i]) / PIXEL_UNIT)
        res.append(weight * sqrt_s * (y - p[vpx + 2 * i + 1]) / PIXEL_UNIT)
        res.append(weight * sqrt_d * (depth - p[vd + i]) / height)

    sqrt_c = ca.sqrt(w_c)
    ct, ca_ = pl.slice("contact_target").start, pl.slice("contact_active").start
    contact_unit = CONTACT_UNIT_OF_HEIGHT * height
    for i, r in enumerate(layout.contacts):
        diff = (world_p[r] - p[ct + 3 * i: ct + 3 * i + 3]) / contact_unit
        res.append(sqrt_c * p[ca_ + i] * diff)

    ot, oa = pl.slice("orient_target").start, pl.slice("orient_active").start
    for i, r in enumerate(layout.oriented):  # pinned world rotations (Frobenius, ~sqrt 2 rad)
        diff = ca.reshape(world_r[r] - _mat(p, ot + 9 * i), 9, 1) / LIMIT_UNIT
        res.append(sqrt_c * p[oa + i] * diff)

    lb, lj = pl.slice("limit_base").start, pl.slice("limit_jinv").start
    llo, lhi = pl.slice("limit_lo").start, pl.slice("limit_hi").start
    for i, mpos in enumerate(layout.limited):
        v = rot_disp[layout.moving[mpos]][0]
        phi = p[lb + 3 * i: lb + 3 * i + 3] + _mat(p, lj + 9 * i) @ v
        over = _smooth_excess(phi - p[lhi + 3 * i: lhi + 3 * i + 3])
        under = _smooth_excess(p[llo + 3 * i: llo + 3 * i + 3] - phi)
        res.append(sqrt_c * (over + under) / LIMIT_UNIT)

    sqrt_p = ca.sqrt(w_p)
    rig = pl.slice("rigidity").start
    for i, m in enumerate(layout.moving):
        res.append(sqrt_p * ca.sqrt(p[rig + i]) * rot_disp[m][1])
    if layout.root_axes:
        res.append(ca.sqrt(w_p * w_root) * u[list(layout.root_axes)] / height)
    return z, p, ca.vertcat(*res) if res else ca.SX.zeros(1)


def layout_key(layout: Layout) -> str:
    """The kernel cache key of a layout: its structure alone (no code generated to hash)."""
    return repr(layout)


@lru_cache(maxsize=64)
def residual_function(layout: Layout) -> ca.Function:
    """The fused per-frame kernel, interpreted: (z, p) -> (residuals, dense Jacobian)."""
    z, p, res = build_residuals(layout)
    return ca.Function("sketch_rj", [z, p], [ca.densify(res), ca.densify(ca.jacobian(res, z))])


def _compiled(name: str, layout: Layout, build) -> tuple[ca.Function, bool]:
    """Kernel `name` of a layout compiled (from the disk cache, or now) when a compiler is
    there, and whether it is. With SKETCHIMO_BACKGROUND_JIT=1 (the default) a kernel not
    in the cache is compiled in a background process instead, and this process runs it
    interpreted (same results, bit for bit): the first edit on a new layout does not wait.
    """
    key = layout_key(layout)
    cached = load_cached(name, key)
    if cached is not None:
        return cached, True
    fn = build(layout)
    if os.environ.get("SKETCHIMO_BACKGROUND_JIT", "1") == "1":
        compile_later(fn, key)
        return fn, False
    compiled, _ = compile_function(fn, key)
    return compiled, compiled is not fn


@lru_cache(maxsize=64)
def residual_kernel(layout: Layout) -> tuple[ca.Function, bool]:
    """The fused residual kernel of a layout and whether it is compiled."""
    return _compiled("sketch_rj", layout, residual_function)


@lru_cache(maxsize=64)
def hessian_kernel(layout: Layout) -> tuple[ca.Function, bool]:
    """The exact Hessian kernel of a layout and whether it is compiled."""
    return _compiled("sketch_hess", layout, hessian_function)


@lru_cache(maxsize=64)
def hessian_function(layout: Layout) -> ca.Function:
    """The exact per-frame Hessian of the objective in z, interpreted (evaluated only on
    frames where Gauss-Newton crawls, and by the IPOPT fallback)."""
    z, p, res = build_residuals(layout)
    return ca.Function("sketch_hess", [z, p], [ca.densify(ca.hessian(ca.sumsqr(res), z)[0])])


@lru_cache(maxsize=32)
def batch_kernels(layout: Layout, frames: int) -> tuple[newton.Residuals, newton.BatchKernel]:
    """The residual and Hessian kernels mapped over `frames` frames, zero-copy buffers."""
    return (newton.Residuals(residual_kernel(layout)[0], frames),
            newton.BatchKernel(hessian_kernel(layout)[0], frames))


@lru_cache(maxsize=32)
def batch_solver(layout: Layout, frames: int, hessian: str = "gauss-newton") -> ca.Function:
    """One IPOPT NLP over `frames` independent frames (the fallback for frames the batched
    Newton leaves unconverged).

    The per-frame kernels are mapped over the frames and handed to IPOPT as its objective,
    gradient and block-diagonal Hessian, so casadi never differentiates the batched graph.
    `hessian` is "gauss-newton" (2 J^T J: positive semi-definite, so IPOPT takes full
    Newton steps; capped in iterations) or "exact".
    """
    rj = residual_function(layout)   # interpreted: IPOPT differentiates the objective
    nz, npar = layout.num_vars, rj.size1_in(1)
    zf, pf = ca.MX.sym("z", nz), ca.MX.sym("p", npar)
    res, jac = rj(zf, pf)
    if hessian == "gauss-newton":
        block = 2 * jac.T @ jac
    else:
        block = hessian_function(layout)(zf, pf)
    per_frame = ca.Function("sketch_fgh", [zf, pf], [ca.sumsqr(res), 2 * jac.T @ res, block])
    x = ca.MX.sym("x", nz * frames)
    p = ca.MX.sym("p", npar * frames)
    costs, grads, blocks = per_frame.map(frames)(ca.reshape(x, nz, frames),
                                                 ca.reshape(p, npar, frames))
    cost = ca.sum2(costs)
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", 0)
    hess_lag = ca.Function("hess_lag", [x, p, lam_f, lam_g],
                           [lam_f * ca.triu(ca.diagcat(*ca.horzsplit(blocks, nz)))],
                           ["x", "p", "lam_f", "lam_g"], ["hess"])
    grad_f = ca.Function("grad_f", [x, p], [cost, ca.reshape(grads, -1, 1)], ["x", "p"],
                         ["f", "grad"])
    options = dict(IPOPT_OPTIONS, grad_f=grad_f, hess_lag=hess_lag, show_eval_warnings=False)
    if hessian == "gauss-newton":
        options["ipopt.max_iter"] = GAUSS_NEWTON_MAX_ITER
    return ca.nlpsol("sketch_ik", "ipopt", {"x": x, "p": p, "f": cost}, options)


@dataclass
class SolveResult:
    z: np.ndarray          # frames x num_vars
    success: bool
    status: str
    iterations: int
    path: str = "newton"   # which solver solved the level: newton, newton+ipopt, ipopt, none
    unconverged: int = 0   # frames Newton left to IPOPT


def solve_frames(layout: Layout, params: np.ndarray, z0: np.ndarray | None = None
                 ) -> SolveResult:
    """Solve every frame's IK at once; params is frames x param_size; starts from z0 (0).

    The batched per-frame Newton (newton.py) solves the frames; IPOPT takes over where it
    leaves any frame unconverged. The status follows IPOPT's words.
    """
    frames = params.shape[0]
    nz = layout.num_vars
    if nz == 0 or frames == 0:
        return SolveResult(np.zeros((frames, nz)), True, "nothing to solve", 0, "none")
    start = np.zeros((frames, nz)) if z0 is None else np.asarray(z0, dtype=float)
    residuals, hessians = batch_kernels(layout, frames)
    fast = newton.least_squares(residuals, params, start, hessians)
    if fast.converged.all():
        return SolveResult(fast.z, True, "Solve_Succeeded", fast.iterations)
    # Newton left frames unconverged: IPOPT finishes them from where Newton stopped; if
    # that fails too (a pathological problem: a stroke far out of reach), IPOPT solves the
    # level over all frames from z = 0, as it always did.
    rows = np.flatnonzero(~fast.converged)
    z, iterations = fast.z.copy(), fast.iterations
    for subset, x0, path in ((rows, fast.z[rows], "newton+ipopt"),
                             (np.arange(frames), np.zeros((frames, nz)), "ipopt")):
        x, success, status, count = _ipopt(layout, params[subset], x0)
        iterations += count
        if success or path == "ipopt":
            z[subset] = x
            return SolveResult(z, success, status, iterations, path, len(rows))
    raise AssertionError("unreachable")


def _ipopt(layout: Layout, params: np.ndarray, x0: np.ndarray
           ) -> tuple[np.ndarray, bool, str, int]:
    """IPOPT over the frames of `params` from x0: Gauss-Newton, then the exact Hessian when
    that stalls. Returns z, success, IPOPT's status and its iterations."""
    frames, nz = x0.shape
    x, iterations = x0.reshape(-1), 0
    for hessian in ("gauss-newton", "exact"):
        solver = batch_solver(layout, frames, hessian)
        with solver_output_dropped():
            out = solver(x0=x, p=params.reshape(-1))
        signals.raise_pending()  # casadi stops IPOPT on SIGINT/SIGTERM but swallows it
        stats = solver.stats()
        iterations += int(stats.get("iter_count", 0))
        x = np.array(out["x"]).ravel()
        if stats.get("success", False):
            break
    return (x.reshape(frames, nz), bool(stats.get("success", False)),
            str(stats.get("return_status")), iterations)
