"""Controllers on any Arm with n joints: per-joint gains, torque limits with anti-windup,
D_hat(0), shapes and errors (issue 9 §3)."""

from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DITSMC, DSMC, FunctionReference, simulate


@dataclass(frozen=True)
class ConstantInertiaArm:
    """M q'' + G(q) = tau with a constant SPD M and G_i = g_i sin(q_i): a small n-joint Arm
    whose dynamics are exact closed forms (C = 0)."""

    M: np.ndarray
    g: np.ndarray
    torque_limits: np.ndarray | None = None

    @property
    def n_joints(self) -> int:
        return len(self.g)

    @property
    def joint_names(self):
        return tuple(f"j{i + 1}" for i in range(self.n_joints))

    position_limits = None

    @property
    def damping(self):
        return np.zeros(self.n_joints)

    friction = armature = damping

    def mass_matrix(self, q):
        return np.array(self.M, float)

    def coriolis_matrix(self, q, qd):
        return np.zeros((self.n_joints, self.n_joints))

    def gravity(self, q):
        return self.g * np.sin(q)

    def forward_dynamics(self, x, tau):
        n = self.n_joints
        return np.concatenate([x[n:], np.linalg.solve(self.M, tau - self.gravity(x[:n]))])

    def dynamics_jacobian(self, x, tau, *, include_gravity=True):
        n = self.n_joints
        minv = np.linalg.inv(self.M)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        if include_gravity:
            A[n:, :n] = -minv @ np.diag(self.g * np.cos(x[:n]))
        return A, np.vstack([np.zeros((n, n)), minv])


def diag_arm(inertias, g, limits=None):
    return ConstantInertiaArm(np.diag(inertias), np.asarray(g, float),
                              None if limits is None else np.asarray(limits, float))


def sines(n, amp=0.3):
    w = np.linspace(0.2, 0.6, n)
    return FunctionReference(lambda t: (amp * np.sin(w * t[:, None]), amp * w * np.cos(w * t[:, None])), n_joints=n)


@pytest.mark.parametrize("law, gains", [
    (ADITSMC, dict(c=[10.0, 20.0, 30.0], lambda1=[0.9, 1.0, 0.975], lambda2=[1.2, 1.0, 1.135], zeta=[0.1, 1.0, 100.0])),
    (DITSMC, dict(c=[10.0, 20.0, 30.0], lambda1=[0.9, 1.0, 0.975], lambda2=[1.2, 1.0, 1.135], beta=[0.05, 0.1, 0.5])),
    (DSMC, dict(c=[10.0, 20.0, 30.0], beta=[0.05, 0.1, 0.5])),
])
def test_per_joint_gains_on_a_decoupled_arm_equal_one_joint_runs(law, gains):
    """Invariant: on a diagonal-M arm the joints do not interact, so a 3-joint run with gains
    per joint equals three 1-joint runs with joint i's scalar gains -- bit for bit up to
    rounding (1e-12 rad), which catches any gain applied to the wrong joint."""
    inertias, g = [2.0, 1.0, 0.5], [5.0, 3.0, 1.0]
    ref = sines(3)
    kw = dict(duration=5.0, disturbance=ditsmc.Disturbance(load=[0.5, -0.3, 0.2], load_time=1.0), seed=1,
              x0=np.array([0.1, -0.2, 0.3, 0.0, 0.0, 0.0]))
    full = simulate(law(ditsmc.discretize(diag_arm(inertias, g), 0.01), **gains), ref, **kw)
    assert full.ok and full.u.shape == (500, 3) and full.x.shape == (500, 6)
    for i in range(3):
        one = law(ditsmc.discretize(diag_arm([inertias[i]], [g[i]]), 0.01), **{k: v[i] for k, v in gains.items()})
        w = np.linspace(0.2, 0.6, 3)[i]
        ref_i = FunctionReference(lambda t, w=w: (0.3 * np.sin(w * t[:, None]), 0.3 * w * np.cos(w * t[:, None])),
                                  n_joints=1)
        noise = ditsmc.Disturbance(load=[0.5, -0.3, 0.2][i], load_time=1.0)
        r = simulate(one, ref_i, duration=5.0, disturbance=noise, seed=1, x0=kw["x0"][[i, i + 3]])
        assert np.abs(r.q[:, 0] - full.q[:, i]).max() < 1e-12, i


def test_per_joint_gains_equal_to_the_scalars_match_the_compiled_path(model):
    """Per-joint gains run the NumPy law; equal per-joint values give the compiled scalar run
    (to the engines' 1e-10 rad agreement)."""
    ref = ditsmc.PaperReference()
    fast = simulate(ADITSMC(model), ref, duration=20.0, seed=2)
    per = ADITSMC(model, c=[20.0, 20.0], lambda1=[0.975, 0.975], zeta=[100.0, 100.0])
    slow = simulate(per, ref, duration=20.0, seed=2)
    assert fast.config["engine"] == "compiled" and slow.config["engine"] == "python"
    assert np.abs(fast.q - slow.q).max() < 1e-10


def test_step_shapes_for_n_joints():
    arm = diag_arm([1.0, 2.0, 3.0, 4.0, 5.0], [1.0] * 5)
    ctrl = ADITSMC(ditsmc.discretize(arm, 0.01))
    u = ctrl.step(np.zeros(10), np.full(10, 0.1), np.full(10, 0.1))
    assert u.shape == (5,) and np.all(np.isfinite(u))
    assert ctrl.S.shape == (5, 10)
    with pytest.raises(ValueError, match=r"^x must have shape \(10,\)"):
        ctrl.step(np.zeros(4), np.zeros(10), np.zeros(10))


def test_wrong_length_gains_and_reference_name_what_is_wrong():
    model = ditsmc.discretize(diag_arm([1.0, 2.0, 3.0], [1.0] * 3), 0.01)
    with pytest.raises(ValueError, match=r"^lambda1 must be a scalar or have one value per joint, shape \(3,\); got shape \(2,\)"):
        ADITSMC(model, lambda1=[1.0, 1.0])
    with pytest.raises(ValueError, match=r"^c must be a scalar or have one value per joint, shape \(3,\); got shape \(4,\)"):
        DSMC(model, c=[1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ValueError, match=r"^zeta must be finite and > 0 on every joint"):
        ADITSMC(model, zeta=[1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match=r"^beta must be finite and > 0 on every joint"):
        DITSMC(model, beta=[1.0, np.nan, 1.0])
    with pytest.raises(ValueError, match=r"^reference returns q of shape \(101, 2\) for a 3-joint controller"):
        simulate(ADITSMC(model), sines(2), duration=1.0)
    bad = ConstantInertiaArm(np.eye(3), np.ones(3), torque_limits=np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match=r"^model.arm.torque_limits must have shape \(3,\)"):
        ADITSMC(ditsmc.discretize(bad, 0.01))
    nan = ConstantInertiaArm(np.eye(3), np.ones(3), torque_limits=np.array([1.0, np.nan, 1.0]))
    with pytest.raises(ValueError, match=r"^model.arm.torque_limits must have shape \(3,\) with entries > 0"):
        ADITSMC(ditsmc.discretize(nan, 0.01))
    some = ConstantInertiaArm(np.eye(3), np.ones(3), torque_limits=np.array([1.0, np.inf, 2.0]))
    assert ADITSMC(ditsmc.discretize(some, 0.01)).torque_limits.tolist() == [1.0, np.inf, 2.0]
    none = ConstantInertiaArm(np.eye(3), np.ones(3), torque_limits=np.full(3, np.inf))
    assert ADITSMC(ditsmc.discretize(none, 0.01)).torque_limits is None
    ADITSMC(ditsmc.discretize(bad, 0.01), saturate=False)  # limits not used: not checked
    with pytest.raises(ValueError, match=r"^saturate must be True or False"):
        ADITSMC(model, saturate="yes")
    with pytest.raises(ValueError, match=r"^d_hat0 must be one of 'zero', 'gravity'"):
        ADITSMC(model, d_hat0="model")


def test_anti_windup_hand_computed_case():
    """Two decoupled joints, M = diag(2, 2) kg m^2, no gravity, limits 1 and 10 N*m, Ts = 0.1 s,
    c = 1, lambda1 = 1, lambda2 = 0.5, alpha = 1/3, zeta = 1, started at rest at q = 0 with
    q_r = (1, 1) held.

    By hand, per joint: B = [Ts^2/2, Ts]/M = [0.0025, 0.05], S B = 0.0525, sigma = -1, s = -1,
    E = Ts sig(-1)^(1/3) = -0.1, J = (Ts/zeta) s = -0.1, target = (s - lambda2 E)/lambda1 - J
    = -0.85, u_law = (target + S x_r(1) - S A x - S D_hat) / S B = 0.15 / 0.0525 = 2.857 N*m.
    Joint 1 clips to 1 N*m, so its integral does not move: E_1(0) = E_1(-1) = 0; joint 2 does
    not clip and integrates: E_2(0) = -0.1.  On the model itself as the plant, x(1) = A x(0) +
    B u(0): the delay estimate of eq. 16, measured against the applied torque, is 0 (against
    u_law it would be B (1 - 2.857) on joint 1)."""
    arm = diag_arm([2.0, 2.0], [0.0, 0.0], limits=[1.0, 10.0])
    ctrl = ADITSMC(ditsmc.discretize(arm, 0.1), c=1.0, lambda1=1.0, lambda2=0.5,
                   alpha=Fraction(1, 3), zeta=1.0, d_hat0="zero", startup_time=0.0)
    x0, xr = np.zeros(4), np.array([1.0, 1.0, 0.0, 0.0])
    u0 = ctrl.step(x0, xr, xr)
    assert u0[0] == 1.0 and u0[1] == pytest.approx(0.15 / 0.0525, rel=1e-13)
    assert ctrl.last.saturated.tolist() == [True, False]
    assert ctrl.last.E[0] == 0.0 and ctrl.last.E[1] == pytest.approx(-0.1, abs=1e-16)
    x1 = ctrl.model.A @ x0 + ctrl.model.B @ u0
    np.testing.assert_allclose(x1[[0, 2]], [0.0025, 0.05], atol=1e-17)
    ctrl.step(x1, xr, xr)
    assert np.abs(ctrl.last.D_hat).max() < 1e-16
    # s(1) = lambda1 sigma(1) + lambda2 E(0): joint 1 with its frozen integral (sigma(1) =
    # 0.0025 + 0.05 - 1 = -0.9475), joint 2 with E = -0.1 after its full step.
    assert ctrl.last.s[0] == pytest.approx(-0.9475, abs=1e-14)
    sigma2 = ctrl.S[1] @ (x1 - xr)
    assert ctrl.last.s[1] == pytest.approx(sigma2 + 0.5 * -0.1, abs=1e-14)
    # Without the limits the law commands 2.857 N*m on both and integrates both.
    free = ADITSMC(ditsmc.discretize(arm, 0.1), c=1.0, lambda1=1.0, lambda2=0.5, alpha=Fraction(1, 3),
                   zeta=1.0, d_hat0="zero", saturate=False, startup_time=0.0)
    np.testing.assert_allclose(free.step(x0, xr, xr), 0.15 / 0.0525, rtol=1e-13)
    np.testing.assert_allclose(free.last.E, -0.1, atol=1e-16)
    assert free.last.saturated is None


def test_dsmc_clips_and_measures_D_against_the_applied_torque():
    arm = diag_arm([2.0], [0.0], limits=[1.0])
    ctrl = DSMC(ditsmc.discretize(arm, 0.1), c=1.0, d_hat0="zero")
    x0, xr, xr_next = np.zeros(2), np.zeros(2), np.array([0.0, 1.0])
    u0 = ctrl.step(x0, xr, xr_next)  # u_law = (S x_r(1) - Q) / S B = 19.05: clipped
    assert u0.tolist() == [1.0]
    ctrl.step(ctrl.model.A @ x0 + ctrl.model.B @ u0, xr_next, xr_next)
    assert np.abs(ctrl.last.D_hat).max() < 1e-16


def test_d_hat0_gravity_is_the_model_gravity_over_one_sample():
    """D_hat(0) = -B(q_r(0)) G(q(0)): started at rest where the law wants to stay, the first
    torque is then exactly G(q(0)) (hand: the law's u = (S B)^-1 (-S D_hat) = G)."""
    arm = ConstantInertiaArm(np.array([[2.0, 0.3], [0.3, 1.0]]), np.array([40.0, 10.0]))
    model = ditsmc.discretize(arm, 0.01)
    q0 = np.array([0.4, -0.7])
    x = np.concatenate([q0, np.zeros(2)])
    assert ADITSMC(model).d_hat0 == "gravity"  # default for arms other than the paper's
    u = ADITSMC(model).step(x, x, x)
    np.testing.assert_allclose(u, arm.gravity(q0), rtol=1e-12)
    assert np.abs(ADITSMC(model, d_hat0="zero").step(x, x, x)).max() < 1e-12
    with pytest.raises(ValueError, match=r"^d_hat0='gravity' needs a model linearized without gravity"):
        ADITSMC(ditsmc.discretize(arm, 0.01, include_gravity=True), linearization="fixed")


def test_paper_arm_keeps_table_1_and_the_compiled_path(model):
    ctrl = ADITSMC(model)
    assert (ctrl.zeta, ctrl.d_hat0, ctrl.torque_limits) == (100.0, "zero", None)
    assert ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=1.0).config["engine"] == "compiled"
    other = ADITSMC(ditsmc.discretize(diag_arm([1.0, 1.0], [1.0, 1.0]), 0.01))
    assert other.zeta == ditsmc.controllers.aditsmc.DEFAULT_ZETA


def test_simulate_records_saturation_per_joint(tmp_path):
    """Far from the reference with 1 N*m on joint 1 and 100 N*m on joint 2, joint 1 clips for a
    while and joint 2 never; the recorded fractions equal a recount from the torques."""
    arm = diag_arm([1.0, 1.0], [0.0, 0.0], limits=[1.0, 100.0])
    ref = FunctionReference(lambda t: (np.tile([1.0, 0.5], (t.size, 1)), np.zeros((t.size, 2))), n_joints=2)
    res = simulate(ADITSMC(ditsmc.discretize(arm, 0.01), startup_time=0.0), ref, duration=5.0, x0=np.zeros(4))
    assert res.saturation.shape == (2,)
    clipped = np.isclose(np.abs(res.u), arm.torque_limits, rtol=0, atol=0)
    np.testing.assert_allclose(res.saturation, clipped.mean(axis=0), atol=0)
    assert res.saturation[0] > 0.05 and res.saturation[1] == 0.0
    assert np.abs(res.u).max(axis=0).tolist() <= [1.0, 100.0]
    assert res.config["controller"]["torque_limits"] == [1.0, 100.0]
    for suffix in (".npz", ".csv"):
        back = ditsmc.SimulationResult.load(res.save(tmp_path / f"run{suffix}"))
        np.testing.assert_array_equal(back.saturation, res.saturation)
    unlimited = simulate(ADITSMC(ditsmc.discretize(arm, 0.01), saturate=False, startup_time=0.0), ref, duration=1.0, x0=np.zeros(4))
    assert unlimited.saturation is None and np.abs(unlimited.u[:, 0]).max() > 1.0


def test_a_refused_step_leaves_the_start_up_state_untouched():
    """The inputs contract (a refused call leaves no trace) covers the start-up fade's offset
    and sample count and D_hat(0) from gravity: after a refused first call, the run equals a
    fresh controller's, bit for bit."""
    arm = ConstantInertiaArm(np.array([[2.0, 0.3], [0.3, 1.0]]), np.array([40.0, 10.0]), np.array([50.0, 20.0]))
    model = ditsmc.discretize(arm, 0.01)
    xs = [np.array([0.1 * k, -0.05 * k, 0.2, 0.1]) for k in range(5)]
    xr = np.array([1.0, -1.0, 0.0, 0.0])
    fresh, used = ADITSMC(model, startup_time=1.0), ADITSMC(model, startup_time=1.0)
    with pytest.raises(ValueError):
        used.step(np.array([np.nan, 0.0, 0.0, 0.0]), xr, xr)
    for x in xs:
        np.testing.assert_array_equal(used.step(x, xr, xr), fresh.step(x, xr, xr))


def test_start_up_fade_by_hand():
    """startup_time T = 3 s, Ts = 0.01 s, offset dq = q(0) - q_r(0): the controller tracks
    q_r + h(k Ts / T) dq with h the quintic smoothstep.  By hand: at k = 0, h = 1, h' = 0, so
    sigma(0) = c * 0 + (qd(0) - qd_r(0)); at k = 150 (tau = 1/2) h = 1/2, h' = -30/16 = -1.875,
    so sigma = c (e - dq/2) + (e_dot + 1.875 dq / T); from k = 300 on, sigma = c e + e_dot."""
    arm = diag_arm([1.0, 2.0], [0.0, 0.0])
    ctrl = ADITSMC(ditsmc.discretize(arm, 0.01), startup_time=3.0, c=20.0)
    xr = np.array([1.0, -0.5, 0.1, 0.2])
    x0 = np.array([0.0, 0.0, 0.0, 0.0])
    dq = x0[:2] - xr[:2]
    ctrl.step(x0, xr, xr)
    np.testing.assert_allclose(ctrl.last.sigma, x0[2:] - xr[2:], atol=1e-15)
    x = np.array([0.3, -0.1, 0.05, -0.02])
    for k in range(1, 301):
        ctrl.step(x, xr, xr)
        if k == 150:
            expected = 20.0 * (x[:2] - xr[:2] - 0.5 * dq) + (x[2:] - xr[2:] + 1.875 * dq / 3.0)
            np.testing.assert_allclose(ctrl.last.sigma, expected, rtol=1e-13)
    np.testing.assert_allclose(ctrl.last.sigma, 20.0 * (x[:2] - xr[:2]) + (x[2:] - xr[2:]), rtol=1e-15)
    # Started on the reference (any velocity), the fade changes nothing.
    on, off = ADITSMC(ditsmc.discretize(arm, 0.01), startup_time=3.0), ADITSMC(ditsmc.discretize(arm, 0.01), startup_time=0.0)
    x_on = np.concatenate([xr[:2], np.zeros(2)])
    np.testing.assert_array_equal(on.step(x_on, xr, xr), off.step(x_on, xr, xr))


def test_discretize_n_joints_closed_form_equals_the_matrix_exponential():
    """On the 7-joint Panda: the closed-form ZOH discretize uses (qd* = 0, u* = 0, no G) equals
    expm of the augmented matrix (scipy, the oracle) to 1e-15 relative, at the model and after
    re-linearizing (DiscreteModel.at); with gravity, A_l is d f / d x of the forward dynamics
    (central differences of pinocchio's ABA, step 1e-6: agreement to 1e-6)."""
    from scipy.linalg import expm

    arm = ditsmc.robots.load("panda")
    q = np.array([0.1, -0.7, 0.2, -2.0, 0.3, 1.5, 0.6])
    for m in (ditsmc.discretize(arm, 0.01, q_op=q), ditsmc.discretize(arm, 0.01).at(q)):
        n = 7
        aug = np.zeros((3 * n, 3 * n))
        aug[:n, n:2 * n] = np.eye(n)
        aug[n:2 * n, 2 * n:] = np.linalg.inv(arm.mass_matrix(q))
        phi = expm(aug * 0.01)
        np.testing.assert_allclose(m.A, phi[:2 * n, :2 * n], rtol=0, atol=1e-15)
        np.testing.assert_allclose(m.B, phi[:2 * n, 2 * n:], rtol=1e-13, atol=1e-18)
    g = ditsmc.discretize(arm, 0.01, q_op=q, include_gravity=True)
    h = 1e-6
    x = np.concatenate([q, np.zeros(7)])
    fd = np.stack([(arm.forward_dynamics(x + h * e, np.zeros(7)) - arm.forward_dynamics(x - h * e, np.zeros(7))) / (2 * h)
                   for e in np.eye(14)], axis=1)
    np.testing.assert_allclose(g.A_l, fd, rtol=1e-6, atol=1e-6)
