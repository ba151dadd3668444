"""``Controller.step`` on an arm of n joints: the compiled law (controllers/_compiled_arm.py)
against the NumPy law (``step_reference``), the reference it is tested against.

Each case runs two closed loops side by side on the same plant (RK4 x 2 of the compiled
forward dynamics, ``ditsmc.arms._compiled``), with the same measurement noise: one driven by
``step()``, one by ``step_reference()``.  Tolerance 1e-12 rad (and rad/s) on the state over the
run: the two laws compute the same arithmetic in different orders (u = M (rhs / d) with M from
the compiled CRBA against ``solve(S B, rhs)`` with pinocchio's M, a precomputed (S B)^-1 against
a solve for the fixed linearization), so each step differs by rounding, about 1e-14 rad in the
state's next sample; the loops are contracting, so the differences do not grow (measured
below 1e-13 rad).  Torques to 1e-9 N*m and the internals to 1e-10 (the state's rounding
amplified by (S B)^-1 ~ 1e3-1e4).  The saturating cases run 1-2 s: a run whose torque sits on
its limit for long is chaotic (tests/test_arm_engine.py).
"""

from __future__ import annotations

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DITSMC, DSMC, robots
from ditsmc.arms._compiled import CompiledDynamics

PANDA_HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
PLANAR3_HOME = np.array([1.0, -0.8, 0.6])
HOMES = {"panda": PANDA_HOME, "planar3": PLANAR3_HOME}
TS = 0.01


@pytest.fixture(scope="module")
def arms():
    return {name: robots.load(name) for name in HOMES}


def reference(home: np.ndarray, n_steps: int, amp: float = 0.3) -> np.ndarray:
    t = np.arange(n_steps + 1)[:, None] * TS
    w = np.linspace(0.4, 1.2, home.size)
    return np.hstack([home + amp * np.sin(w * t), amp * w * np.cos(w * t)])


def rk4(dyn: CompiledDynamics, x: np.ndarray, u: np.ndarray, substeps: int = 2) -> np.ndarray:
    h = TS / substeps
    for _ in range(substeps):
        k1 = dyn.forward_dynamics(x, u)
        k2 = dyn.forward_dynamics(x + 0.5 * h * k1, u)
        k3 = dyn.forward_dynamics(x + 0.5 * h * k2, u)
        k4 = dyn.forward_dynamics(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def twin_loops(make, arm, home, *, n_steps, x0=None, seed=0):
    """Two closed loops, ``step()`` and ``step_reference()``; returns the largest differences
    (state, torque, internals) and how many samples clipped a torque (compiled side)."""
    fast, slow = make(), make()
    dyn = CompiledDynamics(arm)
    n = arm.n_joints
    xr = reference(home, n_steps)
    xa = xb = np.concatenate([xr[0, :n], np.zeros(n)]) if x0 is None else np.asarray(x0, float)
    noise = np.random.default_rng(seed).normal(size=(n_steps, 2 * n)) * np.r_[np.full(n, 1e-5), np.full(n, 1e-4)]
    dx = du = dint = 0.0
    clipped = 0
    for k in range(n_steps):
        ua = fast.step(xa + noise[k], xr[k], xr[k + 1])
        ub = slow.step_reference(xb + noise[k], xr[k], xr[k + 1])
        du = max(du, np.abs(ua - ub).max())
        for key in ("sigma", "s", "E", "beta_hat", "switching", "D_hat"):
            dint = max(dint, np.abs(getattr(fast.last, key) - getattr(slow.last, key)).max())
        sa, sb = fast.last.saturated, slow.last.saturated
        assert (sa is None) == (sb is None)
        if sa is not None:
            np.testing.assert_array_equal(sa, sb)
            clipped += bool(sa.any())
        xa, xb = rk4(dyn, xa, ua), rk4(dyn, xb, ub)
        dx = max(dx, np.abs(xa - xb).max())
    assert type(fast._fast).__name__ == "_ArmFastStep"  # the compiled n-joint law really ran
    assert slow._fast is None
    return dx, du, dint, clipped


def assert_equal_loops(result):
    dx, du, dint, _ = result
    assert dx <= 1e-12
    assert du <= 1e-9
    assert dint <= 1e-10


@pytest.mark.parametrize("name", ["panda", "planar3"])
@pytest.mark.parametrize("law", [DSMC, DITSMC, ADITSMC])
def test_default_laws_equal_step_reference(arms, name, law):
    """The defaults for a loaded arm: D_hat(0) from G(q0), a 3 s start-up fade (here 1 s, so
    that the run sees it end), torque limits from the file; started 0.2 rad off the reference."""
    arm, home = arms[name], HOMES[name]
    n = arm.n_joints
    x0 = np.concatenate([home + 0.2, np.zeros(n)])
    result = twin_loops(lambda: law(ditsmc.discretize(arm, TS), startup_time=1.0), arm, home, n_steps=150, x0=x0)
    assert_equal_loops(result)


def test_saturating_per_joint_gains_on_the_panda(arms):
    """Per-joint c, lambda1, lambda2 and zeta, no fade, started 0.6 rad off: the torque limits
    clip (anti-windup active) in about a third of the samples (33 of 100 measured).  Further
    off, every sample clips and the two loops part by rounding (1e-9 rad after 1 s)."""
    arm = arms["panda"]
    n = arm.n_joints
    gains = {"c": np.linspace(10.0, 30.0, n), "lambda1": np.linspace(1.0, 2.0, n),
             "lambda2": np.linspace(0.5, 1.5, n), "zeta": np.linspace(0.05, 0.15, n)}
    x0 = np.concatenate([PANDA_HOME + 0.6, np.zeros(n)])
    result = twin_loops(lambda: ADITSMC(ditsmc.discretize(arm, TS), startup_time=0.0, **gains), arm, PANDA_HOME,
                        n_steps=100, x0=x0)
    assert_equal_loops(result)
    assert result[3] >= 10


def test_fixed_linearization_and_zero_start_on_planar3(arms):
    """linearization='fixed' (A, B and (S B)^-1 from the model at q_op), D_hat(0) = 0, no fade,
    no torque limits (saturate=False)."""
    arm = arms["planar3"]
    model = ditsmc.discretize(arm, TS, q_op=PLANAR3_HOME)
    result = twin_loops(lambda: DITSMC(model, linearization="fixed", d_hat0="zero", startup_time=0.0, saturate=False),
                        arm, PLANAR3_HOME, n_steps=200)
    assert_equal_loops(result)
    assert result[3] == 0


@pytest.mark.parametrize("law", [DSMC, DITSMC, ADITSMC])
def test_literal_formulation_on_planar3(arms, law):
    """The printed scheme (e = q - q_r, E without Ts, beta unscaled, fixed linearization) on the
    same measurements (open loop: its unscaled switching makes a closed loop flip sgn(s) on
    rounding).  Torque to 1e-10 relative: (S B)^-1 = 2 M / Ts^2 ~ 1e5 amplifies rounding."""
    arm = arms["planar3"]
    model = ditsmc.discretize(arm, TS, q_op=PLANAR3_HOME)
    fast, slow = law(model, formulation="literal"), law(model, formulation="literal")
    xr = reference(PLANAR3_HOME, 100)
    x = xr[:-1] + np.random.default_rng(1).normal(size=(100, 6)) * 1e-3
    for k in range(100):
        ua, ub = fast.step(x[k], xr[k], xr[k + 1]), slow.step_reference(x[k], xr[k], xr[k + 1])
        assert np.all(np.abs(ua - ub) <= 1e-10 * (1 + np.abs(ub)))
        for key in ("sigma", "s", "E", "beta_hat", "switching", "D_hat"):
            np.testing.assert_allclose(getattr(fast.last, key), getattr(slow.last, key), rtol=1e-10, atol=1e-12)
    assert type(fast._fast).__name__ == "_ArmFastStep"


BAD = {
    "nan": lambda v: np.where(np.arange(v.size) == 1, np.nan, v),
    "inf": lambda v: np.where(np.arange(v.size) == 0, np.inf, v),
    "1e200": lambda v: np.where(np.arange(v.size) == v.size - 1, -1e200, v),
    "short": lambda v: v[:-1],
    "bools": lambda v: np.zeros(v.size, dtype=bool),
    "strings": lambda v: v.astype(str),
    "None": lambda v: None,
}


@pytest.mark.parametrize("method", ["step", "step_reference"])
def test_a_refused_step_leaves_the_panda_controller_as_it_was(arms, method):
    """Oracle: a twin that never saw the refused calls.  Every bad value in every argument is
    refused naming the argument, at the first call (before D_hat(0) from gravity and the fade's
    offset exist) and mid-episode; the next good call equals the twin's bit for bit (torque and
    internals, the saturation flags included)."""
    arm = arms["panda"]
    model = ditsmc.discretize(arm, TS)
    probed, twin = ADITSMC(model, startup_time=1.0), ADITSMC(model, startup_time=1.0)
    xr = reference(PANDA_HOME, 6)
    x0 = np.concatenate([PANDA_HOME + 0.3, np.zeros(7)])
    for k in range(6):
        good = [x0 + 0.01 * k, xr[k], xr[k + 1]]
        if k in (0, 3):
            for i, name in enumerate(("x", "xr", "xr_next")):
                for bad in BAD.values():
                    args = list(good)
                    args[i] = bad(good[i])
                    with pytest.raises(ValueError, match=rf"^{name} (must|=)"):
                        getattr(probed, method)(*args)
            if k == 0:
                assert probed.last is None
        np.testing.assert_array_equal(getattr(probed, method)(*good), getattr(twin, method)(*good))
        for key in ("sigma", "s", "E", "beta_hat", "switching", "D_hat", "saturated"):
            np.testing.assert_array_equal(getattr(probed.last, key), getattr(twin.last, key))
    assert probed.last.saturated.any()  # the limits were active in the probed episode
    if method == "step":
        assert type(probed._fast).__name__ == "_ArmFastStep"


@pytest.mark.parametrize("method", ["step", "step_reference"])
def test_a_step_whose_law_overflows_is_refused_and_rolled_back(arms, method):
    """Ts = 1e-157 s: (S B)^-1 = M / (c Ts^2/2 + Ts) ~ 1e157, so x_r = -1e150, x_r(k+1) = +1e150
    (within the measurement limit) give an infinite torque: refused naming xr, and the episode
    goes on exactly as the twin's."""
    arm = arms["planar3"]
    tiny = ditsmc.discretize(arm, 1e-157)
    probed, twin = ADITSMC(tiny, saturate=False), ADITSMC(tiny, saturate=False)  # the fade on (3 s)
    huge = np.full(6, 1e150)
    xr = np.concatenate([PLANAR3_HOME, np.zeros(3)])
    for k in range(4):
        good = [xr + 1e-3 * k, xr, xr]
        if k in (0, 2):
            with pytest.raises(ValueError, match=r"^xr = \[.*\] makes the control law overflow"):
                getattr(probed, method)(good[0], -huge, huge)
        np.testing.assert_array_equal(getattr(probed, method)(*good), getattr(twin, method)(*good))
        np.testing.assert_array_equal(probed.last.D_hat, twin.last.D_hat)


def test_which_controllers_step_compiled(arms):
    """The compiled n-joint step runs exactly where the arm engine could run the controller
    (``engine.arm.arm_unsupported_reason`` with the model arm as plant); the others run NumPy.
    ``reset()`` starts over, on the compiled path again."""
    from ditsmc.engine.arm import arm_unsupported_reason

    class Tweaked(ADITSMC):  # a subclass that may change the law: NumPy
        def _target(self, sigma):
            return super()._target(sigma)

    arm = arms["planar3"]
    model = ditsmc.discretize(arm, TS)
    cases = {
        "default": ADITSMC(model),
        "momentum": ADITSMC(model, estimator="momentum"),
        "gravity model": ADITSMC(ditsmc.discretize(arm, TS, include_gravity=True), d_hat0="zero"),
        "subclass": Tweaked(model),
    }
    x = np.concatenate([PLANAR3_HOME, np.zeros(3)])
    for name, ctrl in cases.items():
        ctrl.step(x, x, x)
        expected = name == "default"
        assert (type(ctrl._fast).__name__ == "_ArmFastStep") == expected, name
        assert (arm_unsupported_reason(ctrl, arm) is None) == expected, name
    ctrl = cases["default"]
    before = ctrl.last
    ctrl.reset()
    assert ctrl.last is None
    np.testing.assert_array_equal(ctrl.step(x, x, x), ADITSMC(model).step(x, x, x))
    np.testing.assert_array_equal(ctrl.last.D_hat, before.D_hat)


def test_step_and_step_reference_refuse_with_the_same_words(arms):
    """The compiled step's refusals are the NumPy law's, word for word (bad entries, shapes and
    types; the overflow of the law's arithmetic)."""
    model = ditsmc.discretize(arms["planar3"], TS)
    x = np.concatenate([PLANAR3_HOME, np.zeros(3)])
    for i in range(3):
        for bad in BAD.values():
            words = []
            for method in ("step", "step_reference"):
                args = [x, x, x]
                args[i] = bad(x)
                with pytest.raises(ValueError) as info:
                    getattr(ADITSMC(model), method)(*args)
                words.append(str(info.value))
            assert words[0] == words[1]
    tiny = ditsmc.discretize(arms["planar3"], 1e-157)
    huge = np.full(6, 1e150)
    words = []
    for method in ("step", "step_reference"):
        with pytest.raises(ValueError) as info:
            getattr(ADITSMC(tiny, saturate=False), method)(x, -huge, huge)
        words.append(str(info.value))
    assert words[0] == words[1]


def test_read_only_measurements_do_not_compile_the_step_again(arms):
    """numba types a read-only array apart from a writable one: passing one straight through
    would compile the whole n-joint step a second time (about 8 s, with no notice).  The step
    copies it instead, so the dispatcher keeps the one signature and the torque is the same."""
    from ditsmc.controllers import _compiled_arm

    model = ditsmc.discretize(arms["planar3"], TS)
    x = np.concatenate([PLANAR3_HOME, np.zeros(3)])
    u = ADITSMC(model).step(x, x, x)
    signatures = list(_compiled_arm.contract_step.signatures)
    frozen = x.copy()
    frozen.setflags(write=False)
    np.testing.assert_array_equal(ADITSMC(model).step(frozen, frozen, frozen), u)
    assert list(_compiled_arm.contract_step.signatures) == signatures
    assert all(s[0].mutable for s in signatures)
