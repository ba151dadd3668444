"""The compiled closed loop for loaded arms (ditsmc.engine.arm) against the Python path.

Oracle: ``simulate(..., engine="python")``, which calls the controllers' NumPy law
(``step_reference``, term by term) and pinocchio's ``aba`` in an RK4 loop (``ditsmc.plant``).
Tolerance 1e-12 rad on the state over the whole run: the two compute the same arithmetic in
different orders (u = M (rhs / d) against ``solve(S B, rhs)``, CRBA/RNEA against pinocchio), and
in these runs rounding differences do not grow (measured 3e-14 rad over 10 s).  Runs whose
torque sits on its limit most of the time are chaotic (differences grow tenfold every 50
steps), so the saturating case is the planar arm's short recovery, not the Panda's.

The Panda and planar3 runs take 60 s of simulated time (6,000 steps, about 5 s each on the
Python path here); the other laws and options run 10 s.
"""

from __future__ import annotations

import numpy as np
import pytest

import ditsmc
from ditsmc import (
    ADITSMC,
    DITSMC,
    DSMC,
    Disturbance,
    FunctionReference,
    Scenario,
    robots,
    simulate,
    simulate_batch,
)

TOL = 1e-12
PANDA_HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
PLANAR3_HOME = np.array([1.0, -0.8, 0.6])
HOMES = {"panda": PANDA_HOME, "planar3": PLANAR3_HOME, 7: PANDA_HOME, 3: PLANAR3_HOME}
NOISE = Disturbance(torque_noise_std=0.02, position_noise_std=1e-5, velocity_noise_std=1e-4)


def sines_about(home, amp=0.3):
    w = np.linspace(0.2, 0.6, home.size)
    return FunctionReference(lambda t: (home + amp * np.sin(w * t[:, None]), amp * w * np.cos(w * t[:, None])),
                             n_joints=home.size)


@pytest.fixture(scope="module")
def arms():
    return {name: robots.load(name) for name in ("panda", "planar3")}


def both(ctrl, ref, **kw):
    fast = simulate(ctrl, ref, **kw)
    slow = simulate(ctrl, ref, engine="python", **kw)
    assert fast.config["engine"] == "compiled" and slow.config["engine"] == "python"
    return fast, slow


def assert_same_run(fast, slow, *, tol=TOL):
    assert fast.status == slow.status and fast.diverged_at == slow.diverged_at
    assert fast.x.shape == slow.x.shape
    assert np.abs(fast.x - slow.x).max() <= tol
    # torques: (S B)^-1 ~ 1e3-1e4 amplifies rounding (measured 3e-12 N*m)
    assert np.abs(fast.u - slow.u).max() <= 1e-9
    assert set(fast.internals) == set(slow.internals)
    for key in slow.internals:
        assert np.abs(fast.internals[key] - slow.internals[key]).max() <= 1e-10, key
    np.testing.assert_array_equal(fast.d, slow.d)  # the same noise streams, bit for bit
    if slow.saturation is None:
        assert fast.saturation is None
    else:
        np.testing.assert_array_equal(fast.saturation, slow.saturation)


@pytest.mark.parametrize("name", ["panda", "planar3"])
def test_default_aditsmc_60_s_with_noise_equals_the_python_path(arms, name):
    arm = arms[name]
    ctrl = ADITSMC(ditsmc.discretize(arm, 0.01))
    assert ctrl.torque_limits is not None and ctrl.d_hat0 == "gravity" and ctrl.startup_time > 0
    fast, slow = both(ctrl, sines_about(HOMES[name]), duration=60.0, disturbance=NOISE, seed=4)
    assert_same_run(fast, slow)
    assert fast.ok and np.abs(fast.e[fast.t >= 5]).max() < 0.004  # and it tracks


@pytest.mark.parametrize("make", [
    lambda arm, n: DITSMC(ditsmc.discretize(arm, 0.01), c=np.linspace(10, 25, n), lambda1=np.linspace(0.9, 1.0, n),
                          beta=np.linspace(0.02, 0.06, n)),
    lambda arm, n: DSMC(ditsmc.discretize(arm, 0.01), d_hat0="zero"),
    lambda arm, n: ADITSMC(ditsmc.discretize(arm, 0.01), zeta=np.linspace(0.05, 0.2, n), saturate=False,
                           startup_time=1.0),
], ids=["ditsmc-per-joint", "dsmc-dhat0-zero", "aditsmc-unsaturated"])
@pytest.mark.parametrize("name", ["panda", "planar3"])
def test_laws_and_options_equal_the_python_path(arms, name, make):
    arm = arms[name]
    ctrl = make(arm, arm.n_joints)
    x0 = np.concatenate([HOMES[name] + 0.05, np.zeros(arm.n_joints)])
    fast, slow = both(ctrl, sines_about(HOMES[name]), duration=10.0, disturbance=NOISE, seed=2, x0=x0,
                      on_divergence="return")
    assert_same_run(fast, slow)


@pytest.mark.parametrize("law", [DSMC, ADITSMC])
def test_fixed_linearization_equals_the_python_path(arms, law):
    """One linearization (A, B, (S B)^-1 packed) on the planar arm.  Not on the Panda: with one
    M(q*) its delay loop I - M(q*) M(q)^-1 is not contracting along these references (the runs
    lose track, and the two paths' rounding differences grow to the size of the motion)."""
    arm = arms["planar3"]
    ctrl = law(ditsmc.discretize(arm, 0.01, q_op=PLANAR3_HOME), linearization="fixed")
    x0 = np.concatenate([PLANAR3_HOME + 0.05, np.zeros(3)])
    fast, slow = both(ctrl, sines_about(PLANAR3_HOME), duration=10.0, disturbance=NOISE, seed=2, x0=x0)
    assert fast.ok
    assert_same_run(fast, slow)


def test_saturating_recovery_equals_the_python_path(arms):
    """planar3 from rest at q = 0 with the fade off: the torque limits clip (anti-windup runs)."""
    arm = arms["planar3"]
    ctrl = ADITSMC(ditsmc.discretize(arm, 0.01), startup_time=0.0)
    fast, slow = both(ctrl, sines_about(PLANAR3_HOME), duration=10.0, seed=1, x0=np.zeros(6))
    assert slow.saturation.max() > 0.002  # it did clip
    assert_same_run(fast, slow)


def test_a_heavier_plant_than_model(arms, tmp_path):
    """Model and plant differ (the planar arm's last link 20 % heavier in the plant only)."""
    from ditsmc.arms import load_arm
    text = robots.path("planar3", "urdf").read_text()
    arm = arms["planar3"]
    tree = arm.tree()
    m_last = float(tree.masses[-1])
    head, found, tail = text.rpartition(f'<mass value="{m_last!r}"/>')  # the last link's
    assert found
    heavy_text = head + f'<mass value="{1.2 * m_last!r}"/>' + tail
    assert heavy_text != text
    path = tmp_path / "heavy.urdf"
    path.write_text(heavy_text)
    heavy = load_arm(path)
    assert heavy.tree().masses[-1] == pytest.approx(1.2 * m_last)
    ctrl = ADITSMC(ditsmc.discretize(arm, 0.01))
    fast, slow = both(ctrl, sines_about(PLANAR3_HOME), duration=10.0, disturbance=NOISE, seed=3, plant=heavy)
    assert_same_run(fast, slow)
    same = simulate(ctrl, sines_about(PLANAR3_HOME), duration=10.0, disturbance=NOISE, seed=3)
    assert np.abs(same.x - fast.x).max() > 1e-6  # the plant's mass mattered


def test_divergence_is_named_and_the_samples_before_it_kept(arms):
    """A state bound the run passes: the same step and cause on both paths."""
    arm = arms["planar3"]
    ctrl = ADITSMC(ditsmc.discretize(arm, 0.01), startup_time=0.0, saturate=False)
    kw = {"duration": 5.0, "x0": np.zeros(6), "state_bound": 1.5, "on_divergence": "return"}
    fast, slow = both(ctrl, sines_about(PLANAR3_HOME), **kw)
    assert fast.status == "diverged" and fast.diverged_at == slow.diverged_at and fast.cause == slow.cause
    assert "passed the state bound 1.5" in fast.cause
    assert len(fast.t) == fast.diverged_at
    assert_same_run(fast, slow)
    with pytest.raises(ditsmc.SimulationDiverged, match=f"diverged at step {fast.diverged_at}"):
        simulate(ctrl, sines_about(PLANAR3_HOME), duration=5.0, x0=np.zeros(6), state_bound=1.5)


def test_batch_equals_single_bit_for_bit(arms):
    arm = arms["panda"]
    model = ditsmc.discretize(arm, 0.01)
    ref = sines_about(PANDA_HOME)
    scenarios = [Scenario(ADITSMC(model, zeta=0.05 + 0.05 * i), disturbance=NOISE, seed=10 + i,
                          x0=tuple(np.r_[PANDA_HOME + 0.02 * i, np.zeros(7)])) for i in range(5)]
    scenarios.append(Scenario(DITSMC(model), disturbance=NOISE, seed=99))
    batch = simulate_batch(scenarios, ref, duration=3.0, transient=1.0, keep_trajectories=True, workers=2, block_size=2)
    other = simulate_batch(scenarios[::-1], ref, duration=3.0, transient=1.0, workers=1)
    for i, sc in enumerate(scenarios):
        alone = simulate(sc.controller, ref, duration=3.0, disturbance=sc.disturbance, seed=sc.seed, x0=sc.x0)
        kept = batch.results[i]
        for key in ("x", "u", "d"):
            np.testing.assert_array_equal(getattr(kept, key), getattr(alone, key))
        for key in alone.internals:
            np.testing.assert_array_equal(kept.internals[key], alone.internals[key])
        np.testing.assert_array_equal(kept.saturation, alone.saturation)
        j = len(scenarios) - 1 - i
        assert batch.mse[i] == other.mse[j] and batch.iafv[i] == other.iafv[j]
        np.testing.assert_array_equal(batch.max_abs_error[i], other.max_abs_error[j])
        # the kernel's metric accumulators against evaluate() on the kept trajectory
        m = ditsmc.evaluate(alone, transient=1.0)
        assert batch.mse[i] == pytest.approx(m.mse, rel=1e-12)
        assert batch.iafv[i] == pytest.approx(m.iafv, rel=1e-12)
        np.testing.assert_allclose(batch.max_abs_error[i], m.max_abs_error, rtol=0, atol=0)
        np.testing.assert_allclose(batch.rms_error[i], m.rms_error, rtol=1e-12)
    assert batch.max_abs_error.shape == (6, 7)


def test_batch_refuses_mixed_arms_and_a_reference_of_another_width(arms):
    model = ditsmc.discretize(arms["panda"], 0.01)
    two = ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)
    with pytest.raises(ValueError, match=r"^scenarios\[1\] runs a 2-joint TwoLinkArm"):
        simulate_batch([Scenario(ADITSMC(model)), Scenario(ADITSMC(two))], sines_about(PANDA_HOME), duration=0.1)
    with pytest.raises(ValueError, match="^reference has 3 joints; the scenarios' arms have 7"):
        simulate_batch([Scenario(ADITSMC(model))], sines_about(PLANAR3_HOME), duration=0.1)


def test_routing(arms):
    from ditsmc.engine import compiled_route
    from ditsmc.engine.arm import arm_unsupported_reason
    model = ditsmc.discretize(arms["panda"], 0.01)
    ctrl = ADITSMC(model)
    assert compiled_route(ctrl, arms["panda"], state_bound=1e3) == ("arm", None)
    assert compiled_route(ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)), ditsmc.TwoLinkArm(),
                          state_bound=1e3) == ("two_link", None)
    # the paper's arm loaded from its URDF is a RigidBodyArm: the n-joint engine runs it
    paper = robots.load("paper")
    assert compiled_route(ADITSMC(ditsmc.discretize(paper, 0.01)), paper, state_bound=1e3) == ("arm", None)

    class Tweaked(type(arms["panda"])):
        def gravity(self, q):
            return 0 * q

    tweaked = Tweaked.__new__(Tweaked)
    tweaked.__setstate__(arms["panda"].__getstate__())
    assert "own dynamics" in arm_unsupported_reason(ctrl, tweaked)
    gravity_model = ditsmc.discretize(arms["panda"], 0.01, include_gravity=True)
    reason = arm_unsupported_reason(ADITSMC(gravity_model, d_hat0="zero"), arms["panda"])
    assert "closed form only" in reason
    with pytest.raises(ValueError, match="^engine='compiled' cannot run this: the compiled arm engine integrates"):
        simulate(ctrl, sines_about(PANDA_HOME), duration=0.1, plant=tweaked, engine="compiled")


def test_paper_arm_from_urdf_on_the_arm_engine_equals_two_link_arm():
    """The paper's arm as URDF (n-joint engine) beside TwoLinkArm (specialised engine): the same
    physics by two compiled paths, to 1e-10 rad over 20 s (the URDF's M, C, G equal TwoLinkArm's
    to 1e-12, tests/test_robots.py)."""
    paper = robots.load("paper")
    two = ditsmc.TwoLinkArm()
    ref = ditsmc.PaperReference()
    a = simulate(ADITSMC(ditsmc.discretize(paper, 0.01), zeta=100.0, d_hat0="zero", startup_time=0.0, saturate=False),
                 ref, duration=20.0, disturbance=Disturbance(torque_noise_std=0.1), seed=5)
    b = simulate(ADITSMC(ditsmc.discretize(two, 0.01)), ref, duration=20.0, disturbance=Disturbance(torque_noise_std=0.1),
                 seed=5)
    assert a.config["engine"] == b.config["engine"] == "compiled"
    assert np.abs(a.x - b.x).max() <= 1e-10


_SPLIT_PROBE = """
import json, sys
import numpy as np
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, ev): pass
    def on_end(self, ev): compiled.append(ev.data["dispatcher"].py_func.__name__)
event.register("numba:compile", Listener())
from ditsmc import ADITSMC, Disturbance, FunctionReference, discretize, robots, simulate
home = np.array([1.0, -0.8, 0.6])
w = np.linspace(0.2, 0.6, 3)
ref = FunctionReference(lambda t: (home + 0.3 * np.sin(w * t[:, None]), 0.3 * w * np.cos(w * t[:, None])), n_joints=3)
r = simulate(ADITSMC(discretize(robots.load("planar3"), 0.01)), ref, duration=1.0,
             disturbance=Disturbance(torque_noise_std=0.02), seed=3)
assert r.config["engine"] == "compiled"
np.save(sys.argv[1], r.x)
print(json.dumps({"compiled": compiled}))
"""


def test_the_arm_engine_compiled_in_two_processes_is_the_arm_engine(tmp_path):
    """A first run in a fresh process with an empty cache (NUMBA_CACHE_DIR of its own): it says
    on stderr that it compiles; a forked child compiles the plant's ABA, this process does not
    (numba's compile events) but the law and ``advance``; and the run gives the bits of the
    same run on the engine compiled the usual way (this process's)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = str(Path(ditsmc.__file__).resolve().parents[1])
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", _SPLIT_PROBE, str(tmp_path / "x.npy")], env=env,
                         capture_output=True, text=True, check=True, timeout=300)
    assert "ditsmc: compiling the arm engine (first run only" in out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])["compiled"]
    assert {"advance", "control", "kinematics"} <= set(got)
    assert "aba_x" not in got  # loaded from the child's cache entry
    assert got.count("control") == 1 and got.count("advance") == 1  # one specialization each
    home = PLANAR3_HOME
    r = simulate(ADITSMC(ditsmc.discretize(robots.load("planar3"), 0.01)), sines_about(home), duration=1.0,
                 disturbance=Disturbance(torque_noise_std=0.02), seed=3)
    np.testing.assert_array_equal(np.load(tmp_path / "x.npy"), r.x)
