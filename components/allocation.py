"""Thruster allocation: the wrench tau onto eight thrust setpoints.

The constrained allocation of the study's framework is the quadratic program

    min_f  || W (B f - tau) ||^2 + lambda || P_N f ||^2     s.t.  f_rev_max <= f_i <= f_fwd_max

with B the 6 x 8 configuration matrix of the thruster geometry, W the per-DOF wrench
weights, P_N the projector onto the null space of B and lambda the effort weight. The
effort term acts only on thrust patterns that produce no wrench, so a feasible wrench
is reproduced exactly (to rounding) by the least-effort thrusts, whatever lambda, and
the problem stays well conditioned; CasADi formulates it and generates C code for its
solver, a box-constrained active-set method written in CasADi symbols (fmus_src/allocation
builds that into a C FMU). The weighted
pseudo-inverse, with the result scaled back inside the limits, is the unconstrained
alternative behind the same interface.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

__all__ = ["qp_function", "pseudo_inverse", "null_projector", "N_PARAMS"]

#: parameters of the QP: tau (6), W (6), lambda (1)
N_PARAMS = 13


def qp_function(
    matrix: NDArray[np.float64], name: str = "allocation_qp", iterations: int = 30
) -> ca.Function:
    """Build the allocation QP for configuration ``matrix`` (6 x n) as one CasADi function.

    ``allocation_qp(tau[6], w[6], lambda, f_min, f_max, f0[n]) -> f[n]`` (N, N.m).

    The solver is a primal active-set method for box constraints, written in CasADi
    symbols and unrolled for a fixed number of iterations, so that CasADi generates
    plain C for all of it. Each iteration solves the equality-constrained problem on
    the free thrusters, steps as far as the bounds allow (fixing the blocking thruster
    at its bound), or, at a stationary point, frees the bound thruster with the most
    negative multiplier. Eight thrusters converge in at most a few dozen iterations.
    (CasADi's own ``qrqp`` was the first choice: on strongly infeasible wrenches it
    reported convergence with the thrust bounds violated, see tests/components.)
    Thrusts are handled in units of 100 N for conditioning; the minimizer is the same.
    """
    n = matrix.shape[1]
    scale = 100.0
    sym = ca.MX.sym  # MX: each iteration's linear solve is one QR node, not an unrolled expression
    tau = sym("tau", 6)
    w = sym("w", 6)
    lam = sym("lambda")
    lo_n = sym("f_min")
    hi_n = sym("f_max")
    f0 = sym("f0", n)
    b = ca.DM(matrix)
    lo, hi = lo_n / scale, hi_n / scale
    w2 = ca.diag(w * w)
    h = 2 * (b.T @ w2 @ b + lam * ca.DM(null_projector(matrix)))
    c = 2 * (b.T @ w2 @ (tau / scale))
    x = ca.fmin(ca.fmax(f0 / scale, lo), hi)
    a_lo = ca.MX.zeros(n)
    a_hi = ca.MX.zeros(n)
    eye = ca.MX.eye(n)
    for _ in range(iterations):
        free = 1 - a_lo - a_hi
        fixed = a_lo * lo + a_hi * hi
        d = ca.diag(free)
        m = d @ h @ d + (eye - d)
        rhs = free * (c - h @ fixed) + (1 - free) * fixed
        target = ca.solve(m, rhs, "qr")
        step = target - x
        # the largest step toward the target that keeps the free thrusters in bounds
        ratio_lo = ca.if_else(step < -1e-14, (lo - x) / ca.fmin(step, -1e-14), 1.0)
        ratio_hi = ca.if_else(step > 1e-14, (hi - x) / ca.fmax(step, 1e-14), 1.0)
        ratio = ca.fmin(ca.fmin(ratio_lo, ratio_hi), 1.0) * free + (1 - free)
        alpha = ca.fmax(ca.mmin(ratio), 0.0)
        blocked = alpha < 1.0 - 1e-12
        hit = free * (ratio <= alpha + 1e-12)
        x_blocked = x + alpha * step
        new_lo = ca.if_else(blocked, a_lo + hit * (step < 0), a_lo)
        new_hi = ca.if_else(blocked, a_hi + hit * (step > 0), a_hi)
        x_new = ca.if_else(blocked, x_blocked, target)
        # at the stationary point: the multipliers of the bound thrusters
        grad = h @ x_new - c
        mult = a_lo * grad - a_hi * grad  # >= 0 at the optimum
        worst = ca.mmin(mult + (1 - a_lo - a_hi) * 1e30)
        release = (1 - blocked) * (worst < -1e-12) * ((mult <= worst + 1e-15) * (a_lo + a_hi))
        a_lo = ca.fmin(ca.fmax(new_lo - release * a_lo, 0), 1)
        a_hi = ca.fmin(ca.fmax(new_hi - release * a_hi, 0), 1)
        x = ca.fmin(ca.fmax(x_new, lo), hi)
    return ca.Function(
        name,
        [tau, w, lam, lo_n, hi_n, f0],
        [x * scale],
        ["tau", "w", "lambda", "f_min", "f_max", "f0"],
        ["f"],
    )


def unconstrained_function(matrix: NDArray[np.float64], name: str = "allocation_unc") -> ca.Function:
    """Return the allocation QP's minimizer without the thrust bounds, as one CasADi function.

    ``allocation_unc(tau[6], w[6], lambda) -> f[n]``: the same objective as
    :func:`qp_function` (one linear solve). When it lies within the bounds it *is* the QP's
    solution (the bounds are inactive, the KKT conditions hold), so the FMU tries it first
    and runs the active-set iterations only when a thruster would saturate.
    """
    tau, w, lam = ca.MX.sym("tau", 6), ca.MX.sym("w", 6), ca.MX.sym("lambda")
    b = ca.DM(matrix)
    w2 = ca.diag(w * w)
    h = 2 * (b.T @ w2 @ b + lam * ca.DM(null_projector(matrix)))
    c = 2 * (b.T @ w2 @ tau)
    return ca.Function(name, [tau, w, lam], [ca.solve(h, c, "qr")], ["tau", "w", "lambda"], ["f"])


def null_projector(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the orthogonal projector onto the null space of ``matrix``."""
    _, sv, vt = np.linalg.svd(matrix)
    rank = int(np.sum(sv > 1e-10 * sv[0]))
    v = vt[rank:].T
    return v @ v.T


def pseudo_inverse(
    matrix: NDArray[np.float64],
    tau: NDArray[np.float64],
    weights: NDArray[np.float64],
    lam: float,
    f_max: float,
    f_min: float,
) -> NDArray[np.float64]:
    """Weighted damped pseudo-inverse allocation, scaled uniformly into [f_min, f_max]."""
    w2 = np.diag(np.asarray(weights, dtype=float) ** 2)
    h = matrix.T @ w2 @ matrix + lam * null_projector(matrix)
    f = np.linalg.solve(h, matrix.T @ w2 @ np.asarray(tau, dtype=float))
    over = max(
        float(np.max(f)) / f_max if f_max > 0 else 0.0, float(np.min(f)) / f_min if f_min < 0 else 0.0, 1.0
    )
    return f / over
