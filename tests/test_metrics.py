"""Metrics (eq. 65-66) on hand-computed cases."""

import numpy as np
import pytest

from ditsmc import SimulationResult, evaluate, iafv, mse


def test_constant_torque_has_zero_iafv():
    assert iafv(np.full((100, 2), 7.5)) == 0.0


def test_alternating_torque_gives_2_n_minus_1_per_joint():
    N = 101
    u = np.where(np.arange(N) % 2 == 0, 1.0, -1.0)[:, None] * np.ones((1, 2))
    assert iafv(u) == 2 * (N - 1) * 2  # |+-2| per step, N - 1 steps, 2 joints


def test_mse_is_eq65():
    e = np.array([[1.0, 2.0], [3.0, -4.0]])
    assert mse(e) == pytest.approx((1 + 4 + 9 + 16) / (2 * 2))


def _result(e1, u):
    n = len(e1)
    t = np.arange(n) * 0.01
    x = np.zeros((n, 4))
    x[:, 0] = e1
    return SimulationResult(t=t, x=x, xr=np.zeros((n, 4)), u=u, d=np.zeros((n, 2)))


def test_max_and_rms_after_transient():
    e1 = np.r_[np.full(100, 5.0), np.full(100, 0.5) * (-1) ** np.arange(100)]
    m = evaluate(_result(e1, np.zeros((200, 2))), transient=1.0)
    assert m.max_abs_error[0] == 0.5 and m.rms_error[0] == pytest.approx(0.5)
    assert m.status == "ok" and m.n_samples == 200
    assert m.mse == pytest.approx((100 * 25 + 100 * 0.25) / 400)


def test_bad_inputs():
    with pytest.raises(ValueError, match="u must"):
        iafv(np.zeros(5))
    with pytest.raises(ValueError, match="transient"):
        evaluate(_result(np.zeros(10), np.zeros((10, 2))), transient=5.0)
    with pytest.raises(ValueError, match="non-finite"):
        evaluate(_result(np.r_[np.zeros(9), np.nan], np.zeros((10, 2))), transient=0.0)


def test_the_transient_window_includes_its_boundary():
    """max |e| and RMS "for t >= transient": the sample at t = transient counts.  Hand case:
    |e| = 0.7 at exactly t = 1 s (sample 100), 0.1 after it, 5 before it."""
    e1 = np.r_[np.full(100, 5.0), 0.7, np.full(99, 0.1)]
    m = evaluate(_result(e1, np.zeros((200, 2))), transient=1.0)
    assert m.max_abs_error[0] == 0.7
    assert m.rms_error[0] == pytest.approx(np.sqrt((0.49 + 99 * 0.01) / 100), rel=1e-15)


def test_the_boundary_counts_when_k_Ts_rounds_below_it():
    """With Ts = 0.3 s, 3 * 0.3 = 0.8999999999999999 in binary: the sample meant as t = 0.9 s is
    inside a 0.9 s window (the check allows 1e-9 s for the rounding of k Ts)."""
    n = 10
    t = np.arange(n) * 0.3
    assert t[3] < 0.9
    x = np.zeros((n, 4))
    x[:, 0] = np.r_[9.0, 9.0, 9.0, 0.7, np.full(6, 0.1)]
    res = SimulationResult(t=t, x=x, xr=np.zeros((n, 4)), u=np.zeros((n, 2)), d=np.zeros((n, 2)))
    assert evaluate(res, transient=0.9).max_abs_error[0] == 0.7
    assert evaluate(res, transient=0.9 + 1e-6).max_abs_error[0] == 0.1
