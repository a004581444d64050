"""Batched per-frame damped Newton on the IK's sum of squares (the fast path of ik.py).

The IK objective is a sum over frames of independent least-squares problems (the frames
couple only through the displacement fit that follows), so its Hessian is block-diagonal.
One fused compiled kernel returns every frame's residuals r and Jacobian J; each frame then
steps along its own Newton direction H dz = -grad with a backtracking line search. H is
2 J^T J (Gauss-Newton) at first; frames still unconverged after
GAUSS_NEWTON_ITER steps (large residuals with curvature, where Gauss-Newton crawls) switch
to the exact Hessian, evaluated for those frames only. A converged frame stops while the
others go on: no global line search ties a hard frame's step to the easy ones, as one NLP
over all frames does. Frames that still do not converge are left to IPOPT (ik.py).

Evaluation is zero-copy: the mapped kernel reads and writes numpy arrays in place through
casadi's Function.buffer().
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

MAX_ITER = 60
GAUSS_NEWTON_ITER = 8    # steps; then the exact Hessian on the frames not yet converged
GRAD_TOL = 1e-9          # converged: |grad f|_inf under this (scaled as IPOPT scales) ...
ACCEPT_TOL = 1e-6        # ... or, when the steps run out, under IPOPT's own tolerance
ARMIJO = 1e-4            # sufficient decrease of the line search
LINE_SEARCH_HALVINGS = 12
RIDGE = 1e-12            # relative ridge on the Newton systems ...
RIDGE_MAX = 1e6          # ... raised after failed line searches up to this


class BatchKernel:
    """A per-frame kernel (z, p) -> outputs evaluated for many frames at once, in place on
    numpy arrays: z (n x nz), p (n x np) in; each output (rows x cols per frame) comes out
    as n x cols x rows (casadi's column-major layout is numpy's row-major of that), so a
    residual vector is n x nr and a Jacobian comes out transposed. Subsets of the frames
    run through smaller maps (power-of-two sizes up to half the frames, padded), built on
    first use."""

    def __init__(self, kernel: ca.Function, frames: int):
        self.kernel, self.frames = kernel, frames
        self.nz, self.npar = kernel.size1_in(0), kernel.size1_in(1)
        self.shapes = [(kernel.size2_out(i), kernel.size1_out(i))
                       for i in range(kernel.n_out())]
        self.params = np.zeros((frames, self.npar))
        self._maps: dict[int, tuple] = {}

    def _mapped(self, size: int) -> tuple:
        if size not in self._maps:
            args = (np.zeros((size, self.nz)), np.zeros((size, self.npar)))
            outs = tuple(np.zeros((size, *shape)) for shape in self.shapes)
            buffer, trigger = self.kernel.map(size).buffer()
            for i, arg in enumerate(args):
                buffer.set_arg(i, memoryview(arg))
            for i, out in enumerate(outs):
                buffer.set_res(i, memoryview(out))
            self._maps[size] = (buffer, trigger, args, outs)
        return self._maps[size]

    def set_params(self, params: np.ndarray) -> None:
        np.copyto(self.params, params)

    def __call__(self, z: np.ndarray, rows: np.ndarray | None = None) -> tuple:
        """The outputs at z for `rows` of the frames (all when None; z has one row per
        evaluated frame), as copies (the buffers are reused)."""
        n = len(z)
        # the next power of two, or the whole map where that is over half the frames
        # (building a map costs more than evaluating its padding)
        size = self.frames if rows is None else 1 << (n - 1).bit_length()
        if 2 * size > self.frames:
            size = self.frames
        _, trigger, (zb, pb), outs = self._mapped(size)
        zb[:n] = z
        pb[:n] = self.params if rows is None else self.params[rows]
        zb[n:], pb[n:] = zb[:1], pb[:1]      # padding: copies of the first frame
        trigger()
        return tuple(out[:n].copy() for out in outs)


class Residuals(BatchKernel):
    """The fused (z, p) -> (r, J) kernel: returns r (n x nr) and J^T (n x nz x nr)."""

    def __call__(self, z: np.ndarray, rows: np.ndarray | None = None) -> tuple:
        r, jt = super().__call__(z, rows)
        return r[:, 0, :], jt


@dataclass
class NewtonResult:
    z: np.ndarray            # frames x nz
    converged: np.ndarray    # per frame
    iterations: int          # steps taken (kernel evaluations after the first)
    exact_frames: int        # frames that took exact-Hessian steps


def least_squares(kernel: Residuals, params: np.ndarray, z0: np.ndarray,
                  hessian: BatchKernel | None = None) -> NewtonResult:
    """Minimise f = |r_f(z_f, p_f)|^2 for every frame f at once, starting from z0;
    `hessian` (z, p) -> exact Hessian of f is evaluated on slow frames only.

    Each frame steps along its own Newton direction with a backtracking (Armijo) line
    search; only the frames still moving are evaluated.
    """
    kernel.set_params(params)
    if hessian is not None:
        hessian.set_params(params)
    z = np.array(z0, dtype=float)
    r, jt = kernel(z)
    cost = np.einsum("fr,fr->f", r, r)
    frames = len(z)
    grad = 2 * np.einsum("fzr,fr->fz", jt, r)
    # IPOPT's scaling of the tolerance: objectives with steep starts are scaled down.
    ipopt_scale = np.maximum(1.0, np.abs(grad).max(axis=1) / 100.0)
    tol = GRAD_TOL * ipopt_scale
    converged = np.zeros(frames, dtype=bool)
    stalled = ~np.isfinite(cost)
    exact = np.zeros(frames, dtype=bool)
    steps = np.zeros(frames, dtype=int)
    ridge = np.full(frames, RIDGE)
    iterations = 0
    for _ in range(MAX_ITER):
        converged |= np.abs(grad).max(axis=1) <= tol
        rows = np.flatnonzero(~(converged | stalled))
        if not len(rows):
            break
        jt_a = jt[rows]
        hess = 2 * jt_a @ jt_a.transpose(0, 2, 1)           # Gauss-Newton: 2 J^T J
        slow = steps[rows] >= GAUSS_NEWTON_ITER
        if hessian is not None and slow.any():
            exact[rows[slow]] = True
            hess[slow] = hessian(z[rows[slow]], rows[slow])[0]
        direction = _newton_directions(hess, grad[rows], exact[rows], ridge[rows])
        slope = np.einsum("fz,fz->f", grad[rows], direction)    # < 0: a descent direction
        flat = -slope <= 16 * np.finfo(float).eps * np.maximum(cost[rows], 1e-300)
        converged[rows[flat]] = True     # what is left to gain is below rounding
        rows, direction, slope = rows[~flat], direction[~flat], slope[~flat]
        alpha = np.ones(len(rows))
        pending = np.arange(len(rows))
        for _ in range(LINE_SEARCH_HALVINGS):
            if not len(pending):
                break
            sub = rows[pending]
            trial_z = z[sub] + alpha[pending, None] * direction[pending]
            trial_r, trial_jt = kernel(trial_z, sub)
            iterations += 1
            trial_cost = np.einsum("fr,fr->f", trial_r, trial_r)
            ok = np.isfinite(trial_cost) & (
                trial_cost <= cost[sub] + ARMIJO * alpha[pending] * slope[pending])
            kept = sub[ok]
            z[kept], r[kept], jt[kept] = trial_z[ok], trial_r[ok], trial_jt[ok]
            cost[kept] = trial_cost[ok]
            grad[kept] = 2 * np.einsum("fzr,fr->fz", trial_jt[ok], trial_r[ok])
            steps[kept] += 1
            pending = pending[~ok]
            alpha[pending] *= 0.5
        # No decrease along the direction at all: damp that frame's next direction more
        # (towards steepest descent, Levenberg-Marquardt-like); past RIDGE_MAX it stalled.
        failed = rows[pending]
        ridge[failed] *= 1e3
        stalled[failed[ridge[failed] > RIDGE_MAX]] = True
        full = rows[alpha == 1.0]
        ridge[full] = np.maximum(ridge[full] / 10, RIDGE)
    converged |= np.abs(grad).max(axis=1) <= ACCEPT_TOL * ipopt_scale
    return NewtonResult(z, converged & np.isfinite(cost), iterations, int(exact.sum()))


def _newton_directions(hess: np.ndarray, grad: np.ndarray, exact: np.ndarray,
                       ridge: np.ndarray) -> np.ndarray:
    """Per frame: dz solving (H + shift I) dz = -grad, with a relative `ridge` and, on
    `exact` rows, the shift that makes an indefinite Hessian positive definite."""
    nz = hess.shape[1]
    scale = np.abs(np.einsum("fii->f", hess)) / nz + 1e-300
    shift = ridge * scale
    rows = np.flatnonzero(exact)
    if len(rows):
        lowest = np.linalg.eigvalsh(hess[rows])[:, 0]
        indefinite = lowest <= 0.0
        shift[rows[indefinite]] += 1.01 * -lowest[indefinite] + 1e-10 * scale[rows[indefinite]]
    system = hess + shift[:, None, None] * np.eye(nz)
    return -np.linalg.solve(system, grad[:, :, None])[:, :, 0]
