"""The articulated-body algorithm over lanes (ditsmc.arms._compiled_soa) against pinocchio, bit
for bit against the scalar kernel, every lane of every width equal to the same run alone; and the
engine's lane kernel (engine._arm_kernel.advance_lanes) giving a run the bits of simulate().

Oracle: pinocchio's ``aba`` (the passive torque -b qd - f sign(qd) taken off tau first, as
RigidBodyArm.forward_dynamics does), 1e-10 relative as in test_rigid_body.py (exact recursive
algorithms in double precision differ by ~1e-15; a wrong axis, offset or inertia shows at 1e-3).
Bit for bit against ``_compiled.aba`` is the lane kernel's promise (the same expressions in the
order written, contraction only, on both sides): a one-term slip in either shows.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
import test_rigid_body
from test_rigid_body import random_arm, random_spec, shipped

from ditsmc.arms import ChainSpec, load_arm, write_mjcf
from ditsmc.arms import _compiled as rb
from ditsmc.arms import _compiled_soa as soa

arm = test_rigid_body.arm  # the same fixture: every shipped arm and random chains of 1-8 joints

TOL = 1e-10
N_STATES = 200  # per arm, in blocks of LANES


def lanes(T, q, qd, tau):
    """aba_lanes on the columns of q, qd, tau (n, W): (qdd (n, W), ok (W,))."""
    n, W = q.shape
    TL = soa.lane_trees([T] * W)
    qdd, ok = np.zeros((n, W)), np.ones(W)
    soa.aba_lanes(TL, np.ascontiguousarray(q), np.ascontiguousarray(qd), np.ascontiguousarray(tau),
                  soa.lane_workspace(n), soa.lane_scratch(), qdd, ok)
    return qdd, ok


def states(rng, n, W):
    return rng.uniform(-3, 3, (n, W)), rng.uniform(-3, 3, (n, W)), rng.uniform(-30, 30, (n, W))


def close(a, b):
    return np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)))


def test_lanes_match_pinocchio_and_equal_the_scalar_aba(arm):
    n = arm.n_joints
    T = rb.pack_tree(arm.tree())
    model = arm.pinocchio_model
    data = model.createData()
    rng = np.random.default_rng(2000 + n)
    K, out = rb.workspace(n), np.zeros(n)
    worst_pin = 0.0
    for _ in range(N_STATES // soa.LANES + 1):
        q, qd, tau = states(rng, n, soa.LANES)
        qdd, ok = lanes(T, q, qd, tau)
        assert ok.all()
        for l in range(soa.LANES):
            ref = pin.aba(model, data, q[:, l], qd[:, l],
                          tau[:, l] - arm.damping * qd[:, l] - arm.friction * np.sign(qd[:, l]))
            worst_pin = max(worst_pin, close(qdd[:, l], ref))
            assert rb.aba(T, q[:, l].copy(), qd[:, l].copy(), tau[:, l].copy(), K, out)
            np.testing.assert_array_equal(qdd[:, l], out)  # the scalar kernel's bits
    assert worst_pin <= TOL, worst_pin


def _branching_arm(principal, tmp_path):
    """Bodies 1 and 2 on body 0, 3 and 5 on body 1, body 4 a second root (6 joints)."""
    spec = random_spec(77, 6, principal_axes=principal)
    parents = [None, "b0", "b0", "b1", None, "b1"]
    bodies = [dataclasses.replace(b, parent=p) for b, p in zip(spec.bodies, parents)]
    path = tmp_path / "tree.xml"
    path.write_text(write_mjcf(ChainSpec(spec.name, tuple(bodies), gravity=spec.gravity)))
    return load_arm(path)


@pytest.mark.parametrize("principal", [False, True])
def test_a_branching_trees_mass_matrix_is_pinocchios_whatever_its_scratch_held(principal, tmp_path):
    """The CRBA writes M(i, j) along each joint's path to its root; the pairs on no common path
    are 0 in a tree (here 2 with 3, 1 with 4, the second root 5 with all), written as 0: the engine's M
    scratch may hold another run's M, and forward_dynamics leaves a Cholesky factor in it.
    Oracle: pinocchio's ``crba`` (its upper triangle mirrored) and ``aba``, 1e-10, from a scratch
    full of NaN and after a forward_dynamics call on the same scratch."""
    arm = _branching_arm(principal, tmp_path)
    n = arm.n_joints
    T = rb.pack_tree(arm.tree())
    model, data = arm.pinocchio_model, arm.pinocchio_model.createData()
    rng = np.random.default_rng(12)
    K, M, zero, qdd = rb.workspace(n), np.full((n, n), np.nan), np.zeros(n), np.zeros(n)
    for _ in range(20):
        q, qd, tau = (v[:, 0] for v in states(rng, n, 1))
        rb.crba(T, q, K, M)
        ref = pin.crba(model, data, q)
        ref = np.triu(ref) + np.triu(ref, 1).T  # pinocchio's model holds the armature
        assert close(M, ref) <= TOL
        assert (M[2, 3], M[1, 4], M[5, 0]) == (0.0, 0.0, 0.0)
        assert rb.forward_dynamics(T, q, qd, tau, K, M, zero, qdd)  # leaves its factor in M
        ref = pin.aba(model, data, q, qd, tau - arm.damping * qd - arm.friction * np.sign(qd))
        assert close(qdd, ref) <= TOL


@pytest.mark.parametrize("principal", [False, True])
def test_a_branching_tree_matches_pinocchio_and_the_scalar_aba(principal, tmp_path):
    """A tree, not a chain (the shipped arms and random chains give every joint one child at most):
    bodies 1 and 2 on body 0, 3 and 5 on body 1, body 4 a second root (pinocchio numbers the joints
    depth first: parents -1, 0, 1, 1, 0, -1).  The lane ABA
    starts a joint's articulated inertia where its first child hands it on and adds the others'
    (pass 2), and hands nothing to the base: against pinocchio (1e-10) and the scalar kernel's bits."""
    arm = _branching_arm(principal, tmp_path)
    n = arm.n_joints
    T = rb.pack_tree(arm.tree())
    parent = list(T[:n, rb.T_PARENT].astype(int))
    assert parent.count(-1) == 2 and parent.count(0) == 2 and parent.count(1) == 2, parent
    model, data = arm.pinocchio_model, arm.pinocchio_model.createData()
    rng = np.random.default_rng(11)
    K, out = rb.workspace(n), np.zeros(n)
    for W in (soa.LANES, 13):
        q, qd, tau = states(rng, n, W)
        qdd, ok = lanes(T, q, qd, tau)
        assert ok.all()
        for l in range(W):
            ref = pin.aba(model, data, q[:, l], qd[:, l],
                          tau[:, l] - arm.damping * qd[:, l] - arm.friction * np.sign(qd[:, l]))
            assert close(qdd[:, l], ref) <= TOL
            assert rb.aba(T, q[:, l].copy(), qd[:, l].copy(), tau[:, l].copy(), K, out)
            np.testing.assert_array_equal(qdd[:, l], out)


def test_lane_tables_and_workspaces_are_used_on_64_byte_boundaries():
    """Unaligned workspaces (as numba or numpy may allocate them) give the same bits as aligned
    ones: aba_lanes starts K and X on a cache line itself; lane_trees allocates on one, and fills
    the unused lanes with tree 0."""
    arm = shipped("panda")
    n = arm.n_joints
    T = rb.pack_tree(arm.tree())
    TL = soa.lane_trees([T] * 5)
    assert TL.ctypes.data % 64 == 0
    np.testing.assert_array_equal(TL.reshape(n + 1, rb.NT, soa.LANES)[..., 5:], np.repeat(T[..., None], soa.LANES - 5, -1))
    q, qd, tau = states(np.random.default_rng(5), n, 5)
    results = []
    for shift in range(8):
        K = np.zeros(soa.lane_workspace(n).size + 8)[shift:shift + soa.lane_workspace(n).size]
        X = np.zeros(soa.lane_scratch().size + 8)[shift:shift + soa.lane_scratch().size]
        qdd, ok = np.zeros((n, 5)), np.ones(5)
        soa.aba_lanes(TL, q, qd, tau, K, X, qdd, ok)
        results.append(qdd)
    for r in results[1:]:
        np.testing.assert_array_equal(r, results[0])
    np.testing.assert_array_equal(results[0], lanes(T, q, qd, tau)[0])


@pytest.mark.parametrize("name", ["panda", "chain-7", "chain-3", "principal-6"])
def test_every_lane_of_every_width_equals_the_run_alone(name, tmp_path_factory):
    """A state's qdd is the same bits at any lane of any width 1..LANES (the vector body and the
    scalar remainder of each lane loop compute the same operations), whatever the other lanes hold:
    random states, a diverged lane (inf, NaN, 1e300) and repeated states beside it."""
    kind, _, arg = name.partition("-")
    arm = shipped(name) if kind == "panda" else random_arm(tmp_path_factory, int(arg), principal=kind == "principal")
    n = arm.n_joints
    T = rb.pack_tree(arm.tree())
    rng = np.random.default_rng(7)
    q, qd, tau = states(rng, n, soa.LANES)
    alone = np.column_stack([lanes(T, q[:, l:l + 1], qd[:, l:l + 1], tau[:, l:l + 1])[0][:, 0]
                             for l in range(soa.LANES)])
    for W in sorted({1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, soa.LANES - 1, soa.LANES}):
        for start in sorted({0, 1, soa.LANES - W}):
            if start + W > soa.LANES:
                continue
            sl = slice(start, start + W)
            qdd, _ = lanes(T, q[:, sl], qd[:, sl], tau[:, sl])
            np.testing.assert_array_equal(qdd, alone[:, sl], err_msg=f"W={W}, lanes {start}..{start + W - 1}")
    # the run of interest (column 0) at every lane, the others diverged or garbage
    bad_q = np.full((n, soa.LANES), np.nan)
    bad_q[:, ::3] = np.inf
    bad_q[:, 1::3] = 1e300
    for l in range(soa.LANES):
        qq, qqd, tt = bad_q.copy(), bad_q.copy(), bad_q.copy()
        qq[:, l], qqd[:, l], tt[:, l] = q[:, 0], qd[:, 0], tau[:, 0]
        with np.errstate(all="raise"):  # compiled code raises no floating-point warnings
            qdd, ok = lanes(T, qq, qqd, tt)
        np.testing.assert_array_equal(qdd[:, l], alone[:, 0], err_msg=f"lane {l}")
        assert ok[l] == 1.0


def test_lane_trees_with_other_numbers_and_a_bad_pivot():
    """Lanes share the structure, not the numbers: a heavier payload in one lane gives that lane
    the payload's dynamics (against the scalar kernel on the same tree) and leaves the others' bits;
    a zero pivot in one lane clears that lane's ok only."""
    arm = shipped("planar3")
    T = rb.pack_tree(arm.tree())
    heavy = T.copy()
    heavy[2, rb.T_MASS] *= 3.0
    heavy[2, rb.T_H:rb.T_H + 3] *= 3.0
    heavy[2, rb.T_IO:rb.T_IO + 9] *= 3.0
    zero = T.copy()
    zero[2, rb.T_MASS] = 0.0
    zero[2, rb.T_H:rb.T_H + 3] = 0.0
    zero[2, rb.T_IO:rb.T_IO + 9] = 0.0
    zero[2, rb.T_ARM] = 0.0
    rng = np.random.default_rng(3)
    q, qd, tau = states(rng, 3, 3)
    qdd, ok = np.zeros((3, 3)), np.ones(3)
    soa.aba_lanes(soa.lane_trees([T, heavy, zero]), q, qd, tau, soa.lane_workspace(3), soa.lane_scratch(), qdd, ok)
    assert list(ok) == [1.0, 1.0, 0.0]
    np.testing.assert_array_equal(qdd[:, 0], lanes(T, q[:, :1], qd[:, :1], tau[:, :1])[0][:, 0])
    out = np.zeros(3)
    rb.aba(heavy, q[:, 1].copy(), qd[:, 1].copy(), tau[:, 1].copy(), rb.workspace(3), out)
    np.testing.assert_array_equal(qdd[:, 1], out)
    rb.aba(T, q[:, 1].copy(), qd[:, 1].copy(), tau[:, 1].copy(), rb.workspace(3), out)
    assert close(qdd[:, 1], out) > 1e-3  # the payload shows


def test_lane_trees_refuses_another_structure_and_too_many_lanes():
    T = rb.pack_tree(shipped("planar3").tree())
    other = T.copy()
    other[1, rb.T_TYPE] = 1.0
    with pytest.raises(ValueError, match=r"trees\[1\] has another structure"):
        soa.lane_trees([T, other])
    with pytest.raises(ValueError, match="1 to LANES"):
        soa.lane_trees([T] * (soa.LANES + 1))
    assert soa.structure_key(T) != soa.structure_key(other)


# ---------------------------------------------------------------- the closed loop on lanes
def _same_run(kept, alone):
    assert kept.status == alone.status and kept.diverged_at == alone.diverged_at
    for key in ("x", "u", "d"):
        np.testing.assert_array_equal(getattr(kept, key), getattr(alone, key))
    for key in alone.internals:
        np.testing.assert_array_equal(kept.internals[key], alone.internals[key])
    np.testing.assert_array_equal(kept.saturation, alone.saturation)


@pytest.mark.parametrize("name, R", [("planar3", 6), ("panda", 9)])
def test_closed_loop_run_at_every_lane_equals_the_run_alone(name, R, monkeypatch):
    """The run of interest (per-joint gains, torque limits, noise on torque, position and velocity,
    every step recorded) at each lane of one lane block (R runs), beside runs that diverge at
    different steps and runs of other gains: its record equals ``simulate``'s, bit for bit (the
    run alone goes through the scalar kernel)."""
    from test_arm_engine import PANDA_HOME, PLANAR3_HOME, sines_about

    import ditsmc
    from ditsmc import ADITSMC, Disturbance, Scenario, simulate, simulate_batch

    arm = shipped(name)
    n = arm.n_joints
    home = PANDA_HOME if name == "panda" else PLANAR3_HOME
    model = ditsmc.discretize(arm, 0.01)
    ref = sines_about(home)
    noise = Disturbance(torque_noise_std=0.02, position_noise_std=1e-5, velocity_noise_std=1e-4)
    # from rest at q = 0 with the fade off: the torque limits clip, the anti-windup runs
    ours = Scenario(ADITSMC(model, zeta=np.linspace(0.03, 0.2, n), startup_time=0.0), disturbance=noise, seed=5,
                    x0=tuple(np.zeros(2 * n)))
    alone = simulate(ours.controller, ref, duration=1.0, disturbance=noise, seed=5, x0=ours.x0)
    assert alone.status == "ok" and alone.saturation.max() > 0
    others = []
    for j in range(R - 1):
        if j % 2 == 0:  # diverges: torque noise far past the limits, at a step that depends on the seed
            others.append(Scenario(ADITSMC(model), disturbance=Disturbance(torque_noise_std=3e3 * (1 + j)), seed=j))
        else:
            others.append(Scenario(ADITSMC(model, zeta=0.05 * j), disturbance=noise, seed=100 + j))
    from ditsmc.engine import arm as EA

    def scalar_kernel(*args):
        raise AssertionError("the batch ran on the scalar kernel, not on lanes")

    monkeypatch.setattr(EA.AK, "advance", scalar_kernel)  # the run alone has run already
    for lane in range(R):
        batch = simulate_batch(others[:lane] + [ours] + others[lane:], ref, duration=1.0, transient=0.0,
                               keep_trajectories=True, workers=1, state_bound=50.0)
        assert sum(s != "ok" for s in batch.status) >= (R - 1) // 2  # the diverging neighbours did
        _same_run(batch.results[lane], alone)


def test_lane_groups():
    from ditsmc.engine.arm import MIN_LANES, lane_groups

    T = rb.pack_tree(shipped("planar3").tree())
    TP = np.repeat(T[None], 70, axis=0)
    assert lane_groups(TP[:MIN_LANES - 1]) is None
    assert lane_groups(TP[:MIN_LANES]) == [(0, MIN_LANES)]
    groups = lane_groups(TP)
    assert groups[0][0] == 0 and groups[-1][1] == 70 and all(b - a <= soa.LANES for a, b in groups)
    assert max(b - a for a, b in groups) - min(b - a for a, b in groups) <= 1  # even
    mixed = TP.copy()
    mixed[5, 1, rb.T_TYPE] = 1.0
    assert lane_groups(mixed) is None


def test_a_payload_sweep_shares_a_lane_block(tmp_path, monkeypatch):
    """Plants that differ in their numbers only (the last link 1.0-1.6 times as heavy) run in one
    lane block, each lane on its own plant: every run equals its run alone (simulate(plant=))."""
    from test_arm_engine import PLANAR3_HOME, sines_about

    import ditsmc
    from ditsmc import ADITSMC, Disturbance, Scenario, simulate, simulate_batch
    from ditsmc.arms import load_arm
    from ditsmc.engine import arm as EA

    text = ditsmc.robots.path("planar3", "urdf").read_text()
    arm = shipped("planar3")
    m_last = float(arm.tree().masses[-1])
    head, found, tail = text.rpartition(f'<mass value="{m_last!r}"/>')
    assert found
    plants = []
    for j, f in enumerate((1.0, 1.2, 1.4, 1.6, 1.1)):
        path = tmp_path / f"heavy{j}.urdf"
        path.write_text(head + f'<mass value="{f * m_last!r}"/>' + tail)
        plants.append(load_arm(path))
    ctrl = ADITSMC(ditsmc.discretize(arm, 0.01))
    ref, noise = sines_about(PLANAR3_HOME), Disturbance(torque_noise_std=0.02)
    alone = [simulate(ctrl, ref, duration=1.0, disturbance=noise, seed=j, plant=p) for j, p in enumerate(plants)]

    def scalar_kernel(*args):
        raise AssertionError("the batch ran on the scalar kernel, not on lanes")

    monkeypatch.setattr(EA.AK, "advance", scalar_kernel)
    batch = simulate_batch([Scenario(ctrl, plant=p, disturbance=noise, seed=j) for j, p in enumerate(plants)], ref,
                           duration=1.0, transient=0.0, keep_trajectories=True, workers=1)
    for kept, one in zip(batch.results, alone):
        _same_run(kept, one)
    assert np.abs(alone[0].x - alone[3].x).max() > 1e-6  # the payload mattered
