"""Shared checks of an arm's dynamics against MuJoCo and invariants (used by test_arms and
test_robots)."""

from __future__ import annotations

import numpy as np

N_STATES = 200  # the "200 random states"


def random_states(arm, rng, n=N_STATES):
    """q strictly inside the position limits (MuJoCo's limit constraints stay inactive), ±pi
    where unlimited; qd, tau normal."""
    lim = arm.position_limits if arm.position_limits is not None else np.tile([-np.inf, np.inf], (arm.n_joints, 1))
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -np.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], np.pi)
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * 0.98
    q = mid + rng.uniform(-1, 1, size=(n, arm.n_joints)) * half
    qd = rng.normal(size=(n, arm.n_joints)) * 1.5
    tau = rng.normal(size=(n, arm.n_joints)) * 5
    return q, qd, tau


def full_inertia(mujoco, m, d):
    """mj_fullM's signature changed in MuJoCo 4 (m, d, dst); 3.x took (m, dst, qM)."""
    out = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, out)
    except TypeError:
        mujoco.mj_fullM(m, out, d.qM)
    return out


def mujoco_dynamics(mujoco, m, d, q, qd, tau):
    """MuJoCo's M, C qd + G and qacc (torque as qfrc_applied, damping as its passive force)."""
    d.qpos[:], d.qvel[:], d.qfrc_applied[:], d.ctrl[:] = q, qd, tau, 0
    mujoco.mj_forward(m, d)
    return full_inertia(mujoco, m, d), d.qfrc_bias.copy(), d.qacc.copy()


def close(a, b, rel):
    """|a - b| <= rel * max(1, |b|): relative to the size of the quantity (M of order 0.01-30,
    torques up to ~200 N*m, accelerations up to ~1e3 rad/s^2)."""
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) <= rel * max(1.0, np.max(np.abs(b)))


def assert_same_dynamics(arms, mj, rng, *, rel=1e-10):
    """All arms and MuJoCo (if given) agree on M, C qd + G and the forward dynamics at
    N_STATES random states. 1e-10 relative: every implementation is an exact recursive
    algorithm in double precision (they differ by ~1e-15 relative); a wrong axis, offset,
    inertia, damping or armature shows at 1e-3 or more."""
    ref = arms[0]
    worst = 0.0
    for q, qd, tau in zip(*random_states(ref, rng)):
        x = np.concatenate([q, qd])
        M0, b0, a0 = ref.mass_matrix(q), ref.coriolis_matrix(q, qd) @ qd + ref.gravity(q), ref.forward_dynamics(x, tau)[ref.n_joints:]
        others = [(a.mass_matrix(q), a.coriolis_matrix(q, qd) @ qd + a.gravity(q), a.forward_dynamics(x, tau)[a.n_joints:]) for a in arms[1:]]
        if mj is not None:
            mujoco, m, d = mj
            M, bias, qacc = mujoco_dynamics(mujoco, m, d, q, qd, tau)
            others.append((M, bias, qacc))
        for M, bias, acc in others:
            assert close(M, M0, rel), (q, M - M0)
            assert close(bias, b0, rel), (q, qd, bias - b0)
            assert close(acc, a0, rel), (q, qd, tau, acc - a0)
            worst = max(worst, np.abs(M - M0).max(), np.abs(bias - b0).max(), np.abs(acc - a0).max())
    return worst


def mdot_minus_2c_asymmetry(arm, rng, n=N_STATES, h=1e-3):
    """max |N + N^T| for N = dM/dt - 2C at n random states.

    dM/dt = |qd| dM/ds along the unit direction u = qd/|qd|, by a 4th-order central difference
    with step h = 1e-3 in s: truncation ~h^4/30 |d^5M/ds^5| ~ 1e-12 |M|, rounding
    ~1.5 eps |M| / h ~ 1e-11 for |M| ~ 30 kg*m^2; times |qd| (< 6 rad/s) that is < 1e-10, so a
    bound of 1e-9 has a margin of 10 while a wrong C (a sign, a missing term) shows at 1e-2.
    """
    worst = 0.0
    for q, qd, _ in zip(*random_states(arm, rng, n)):
        speed = np.linalg.norm(qd)
        u = qd / speed
        Mf = [arm.mass_matrix(q + k * h * u) for k in (-2, -1, 1, 2)]
        Mdot = speed * (Mf[0] - 8 * Mf[1] + 8 * Mf[2] - Mf[3]) / (12 * h)
        N = Mdot - 2 * arm.coriolis_matrix(q, qd)
        worst = max(worst, np.abs(N + N.T).max())
    return worst
