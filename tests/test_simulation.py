"""The closed loop: accuracy against a tight integrator, the paper's claims, divergence, saving."""

import re

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DITSMC, DSMC, Disturbance, SimulationDiverged, evaluate, simulate
from ditsmc.paper import PAPER_TORQUE_NOISE_STD

NOISE = Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD)


@pytest.mark.parametrize("reference", [ditsmc.PaperReference(), ditsmc.ComplexReference()])
def test_rk4_matches_a_tight_solve_ivp_integration(model, reference):
    """RK4 closed loops against DOP853 at 1e-12 per sample over 10 s with noise.  Measured:
    2 substeps (default) 3e-12 rad, 1 substep 5e-11 rad; asserted at 3x those (the DOP853
    reference itself is good to about 1e-12)."""
    kw = dict(duration=10.0, disturbance=NOISE, seed=3)
    tight = simulate(ADITSMC(model), reference, integrator="dop853", **kw)
    rk4 = simulate(ADITSMC(model), reference, **kw)
    assert np.abs(rk4.q - tight.q).max() < 1e-11
    assert np.abs(rk4.qd - tight.qd).max() < 3e-10
    one = simulate(ADITSMC(model), reference, substeps=1, **kw)
    assert np.abs(one.q - tight.q).max() < 1.5e-10


def test_headline_paper_reference(model):
    """Paper's claim: ADITSMC keeps |e| <= 0.004 rad per joint after the first 20 s of 500 s,
    with white torque noise (the calibrated level), on the nonlinear plant."""
    res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=500.0, disturbance=NOISE, seed=0)
    m = evaluate(res, transient=20.0)
    assert res.ok and res.t[-1] == pytest.approx(499.99)
    assert np.all(m.max_abs_error <= 0.004), m.max_abs_error


def test_complex_reference_holds(model):
    """Figures 11-12: the same default ADITSMC on 3 sin(0.035 t) + 2 cos(0.087 t), 500 s."""
    res = simulate(ADITSMC(model), ditsmc.ComplexReference(), duration=500.0, disturbance=NOISE, seed=0)
    m = evaluate(res, transient=20.0)
    assert res.ok
    assert np.all(m.max_abs_error <= 0.004), m.max_abs_error
    # q2 really sweeps every angle on this reference (the reason it is hard):
    assert np.ptp(res.q[:, 1]) > 2 * np.pi


@pytest.mark.parametrize("law, step", [(DSMC, 17), (DITSMC, 6), (ADITSMC, 12)])
def test_literal_variants_are_reported_as_diverging(model, law, step):
    """The printed scheme (y = q) on the nonlinear arm stops with a named step and cause, and
    the samples before it stay available and finite (no NaN metrics).

    The stop step is pinned exactly: the state jumps across the bound 1000, max |x| going
    476 -> 3.1e10 (DSMC), 197 -> 1.5e3 (DITSMC), 832 -> 6e57 (ADITSMC) in its last step, so a
    rounding difference between platforms (relative 1e-12, see ``test_engine.py``) cannot
    move it."""
    with pytest.raises(SimulationDiverged) as info:
        simulate(law(model, formulation="literal"), ditsmc.PaperReference(), duration=20.0,
                 disturbance=NOISE, seed=0)
    err = info.value
    assert err.step == step
    assert np.abs(err.result.x).max() < 0.9 * 1e3  # the last sample kept is well inside the bound
    assert law.__name__ in str(err) and f"step {err.step}" in str(err)
    part = err.result
    assert part.status == "diverged" and part.diverged_at == err.step
    assert len(part.t) == err.step and np.all(np.isfinite(part.x)) and np.all(np.isfinite(part.u))
    m = evaluate(part, transient=0.0)
    assert np.isfinite(m.mse) and np.isfinite(m.iafv)


def test_divergence_can_return_instead(model):
    res = simulate(DSMC(model, formulation="literal"), ditsmc.PaperReference(), duration=5.0,
                   on_divergence="return")
    assert res.status == "diverged" and res.cause and len(res.t) == res.diverged_at


def test_same_seed_same_result_bit_for_bit(model):
    kw = dict(duration=5.0, disturbance=Disturbance(torque_noise_std=0.05, velocity_noise_std=1e-3), seed=7)
    a = simulate(ADITSMC(model), ditsmc.PaperReference(), **kw)
    b = simulate(ADITSMC(model), ditsmc.PaperReference(), **kw)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)
    c = simulate(ADITSMC(model), ditsmc.PaperReference(), **{**kw, "seed": 8})
    assert not np.array_equal(a.u, c.u)


def test_torque_noise_stream_does_not_depend_on_measurement_noise():
    a = Disturbance(torque_noise_std=0.1).sample(n_steps=100, n_joints=2, Ts=0.01, seed=3)
    b = Disturbance(torque_noise_std=0.1, position_noise_std=1e-3).sample(n_steps=100, n_joints=2, Ts=0.01, seed=3)
    np.testing.assert_array_equal(a.d, b.d)
    assert np.all(a.noise == 0) and np.std(b.noise[:, :2]) == pytest.approx(1e-3, rel=0.2)


def test_step_load_starts_at_its_time():
    s = Disturbance(load=(5.0, -1.0), load_time=0.5).sample(n_steps=100, n_joints=2, Ts=0.01, seed=0)
    assert np.all(s.d[:50] == 0) and np.all(s.d[50:] == [5.0, -1.0])


def test_payload_mismatch_and_step_load_are_rejected_by_the_delay_estimate(model):
    """A 2 kg payload the model does not know, plus a 10 N*m step load at 5 s: the corrected
    ADITSMC absorbs both through the delay estimate.  Measured: 9e-4 rad just after the step,
    5e-5 rad from 10 s on; asserted 2e-3 and 2e-4."""
    plant = ditsmc.TwoLinkArm().with_payload(2.0, distance=1.0)
    res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=30.0, plant=plant,
                   disturbance=Disturbance(torque_noise_std=0.05, load=10.0, load_time=5.0))
    assert res.config["plant"]["q01"] > ditsmc.TwoLinkArm().q01
    assert np.abs(res.e[500:1000]).max() < 2e-3
    assert np.abs(res.e[1000:]).max() < 2e-4


def test_measurement_noise_enters_only_what_the_controller_sees(model):
    res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=10.0,
                   disturbance=Disturbance(position_noise_std=1e-5, velocity_noise_std=1e-4))
    assert res.ok and np.all(res.d == 0)
    assert np.abs(res.e[500:]).max() < 1e-3  # after the start-up transient (5 s)


def test_user_references(model):
    ref_fn = ditsmc.FunctionReference(lambda t: np.stack([0.1 * np.sin(t), 1 + 0.0 * t], axis=-1))
    t = np.linspace(0, 12, 1201)
    ref_s = ditsmc.SampledReference(t, np.stack([0.1 * np.sin(t), np.ones_like(t)], axis=-1))
    a = simulate(ADITSMC(model), ref_fn, duration=10.0)
    b = simulate(ADITSMC(model), ref_s, duration=10.0)
    np.testing.assert_allclose(a.xr[:, 0], 0.1 * np.sin(a.t), atol=1e-12)
    np.testing.assert_allclose(a.xr[:, 2], 0.1 * np.cos(a.t), atol=1e-8)
    assert np.abs(a.e[500:]).max() < 1e-3 and np.abs(b.e[500:]).max() < 1e-3
    with pytest.raises(ValueError, match="reference sampled on"):
        simulate(ADITSMC(model), ref_s, duration=20.0)


def test_save_and_load(model, tmp_path):
    res = simulate(DITSMC(model), ditsmc.PaperReference(), duration=2.0, disturbance=NOISE, seed=5)
    back = ditsmc.SimulationResult.load(res.save(tmp_path / "run.npz"))
    np.testing.assert_array_equal(back.x, res.x)
    np.testing.assert_array_equal(back.internals["D_hat"], res.internals["D_hat"])
    assert back.config["controller"]["controller"] == "DITSMC" and back.seed == 5
    csv = res.save(tmp_path / "run.csv")
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("# {") and lines[1].startswith("t,q1,q2,qd1,qd2,")
    data = np.loadtxt(csv, delimiter=",", skiprows=2)
    np.testing.assert_array_equal(data[:, 1:5], res.x)  # %.17g round-trips exactly
    assert not list(tmp_path.glob(".*.tmp"))
    with pytest.raises(ValueError, match="path"):
        res.save(tmp_path / "run.txt")


@pytest.mark.parametrize(
    "kw, name",
    [({"duration": 0}, "duration"), ({"duration": float("nan")}, "duration"), ({"seed": -1}, "seed"),
     ({"x0": [0, 1]}, "x0"), ({"substeps": 0}, "substeps"), ({"state_bound": -1}, "state_bound"),
     ({"on_divergence": "ignore"}, "on_divergence"), ({"integrator": "euler"}, "integrator"),
     ({"seed": True}, "seed"), ({"plant": "x"}, "plant"), ({"disturbance": 0.1}, "disturbance"),
     ({"integrator": "dop853", "substeps": 2}, "substeps"),
     ({"duration": "5"}, "^duration must be a real number, not a string"),
     ({"duration": True}, "^duration must be a real number, not a bool"),
     ({"state_bound": "1e3"}, "^state_bound must be a real number, not a string")],
)
def test_bad_simulation_arguments_name_themselves(model, kw, name):
    with pytest.raises(ValueError, match=name):
        simulate(ADITSMC(model), ditsmc.PaperReference(), **{"duration": 1.0, **kw})


def test_absurd_substeps_are_refused_not_run(model):
    """substeps = 10**9 would take hours for one 0.01 s sample: refused before anything runs."""
    with pytest.raises(ValueError, match=r"^substeps = 1,000,000,000 is more than 10,000 RK4 steps per sample"):
        simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.01, substeps=10**9)
    assert simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.01, substeps=10_000).ok


def test_bad_disturbances_name_themselves():
    with pytest.raises(ValueError, match="torque_noise_std"):
        Disturbance(torque_noise_std=-1)
    with pytest.raises(ValueError, match="load_time"):
        Disturbance(load_time=float("inf"))
    with pytest.raises(ValueError, match="velocity_noise_std"):
        Disturbance(velocity_noise_std=(0.1, 0.1, 0.1)).sample(n_steps=3, n_joints=2, Ts=0.01, seed=0)


def test_saved_files_get_ordinary_permissions(model, tmp_path):
    """atomic_write's temporary file is private (0600); the final file is 0666 less the umask."""
    import os

    mask = os.umask(0o022)
    os.umask(mask)
    res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.1)
    path = res.save(tmp_path / "run.npz")
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask


def test_a_controller_must_return_n_torques():
    class Scalar(ditsmc.Controller):
        n_joints, Ts = 2, 0.01

        def reset(self):
            pass

        def step(self, x, xr, xr_next):
            return 1.0

    with pytest.raises(ValueError, match=r"returned shape \(\)"):
        simulate(Scalar(), ditsmc.PaperReference(), duration=0.1, plant=ditsmc.TwoLinkArm())


def test_a_run_that_stops_at_step_0_is_kept_and_named(model, tmp_path):
    """A switching gain near the float limit (as printed, not in units of Ts^2): the first torque
    is not finite; nothing to score, but saving works.  (This used x0 = 1e308, now refused.)"""
    for engine in ("compiled", "python"):
        with np.errstate(all="ignore"):
            res = simulate(ditsmc.DSMC(model, beta=1e308, beta_scaling="none"), ditsmc.PaperReference(),
                           duration=1.0, on_divergence="return", engine=engine, state_bound=1e5)
        assert res.status == "diverged" and res.diverged_at in (0, 1) and len(res.t) == res.diverged_at
        assert all(v.shape[0] == len(res.t) and v.ndim == 2 for v in res.internals.values()), engine
    assert res.diverged_at == 0 and res.cause == "torque u(k) is not finite"
    m = evaluate(res)  # nothing kept: every score NaN, and the metrics say why
    assert np.isnan([m.mse, m.iafv, *m.max_abs_error, *m.rms_error]).all()
    assert (m.status, m.n_samples) == ("diverged", 0)
    res.save(tmp_path / "empty.csv")
    with pytest.raises(ValueError, match="^x0 must be finite"):
        simulate(ADITSMC(model), ditsmc.PaperReference(), duration=1.0, x0=[np.nan, 0, 0, 0])


@pytest.mark.parametrize("x0, says", [
    ([1e308, 0, 0, 0], "x0 has q1 = 1e+308 rad, outside state_bound 1000"),
    ([0, 0, 0, -1000.5], "x0 has qd2 = -1000.5 rad/s, outside state_bound 1000"),
])
def test_an_initial_state_outside_the_state_bound_is_refused(model, x0, says):
    """It ran and stopped at its first step ("torque u(k) is not finite" for 1e308); simulate and
    simulate_batch now refuse it by name, before anything runs; the bound itself is accepted."""
    ctrl = ADITSMC(model)
    with pytest.raises(ValueError, match="^" + re.escape(says) + r" \(the run would stop as diverged"):
        simulate(ctrl, ditsmc.PaperReference(), duration=0.05, x0=x0)
    with pytest.raises(ValueError, match="^scenarios\\[0\\]." + re.escape(says)):
        ditsmc.simulate_batch([ditsmc.Scenario(ctrl, x0=tuple(x0))], ditsmc.PaperReference(), duration=0.05,
                              transient=0.0)
    res = simulate(ctrl, ditsmc.PaperReference(), duration=0.05, x0=[0, 0, 0, 1000.0], on_divergence="return")
    assert len(res.t) >= 1


def test_a_reference_beyond_the_angle_bound_is_refused(model):
    """A reference of 1e300 rad was sampled and tracked (sin of an angle whose ulp is 1e284 rad)."""
    ref = ditsmc.FunctionReference(lambda t: (np.column_stack([1e300 + 0 * t, 0 * t]), np.zeros((t.size, 2))),
                                   n_joints=2)
    with pytest.raises(ValueError, match=r"^reference q1 = 1e\+300 rad at t = 0 s \(sample 0\) is beyond \+-100000 rad"):
        simulate(ADITSMC(model), ref, duration=0.05)
    fast = ditsmc.FunctionReference(lambda t: (np.zeros((t.size, 2)), np.column_stack([0 * t, 3e5 * (t > 0.02)])),
                                    n_joints=2)
    with pytest.raises(ValueError, match=r"^reference qd2 = 300000 rad/s at t = 0.03 s \(sample 3\) is beyond"):
        ditsmc.references.sample(fast, 0.01, 5, n_joints=2)


def test_config_summarises_without_copying(model):
    """The config holds plain values; a reference built on an object with a lock (not
    deep-copyable) and a long sampled reference are summarised, not copied."""
    import threading

    class Source:
        def __init__(self):
            self.lock = threading.Lock()

        def ref(self, t):
            return np.stack([0.1 * np.sin(t), 1 + 0 * t], axis=-1)

    res = simulate(ADITSMC(model), ditsmc.FunctionReference(Source().ref), duration=0.5)
    assert res.config["reference"]["fn"].endswith("Source.ref")
    t = np.linspace(0, 2, 2001)
    sampled = ditsmc.SampledReference(t, np.stack([0 * t, 1 + 0 * t], axis=-1))
    res = simulate(ADITSMC(model), sampled, duration=1.0)
    assert res.config["reference"]["t"] == {"array": [2001], "dtype": "float64"}


# ---------------------------------------------------------------------- the Python engine's loop
class ConstantTorque(ditsmc.Controller):
    """Applies a fixed torque whatever it measures, and records what it was shown."""

    n_joints, Ts = 2, 0.01

    def __init__(self, u):
        self.u = np.asarray(u, float)
        self.seen = []

    def reset(self):
        self.seen = []

    def step(self, x, xr, xr_next):
        self.seen.append(np.array(x, dtype=float))
        return self.u


class UnitMass:
    """Two decoupled unit inertias without gravity, qdd = tau: the state under a constant
    torque from rest is qd(k Ts) = tau k Ts, q = tau (k Ts)^2 / 2, which RK4 integrates
    exactly (a polynomial of degree 2), so the sample at which |x| passes a bound is known."""

    n_joints = 2
    joint_names = ("j1", "j2")
    torque_limits = position_limits = None
    damping = friction = armature = np.zeros(2)

    def mass_matrix(self, q):
        return np.eye(2)

    def coriolis_matrix(self, q, qd):
        return np.zeros((2, 2))

    def gravity(self, q):
        return np.zeros(2)

    def forward_dynamics(self, x, tau):
        return np.concatenate([x[2:], tau])

    def dynamics_jacobian(self, x, tau, *, include_gravity=True):
        return np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 4))]]), np.vstack([np.zeros((2, 2)), np.eye(2)])


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_python_engine_stops_at_the_first_sample_past_the_bound_either_way(sign):
    """tau = +-3000 N*m on joint 1 of :class:`UnitMass` from rest: |qd1(k)| = 30 k rad/s passes
    the bound 1000 first at k = 34 (990 at k = 33; |q1| is then 173 rad), whether the state runs
    to +inf or to -inf.  The run stops at step 34 exactly and keeps samples 0..33."""
    ctrl = ConstantTorque([sign * 3000.0, 0.0])
    res = simulate(ctrl, ditsmc.PaperReference(), plant=UnitMass(), duration=2.0, x0=np.zeros(4),
                   state_bound=1000.0, on_divergence="return", engine="python")
    assert res.config["engine"] == "python"
    assert res.status == "diverged" and res.diverged_at == 34 and len(res.t) == 34
    assert res.cause == "|qd1| = 1.02e+03 passed the state bound 1000"
    np.testing.assert_allclose(res.x[:, 2], sign * 30.0 * np.arange(34), rtol=1e-12)
    np.testing.assert_allclose(res.x[:, 0], sign * 1500.0 * (0.01 * np.arange(34)) ** 2, rtol=1e-12, atol=1e-12)
    with pytest.raises(SimulationDiverged, match=r"diverged at step 34 \(t = 0.34 s\)"):
        simulate(ConstantTorque([sign * 3000.0, 0.0]), ditsmc.PaperReference(), plant=UnitMass(),
                 duration=2.0, x0=np.zeros(4), state_bound=1000.0, engine="python")


def test_measurement_noise_reaches_the_controller_in_the_python_engine():
    """The controller sees x(k) + n(k) with n(k) the noise Disturbance.sample draws for the
    seed; the plant does not: a controller that ignores its input leaves the same trajectory,
    bit for bit, with and without measurement noise."""
    noisy = Disturbance(position_noise_std=(1e-3, 2e-3), velocity_noise_std=(3e-2, 4e-2))
    kw = {"plant": ditsmc.TwoLinkArm(), "duration": 0.5, "seed": 4, "engine": "python"}
    a = ConstantTorque([100.0, 40.0])
    res = simulate(a, ditsmc.PaperReference(), disturbance=noisy, **kw)
    b = ConstantTorque([100.0, 40.0])
    clean = simulate(b, ditsmc.PaperReference(), **kw)
    np.testing.assert_array_equal(res.x, clean.x)
    n = noisy.sample(n_steps=50, n_joints=2, Ts=0.01, seed=4).noise
    assert np.all(n != 0)  # its level is checked in test_disturbances.py
    np.testing.assert_array_equal(np.array(a.seen), res.x + n)
    np.testing.assert_array_equal(np.array(b.seen), clean.x)


@pytest.mark.parametrize("engine", ["compiled", "python"])
@pytest.mark.parametrize("reference", [ditsmc.PaperReference(), ditsmc.ComplexReference()])
def test_a_run_starts_at_rest_at_the_references_first_angles(model, engine, reference):
    """x(0) = [q_r(0), 0] by default (§4.2 gives only the initial positions): (0, 1) rad for
    the paper's reference, (2, 2) for the complex one, velocities 0 although qd_r(0) is
    (0.008 pi, 0) and (0.105, 0.105) rad/s."""
    res = simulate(ADITSMC(model), reference, duration=0.05, engine=engine)
    q0 = [0.0, 1.0] if isinstance(reference, ditsmc.PaperReference) else [2.0, 2.0]
    np.testing.assert_array_equal(res.x[0], [*q0, 0.0, 0.0])
    assert np.abs(res.xr[0, 2:]).max() > 0.02  # so starting "on the reference" would differ
    np.testing.assert_array_equal(res.config["x0"], [*q0, 0.0, 0.0])


def test_huge_torque_noise_is_blamed_and_not_scored_as_perfect(model):
    """Torque noise of 1e300 N*m: the state overflows over the first sample.  The cause names
    the disturbance with the very d(0) that Disturbance.sample draws for that seed (the
    oracle), not the controller's torque; the one kept sample scores NaN, not MSE = 0."""
    dist = Disturbance(torque_noise_std=1e300)
    d0 = dist.sample(n_steps=1, n_joints=2, Ts=0.01, seed=4).d[0]
    causes = []
    for engine in ("compiled", "python"):
        with np.errstate(all="ignore"):
            res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=1.0, disturbance=dist, seed=4,
                           on_divergence="return", engine=engine)
        assert (res.status, res.diverged_at, len(res.t)) == ("diverged", 1, 1)
        causes.append(res.cause)
        m = evaluate(res, transient=0.0)
        assert np.isnan(m.mse) and np.isnan(m.iafv) and m.n_samples == 1 and "DIVERGED" in str(m)
    with np.errstate(all="ignore"):
        batch = ditsmc.simulate_batch([ditsmc.Scenario(ADITSMC(model), disturbance=dist, seed=4)],
                                      ditsmc.PaperReference(), duration=1.0, transient=0.0)
    causes.append(batch.cause[0])
    assert causes[0] == causes[1] == causes[2]
    assert causes[0].startswith(f"state is not finite after the torque disturbance d(k) = {d0} N*m")
    assert np.isnan(batch.mse[0]) and np.isnan(batch.iafv[0])
    assert batch.rows()[0]["n_samples"] == 1 and batch.metrics(0).status == "diverged"
    with pytest.raises(ValueError, match="torque_noise_std must be finite"):
        Disturbance(torque_noise_std=float("inf"))


def test_a_torque_that_overflows_the_state_is_blamed(model):
    """No disturbance, a start at 1e4 rad/s: the controller's own torque blows the state up."""
    for engine in ("compiled", "python"):
        with np.errstate(all="ignore"):
            res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=1.0, x0=[0, 1, 0, 1e4],
                           on_divergence="return", engine=engine, state_bound=1e5)
        assert res.diverged_at == 1 and res.cause.startswith("state is not finite after torque [")
        assert "disturbance" not in res.cause, engine


def test_a_load_that_throws_the_arm_past_the_bound_is_blamed(model):
    """A 2e6 N*m step load from t = 0: over the first sample |qd2| passes the bound, and the
    load, 1e5 times the controller's 15.8 N*m, is named with the value it had."""
    dist = Disturbance(load=(2e6, 0.0))
    for engine in ("compiled", "python"):
        res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=1.0, disturbance=dist,
                       on_divergence="return", engine=engine)
        assert res.diverged_at == 1 and "passed the state bound 1000 after the torque disturbance d(k) = " \
            f"{np.array([2e6, 0.0])} N*m" in res.cause, engine


@pytest.mark.parametrize("engine, N", [("compiled", 50_000), ("python", 300)])
def test_the_memory_estimate_of_simulate_holds_to_a_measurement(model, engine, N):
    """tracemalloc around a run: the per-step figure simulate checks against the machine is
    at or above the measured peak, and within 10 % of it."""
    import gc
    import tracemalloc

    from ditsmc.simulation import BYTES_PER_STEP

    simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.1, engine=engine)  # warm
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        simulate(ADITSMC(model), ditsmc.PaperReference(), duration=N * 0.01, engine=engine, disturbance=NOISE)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert peak <= BYTES_PER_STEP[engine] * N <= 1.10 * peak, (peak / N, engine)


def test_a_run_too_long_for_the_machine_is_refused_before_it_runs(model, monkeypatch):
    from ditsmc import _memory

    for duration, steps, need in ((1e9, "100,000,000,000", "23.5 TB"), (1e300, "1e+302", "2.35e+304 B")):
        with pytest.raises(ValueError, match=re.escape(f"duration={duration:g} s ({steps} steps of Ts=0.01 s, "
                                                       f"compiled engine) needs about {need} of memory, and ")):
            simulate(ADITSMC(model), ditsmc.PaperReference(), duration=duration)
    monkeypatch.setattr(_memory, "available_bytes", lambda: (10**6, "a test's figure"))
    with pytest.raises(ValueError, match=r"\(10,000 steps .*python engine\) needs about 12 MB of memory, and 1 MB"):
        simulate(ADITSMC(model), ditsmc.PaperReference(), duration=100.0, engine="python")
    assert len(simulate(ADITSMC(model), ditsmc.PaperReference(), duration=40.0).t) == 4000  # 0.96 MB fits


@pytest.mark.parametrize("disturbance", [ditsmc.Disturbance(position_noise_std=1e300),
                                         ditsmc.Disturbance(torque_noise_std=1e300)],
                         ids=["1e300 measurement noise", "1e300 torque noise"])
def test_a_run_driven_off_the_floats_stops_as_diverged_on_every_engine(model, disturbance):
    """step() now refuses a non-finite measurement and the arm's dynamics an overflowing state
    (issue 8 §1); inside a simulation both still mean 'the run diverged here', reported with the
    step and kept, on the compiled engine, the Python one, and the Python one with a plant that
    integrates through forward_dynamics (a subclass) -- never a ValueError out of simulate."""
    class Heavier(ditsmc.TwoLinkArm):
        def gravity(self, q):
            return 1.1 * super().gravity(q)

    runs = {}
    with np.errstate(all="ignore"):
        for label, kw in (("compiled", {"engine": "compiled"}), ("python", {"engine": "python"}),
                          ("python, subclass plant", {"engine": "python", "plant": Heavier()})):
            runs[label] = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=1.0, seed=1,
                                   disturbance=disturbance, on_divergence="return", **kw)
    for label, res in runs.items():
        assert res.status == "diverged", label
        assert len(res.t) == res.diverged_at, label
    assert runs["python"].diverged_at == runs["compiled"].diverged_at
    assert runs["python"].cause == runs["compiled"].cause
