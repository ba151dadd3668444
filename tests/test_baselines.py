"""Baselines (ComputedTorque, PID): closed forms on a linear arm, torque limits, anti-windup."""

import numpy as np
import pytest

import ditsmc

# q02 = 0, g = 0: constant M = [[2, 1], [1, 1]], no Coriolis, no gravity.  The plant's RK4 is
# exact for the constant acceleration held over a sample, so the closed loop is linear and exact.
LINEAR = ditsmc.TwoLinkArm(v=1.0, q01=1.0, q02=0.0, g=0.0)
MINV = np.linalg.inv(LINEAR.mass_matrix(np.zeros(2)))
TS = 0.01
TARGET = np.array([0.3, -0.2])
REF = ditsmc.FunctionReference(lambda t: (np.tile(TARGET, (len(t), 1)), np.zeros((len(t), 2))), n_joints=2)


def test_computed_torque_closed_form_on_the_linear_arm():
    kp, kd = 400.0, 40.0
    ctrl = ditsmc.ComputedTorque(ditsmc.discretize(LINEAR, TS), kp=kp, kd=kd)
    r = ditsmc.simulate(ctrl, REF, duration=1.0, x0=np.zeros(4))
    # per joint, eps = q - q_r obeys [eps, eps_dot](k+1) = Phi [eps, eps_dot](k),
    # Phi = [[1 - kp Ts^2/2, Ts - kd Ts^2/2], [-kp Ts, 1 - kd Ts]]
    Phi = np.array([[1 - kp * TS**2 / 2, TS - kd * TS**2 / 2], [-kp * TS, 1 - kd * TS]])
    for j in range(2):
        z = np.array([-TARGET[j], 0.0])
        want = []
        for _ in range(100):
            want.append(z)
            z = Phi @ z
        want = np.array(want)
        np.testing.assert_allclose(r.q[:, j] - TARGET[j], want[:, 0], atol=1e-12)
        np.testing.assert_allclose(r.qd[:, j], want[:, 1], atol=1e-11)


def test_pid_closed_form_on_the_linear_arm():
    kp, ki, kd = np.array([50.0, 20.0]), np.array([30.0, 10.0]), np.array([8.0, 4.0])
    ctrl = ditsmc.PID(ditsmc.discretize(LINEAR, TS), kp=kp, ki=ki, kd=kd)
    r = ditsmc.simulate(ctrl, REF, duration=2.0, x0=np.zeros(4))
    # z = [q, qd, E(k-1)]: e = r - q, E = E_prev + Ts e, u = kp e + ki E - kd qd,
    # q' = q + Ts qd + Ts^2/2 M^-1 u, qd' = qd + Ts M^-1 u
    I, Z = np.eye(2), np.zeros((2, 2))
    Kp, Ki, Kd = np.diag(kp), np.diag(ki), np.diag(kd)
    # u = U z + u0 with e = TARGET - q
    U = np.hstack([-Kp - Ki * TS, -Kd, Ki])
    u0 = (Kp + Ki * TS) @ TARGET
    F = np.vstack([np.hstack([I, TS * I, Z]) + TS**2 / 2 * MINV @ U,
                   np.hstack([Z, I, Z]) + TS * MINV @ U,
                   np.hstack([-TS * I, Z, I])])
    g = np.concatenate([TS**2 / 2 * MINV @ u0, TS * MINV @ u0, TS * TARGET])
    z = np.zeros(6)
    for k in range(200):
        np.testing.assert_allclose(r.x[k], z[:4], atol=1e-12, err_msg=f"step {k}")
        z = F @ z + g


def test_pid_from_bandwidth_gains():
    model = ditsmc.discretize(LINEAR, TS)
    pid = ditsmc.PID.from_bandwidth(model, 10.0)
    m = 1 / np.diag(MINV)  # [1, 2]
    np.testing.assert_allclose(pid.kp, 300 * m)
    np.testing.assert_allclose(pid.kd, 30 * m)
    np.testing.assert_allclose(pid.ki, 1000 * m)


@pytest.mark.parametrize("bandwidth", [1e200, 1e-300])
def test_pid_from_bandwidth_refuses_a_bandwidth_whose_gains_overflow_or_vanish(bandwidth):
    # kp = 3 m w^2 and ki = m w^3 leave the doubles at w = 1e200 (inf) and w = 1e-300 (0):
    # the error names the bandwidth the user gave, not the gains it was turned into.
    model = ditsmc.discretize(LINEAR, TS)
    with pytest.raises(ValueError, match=r"^bandwidth = .* rad/s gives PID gains that are not finite positive"):
        ditsmc.PID.from_bandwidth(model, bandwidth)


class _Limited(ditsmc.TwoLinkArm):
    @property
    def torque_limits(self):
        return np.array([5.0, 5.0])


def test_torque_limits_clip_and_pid_integral_stops_where_clipped():
    arm = _Limited(v=1.0, q01=1.0, q02=0.0, g=0.0)
    model = ditsmc.discretize(arm, TS)
    ct = ditsmc.ComputedTorque(model)
    u = ct.step(np.zeros(4), np.array([1.0, 0.001, 0, 0]), np.array([1.0, 0.001, 0, 0]))
    # unclipped: M @ [400, 0.4] = [800.4, 400.4]
    np.testing.assert_array_equal(u, [5.0, 5.0])
    np.testing.assert_array_equal(ct.last.saturated, [True, True])
    pid = ditsmc.PID(model, kp=10.0, ki=100.0, kd=1.0)
    x, xr = np.zeros(4), np.array([1.0, 0.01, 0.0, 0.0])
    u = pid.step(x, xr, xr)
    # joint 1: 10 * 1 + 100 * 0.01 = 11 -> 5 (clipped, E stays 0); joint 2: 0.1 + 0.01 = 0.11
    np.testing.assert_allclose(u, [5.0, 0.11])
    np.testing.assert_allclose(pid._E, [0.0, 1e-4])
    r = ditsmc.simulate(ditsmc.PID(model, kp=10.0, ki=100.0, kd=1.0), REF, duration=0.5, x0=np.zeros(4))
    assert r.saturation is not None and r.saturation[0] > 0
    unlimited = ditsmc.PID(model, kp=10.0, ki=100.0, kd=1.0, saturate=False)
    assert unlimited.step(x, xr, xr)[0] == pytest.approx(11.0)


def test_baselines_refuse_bad_input_by_name():
    model = ditsmc.discretize(ditsmc.TwoLinkArm(), TS)
    with pytest.raises(ValueError, match="kp"):
        ditsmc.ComputedTorque(model, kp=-1.0)
    with pytest.raises(ValueError, match="ki"):
        ditsmc.PID(model, kp=1.0, kd=1.0, ki=-1.0)
    with pytest.raises(ValueError, match="kd"):
        ditsmc.PID(model, kp=1.0, kd=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="xr"):
        ditsmc.ComputedTorque(model).step(np.zeros(4), np.array([np.nan, 0, 0, 0]), np.zeros(4))
    with pytest.raises(ValueError, match="model"):
        ditsmc.PID(ditsmc.TwoLinkArm(), kp=1.0, kd=1.0)
