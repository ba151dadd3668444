"""The shipped arms (ditsmc.robots): URDF, MJCF, MuJoCo and, for the paper's arm, TwoLinkArm
agree; the files are what the specs write; the Panda carries Franka's published numbers."""

from __future__ import annotations

import numpy as np
import pytest
from arm_checks import (
    assert_same_dynamics,
    close,
    mdot_minus_2c_asymmetry,
    random_states,
)

import ditsmc
from ditsmc.robots import build


@pytest.mark.parametrize("name", ["paper", "planar3", "panda"])
def test_urdf_mjcf_and_mujoco_agree(name, rng):
    mujoco = pytest.importorskip("mujoco")
    urdf = ditsmc.robots.load(name)
    mjcf = ditsmc.robots.load(name, format="mjcf")
    assert urdf.joint_names == mjcf.joint_names
    np.testing.assert_array_equal(urdf.gravity_vector, mjcf.gravity_vector)
    m = mujoco.MjModel.from_xml_path(str(ditsmc.robots.path(name, "mjcf")))
    assert_same_dynamics([urdf, mjcf], (mujoco, m, mujoco.MjData(m)), rng)


@pytest.mark.parametrize("name", ["paper", "planar3", "panda"])
def test_mdot_minus_2c_is_skew_symmetric(name, rng):
    assert mdot_minus_2c_asymmetry(ditsmc.robots.load(name), rng) < 1e-9


@pytest.mark.parametrize("fmt", ["urdf", "mjcf"])
def test_paper_arm_equals_two_link_arm(fmt, arm, rng):
    """M, C, G to 1e-12 relative (exact up to rounding: the physical arm of LinkData has the
    paper's lumped parameters), forward dynamics to 1e-10; q over the whole circle."""
    if fmt == "mjcf":
        pytest.importorskip("mujoco")
    paper = ditsmc.robots.load("paper", format=fmt)
    np.testing.assert_array_equal(paper.gravity_vector, [0.0, -9.8, 0.0])
    for q, qd, tau in zip(*random_states(paper, rng)):
        x = np.concatenate([q, qd])
        assert close(paper.mass_matrix(q), arm.mass_matrix(q), 1e-12)
        assert close(paper.coriolis_matrix(q, qd), arm.coriolis_matrix(q, qd), 1e-12)
        assert close(paper.gravity(q), arm.gravity(q), 1e-12)
        assert close(paper.forward_dynamics(x, tau), arm.forward_dynamics(x, tau), 1e-10)
        A, B = paper.dynamics_jacobian(x, tau, include_gravity=False)
        A0, B0 = arm.dynamics_jacobian(x, tau, include_gravity=False)
        assert close(A, A0, 1e-10) and close(B, B0, 1e-10)


def test_shipped_files_are_what_the_specs_write():
    for fname, text in build.files().items():
        shipped = (ditsmc.robots.path(fname.rsplit(".", 1)[0], "urdf" if fname.endswith(".urdf") else "mjcf"))
        assert shipped.read_text() == text, f"{fname} is stale: run python -m ditsmc.robots.build"


def test_panda_has_frankas_published_limits():
    # franka_description/robots/panda/joint_limits.yaml (franka_ros).
    panda = ditsmc.robots.load("panda")
    assert panda.n_joints == 7
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_array_equal(panda.torque_limits, [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_array_equal(panda.position_limits, [
        [-2.8973, 2.8973], [-1.7628, 1.7628], [-2.8973, 2.8973], [-3.0718, -0.0698],
        [-2.8973, 2.8973], [-0.0175, 3.7525], [-2.8973, 2.8973]])
    np.testing.assert_array_equal(panda.damping, np.full(7, 0.003))
    # Moving mass: links 1-7 of inertial.yaml, 16.062132 kg (link0 is fixed to the world).
    assert panda.tree().masses.sum() == pytest.approx(16.062132, abs=1e-9)
    for fmt in ("urdf", "mjcf"):
        text = ditsmc.robots.path("panda", fmt).read_text()
        assert "Apache License, Version 2.0" in text and "franka_description" in text


def test_panda_kinematics_match_frankas_dh_table():
    """Franka's published DH parameters (d1 = 0.333, d3 = 0.316, a4 = 0.0825, a5 = -0.0825,
    d5 = 0.384, a7 = 0.088): at q = 0 joint 7's frame sits at (0.088, 0, 1.033) m with its z
    axis pointing down; at q2 = pi/2 the upper arm lies along +x, so joint 4 is at
    (0.316, 0, 0.333 - 0.0825)."""
    import pinocchio as pin

    model = ditsmc.robots.load("panda").pinocchio_model
    data = model.createData()
    pin.forwardKinematics(model, data, np.zeros(7))
    np.testing.assert_allclose(data.oMi[7].translation, [0.088, 0, 1.033], atol=1e-12)
    np.testing.assert_allclose(data.oMi[7].rotation[:, 2], [0, 0, -1], atol=1e-12)
    pin.forwardKinematics(model, data, np.array([0, np.pi / 2, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(data.oMi[4].translation, [0.316, 0, 0.333 - 0.0825], atol=1e-12)


def test_planar3_holding_torques_and_limits():
    # Hand-computed: horizontal arm (q = 0) held against 9.81 m/s^2: joint 1 carries
    # 3*0.25 + 2*0.7 + 1*1.05 = 3.2 kg*m, joint 2 2*0.2 + 1*0.55 = 0.95, joint 3 0.15.
    arm = ditsmc.robots.load("planar3")
    np.testing.assert_allclose(arm.gravity(np.zeros(3)), 9.81 * np.array([3.2, 0.95, 0.15]), rtol=1e-12)
    np.testing.assert_array_equal(arm.torque_limits, [80, 40, 15])
    # Positive angles lift the links: pointing straight up needs no holding torque.
    np.testing.assert_allclose(arm.gravity([np.pi / 2, 0, 0]), 0, atol=1e-12)


def test_names_and_bad_names():
    assert ditsmc.robots.names() == ("paper", "planar3", "panda")
    with pytest.raises(ValueError, match=r"^name must be one of 'paper', 'planar3', 'panda'"):
        ditsmc.robots.load("ur1000")
    with pytest.raises(ValueError, match=r"^format must be 'urdf' or 'mjcf', got 'sdf'"):
        ditsmc.robots.load("panda", format="sdf")
    with pytest.raises(ValueError, match=r"^name must be a string"):
        ditsmc.robots.load(3)


def test_example_robot_data_by_name():
    pytest.importorskip("example_robot_data")
    ur5 = ditsmc.robots.load("ur5")
    assert ur5.n_joints == 6
    assert isinstance(ur5, ditsmc.Arm)
    with pytest.raises(ValueError, match=r"^example-robot-data's 'solo12' has a floating base"):
        ditsmc.robots.load("solo12")
