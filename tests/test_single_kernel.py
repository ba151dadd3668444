"""The single-run kernel (``engine/_single.py``, what ``simulate`` runs on the paper's arm)
against the batch kernel (``engine/_kernel.py``, what ``simulate_batch`` runs), bit for bit.

The two are separate compiled loops over the same inline arithmetic; the oracle for each is the
other, in a batch where the run sits at several positions beside other runs (the batch kernel
vectorizes across runs, four to a vector), and the Python engine and the hand-written loop
(``tests/test_engine.py``, ``tests/test_hand_loop.py``) for both.  Every output is compared with
``array_equal``: status, stop step, the state-bound component and value, the eight metric
accumulators, the last torque, the disturbance of the last sample, and every recorded row and
disturbance up to the stop.
"""

import numpy as np
import pytest

import ditsmc
from ditsmc import (
    ADITSMC,
    DITSMC,
    DSMC,
    Disturbance,
    Scenario,
    engine,
    simulate,
    simulate_batch,
)
from ditsmc._fastmath import abs_pow, abs_pow1
from ditsmc.engine import _kernel as K
from ditsmc.engine import _single, pack_params, run_block, run_single
from ditsmc.references import sample

N = 2500  # 25 s: past the first 2048-sample noise chunk
TORQUE = Disturbance(torque_noise_std=0.039)


def _cases():
    arm = ditsmc.TwoLinkArm()
    model = ditsmc.discretize(arm, 0.01)
    paper, cplx = ditsmc.PaperReference(), ditsmc.ComplexReference()
    return {
        "ADITSMC": dict(ctrl=ADITSMC(model), ref=paper, dist=TORQUE),
        "DITSMC c=15, complex, RK4 x1, torque and velocity noise": dict(
            ctrl=DITSMC(model, c=15.0), ref=cplx, substeps=1,
            dist=Disturbance(torque_noise_std=(0.05, 0.02), velocity_noise_std=1e-4)),
        "DSMC, payload, x0, position noise, step load": dict(
            ctrl=DSMC(model), ref=paper, plant=arm.with_payload(1.0), x0=(0.2, 0.7, -0.1, 0.3),
            dist=Disturbance(position_noise_std=1e-5, load=3.0, load_time=0.37)),
        "DSMC fixed linearization, RK4 x1": dict(ctrl=DSMC(model, linearization="fixed", c=8.0), ref=paper,
                                                substeps=1, dist=TORQUE),
        # ADITSMC with the fixed model diverges on the complex reference (step 52)
        "ADITSMC fixed linearization, complex": dict(ctrl=ADITSMC(model, linearization="fixed"), ref=cplx,
                                                     dist=TORQUE, stops=K.STATE_BOUND),
        "ADITSMC literal": dict(ctrl=ADITSMC(model, formulation="literal"), ref=paper, dist=TORQUE, stops=K.STATE_BOUND),
        "DITSMC literal, complex": dict(ctrl=DITSMC(model, formulation="literal"), ref=cplx, dist=TORQUE, stops=K.STATE_BOUND),
        "DSMC literal, state bound 1e5": dict(ctrl=DSMC(model, formulation="literal"), ref=paper, dist=TORQUE,
                                              state_bound=1e5, stops=K.STATE_BOUND),
        # noise that overflows the measurement: u(0) is not finite
        "torque not finite": dict(ctrl=ADITSMC(model), ref=paper, dist=Disturbance(position_noise_std=1e307), stops=K.TORQUE_NONFINITE),
        # a 1e306 N*m load from 21 s: the state leaves the floats at step 2101, in the second chunk
        "state not finite": dict(ctrl=DITSMC(model), ref=paper,
                                 dist=Disturbance(torque_noise_std=0.039, load=(1e306, 0.0), load_time=21.0), stops=K.STATE_NONFINITE),
        "state bound 2.3 rad, complex": dict(ctrl=ADITSMC(model), ref=cplx, dist=TORQUE, state_bound=2.3, stops=K.STATE_BOUND),
    }


CASES = _cases()


def _column(case, seed):
    ctrl = case["ctrl"]
    p = pack_params(ctrl, case.get("plant") or ctrl.model.arm, state_bound=case.get("state_bound", 1e3),
                    late_step=N // 2)
    _, xr = sample(case["ref"], ctrl.Ts, N, n_joints=2)
    x0 = np.array(case.get("x0") or (xr[0, 0], xr[0, 1], 0.0, 0.0))
    return p, x0, case["dist"].stream(n_joints=2, Ts=ctrl.Ts, seed=seed), xr


def _fillers(case, k):
    """k other runs for the batch: the same reference and substeps, other laws, seeds and noise,
    one of them diverging (literal)."""
    model = case["ctrl"].model
    ctrls = [ADITSMC(model, c=12.0), DSMC(model, formulation="literal"), DITSMC(model), DSMC(model, c=30.0)]
    out = []
    for i in range(k):
        dist = Disturbance(torque_noise_std=0.02 * (i + 1), velocity_noise_std=1e-5 * (i % 2))
        out.append(_column(dict(case, ctrl=ctrls[i % len(ctrls)], dist=dist, x0=None, plant=None,
                                state_bound=1e3) | ({} if i % 3 else {"x0": (0.1, 0.9, 0.0, 0.0)}), 50 + i))
    return out


def _fields(out, r):
    """Run r's outputs of a BlockOutput, up to its stop."""
    k = int(out.stop[r])
    return {"status": out.status[r], "stop": out.stop[r], "aux": out.aux[:, r], "acc": out.acc[:, r],
            "last_u": out.last_u[r], "last_d": out.last_d[r], "rec": out.rec[r, :k], "d": out.d[r, :k]}


def _assert_same(a, b):
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key


@pytest.mark.parametrize("name", list(CASES))
def test_single_kernel_equals_the_batch_kernel_at_every_position(name):
    """The run alone on the single-run kernel against the same run as column 0, 3 and 6 of a
    block of 7 on the batch kernel (and alone on it): every output bit for bit, the stop step
    and the partial record of a diverging run included."""
    case = CASES[name]
    substeps = case.get("substeps", 2)
    p, x0, _, xr = _column(case, 7)
    single = run_single(p, x0, _column(case, 7)[2], xr, n_steps=N, Ts=0.01, substeps=substeps, record=True)
    mine = _fields(single, 0)
    assert single.rec.shape == (1, N, K.REC_WIDTH)
    alone = run_block(p[:, None], x0[None], [_column(case, 7)[2]], xr, n_steps=N, Ts=0.01, substeps=substeps,
                      record=True)
    _assert_same(mine, _fields(alone, 0))
    for pos in (0, 3, 6):
        cols = _fillers(case, 6)
        cols.insert(pos, _column(case, 7))
        out = run_block(np.stack([c[0] for c in cols], axis=1), np.stack([c[1] for c in cols]), [c[2] for c in cols],
                        xr, n_steps=N, Ts=0.01, substeps=substeps, record=True)
        _assert_same(mine, _fields(out, pos))
    # the case does what its name says
    assert mine["status"] == case.get("stops", K.OK)
    assert (mine["stop"] == N) == (mine["status"] == K.OK)
    if mine["status"] == K.STATE_BOUND:
        assert mine["aux"][1] > case.get("state_bound", 1e3)
    if name == "state not finite":
        assert mine["stop"] == 2101
    if name == "state bound 2.3 rad, complex":
        assert 2.3 < mine["aux"][1] < 2.4 and mine["stop"] > 100


def test_single_kernel_without_record_and_in_other_chunks_keeps_its_bits():
    """Metrics only (no record), and chunks of 700 and 1 samples: the same accumulators, stop and last
    torque as one run in 2048-sample chunks (the state, memory and scores carried across calls)."""
    for name in ("ADITSMC", "state not finite", "DITSMC c=15, complex, RK4 x1, torque and velocity noise"):
        case = CASES[name]
        p, x0, _, xr = _column(case, 7)
        kw = dict(n_steps=N, Ts=0.01, substeps=case.get("substeps", 2))
        whole = run_single(p, x0, _column(case, 7)[2], xr, record=True, **kw)
        for chunk, record in ((700, True), (2048, False), (1, False)):
            part = run_single(p, x0, _column(case, 7)[2], xr, record=record, chunk=chunk, **kw)
            for key in ("status", "stop", "aux", "acc", "last_u", "last_d"):
                assert np.array_equal(getattr(whole, key), getattr(part, key), equal_nan=True), (name, chunk, key)
            if record:
                k = int(whole.stop[0])
                assert np.array_equal(whole.rec[:, :k], part.rec[:, :k]) and np.array_equal(whole.d, part.d)


@pytest.mark.parametrize("name", ["ADITSMC", "DSMC, payload, x0, position noise, step load", "ADITSMC literal",
                                  "DITSMC c=15, complex, RK4 x1, torque and velocity noise", "state bound 2.3 rad, complex"])
def test_simulate_equals_simulate_batch_bit_for_bit(name):
    """End to end: simulate (single-run kernel) against simulate_batch (batch kernel) with the
    run second of three: trajectory, torque, disturbance, internals, status, stop step and cause."""
    case = CASES[name]
    kw = dict(duration=N * 0.01, substeps=case.get("substeps", 2), state_bound=case.get("state_bound", 1e3))
    x0 = case.get("x0")
    sc = Scenario(case["ctrl"], plant=case.get("plant"), disturbance=case["dist"], seed=11, x0=x0)
    model = case["ctrl"].model
    others = [Scenario(DITSMC(model), disturbance=TORQUE, seed=1), Scenario(DSMC(model, formulation="literal"), seed=2)]
    batch = simulate_batch([others[0], sc, others[1]], case["ref"], keep_trajectories=True, block_size=3, **kw)
    a = simulate(case["ctrl"], case["ref"], plant=case.get("plant"), disturbance=case["dist"], seed=11, x0=x0,
                 on_divergence="return", **kw)
    b = batch.results[1]
    assert a.config["engine"] == "compiled"
    assert (a.status, a.diverged_at, a.cause) == (b.status, b.diverged_at, b.cause)
    for key in ("t", "x", "xr", "u", "d"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert a.internals.keys() == b.internals.keys()
    for key in a.internals:
        assert np.array_equal(a.internals[key], b.internals[key]), key


@pytest.mark.parametrize("omega, Ts, n", [(0.008 * np.pi, 0.01, 50_000), (1.7, 0.003, 20_000), (-0.3, 0.02, 5_000)])
def test_the_kernel_samples_the_paper_reference_as_sample_does(omega, Ts, n):
    """The single-run kernel samples PaperReference itself (libm's sin and cos in its loop):
    every row of a 500 s run and of two other frequencies and periods, bit for bit against
    ``references.sample`` (NumPy's sin and cos), and the run's outputs against the same run
    given sample()'s rows (which also checks cos q_r2, taken in the kernel)."""
    ctrl = ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), Ts))
    ref = ditsmc.PaperReference(omega=omega)
    p = pack_params(ctrl, ctrl.model.arm, state_bound=1e3, late_step=n // 2)
    _, xr = sample(ref, Ts, n, n_joints=2)
    x0 = np.array([xr[0, 0], xr[0, 1], 0.0, 0.0])
    given = run_single(p, x0, TORQUE.stream(n_joints=2, Ts=Ts, seed=3), xr, n_steps=n, Ts=Ts, substeps=2,
                       record=True)
    mine = np.full_like(xr, np.nan)
    mine[0] = xr[0]
    sampled = run_single(p, x0, TORQUE.stream(n_joints=2, Ts=Ts, seed=3), mine, n_steps=n, Ts=Ts, substeps=2,
                         record=True, paper_omega=omega)
    assert sampled.status[0] == K.OK
    assert np.array_equal(mine.view(np.int64), xr.view(np.int64))  # every bit, signed zeros too
    _assert_same(_fields(sampled, 0), _fields(given, 0))
    # in chunks: each call samples on from the row the last one wrote
    again = np.full_like(xr, np.nan)
    again[0] = xr[0]
    chunked = run_single(p, x0, TORQUE.stream(n_joints=2, Ts=Ts, seed=3), again, n_steps=n, Ts=Ts, substeps=2,
                         record=True, paper_omega=omega, chunk=777)
    assert np.array_equal(again.view(np.int64), xr.view(np.int64))
    _assert_same(_fields(chunked, 0), _fields(given, 0))


def test_simulate_runs_the_single_kernel_and_simulate_batch_the_batch_kernel(monkeypatch):
    kernels = []

    def spy(kernel):
        def call(*args):
            kernels.append(kernel)
            return kernel(*args)
        return call

    model = ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)
    p, x0, stream, xr = _column(CASES["ADITSMC"], 0)
    run_single(p, x0, stream, xr, n_steps=N, Ts=0.01, substeps=2, record=False)  # loaded (or compiled) here
    assert engine.single_kernel_pays()
    from ditsmc import _compile_notice

    monkeypatch.setattr(_compile_notice, "will_compile", lambda kernel: False)  # it would not: asserted above
    single, batch = _single.advance, K.advance
    monkeypatch.setattr(_single, "advance", spy(single))
    simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.5)
    assert kernels == [single]  # one call: the whole run
    monkeypatch.setattr(K, "advance", spy(batch))
    simulate_batch([Scenario(ADITSMC(model))], ditsmc.PaperReference(), duration=0.5, transient=0.0)
    assert kernels == [single, batch]


def test_a_process_with_the_batch_kernel_does_not_compile_the_single_one(monkeypatch):
    """Where the single-run kernel would compile (numba's cache empty for it) and the batch
    kernel is loaded, simulate runs on the batch kernel (the same bits); otherwise on the
    single-run one.  (A fresh process with an empty cache: ``tests/test_engine.py``'s split probe.)"""
    from ditsmc import _compile_notice

    assert K.advance.signatures or simulate_batch([Scenario(ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)))],
                                                  ditsmc.PaperReference(), duration=0.1, transient=0.0)
    monkeypatch.setattr(_compile_notice, "will_compile", lambda kernel: kernel is _single.advance)
    assert not engine.single_kernel_pays()
    monkeypatch.setattr(_compile_notice, "will_compile", lambda kernel: False)
    assert engine.single_kernel_pays()


def test_run_single_refuses_a_block():
    p = np.zeros((K.N_PARAMS, 2))
    with pytest.raises(ValueError, match="params must have shape"):
        run_single(p, np.zeros(4), None, np.zeros((2, 4)), n_steps=1, Ts=0.01, substeps=1, record=False)


def test_abs_pow1_is_abs_pow_for_one_number():
    """The single-run kernel's |x|^alpha against the batch kernel's, bit for bit: normal numbers
    over 300 decades, the mantissa near sqrt 2 (where the log kernel halves it), powers of two,
    signed zeros, the smallest normal double and below it, infinities, NaN."""
    from numba import njit

    @njit
    def each(x, alpha):
        out = np.empty_like(x)
        for i in range(x.size):
            out[i] = abs_pow1(x[i], alpha[i])
        return out

    rng = np.random.default_rng(5)
    x = np.r_[rng.normal(size=20_000) * 10.0 ** rng.uniform(-150, 150, 20_000),
              np.sqrt(2.0) * (1 + np.arange(-50, 50) * 2.2e-16), 2.0 ** np.arange(-1022, 1024, 7),
              0.0, -0.0, 2.2250738585072014e-308, -2.2250738585072014e-308, 1e-310, -5e-324, np.inf, -np.inf, np.nan]
    alpha = np.where(np.arange(x.size) % 3 == 0, 17 / 19, rng.uniform(0.05, 0.99, x.size))
    out = np.empty_like(x)
    work = np.empty_like(x)
    abs_pow(x, alpha, out, work, work.view(np.int64))
    got = each(x, alpha)
    assert np.array_equal(got.view(np.int64), out.view(np.int64))
