"""The default ADITSMC on the shipped arms, with MuJoCo as the plant (issue 9, "Must show").

The controller's model is the arm's URDF (pinocchio); the plant is the same robot's MJCF in
MuJoCo (RK4 at 2 ms, its joint damping, joint limits and actuator ctrlrange), so model and
plant are independent implementations.
"""

import copy

import numpy as np
import pytest

import ditsmc
from ditsmc import (
    ADITSMC,
    Disturbance,
    FunctionReference,
    MujocoPlant,
    robots,
    simulate,
)

mujoco = pytest.importorskip("mujoco")

PANDA_HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])  # Franka's "ready" pose
PLANAR3_HOME = np.array([1.0, -0.8, 0.6])
NOISE = Disturbance(torque_noise_std=0.02)


def sines_about(home, amp=0.3):
    """q_r = home + amp sin(w_i t), w_i spread over [0.2, 0.6] rad/s."""
    w = np.linspace(0.2, 0.6, home.size)
    return FunctionReference(lambda t: (home + amp * np.sin(w * t[:, None]), amp * w * np.cos(w * t[:, None])),
                             n_joints=home.size)


def controller(name):
    return ADITSMC(ditsmc.discretize(robots.load(name), 0.01))


def within_limits(res, arm):
    return bool(np.all(np.abs(res.u) <= arm.torque_limits))


def test_panda_tracks_on_mujoco_with_torque_noise():
    """60 s, 0.02 N*m torque noise: |e| <= 0.004 rad on every joint after 5 s (measured max
    2.5e-3, joint 7, the lightest), torques within 87/12 N*m (measured at most 0.23 of them,
    never clipped)."""
    ctrl = controller("panda")
    res = simulate(ctrl, sines_about(PANDA_HOME), duration=60.0, disturbance=NOISE, seed=0,
                   plant=MujocoPlant(robots.path("panda", "mjcf")))
    assert res.ok and res.config["engine"] == "python"
    e = np.abs(res.e[res.t >= 5.0]).max(axis=0)
    assert np.all(e <= 0.004), e
    assert within_limits(res, ctrl.model.arm)
    assert res.saturation is not None and not res.saturation.any()


def test_panda_with_a_heavier_last_link_in_the_plant_only():
    """The plant's link 7 20 % heavier (mass and inertia), the model unchanged: |e| <= 0.01 rad
    (measured 2.5e-3: the delay estimate absorbs the mismatch)."""
    m = mujoco.MjModel.from_xml_path(str(robots.path("panda", "mjcf")))
    heavy = copy.deepcopy(m)
    last = m.nbody - 1
    heavy.body_mass[last] *= 1.2
    heavy.body_inertia[last] *= 1.2
    ctrl = controller("panda")
    res = simulate(ctrl, sines_about(PANDA_HOME), duration=60.0, disturbance=NOISE, seed=0, plant=MujocoPlant(heavy))
    assert res.ok
    e = np.abs(res.e[res.t >= 5.0]).max(axis=0)
    assert np.all(e <= 0.01), e
    assert within_limits(res, ctrl.model.arm)


@pytest.mark.parametrize("name, home", [("panda", PANDA_HOME), ("planar3", PLANAR3_HOME)])
def test_recovery_from_rest_at_zero(name, home):
    """Started at rest at q = 0, far from the reference (2.4 rad on the Panda's joint 4), the
    default design (start-up fade 3 s, zeta = 0.1, D_hat(0) from gravity, torque limits) is
    within 0.004 rad on every joint from 10 s on, without exceeding the torque limits.
    Measured: 1.5e-3 rad (Panda), 4.6e-4 (planar3).  q = 0 lies outside the Panda's joint-4
    range (-3.07, -0.07) rad: MuJoCo's limit pushes it back, and the torque on joint 4 is
    clipped on 1.7 % of the samples around t = 0.3 s."""
    ctrl = controller(name)
    n = ctrl.n_joints
    res = simulate(ctrl, sines_about(home), duration=15.0, disturbance=NOISE, seed=0, x0=np.zeros(2 * n),
                   plant=MujocoPlant(robots.path(name, "mjcf")))
    assert res.ok
    assert np.abs(res.e[0]).max() > 0.5  # it did start far away
    e = np.abs(res.e[res.t >= 10.0]).max(axis=0)
    assert np.all(e <= 0.004), e
    assert within_limits(res, ctrl.model.arm)


def test_what_the_defaults_buy_on_the_panda():
    """Measured 15 s runs from rest at q = 0 (max |e| from 10 s on):

    * Table 1's zeta = 100 without the fade: 3.1 rad, clipped 99 % of the time -- the
      reaching term (Ts/zeta) s is too weak to pull s back, and sigma = c e + e_dot asks for
      c |e| = 47 rad/s at once;
    * zeta = 0.1 without the fade: 1.5e-3 rad, clipped on 3 % of the samples (the
      anti-windup keeps the integral from running away while clipped);
    * the default (zeta = 0.1 and the 3 s fade): 1.5e-3 rad, clipped on 1.7 % of the samples
      (joint 4 leaving MuJoCo's joint limit, see above); with zeta = 100 and the fade, 2.9e-3.
    """
    arm = robots.load("panda")
    plant = MujocoPlant(robots.path("panda", "mjcf"))

    def run(**kw):
        ctrl = ADITSMC(ditsmc.discretize(arm, 0.01), **kw)
        res = simulate(ctrl, sines_about(PANDA_HOME), duration=15.0, disturbance=NOISE, seed=0,
                       x0=np.zeros(14), plant=plant)
        return np.abs(res.e[res.t >= 10.0]).max(), res.saturation.max()

    e, sat = run(zeta=100.0, startup_time=0.0)
    assert e > 1.0 and sat > 0.9
    e, sat = run(startup_time=0.0)
    assert e < 0.004 and 0.0 < sat < 0.1
