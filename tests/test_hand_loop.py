"""The benchmark's hand-written loop (``benchmarks/hand_loop.py``) against ``ditsmc.simulate``.

The hand loop is an independent implementation of the paper's closed loop: eq. 57-60 with the
paper's numbers written in, RK4 x2, and ADITSMC (eq. 11-21, corrected formulation, Table 1) in
scalar arithmetic, (S B)^-1 as M(q_r) over a scalar, the §4.2 reference computed inside the loop
with libm's sin/cos.  It calls no package code, so beside checking that the benchmark's ratio
compares the same law and integrator, this is an oracle for the compiled engine (its packing of
the parameters, its fdlibm sin/cos, its RK4, its record layout).
"""

import sys
from pathlib import Path

import numpy as np
import pytest

import ditsmc
import ditsmc.paper

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import hand_loop as H

N = 5_000  # 50 s at Ts = 10 ms: a period's fifth of the reference, q2 swept from 1 to 0.3 rad


@pytest.fixture(scope="module")
def runs():
    return H.run_hand(N), H.run_package(N)


def test_hand_loop_equals_simulate_over_50_s(runs):
    """Same x and u every step.  Tolerances: q 1e-12 rad, qd 1e-11 rad/s, u 1e-9 N*m (u reaches
    244 N*m); measured 2.2e-15 rad, 1.5e-14 rad/s, 3.6e-11 N*m -- rounding only (libm against
    fdlibm sin/cos, (S B)^-1 by Cramer's rule against M(q_r) / scalar), which the stable loop
    does not amplify.  The torque noise is the package's, bit for bit."""
    (X, U), res = runs
    assert res.status == "ok"
    assert res.x.shape == X.shape and res.u.shape == U.shape
    np.testing.assert_array_equal(res.d, H.torque_noise(N))
    assert np.abs(res.x[:, :2] - X[:, :2]).max() <= 1e-12
    assert np.abs(res.x[:, 2:] - X[:, 2:]).max() <= 1e-11
    assert np.abs(res.u - U).max() <= 1e-9
    assert _equal_to_hand(res, X, U)
    # the run does something: it tracks the reference while the torque swings
    assert np.abs(res.u).max() > 100
    assert np.abs(X[:, :2] - res.xr[:, :2]).max() < 1e-2


def _equal_to_hand(res, X, U) -> bool:
    """The equality test's three tolerances."""
    return bool(np.abs(res.x[:, :2] - X[:, :2]).max() <= 1e-12 and np.abs(res.x[:, 2:] - X[:, 2:]).max() <= 1e-11
                and np.abs(res.u - U).max() <= 1e-9)


@pytest.mark.parametrize("change", ["rk4 x1", "q02 1e-9 relative"])
def test_the_tolerances_see_a_different_integrator_or_constant(runs, change):
    """The comparison above is tight enough to tell the integrators and the arm's constants
    apart: the package run with RK4 x1 instead of x2 leaves the hand loop's q by 1.3e-10 rad
    (a tolerance of 1e-10 rad would barely see it); a plant whose q02 is off by 1e-9 relative (a wrong
    last digit of a constant) moves q by only 8e-13 rad (the law rejects the mismatch) but u by
    6e-8 N*m."""
    (X, U), _ = runs
    ctrl = ditsmc.paper.make_controller("ADITSMC")
    kw = {"substeps": 1} if change == "rk4 x1" else {"substeps": 2, "plant": ditsmc.TwoLinkArm(q02=8.75 * (1 + 1e-9))}
    res = ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=N * H.TS, seed=0,
                          disturbance=ditsmc.Disturbance(torque_noise_std=H.NOISE_STD), **kw)
    assert not _equal_to_hand(res, X, U)


def test_hand_loop_as_engine_is_the_same_loop(runs):
    """The benchmark's variant that also records internals, scores and checks (to price those
    features) runs the same trajectory: to 1e-12 rad against the plain hand loop (only the
    sin/cos differ, fdlibm against libm), its internals equal the package's to 1e-9 (s and sigma
    are O(1e-2..1), D_hat O(1e-4)), and its squared-error sum is the package's recorded errors'."""
    (X, U), res = runs
    X2, U2, I2, acc = np.empty((N, 4)), np.empty((N, 2)), np.empty((N, 14)), np.zeros(8)
    assert H.hand_loop_as_engine(H.torque_noise(N), H.TS, 2, X2, U2, I2, acc, 1e3) == -1
    assert np.abs(X2[:, :2] - X[:, :2]).max() <= 1e-12
    for j, key in ((0, "sigma"), (2, "s"), (4, "E"), (6, "beta_hat"), (8, "switching"), (10, "D_hat")):
        width = res.internals[key].shape[1]
        assert np.abs(I2[:, j:j + width] - res.internals[key]).max() <= 1e-9, key
    e = res.x[:, :2] - res.xr[:, :2]
    assert acc[0] == pytest.approx((e**2).sum(), rel=1e-9)
    assert acc[2] == pytest.approx(np.abs(np.diff(res.u, axis=0)).sum(), rel=1e-9)
    # the checks stop a run: a bound below the reference's 1 rad stops it at the first step
    assert H.hand_loop_as_engine(H.torque_noise(N), H.TS, 2, X2, U2, I2, np.zeros(8), 0.5) == 1
