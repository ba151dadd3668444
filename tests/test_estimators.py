"""Disturbance estimators (ditsmc.controllers.estimators): convergence at the stated bandwidth,
hand-computed steps, the ESO's poles, and the default "tde" unchanged bit for bit."""

import hashlib
import math

import numpy as np
import pytest

import ditsmc
from ditsmc.controllers.estimators import (
    DelayEstimate,
    ExtendedStateObserver,
    FilteredDelayEstimate,
    MomentumObserver,
)
from ditsmc.paper import make_controller, setup

# A linear arm: q02 = 0 and g = 0 leave M = [[v + q01, q01], [q01, q01]] constant, C = 0, G = 0,
# so the zero-order hold of the model is the exact sample map x(k+1) = A x + B (u + d).
LINEAR = ditsmc.TwoLinkArm(v=1.0, q01=1.0, q02=0.0, g=0.0)
TS = 0.01


def _drive(est, *, d, n_steps, Ts=TS, seed=1):
    """Run an estimator on the exact linear plant with a constant torque disturbance d and a
    random torque; return D_hat(k) and the true D = B d."""
    model = ditsmc.discretize(LINEAR, Ts)
    est = est.bind(model=model, d_hat0="zero")
    rng = np.random.default_rng(seed)
    x = np.array([0.1, -0.2, 0.3, 0.0])
    A, B = model.A, model.B
    out = []
    for _ in range(n_steps):
        out.append(est.update(x, A, B))
        u = rng.normal(scale=2.0, size=2)
        est.applied(u)
        x = A @ x + B @ (u + d)
    return np.array(out), B @ d


@pytest.mark.parametrize("cls", [FilteredDelayEstimate, MomentumObserver, ExtendedStateObserver])
@pytest.mark.parametrize("bandwidth", [5.0, 20.0])
def test_constant_disturbance_within_one_percent_by_five_over_bandwidth(cls, bandwidth):
    d = np.array([3.0, -1.5])
    D_hat, D = _drive(cls(bandwidth=bandwidth), d=d, n_steps=int(8 / (bandwidth * TS)))
    err = np.max(np.abs(D_hat - D), axis=1) / np.max(np.abs(D))
    k5 = math.ceil(5 / (bandwidth * TS))
    assert np.all(err[k5:] <= 0.01), err[k5]
    # ... and the bandwidth means what it says: at 0.5 / bandwidth it is still far off (> 20 %).
    assert err[int(0.5 / (bandwidth * TS))] > 0.2


def test_momentum_observer_pole_is_exp_minus_omega_ts():
    """On the exact linear plant r(k) - d = exp(-omega Ts) (r(k-1) - d): the error ratio is exact."""
    bw = 10.0
    d = np.array([2.0, -1.0])  # M^-1 d = [3, -4]: no component of D is zero
    D_hat, D = _drive(MomentumObserver(bandwidth=bw), d=d, n_steps=40)
    err = D_hat - D
    np.testing.assert_allclose(err[2:] / err[1:-1], math.exp(-bw * TS), rtol=1e-9)


def test_eso_error_dynamics_have_a_triple_pole_at_b():
    bw = 10.0
    model = ditsmc.discretize(LINEAR, TS)
    est = ExtendedStateObserver(bandwidth=bw).bind(model=model, d_hat0="zero")
    l1, l2, l3 = est.gains
    Phi = np.array([[1, TS, TS * TS / 2], [0, 1, TS], [0, 0, 1]])
    L = np.array([[l1], [l2], [l3]])
    F = (np.eye(3) - L @ np.array([[1.0, 0, 0]])) @ Phi
    b = math.exp(-bw * TS / math.sqrt(2 ** (1 / 3) - 1))
    np.testing.assert_allclose(np.poly(F), np.poly([b, b, b]), atol=1e-13)
    # the -3 dB bandwidth of omega_p^3 / (s + omega_p)^3 is the stated bandwidth
    wp = bw * ExtendedStateObserver.POLE_RATIO
    assert abs(wp**3 / abs(1j * bw + wp) ** 3 - 1 / math.sqrt(2)) < 1e-12


# ---------------------------------------------------------------- hand-computed steps
# Ts = 0.1, M = [[2, 1], [1, 1]], M^-1 = [[1, -1], [-1, 2]], B = [0.005 M^-1; 0.1 M^-1].
HAND_TS = 0.1
HALF = math.log(2) / HAND_TS  # exp(-omega Ts) = 1/2


def _hand(est):
    model = ditsmc.discretize(LINEAR, HAND_TS)
    return model, est.bind(model=model, d_hat0="zero")


def test_tde_and_filtered_tde_hand_case():
    model, tde = _hand(DelayEstimate())
    _, ftde = _hand(FilteredDelayEstimate(bandwidth=HALF))
    x0 = np.zeros(4)
    x1 = np.array([0.01, 0.0, 0.2, -0.1])
    u0 = np.array([1.0, 0.0])
    for est in (tde, ftde):
        np.testing.assert_array_equal(est.update(x0, model.A, model.B), np.zeros(4))
        est.applied(u0)
    # D(0) = x1 - A x0 - B u0 = x1 - [0.005, -0.005, 0.1, -0.1]
    raw = np.array([0.005, 0.005, 0.1, 0.0])
    np.testing.assert_allclose(tde.update(x1, model.A, model.B), raw, atol=1e-15)
    np.testing.assert_allclose(ftde.update(x1, model.A, model.B), 0.5 * raw, atol=1e-15)


def test_momentum_hand_case():
    # K = (1 - 1/2) / 0.1 = 5; x0: qd = [1, 0], p0 = M qd = [2, 1] = I0, r0 = 0.
    model, est = _hand(MomentumObserver(bandwidth=HALF))
    np.testing.assert_array_equal(est.update(np.array([0.0, 0.0, 1.0, 0.0]), model.A, model.B), np.zeros(4))
    est.applied(np.array([1.0, 0.0]))
    # qd1 = [1.5, 0.5]: p1 = [3.5, 2.0]; I1 = I0 + 0.1 (u0 + r0) = [2.1, 1.0]; r1 = 5 (p1 - I1) = [7, 5];
    # M^-1 r1 = [2, 3]; D_hat = [0.005 * [2, 3], 0.1 * [2, 3]].
    D = est.update(np.array([0.12, 0.03, 1.5, 0.5]), model.A, model.B)
    np.testing.assert_allclose(D, [0.01, 0.015, 0.2, 0.3], atol=1e-13)


def test_eso_hand_case():
    # b = 1/2: L = [1 - 1/8, 1.5 (1/4)(3/2) / 0.1, (1/8) / 0.01] = [0.875, 5.625, 12.5].
    bw = math.log(2) / (HAND_TS * ExtendedStateObserver.POLE_RATIO)
    model, est = _hand(ExtendedStateObserver(bandwidth=bw))
    np.testing.assert_allclose(est.gains, (0.875, 5.625, 12.5), rtol=1e-12)
    est.update(np.zeros(4), model.A, model.B)
    est.applied(np.array([1.0, 0.0]))  # B u0 = [0.005, -0.005, 0.1, -0.1]
    # q1 = [0.01, 0]: z_bar1 = [0.005, -0.005], innovation [0.005, 0.005], f_hat = 12.5 * 0.005.
    D = est.update(np.array([0.01, 0.0, 123.0, -7.0]), model.A, model.B)  # velocity not used
    np.testing.assert_allclose(D, [0.005 * 0.0625, 0.005 * 0.0625, 0.00625, 0.00625], atol=1e-15)


# ---------------------------------------------------------------- in the controllers
def _digest(r):
    return hashlib.sha256(np.ascontiguousarray(r.u).tobytes() + np.ascontiguousarray(r.x).tobytes()).hexdigest()[:16]


# Recorded before estimators were pluggable (commit 3dfcb89 of branch mjplant): u and x of 5 s runs on the
# compiled engine, whose bits do not depend on the CPU (numba's code; the same digests on an Intel Xeon
# and an AMD EPYC).  The Python engine's bits do: NumPy's and OpenBLAS's kernels are picked by CPU (its
# digests recorded on the Xeon differ on the EPYC), so it is held to the compiled run instead, to the
# engines' tolerance: measured 2e-14 rad and 2e-11 N*m (of 245) apart over these runs.
BEFORE = {"ADITSMC": "b9f0ede76ea5babc", "DITSMC": "532b7bf6142e27cf", "DSMC": "cd024da652bfaec0"}
_NOISE = dict(torque_noise_std=0.039, position_noise_std=1e-4)


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_tde_is_bit_identical_to_before_and_the_python_engine_within_1e_12(name):
    runs = {engine: ditsmc.simulate(make_controller(name, estimator="tde"), setup("paper").reference, duration=5.0,
                                    seed=3, engine=engine, disturbance=ditsmc.Disturbance(**_NOISE))
            for engine in ("compiled", "python")}
    assert _digest(runs["compiled"]) == BEFORE[name]
    np.testing.assert_allclose(runs["python"].x, runs["compiled"].x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(runs["python"].u, runs["compiled"].u, rtol=0, atol=1e-9)


# The Python engine only (the compiled paper's-arm kernel takes neither): x at 5 s, u at samples 0, 1
# and the last, and sum |u|, recorded on the EPYC and held to 1e-11 relative -- 20x what parts two
# implementations of these runs (the compiled and Python engines: 2e-11 N*m at u of 40 N*m and more),
# so above what parts two CPUs' NumPy, and far below any change of the law (dropping D_hat(0) = -B G
# moves u(0) by 190 N*m).
GRAVITY_AND_PER_JOINT = (
    ({"d_hat0": "gravity"},
     [0.12465078519481591, 0.9926676856518815, 0.023765020238036536, -0.0034909107217453725],
     [172.0452593349492, 43.54890213804018, 169.95765722337828, 40.414673207141306, 188.98402223213185,
      40.715945968248526], 115258.86023889133),
    ({"c": [20.0, 15.0], "startup_time": 1.0},
     [0.1251280147245331, 0.9921960920028938, 0.023834940187011322, -0.003604052135098523],
     [15.933529329334007, 6.998834436118591, 244.85927506636557, 63.51754961513113, 188.23086616872754,
      40.228817666170656], 115256.329900194),
)


@pytest.mark.parametrize(("kw", "x_end", "u_at", "u_abs_sum"), GRAVITY_AND_PER_JOINT, ids=("gravity", "per-joint"))
def test_tde_with_gravity_start_and_per_joint_gains_as_recorded(kw, x_end, u_at, u_abs_sum):
    r = ditsmc.simulate(make_controller("ADITSMC", **kw), setup("paper").reference, duration=5.0, x0=[0.1, 0.9, 0, 0],
                        seed=3, engine="python", disturbance=ditsmc.Disturbance(**_NOISE))
    np.testing.assert_allclose(r.x[-1], x_end, rtol=1e-11)
    np.testing.assert_allclose(r.u[[0, 1, -1]].ravel(), u_at, rtol=1e-11)
    assert abs(float(np.abs(r.u).sum()) / u_abs_sum - 1.0) < 1e-11


def test_other_estimators_pick_the_python_engine_and_refuse_the_compiled_one():
    c = make_controller("ADITSMC", estimator="momentum")
    r = ditsmc.simulate(c, setup("paper").reference, duration=0.5)
    assert r.config["engine"] == "python"
    assert r.config["controller"]["estimator"] == "momentum"
    assert r.config["controller"]["estimator_bandwidth"] == 30.0
    with pytest.raises(ValueError, match="estimator='momentum'"):
        ditsmc.simulate(c, setup("paper").reference, duration=0.5, engine="compiled")


def test_momentum_observer_cuts_angle_noise_on_the_paper_arm():
    """The issue's target, on a 30 s run: |e| <= 0.004 rad after 20 s, IAFV >= 10x below TDE's."""
    ref = setup("paper").reference
    dist = ditsmc.Disturbance(torque_noise_std=0.039)
    sensor = ditsmc.Sensor(angle_noise_std=1e-4)
    out = {}
    for est in ("tde", "momentum"):
        r = ditsmc.simulate(make_controller("ADITSMC", estimator=est), ref, duration=30.0, disturbance=dist,
                            sensor=sensor, seed=0)
        out[est] = ditsmc.evaluate(r, transient=20.0)
    assert np.max(out["momentum"].max_abs_error) <= 0.004
    assert out["momentum"].iafv * 10 <= out["tde"].iafv


def test_bad_estimator_options_are_named():
    model = ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)
    with pytest.raises(ValueError, match="estimator must be one of"):
        ditsmc.ADITSMC(model, estimator="kalman")
    with pytest.raises(ValueError, match="estimator_bandwidth"):
        ditsmc.ADITSMC(model, estimator="momentum", estimator_bandwidth=-1.0)
    with pytest.raises(ValueError, match="has no bandwidth"):
        ditsmc.ADITSMC(model, estimator="tde", estimator_bandwidth=10.0)
    with pytest.raises(ValueError, match="double-integrator"):
        ditsmc.ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01, include_gravity=True), linearization="fixed",
                       estimator="eso")


def test_refused_step_leaves_no_trace_in_the_estimator():
    """A step refused for overflow must not move the observer: the next steps equal a run without it."""
    model = ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)
    xr = np.array([0.0, 1.0, 0.0, 0.0])
    xs = [np.array([0.001 * k, 1.0, 0.01, -0.02]) for k in range(4)]
    for est in ("filtered-tde", "momentum", "eso"):
        a, b = ditsmc.ADITSMC(model, estimator=est), ditsmc.ADITSMC(model, estimator=est)
        ua = [a.step_reference(xs[0], xr, xr), a.step_reference(xs[1], xr, xr)]
        ub = [b.step_reference(xs[0], xr, xr)]
        with pytest.raises(ValueError):
            b.step_reference(np.array([1e200, 1.0, 0.0, 0.0]), xr, xr)
        ub.append(b.step_reference(xs[1], xr, xr))
        ua.append(a.step_reference(xs[2], xr, xr))
        ub.append(b.step_reference(xs[2], xr, xr))
        np.testing.assert_array_equal(np.array(ua), np.array(ub), err_msg=est)


def test_momentum_observer_refuses_a_bandwidth_whose_gain_rounds_to_zero():
    # omega Ts = 1e-302: 1 - exp(-omega Ts) is 0 in doubles, and I = p - r / K would divide by 0
    # (the run diverged at step 1 with a non-finite torque).  1e-10 rad/s still has a gain.
    model = ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)
    with pytest.raises(ValueError, match=r"^estimator_bandwidth = 1e-300 rad/s is too small for Ts = 0.01 s"):
        ditsmc.ADITSMC(model, estimator="momentum", estimator_bandwidth=1e-300)
    ditsmc.ADITSMC(model, estimator="momentum", estimator_bandwidth=1e-10)
