"""Allocation: feasible wrenches reproduced, limits respected, infeasible ones optimal."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from components.allocation import null_projector, pseudo_inverse, qp_function
from components.thrusters import Thrusters

B = Thrusters().matrix
W = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 1.0])
LAM, FMAX, FMIN = 1e-3, 150.0, -112.0
PN = null_projector(B)


@pytest.fixture(scope="module")
def qp():
    return qp_function(B)


def solve(qp, tau, lam=LAM):
    return np.asarray(qp(tau, W, lam, FMIN, FMAX, np.zeros(8))).ravel()


def test_feasible_wrench_is_reproduced(qp):
    rng = np.random.default_rng(1)
    for _ in range(50):
        tau = np.concatenate([rng.uniform(-150, 150, 3), [0.0, 0.0], rng.uniform(-40, 40, 1)])
        f = solve(qp, tau)
        np.testing.assert_allclose(B @ f, tau, atol=1e-6)
        np.testing.assert_allclose(PN @ f, 0.0, atol=1e-6)  # the least-effort exact solution


def test_limits_are_never_exceeded_and_infeasible_wrenches_are_optimal(qp):
    rng = np.random.default_rng(2)
    a = np.vstack([W[:, None] * B, np.sqrt(LAM) * PN])
    for _ in range(50):
        tau = rng.uniform(-800, 800, 6)
        f = solve(qp, tau)
        assert f.max() <= FMAX + 1e-9 and f.min() >= FMIN - 1e-9
        ref = lsq_linear(a, np.concatenate([W * tau, np.zeros(8)]), bounds=(FMIN, FMAX), tol=1e-12)

        def cost(x, tau=tau):
            return float(np.sum((W * (B @ x - tau)) ** 2) + LAM * x @ PN @ x)

        assert cost(f) == pytest.approx(cost(ref.x), rel=1e-7, abs=1e-9)


def test_pseudo_inverse_reproduces_feasible_wrenches_and_scales_into_limits():
    tau = np.array([40.0, -20.0, 30.0, 0.0, 0.0, 10.0])
    f = pseudo_inverse(B, tau, W, LAM, FMAX, FMIN)
    np.testing.assert_allclose(B @ f, tau, atol=1e-9)
    big = pseudo_inverse(B, tau * 50, W, LAM, FMAX, FMIN)
    assert big.max() <= FMAX + 1e-9 and big.min() >= FMIN - 1e-9
