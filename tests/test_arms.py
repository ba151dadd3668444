"""load_arm (URDF via pinocchio's parser, MJCF via MuJoCo's compiler) against MuJoCo's own
dynamics, against TwoLinkArm, against invariants and closed forms; and the bad files.

Oracles: MuJoCo's mj_fullM / qfrc_bias / qacc (an independent rigid-body implementation reading
the MJCF file itself), pinocchio on the URDF file (another parser, another tree), the paper's
closed-form eq. 57-60, skew-symmetry of dM/dt - 2C, and hand-computed one-joint cases.
"""

from __future__ import annotations

import copy
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from arm_checks import (
    assert_same_dynamics,
    close,
    mdot_minus_2c_asymmetry,
    mujoco_dynamics,
    random_states,
)

import ditsmc
from ditsmc.arms import Body, ChainSpec, JointSpec, load_arm, write_mjcf, write_urdf


# ---------------------------------------------------------------------- helpers
def random_chain(seed: int, *, n: int = 5, armature: bool = False) -> ChainSpec:
    """A random spatial chain of n joints: random axes, offsets, orientations, masses, centres
    of mass and inertias (principal moments of a random box, rotated at random, so MuJoCo's
    triangle inequality holds), revolute/continuous/prismatic joints with damping, and one
    massive welded body in the middle (exercises the merging of fixed bodies)."""
    rng = np.random.default_rng(seed)
    kinds = ["revolute", "continuous", "prismatic", "revolute", "revolute", "revolute", "prismatic"][:n]
    rng.shuffle(kinds)

    def inertia():
        m = rng.uniform(0.5, 3.0)
        a, b, c = rng.uniform(0.05, 0.4, size=3)
        principal = m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        I = Q @ np.diag(principal) @ Q.T
        return m, (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])

    bodies, parent = [], None
    for i, kind in enumerate(kinds):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        lim = {} if kind == "continuous" else (
            {"lower": -2.5, "upper": 2.5} if kind == "revolute" else {"lower": -0.3, "upper": 0.3})
        joint = JointSpec(f"q{i}", kind, axis=tuple(axis), effort=float(rng.uniform(5, 50)),
                          damping=float(rng.uniform(0, 0.5)),
                          armature=float(rng.uniform(0.01, 0.2)) if armature else 0.0, **lim)
        m, I = inertia()
        bodies.append(Body(f"b{i}", parent=parent, joint=joint, xyz=tuple(rng.uniform(-0.3, 0.3, 3)),
                           rpy=tuple(rng.uniform(-np.pi, np.pi, 3)), mass=m,
                           com=tuple(rng.uniform(-0.1, 0.1, 3)), inertia=I))
        parent = f"b{i}"
        if i == n // 2:
            m, I = inertia()
            bodies.append(Body(f"w{i}", parent=parent, xyz=tuple(rng.uniform(-0.2, 0.2, 3)),
                               rpy=tuple(rng.uniform(-np.pi, np.pi, 3)), mass=m,
                               com=tuple(rng.uniform(-0.1, 0.1, 3)), inertia=I))
    return ChainSpec(name=f"random{seed}", bodies=tuple(bodies), gravity=tuple(rng.normal(size=3) * 5))


def write(tmp_path, spec: ChainSpec, *, urdf: bool = True):
    paths = {}
    if urdf:
        paths["urdf"] = tmp_path / f"{spec.name}.urdf"
        paths["urdf"].write_text(write_urdf(spec))
    paths["mjcf"] = tmp_path / f"{spec.name}.xml"
    paths["mjcf"].write_text(write_mjcf(spec))
    return paths


# ---------------------------------------------------------------------- random spatial chain
@pytest.fixture(scope="module")
def chain_files(tmp_path_factory):
    spec = random_chain(7)
    return spec, write(tmp_path_factory.mktemp("chain"), spec)


def test_random_chain_urdf_mjcf_and_mujoco_agree(chain_files, rng):
    mujoco = pytest.importorskip("mujoco")
    spec, paths = chain_files
    urdf = load_arm(paths["urdf"], gravity=spec.gravity)
    mjcf = load_arm(paths["mjcf"])
    assert urdf.n_joints == mjcf.n_joints == 5
    assert urdf.joint_names == mjcf.joint_names == spec.joint_names
    np.testing.assert_array_equal(mjcf.gravity_vector, spec.gravity)  # from <option gravity>
    m = mujoco.MjModel.from_xml_path(str(paths["mjcf"]))
    worst = assert_same_dynamics([urdf, mjcf], (mujoco, m, mujoco.MjData(m)), rng)
    assert worst < 1e-11  # measured ~1e-14


def test_random_chain_with_armature_against_mujoco(tmp_path, rng):
    # URDF has no armature field, so this variant is MJCF only.
    mujoco = pytest.importorskip("mujoco")
    spec = random_chain(11, armature=True)
    path = write(tmp_path, spec, urdf=False)["mjcf"]
    arm = load_arm(path)
    assert np.all(arm.armature > 0)
    m = mujoco.MjModel.from_xml_path(str(path))
    assert_same_dynamics([arm], (mujoco, m, mujoco.MjData(m)), rng)


def test_random_chain_mdot_minus_2c_is_skew_symmetric(chain_files, rng):
    spec, paths = chain_files
    arm = load_arm(paths["urdf"], gravity=spec.gravity)
    assert mdot_minus_2c_asymmetry(arm, rng) < 1e-9


@pytest.mark.parametrize("include_gravity", [True, False])
def test_dynamics_jacobian_against_central_differences(chain_files, rng, include_gravity):
    # Central differences with h = 1e-6: truncation ~h^2 |f'''| ~ 1e-10, rounding ~eps|f|/h
    # ~ 1e-9 relative; 1e-6 relative leaves room while a missing damping term (-M^-1 b,
    # of order 0.1) fails.
    spec, paths = chain_files
    arm = load_arm(paths["urdf"], gravity=spec.gravity)
    f_arm = arm if include_gravity else load_arm(paths["urdf"], gravity=(0, 0, 0))
    n, h = arm.n_joints, 1e-6
    for q, qd, tau in list(zip(*random_states(arm, rng, 20))):
        x = np.concatenate([q, qd])
        A, B = arm.dynamics_jacobian(x, tau, include_gravity=include_gravity)
        A_fd = np.column_stack([(f_arm.forward_dynamics(x + h * e, tau) - f_arm.forward_dynamics(x - h * e, tau)) / (2 * h)
                                for e in np.eye(2 * n)])
        B_fd = np.column_stack([(f_arm.forward_dynamics(x, tau + h * e) - f_arm.forward_dynamics(x, tau - h * e)) / (2 * h)
                                for e in np.eye(n)])
        assert close(A, A_fd, 1e-6)
        assert close(B, B_fd, 1e-6)
        np.testing.assert_allclose(B[n:], np.linalg.inv(arm.mass_matrix(q)), rtol=1e-10, atol=1e-12)


def test_random_chain_limits_damping_and_continuous_joint(chain_files):
    spec, paths = chain_files
    urdf = load_arm(paths["urdf"], gravity=spec.gravity)
    mjcf = load_arm(paths["mjcf"])
    joints = [b.joint for b in spec.bodies if b.joint is not None]
    effort = [j.effort for j in joints]
    limits = [[j.lower, j.upper] if j.lower is not None else [-np.inf, np.inf] for j in joints]
    for arm in (urdf, mjcf):
        np.testing.assert_array_equal(arm.torque_limits, effort)
        np.testing.assert_array_equal(arm.position_limits, limits)
        np.testing.assert_array_equal(arm.damping, [j.damping for j in joints])
        np.testing.assert_array_equal(arm.friction, np.zeros(5))
    # The continuous joint has one position entry (not pinocchio's cos/sin pair).
    assert "continuous" in [j.type for j in joints]
    assert urdf.mass_matrix(np.zeros(5)).shape == (5, 5)


def test_exported_tree_rebuilds_the_mass_matrix_and_gravity(chain_files, rng):
    """A plain-NumPy forward-kinematics model over ArmTree (no pinocchio) gives the same M and
    G: M = sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i, G = -sum_i m_i Jv_i^T g (1e-10)."""
    spec, paths = chain_files
    arm = load_arm(paths["urdf"], gravity=spec.gravity)
    t = arm.tree()
    n = arm.n_joints

    def rot(axis, a):
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k

    for q, _, _ in list(zip(*random_states(arm, rng, 30))):
        frames, axes_w, origins = [], [], []
        for i in range(n):
            P = t.placements[i]
            parent = np.eye(4) if t.parents[i] < 0 else frames[t.parents[i]]
            F = parent @ P
            motion = np.eye(4)
            if t.joint_types[i] == "revolute":
                motion[:3, :3] = rot(t.axes[i], q[i])
            else:
                motion[:3, 3] = t.axes[i] * q[i]
            axes_w.append(F[:3, :3] @ t.axes[i])
            origins.append(F[:3, 3])
            frames.append(F @ motion)
        M, G = np.zeros((n, n)), np.zeros(n)
        for i in range(n):
            c = frames[i][:3, :3] @ t.coms[i] + frames[i][:3, 3]
            Jv, Jw = np.zeros((3, n)), np.zeros((3, n))
            k = i
            while k >= 0:
                if t.joint_types[k] == "revolute":
                    Jv[:, k] = np.cross(axes_w[k], c - origins[k])
                    Jw[:, k] = axes_w[k]
                else:
                    Jv[:, k] = axes_w[k]
                k = t.parents[k]
            R = frames[i][:3, :3]
            M += t.masses[i] * Jv.T @ Jv + Jw.T @ R @ t.inertias[i] @ R.T @ Jw
            G -= t.masses[i] * Jv.T @ t.gravity
        M += np.diag(t.armature)
        assert close(M, arm.mass_matrix(q), 1e-10)
        assert close(G, arm.gravity(q), 1e-10)
    S = t.spatial_inertias()
    assert S.shape == (n, 6, 6) and np.allclose(S, np.swapaxes(S, 1, 2))


# ---------------------------------------------------------------------- MJCF features
def test_mjcf_joint_ref_pos_geom_inertia_and_welded_body_against_mujoco(tmp_path, rng):
    """MuJoCo features the writer does not emit: a joint's ``ref`` (the pose in the file is at
    q = ref) and ``pos`` (the axis off the body origin), a body whose inertia MuJoCo computes
    from its geoms, a welded body, degrees, and a default class."""
    mujoco = pytest.importorskip("mujoco")
    path = tmp_path / "features.xml"
    path.write_text("""<mujoco>
  <compiler angle="degree"/>
  <option gravity="0.3 -2 -9"/>
  <default><joint damping="0.2"/></default>
  <worldbody>
    <body name="a" pos="0.1 0 0.2" euler="10 20 30">
      <joint name="ja" type="hinge" axis="0 1 1" pos="0.05 0.1 0" ref="25" range="-60 80"/>
      <geom type="box" size="0.1 0.05 0.2" density="900"/>
      <body name="weld" pos="0.2 0 0" euler="0 45 0">
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
        <body name="b" pos="0.3 0.1 0">
          <joint name="jb" type="slide" axis="1 0.2 0" pos="0 0.1 0" ref="0.05" range="-0.2 0.3"/>
          <inertial pos="0.02 0 0.01" mass="0.8" diaginertia="0.01 0.02 0.015" quat="0.9 0.1 0.3 0"/>
          <body name="c" pos="0 0 0.2">
            <joint name="jc" type="hinge" axis="1 0 0" pos="0 0 -0.05"/>
            <geom type="sphere" size="0.05" pos="0.1 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>""")
    arm = load_arm(path)
    m = mujoco.MjModel.from_xml_path(str(path))
    # ditsmc's q is MuJoCo's qpos (the file's pose is at q = ref), limits as the file gives them.
    np.testing.assert_allclose(arm.position_limits,
                               [np.deg2rad([-60, 80]), [-0.2, 0.3], [-np.inf, np.inf]], atol=1e-12)
    np.testing.assert_array_equal(arm.damping, [0.2, 0.2, 0.2])
    d = mujoco.MjData(m)
    assert np.all(m.qpos0[:2] != 0)  # the refs are in play
    for q, qd, tau in zip(*random_states(arm, rng)):
        M, bias, qacc = mujoco_dynamics(mujoco, m, d, q, qd, tau)
        x = np.concatenate([q, qd])
        assert close(arm.mass_matrix(q), M, 1e-10)
        assert close(arm.coriolis_matrix(q, qd) @ qd + arm.gravity(q), bias, 1e-10)
        assert close(arm.forward_dynamics(x, tau)[3:], qacc, 1e-10)


def test_mjcf_torque_limits_from_actuators_and_actuatorfrcrange(tmp_path):
    pytest.importorskip("mujoco")
    path = tmp_path / "act.xml"
    path.write_text("""<mujoco>
  <worldbody>
    <body name="a"><joint name="j1" axis="0 0 1"/><geom size="0.1"/>
      <body name="b" pos="0.3 0 0"><joint name="j2" axis="0 1 0" actuatorfrcrange="-7 9"/><geom size="0.1"/>
        <body name="c" pos="0.3 0 0"><joint name="j3" axis="0 1 0"/><geom size="0.1"/>
          <body name="d" pos="0.3 0 0"><joint name="j4" axis="0 1 0"/><geom size="0.1"/></body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j1" gear="3" ctrlrange="-2 2"/>
    <motor joint="j2" gear="10" ctrlrange="-1 1"/>
    <position joint="j3" kp="10" forcerange="-4 5"/>
  </actuator>
</mujoco>""")
    arm = load_arm(path)
    # j1: gear 3 x ctrl 2 = 6; j2: min(actuatorfrcrange 7, 10 x 1) = 7; j3: forcerange, smaller
    # side 4; j4: no actuator.
    np.testing.assert_array_equal(arm.torque_limits, [6.0, 7.0, 4.0, np.inf])
    assert arm.position_limits is None


def test_urdf_continuous_joint_and_dynamics_tags(tmp_path):
    path = tmp_path / "c.urdf"
    path.write_text("""<robot name="c">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.3 0 0" rpy="0 0 0"/><mass value="2"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <dynamics damping="0.4" friction="0.1"/><limit effort="0" velocity="0"/></joint>
</robot>""")
    arm = load_arm(path)
    assert arm.n_joints == 1
    assert arm.torque_limits is None  # effort="0": not given
    assert arm.position_limits is None
    np.testing.assert_array_equal(arm.damping, [0.4])
    np.testing.assert_array_equal(arm.friction, [0.1])
    # Hand-computed: about z through the base, I = izz + m r^2 = 0.03 + 2 * 0.09 = 0.21; no
    # gravity torque about a vertical axis.
    np.testing.assert_allclose(arm.mass_matrix([1.3]), [[0.21]], rtol=1e-14)
    np.testing.assert_allclose(arm.gravity([1.3]), [0.0], atol=1e-14)
    np.testing.assert_array_equal(arm.gravity_vector, [0, 0, -9.81])


@pytest.mark.parametrize("qd", [0.7, -0.7, 0.0])
def test_damping_friction_armature_closed_form(tmp_path, qd):
    """One horizontal slide of mass 2 kg with damping 0.3, friction 0.5, armature 0.25:
    qdd = (tau - 0.3 qd - 0.5 sign(qd)) / (2 + 0.25), gravity along y does nothing."""
    path = tmp_path / "slide.xml"
    path.write_text("""<mujoco><option gravity="0 -9.81 0"/><worldbody><body name="s">
      <joint name="x" type="slide" axis="1 0 0" damping="0.3" frictionloss="0.5" armature="0.25"/>
      <inertial pos="0 0 0" mass="2" diaginertia="1 1 1"/></body></worldbody></mujoco>""")
    pytest.importorskip("mujoco")
    arm = load_arm(path)
    tau = 1.7
    expected = (tau - 0.3 * qd - 0.5 * np.sign(qd)) / 2.25
    np.testing.assert_allclose(arm.forward_dynamics([0.1, qd], [tau]), [qd, expected], rtol=1e-14)
    A, B = arm.dynamics_jacobian(np.array([0.1, qd]), np.array([tau]))
    np.testing.assert_allclose(A, [[0, 1], [0, -0.3 / 2.25]], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(B, [[0], [1 / 2.25]], rtol=1e-14)


def test_pickle_and_deepcopy_give_the_same_arm(chain_files, rng):
    spec, paths = chain_files
    arm = load_arm(paths["urdf"], gravity=spec.gravity)
    q, qd, tau = (v[0] for v in random_states(arm, rng, 1))
    x = np.concatenate([q, qd])
    for other in (pickle.loads(pickle.dumps(arm)), copy.deepcopy(arm)):
        np.testing.assert_array_equal(other.forward_dynamics(x, tau), arm.forward_dynamics(x, tau))
        np.testing.assert_array_equal(other.mass_matrix(q), arm.mass_matrix(q))
        assert other.joint_names == arm.joint_names


def test_rigid_body_arm_is_an_arm_and_checks_its_arguments(chain_files):
    spec, paths = chain_files
    arm = load_arm(paths["urdf"], gravity=spec.gravity)
    assert isinstance(arm, ditsmc.Arm)
    with pytest.raises(ValueError, match=re.escape("q must have shape (5,), got shape (2,)")):
        arm.mass_matrix([0.0, 0.0])
    with pytest.raises(ValueError, match=r"^tau must have shape \(5,\)"):
        arm.forward_dynamics(np.zeros(10), np.zeros(4))
    with pytest.raises(ValueError, match=r"^x must be finite"):
        arm.forward_dynamics(np.full(10, np.nan), np.zeros(5))
    with pytest.raises(ValueError, match=r"^include_gravity must be a bool"):
        arm.dynamics_jacobian(np.zeros(10), np.zeros(5), include_gravity="no")
    with pytest.raises(ValueError, match=r"^gravity must be 3 finite numbers"):
        load_arm(paths["urdf"], gravity=(0, 9.8))
    with pytest.raises(ValueError, match=r"^path must be a file path"):
        load_arm(3)


def test_two_link_arm_satisfies_the_grown_protocol():
    arm = ditsmc.TwoLinkArm()
    assert isinstance(arm, ditsmc.Arm)
    assert arm.joint_names == ("j1", "j2")
    assert arm.torque_limits is None and arm.position_limits is None
    for name in ("damping", "friction", "armature"):
        np.testing.assert_array_equal(getattr(arm, name), np.zeros(2))


# ---------------------------------------------------------------------- bad files
URDF_HEAD = '<robot name="r"><link name="base"/>'
LINK = ('<link name="{name}"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>')
LIMIT = '<limit effort="1" velocity="1" lower="-1" upper="1"/>'


def joint(name, kind, parent, child, extra=LIMIT):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<axis xyz="0 0 1"/>{extra}</joint>')


BAD_URDF = {
    "floating": (URDF_HEAD + LINK.format(name="l1") + joint("j1", "floating", "base", "l1", "") + "</robot>",
                 "<joint name='j1'> has type='floating', a floating base"),
    "planar": (URDF_HEAD + LINK.format(name="l1") + joint("j1", "planar", "base", "l1", "") + "</robot>",
               "<joint name='j1'> has type='planar', a planar joint"),
    "unknown type": (URDF_HEAD + LINK.format(name="l1") + joint("j1", "screw", "base", "l1") + "</robot>",
                     "<joint name='j1'> has type='screw', an unsupported joint type"),
    "no movable joint": (URDF_HEAD + LINK.format(name="l1") + joint("j1", "fixed", "base", "l1", "") + "</robot>",
                         "no movable joint"),
    "zero-mass leaf": (URDF_HEAD + LINK.format(name="l1") + '<link name="tip"/>'
                       + joint("j1", "revolute", "base", "l1") + joint("j2", "revolute", "l1", "tip") + "</robot>",
                       "<link name='tip'> (moved by joint 'j2') and the links after it have no mass"),
    "non-PD inertia": (URDF_HEAD + LINK.format(name="l1").replace('izz="0.01"', 'izz="-0.01"')
                       + joint("j1", "revolute", "base", "l1") + "</robot>",
                       "<link name='l1'>: <inertia> is not positive semi-definite"),
    "negative mass": (URDF_HEAD + LINK.format(name="l1").replace('value="1"', 'value="-1"')
                      + joint("j1", "revolute", "base", "l1") + "</robot>",
                      "<link name='l1'>: <mass value=-1.0> must be a finite number >= 0"),
    "mimic": (URDF_HEAD + LINK.format(name="l1") + LINK.format(name="l2") + joint("j1", "revolute", "base", "l1")
              + joint("j2", "revolute", "l1", "l2", LIMIT + '<mimic joint="j1"/>') + "</robot>",
              "<joint name='j2'> is a <mimic> joint"),
    "revolute without range": (URDF_HEAD + LINK.format(name="l1")
                               + joint("j1", "revolute", "base", "l1", '<limit effort="1" velocity="1"/>') + "</robot>",
                               "<joint name='j1'>: <limit lower=0.0 upper=0.0> leaves no range of motion"),
    # urdfdom and pinocchio take a negative one: a joint that puts energy in
    "negative damping": (URDF_HEAD + LINK.format(name="l1")
                         + joint("j1", "revolute", "base", "l1", LIMIT + '<dynamics damping="-1"/>') + "</robot>",
                         "<joint name='j1'>: <dynamics damping=-1> must be >= 0"),
    "negative friction": (URDF_HEAD + LINK.format(name="l1")
                          + joint("j1", "revolute", "base", "l1", LIMIT + '<dynamics friction="-0.5"/>') + "</robot>",
                          "<joint name='j1'>: <dynamics friction=-0.5> must be >= 0"),
}


@pytest.mark.parametrize("case", list(BAD_URDF))
def test_bad_urdf_names_the_file_and_element(tmp_path, case):
    text, message = BAD_URDF[case]
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(ValueError, match="^" + re.escape(f"{path}: {message}")):
        load_arm(path)


MJ_BODY = '<body name="{name}" pos="0.2 0 0"><joint name="{joint}" {attrs}/><geom name="g{name}" size="0.05"/>'
BAD_MJCF = {
    "free joint": ('<worldbody><body name="a"><freejoint name="f"/><geom size="0.1"/></body></worldbody>',
                   "<joint name='f'> is a free joint (floating base)"),
    "ball joint": ('<worldbody><body name="a"><joint name="b" type="ball"/><geom size="0.1"/></body></worldbody>',
                   "<joint name='b'> is a ball joint"),
    "no joint": ('<worldbody><body name="a"><geom size="0.1"/></body></worldbody>', "no movable joint"),
    "tendon": ('<worldbody>' + MJ_BODY.format(name="a", joint="j1", attrs='axis="0 0 1"')
               + MJ_BODY.format(name="b", joint="j2", attrs='axis="0 0 1"') + "</body></body></worldbody>"
               '<tendon><fixed name="t"><joint joint="j1" coef="1"/><joint joint="j2" coef="-1"/></fixed></tendon>',
               "<tendon name='t'>: tendons couple joints"),
    "equality": ('<worldbody>' + MJ_BODY.format(name="a", joint="j1", attrs='axis="0 0 1"')
                 + MJ_BODY.format(name="b", joint="j2", attrs='axis="0 0 1"') + "</body></body></worldbody>"
                 '<equality><joint name="e" joint1="j1" joint2="j2"/></equality>',
                 "<equality name='e'>: equality constraints"),
    # MuJoCo compiles a negative one
    "negative damping": ('<worldbody>' + MJ_BODY.format(name="a", joint="j1", attrs='axis="0 0 1" damping="-1"')
                         + "</body></worldbody>", "<joint name='j1'> has damping=-1; it must be >= 0"),
    "negative frictionloss": ('<worldbody>' + MJ_BODY.format(name="a", joint="j1", attrs='axis="0 0 1" frictionloss="-2"')
                              + "</body></worldbody>", "<joint name='j1'> has frictionloss=-2; it must be >= 0"),
    "stiffness": ('<worldbody>' + MJ_BODY.format(name="a", joint="j1", attrs='axis="0 0 1" stiffness="5"')
                  + "</body></worldbody>", "<joint name='j1'> has stiffness=5"),
    "two joints in a body": (('<worldbody><body name="a"><joint name="j1" axis="0 0 1"/><joint name="j2" axis="0 1 0"/>'
                              '<geom size="0.1"/></body></worldbody>'), "<body name='a'> has 2 joints"),
    "zero mass": ('<worldbody><body name="a"><joint name="j1" axis="0 0 1"/></body></worldbody>',
                  ("MuJoCo cannot compile this MJCF: mass and inertia of moving bodies must be larger than "
                   "mjMINVAL; Element name 'a'")),
    "site actuator": ('<worldbody>' + MJ_BODY.format(name="a", joint="j1", attrs='axis="0 0 1"')
                      + '<site name="s"/></body></worldbody><actuator><motor name="m" site="s" gear="1 0 0 0 0 0"/></actuator>',
                      "<actuator name='m'> does not act on a single joint"),
}


@pytest.mark.parametrize("case", list(BAD_MJCF))
def test_bad_mjcf_names_the_file_and_element(tmp_path, case):
    pytest.importorskip("mujoco")
    body, message = BAD_MJCF[case]
    path = tmp_path / "bad.xml"
    path.write_text(f"<mujoco>{body}</mujoco>")
    with pytest.raises(ValueError, match="^" + re.escape(f"{path}: {message}")):
        load_arm(path)


def test_missing_file_and_not_xml(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(ValueError, match="^" + re.escape(f"{missing}: no such file")):
        load_arm(missing)
    garbage = tmp_path / "arm.urdf"
    garbage.write_text("this is not <xml")
    with pytest.raises(ValueError, match="^" + re.escape(f"{garbage}: not an XML file")):
        load_arm(garbage)
    other = tmp_path / "arm.xml"
    other.write_text("<sdf/>")
    with pytest.raises(ValueError, match="^" + re.escape(f"{other}: neither URDF (<robot>) nor MJCF (<mujoco>)")):
        load_arm(other)


def test_a_directory_or_device_is_not_called_missing(tmp_path):
    """A path that exists but is no file is said to be what it is, not "no such file"."""
    folder = tmp_path / "arm.urdf"
    folder.mkdir()
    with pytest.raises(ValueError, match="^" + re.escape(f"{folder}: is a directory; load_arm reads")):
        load_arm(folder)
    with pytest.raises(ValueError, match="^" + re.escape("/dev/null: is not a regular file")):
        load_arm("/dev/null")


_URDF_WITHOUT_PARENT = """<robot name="r">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="nolink"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


def test_urdfdoms_reason_is_in_the_error_and_stderr_is_restored(tmp_path, capfd):
    """urdfdom prints why it refuses a file on fd 2 from C++, and pinocchio's exception says only
    that the file "does not contain a valid URDF model": the reason went to the terminal, not
    into the error.  It is captured now, and fd 2 works as before afterwards."""
    path = tmp_path / "orphan.urdf"
    path.write_text(_URDF_WITHOUT_PARENT)
    with pytest.raises(ValueError) as exc:
        load_arm(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: pinocchio cannot read this URDF: ") and "\n" not in msg, msg
    assert "(urdfdom: Error: Failed to build tree: parent link [nolink] of joint [j1] not found." in msg, msg
    assert capfd.readouterr().err == ""  # captured into the message, not printed
    os.write(2, b"fd 2 still goes to stderr\n")
    assert capfd.readouterr().err == "fd 2 still goes to stderr\n"
    assert load_arm(ditsmc.robots.path("planar3", "urdf")).n_joints == 3  # a good file after a bad one


@pytest.mark.parametrize("stderr", ["closed", "devnull"])
def test_the_urdf_error_without_a_usable_stderr(tmp_path, stderr):
    """With fd 2 closed nothing is captured and the error still comes (no crash); with stderr on
    /dev/null the reason is still in the message."""
    path = tmp_path / "orphan.urdf"
    path.write_text(_URDF_WITHOUT_PARENT)
    code = ("import os, sys\n"
            + ("os.close(2)\n" if stderr == "closed" else "")
            + "from ditsmc.arms import load_arm\n"
            f"try:\n    load_arm({str(path)!r})\nexcept ValueError as exc:\n    print(exc)\n")
    proc = subprocess.run([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, timeout=120,
                          stderr=subprocess.DEVNULL if stderr == "devnull" else subprocess.PIPE,
                          env={**os.environ, "PYTHONPATH": str(Path(ditsmc.__file__).resolve().parents[1])})
    assert proc.returncode == 0 and "pinocchio cannot read this URDF" in proc.stdout, (proc.stdout, proc.stderr)
    if stderr == "devnull":
        assert "parent link [nolink] of joint [j1] not found" in proc.stdout
