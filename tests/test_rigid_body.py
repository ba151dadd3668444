"""The compiled rigid-body dynamics (ditsmc.arms._compiled) against pinocchio.

Oracle: pinocchio (``crba``, ``rnea``, ``computeGeneralizedGravity``, ``aba`` through
``RigidBodyArm``), at 1,000 random states per arm, for every shipped arm and for random spatial
chains of 1 to 8 joints (revolute and prismatic, random axes, offsets, orientations, masses,
centres of mass and inertias, armature, damping and dry friction), written as MJCF and loaded.

Tolerance 1e-10 (relative to max(1, |reference|)): both sides compute in double precision with
different operation orders; the observed differences are 1e-13 to 1e-11 (qdd of the Panda at
random states, where M is poorly conditioned).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import ditsmc
from ditsmc.arms import Body, ChainSpec, JointSpec, load_arm, write_mjcf
from ditsmc.arms import _compiled as rb

N_STATES = 1000
TOL = 1e-10


PRINCIPAL = np.vstack([np.eye(3), -np.eye(3)])


def random_spec(seed: int, n: int, *, principal_axes: bool = False) -> ChainSpec:
    """A random chain of n joints (revolute or prismatic, random axes) with armature, damping and
    dry friction, and random gravity.  ``principal_axes``: every axis one of +-e_x, +-e_y, +-e_z (the
    kinematics' specialised path for revolute joints)."""
    rng = np.random.default_rng(seed)
    bodies, parent = [], None
    for i in range(n):
        kind = "prismatic" if rng.random() < 0.3 else "revolute"
        axis = PRINCIPAL[i % 6] if principal_axes else rng.normal(size=3)
        lim = (-2.5, 2.5) if kind == "revolute" else (-0.3, 0.3)
        joint = JointSpec(f"j{i}", kind, axis=tuple(axis / np.linalg.norm(axis)), lower=lim[0], upper=lim[1],
                          damping=float(rng.uniform(0, 0.5)), friction=float(rng.uniform(0, 0.3)),
                          armature=float(rng.uniform(0, 0.2)))
        m = rng.uniform(0.5, 3.0)
        a, b, c = rng.uniform(0.05, 0.4, size=3)
        principal = m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        I = Q @ np.diag(principal) @ Q.T
        bodies.append(Body(f"b{i}", parent=parent, joint=joint, xyz=tuple(rng.uniform(-0.3, 0.3, 3)),
                           rpy=tuple(rng.uniform(-np.pi, np.pi, 3)), mass=m,
                           com=tuple(rng.uniform(-0.1, 0.1, 3)),
                           inertia=(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])))
        parent = f"b{i}"
    return ChainSpec(name=f"chain{n}", bodies=tuple(bodies), gravity=tuple(rng.normal(size=3) * 5))


def shipped(name):
    return ditsmc.robots.load(name)


def random_arm(tmp_path_factory, n, *, principal=False):
    spec = random_spec(100 + n, n, principal_axes=principal)
    path = tmp_path_factory.mktemp("chains") / f"{spec.name}.xml"
    path.write_text(write_mjcf(spec))
    return load_arm(path)


ARMS = ([("shipped", name) for name in ("paper", "planar3", "panda")] + [("chain", n) for n in range(1, 9)]
        + [("principal", 6)])


@pytest.fixture(scope="module", params=ARMS, ids=[f"{k}-{v}" for k, v in ARMS])
def arm(request, tmp_path_factory):
    kind, arg = request.param
    if kind == "shipped":
        return shipped(arg)
    return random_arm(tmp_path_factory, arg, principal=kind == "principal")


def close(a, b):
    return np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)))


def test_names_cover_every_shipped_arm():
    assert set(ditsmc.robots.names()) <= {arg for kind, arg in ARMS if kind == "shipped"}


def test_compiled_dynamics_match_pinocchio(arm):
    n = arm.n_joints
    cd = rb.CompiledDynamics(arm)
    model = arm.pinocchio_model
    data = model.createData()
    rng = np.random.default_rng(n)
    worst = np.zeros(5)
    types = set(arm.tree().joint_types)
    for _ in range(N_STATES):
        q, qd, qdd = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n)
        tau = rng.uniform(-30, 30, n)
        worst[0] = max(worst[0], close(cd.mass_matrix(q), arm.mass_matrix(q)))
        worst[1] = max(worst[1], close(cd.inverse_dynamics(q, qd, qdd), pin.rnea(model, data, q, qd, qdd)))
        worst[2] = max(worst[2], close(cd.bias(q, qd), pin.nonLinearEffects(model, data, q, qd)))
        worst[3] = max(worst[3], close(cd.gravity(q), arm.gravity(q)))
        x = np.concatenate([q, qd])
        worst[4] = max(worst[4], close(cd.forward_dynamics(x, tau), arm.forward_dynamics(x, tau)))
    assert np.all(worst <= TOL), (types, worst)


def test_random_chains_exercise_armature_damping_friction_and_both_joint_types(tmp_path_factory):
    trees = [random_arm(tmp_path_factory, n).tree() for n in range(1, 9)]
    kinds = {k for t in trees for k in t.joint_types}
    assert kinds == {"revolute", "prismatic"}
    for t in trees:
        assert np.all(t.armature > 0) and np.all(t.damping > 0) and np.all(t.friction > 0)
        assert np.all(np.abs(np.abs(t.axes) - 1) > 1e-3)  # not aligned with a frame axis


def test_principal_axes_take_the_specialised_kinematics(tmp_path_factory):
    """The packed tree marks a revolute joint about +-e_k (the specialised rotation) and nothing
    else: every joint of the Panda, the principal chain's revolute joints with their signs, no
    joint of a random chain."""
    T = rb.pack_tree(shipped("panda").tree())
    assert np.all(T[:-1, rb.T_PRINC] == 3.0)  # all about +z
    tree = random_arm(tmp_path_factory, 6, principal=True).tree()
    T = rb.pack_tree(tree)
    for i, kind in enumerate(tree.joint_types):
        k = int(np.argmax(np.abs(tree.axes[i])))
        expected = (k + 1) * np.sign(tree.axes[i][k]) if kind == "revolute" else 0.0
        assert T[i, rb.T_PRINC] == expected
    assert {abs(v) for v in T[:-1, rb.T_PRINC]} - {0.0} == {1.0, 2.0, 3.0}
    assert (T[:-1, rb.T_PRINC] < 0).any()
    assert np.all(rb.pack_tree(random_arm(tmp_path_factory, 5).tree())[:-1, rb.T_PRINC] == 0.0)


def test_forward_dynamics_inverts_inverse_dynamics_without_passive_terms(arm):
    """An invariant beside pinocchio: qdd from forward dynamics, fed to RNEA (which has no damping
    or friction), gives back tau minus the passive torque."""
    n = arm.n_joints
    cd = rb.CompiledDynamics(arm)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q, qd, tau = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-20, 20, n)
        qdd = cd.forward_dynamics(np.concatenate([q, qd]), tau)[n:]
        back = cd.inverse_dynamics(q, qd, qdd) + arm.damping * qd + arm.friction * np.sign(qd)
        assert close(back, tau) <= 1e-10


def test_cholesky_refuses_a_matrix_that_is_not_positive_definite():
    M = np.array([[1.0, 2.0], [2.0, 1.0]])
    assert not rb.cholesky_solve(M.copy(), np.ones(2))
    A = np.array([[4.0, 1.0], [1.0, 3.0]])
    b = np.array([1.0, 2.0])
    y = b.copy()
    assert rb.cholesky_solve(A.copy(), y)
    np.testing.assert_allclose(y, np.linalg.solve(A, b), rtol=1e-15)


def test_pack_tree_refuses_an_unknown_joint_type():
    from dataclasses import replace
    tree = shipped("planar3").tree()
    with pytest.raises(ValueError, match=r"tree.joint_types\[1\] must be"):
        rb.pack_tree(replace(tree, joint_types=("revolute", "spherical", "revolute")))
