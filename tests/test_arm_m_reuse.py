"""The law's reuse of M_model(q_r) (controllers/_compiled_arm.py ``control``: Mm with its key Mk,
the model group ``H_MGROUP`` set by engine/arm.py ``model_groups``).

Oracles: a fresh CRBA of the same law call (an empty key), bit for bit, and pinocchio's mass
matrix to 1e-12 for the control call; in the engine, each run of a batch block against the same
scenario alone (bit for bit: a stale M in the block would move its bits) and against the Python
engine (``engine="python"``, the NumPy law and pinocchio: 1e-12 rad on the state, as
tests/test_arm_engine.py).  The block mixes two model trees (the Panda and the Panda with a
heavier hand: a model mismatch, the plant the stock Panda for all) and two initial states with
the start-up fade on, interleaved so that neighbouring runs share either the model but not the
faded q_r, or the faded q_r but not the model: a cache that ignored the group or the q_r would
hand a run its neighbour's M.
"""

from __future__ import annotations

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, Disturbance, FunctionReference, Scenario, robots, simulate, simulate_batch
from ditsmc.arms._compiled import NK, packed_tree
from ditsmc.controllers import _compiled_arm as law
from ditsmc.engine import arm as EA

TS = 0.01
HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
POISON = 123.0


def sines(home: np.ndarray) -> FunctionReference:
    w = np.linspace(0.2, 0.6, home.size)
    return FunctionReference(lambda t: (home + 0.3 * np.sin(w * t[:, None]), 0.3 * w * np.cos(w * t[:, None])),
                             n_joints=home.size)


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


@pytest.fixture(scope="module")
def heavy_panda(panda, tmp_path_factory):
    """The Panda with its hand 0.5 kg heavier (the URDF's last mass): another model tree, the same structure."""
    from ditsmc.arms import load_arm

    text = robots.path("panda", "urdf").read_text()
    m_last = float(panda.tree().masses[-1])
    head, found, tail = text.rpartition(f'<mass value="{m_last!r}"/>')
    assert found
    path = tmp_path_factory.mktemp("heavy") / "panda_heavy.urdf"
    path.write_text(head + f'<mass value="{m_last + 0.5!r}"/>' + tail)
    heavy = load_arm(path)
    assert heavy.tree().masses[-1] == pytest.approx(m_last + 0.5)
    return heavy


# ---------------------------------------------------------------- the key, on one control call
class _Call:
    """One ``control`` call of ADITSMC on the Panda without the fade (q_r(k) = xr[:n] exactly)."""

    def __init__(self, arm):
        ctrl = ADITSMC(ditsmc.discretize(arm, TS), startup_time=0.0, d_hat0="zero")
        self.n = n = arm.n_joints
        self.P = law.law_params(ctrl)
        self.T = packed_tree(arm)
        self.K, self.Mw = np.zeros((n, NK)), np.zeros((n, n))
        self.Mm, self.Mk = np.zeros((n, n)), np.full(n + 1, -1.0)

    def __call__(self, q: np.ndarray, group: float) -> None:
        n = self.n
        self.P[law.H_MGROUP] = group
        xr = np.concatenate([q, np.zeros(n)])
        law.control(0, self.P, self.T, np.zeros(law.n_state(n)), xr.copy(), xr, xr.copy(), TS, self.K, self.Mm,
                    self.Mw, self.Mk, np.zeros(n), np.zeros(n), np.zeros(8 * n), np.zeros(2 * n), np.zeros(n),
                    np.zeros(n), np.zeros(4 * n))

    def fresh(self, q: np.ndarray) -> np.ndarray:
        """M(q) of a call with an empty key, in a call object of its own."""
        other = _Call.__new__(_Call)
        other.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()})
        other.Mk[0] = -1.0
        other(q, -1.0)
        return other.Mm.copy()

    def poison(self) -> None:
        self.Mm[:] = POISON  # a reused M stays poisoned, a computed one does not


def test_the_key_reuses_m_only_for_the_same_group_and_the_same_q_bits(panda):
    call = _Call(panda)
    q = HOME.copy()
    call(q, 0.0)
    M = call.Mm.copy()
    np.testing.assert_allclose(M, panda.mass_matrix(q) + np.diag(panda.armature), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(M, call.fresh(q))
    assert call.Mk[0] == 0.0 and np.array_equal(call.Mk[1:], q)
    call.poison()
    call(q.copy(), 0.0)  # the same group, the same bits: reused
    assert (call.Mm == POISON).all()
    call(q, 1.0)  # another group: computed, the key now names it
    np.testing.assert_array_equal(call.Mm, M)
    assert call.Mk[0] == 1.0
    for j in range(7):  # one entry one ulp away: computed (each joint, both directions)
        for to in (np.inf, -np.inf):
            q2 = q.copy()
            q2[j] = np.nextafter(q[j], to)
            call.poison()
            call(q2, 1.0)
            np.testing.assert_array_equal(call.Mm, call.fresh(q2))


def test_the_key_tells_minus_zero_and_never_matches_nan(panda):
    call = _Call(panda)
    q = HOME.copy()
    q[0] = 0.0
    call(q, 0.0)
    q2 = q.copy()
    q2[0] = -0.0
    assert (q2 == q).all()  # equal as values, not as bits
    call.poison()
    call(q2, 0.0)
    np.testing.assert_array_equal(call.Mm, call.fresh(q2))
    assert np.signbit(call.Mk[1])
    q3 = q.copy()
    q3[3] = np.nan
    call(q3, 0.0)
    call.poison()
    call(q3, 0.0)  # NaN != NaN: computed again (not left poisoned)
    assert not (call.Mm == POISON).any()


def test_group_minus_one_never_reuses(panda):
    call = _Call(panda)
    call(HOME, -1.0)
    assert call.Mk[0] == -1.0
    call.poison()
    call(HOME, -1.0)
    np.testing.assert_array_equal(call.Mm, call.fresh(HOME))
    assert law.law_params(ADITSMC(ditsmc.discretize(panda, TS)))[law.H_MGROUP] == -1.0


def test_model_groups_are_byte_equal_trees(panda, heavy_panda):
    a, b = packed_tree(panda), packed_tree(heavy_panda)
    c = a.copy()
    zero = np.flatnonzero(c == 0.0)[0]
    c.flat[zero] = -0.0  # equal values, other bytes: its own group (a reuse missed, never a wrong one)
    np.testing.assert_array_equal(EA.model_groups(np.stack([a, b, a.copy(), c, b])), [0, 1, 0, 2, 1])


# ---------------------------------------------------------------- a mixed block in the engine
def test_a_block_of_two_models_and_two_starts_gives_each_run_its_own_bits(panda, heavy_panda):
    ref = sines(HOME)
    stock_model, heavy_model = ditsmc.discretize(panda, TS), ditsmc.discretize(heavy_panda, TS)
    ctrls = {"A": ADITSMC(stock_model, startup_time=0.5), "B": ADITSMC(heavy_model, startup_time=0.5)}
    starts = {"a": np.r_[HOME + 0.05, np.zeros(7)], "b": np.r_[HOME - 0.04, np.zeros(7)]}
    # neighbours share the model or the start, never both; the cycle repeats so both orders occur
    order = ["Aa", "Ba", "Bb", "Ab"] * 2
    noise = Disturbance(torque_noise_std=0.02)  # no measurement noise: equal starts, equal faded q_r
    # one seed: the runs differ by model and start only (the streams are the runs' own anyway)
    scenarios = [Scenario(ctrls[key[0]], plant=panda, x0=tuple(starts[key[1]]), disturbance=noise, seed=7)
                 for key in order]
    kw = {"duration": 1.0}  # the fade (0.5 s) and after it, where all runs share q_r
    assert EA.lane_groups(np.stack([packed_tree(panda)] * len(order))) == [(0, len(order))]  # one lane block
    batch = simulate_batch(scenarios, ref, transient=0.0, keep_trajectories=True, workers=1,
                           block_size=len(order), **kw)
    alone = []
    for i, sc in enumerate(scenarios):
        one = simulate(sc.controller, ref, plant=panda, x0=sc.x0, disturbance=noise, seed=sc.seed, **kw)
        kept = batch.results[i]
        for key in ("x", "u", "d"):
            np.testing.assert_array_equal(getattr(kept, key), getattr(one, key), err_msg=f"run {i} {key}")
        for key in one.internals:
            np.testing.assert_array_equal(kept.internals[key], one.internals[key], err_msg=f"run {i} {key}")
        slow = simulate(sc.controller, ref, plant=panda, x0=sc.x0, disturbance=noise, seed=sc.seed,
                        engine="python", **kw)
        assert one.config["engine"] == "compiled" and slow.config["engine"] == "python"
        assert np.abs(one.x - slow.x).max() <= 1e-12
        assert np.abs(one.u - slow.u).max() <= 1e-9
        alone.append(one)
    # the mix matters: the heavier model moves the torque (Aa, Ba), and so does the start (Ba, Bb)
    assert np.abs(alone[0].u - alone[1].u).max() > 1e-3
    assert np.abs(alone[1].u[:50] - alone[2].u[:50]).max() > 1e-3
    np.testing.assert_array_equal(alone[0].u, alone[4].u)  # the same scenario twice: the same bits


# ---------------------------------------------------------------- ctrl.step (contract_step)
def test_ctrl_step_on_a_set_point_reuses_m_and_equals_step_reference(panda):
    """A constant reference repeats q_r(k) bit for bit after the fade: ``step()`` reuses its M
    every step (its array keeps M and the key); it must still equal the NumPy law.  Started
    0.6 rad off with the fade off, the torques clip (the Cholesky copy of M is used)."""
    from ditsmc.arms._compiled import CompiledDynamics

    n = 7
    dyn = CompiledDynamics(panda)
    xr = np.r_[HOME, np.zeros(n)]
    for opts, dq in (({"startup_time": 0.3}, 0.1), ({"startup_time": 0.0}, 0.6)):
        fast, slow = (ADITSMC(ditsmc.discretize(panda, TS), **opts) for _ in range(2))
        x = np.r_[HOME + dq, np.zeros(n)]
        clipped = 0
        for _ in range(80):
            ua, ub = fast.step(x, xr, xr), slow.step_reference(x, xr, xr)
            assert np.abs(ua - ub).max() <= 1e-9
            clipped += bool(fast.last.saturated.any())
            h = TS / 2
            for _ in range(2):  # RK4 x 2 of the plant on ub
                k1 = dyn.forward_dynamics(x, ub)
                k2 = dyn.forward_dynamics(x + 0.5 * h * k1, ub)
                k3 = dyn.forward_dynamics(x + 0.5 * h * k2, ub)
                k4 = dyn.forward_dynamics(x + h * k3, ub)
                x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        assert type(fast._fast).__name__ == "_ArmFastStep"
        B, o_Mk = fast._fast.B, law.blob_layout(n)[7]
        assert B[o_Mk] == 0.0 and np.array_equal(B[o_Mk + 1:o_Mk + 1 + n], HOME)  # the key: group 0, q_r
        if dq > 0.5:
            assert clipped > 0
