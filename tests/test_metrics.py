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


def _diverged(e1, u):
    res = _result(e1, u)
    return SimulationResult(t=res.t, x=res.x, xr=res.xr, u=res.u, d=res.d, status="diverged",
                            diverged_at=len(e1), cause="test")


def test_a_run_stopped_at_step_1_is_not_scored_as_perfect():
    """One kept sample: e(0) = 0 is x0's doing, eq. 66 has no term; NaN, not MSE = IAFV = 0."""
    m = evaluate(_diverged(np.zeros(1), np.ones((1, 2))), transient=0.0)
    assert np.isnan(m.mse) and np.isnan(m.iafv)
    assert np.all(np.isfinite(m.max_abs_error))  # e(0) itself was kept and is after t = 0
    assert (m.status, m.n_samples, m.ok) == ("diverged", 1, False)
    d = m.as_dict()
    assert d["status"] == "diverged" and d["n_samples"] == 1 and np.isnan(d["mse"]) and np.isnan(d["iafv"])
    text = str(m)
    assert text.startswith("DIVERGED: scored over the 1 sample kept before it stopped")
    assert "MSE not scored, IAFV not scored" in text


def test_a_run_stopped_before_the_transient_scores_what_it_kept():
    """Eq. 65-66 by hand over the 50 kept samples; max and RMS after 1 s: nothing kept, NaN."""
    e1 = np.linspace(0.0, 0.49, 50)
    u = np.c_[np.arange(50.0), np.zeros(50)]
    m = evaluate(_diverged(e1, u), transient=1.0)
    assert m.mse == pytest.approx(np.sum(e1**2) / 100, rel=1e-15)
    assert m.iafv == 49.0  # |u1(k) - u1(k-1)| = 1, 49 times
    assert np.isnan(m.max_abs_error).all() and np.isnan(m.rms_error).all()
    assert "DIVERGED: scored over the 50 samples" in m.format() and "max |e| not scored" in m.format()
    assert m.as_dict()["n_samples"] == 50


def test_a_run_stopped_at_step_0_has_nan_scores():
    m = evaluate(_diverged(np.zeros(0), np.zeros((0, 2))))
    assert np.isnan([m.mse, m.iafv, *m.max_abs_error, *m.rms_error]).all() and m.n_samples == 0


def test_an_ok_run_says_so():
    m = evaluate(_result(np.full(200, 0.5), np.zeros((200, 2))), transient=1.0)
    assert m.ok and m.as_dict()["status"] == "ok" and m.as_dict()["n_samples"] == 200
    assert str(m) == ("ok, 200 samples; MSE 0.125 rad^2, IAFV 0 N*m; after 1 s: max |e| (0.5, 0) rad, "
                      "RMS (0.5, 0) rad")
    with pytest.raises(ValueError, match="no samples"):
        evaluate(_result(np.zeros(0), np.zeros((0, 2))))
