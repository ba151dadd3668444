"""The compiled engine against the Python reference loop, and batches against single runs."""

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DITSMC, DSMC, Disturbance, Scenario, simulate, simulate_batch
from ditsmc._fastmath import abs_pow, sincos
from ditsmc.paper import PAPER_TORQUE_NOISE_STD

NOISE = Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD)


def test_sincos_is_within_one_ulp_of_the_exact_value():
    """fdlibm kernels against sin/cos computed exactly (mpmath at 100 bits, rounded once): the
    oracle does not depend on the platform's libm or NumPy's SIMD paths, which differ by up to
    an ulp between CPUs.  Absolute error <= 1.2e-16 (measured 1.10e-16: one ulp of a result in
    [0.5, 1)) on [-1e3, 1e3], the engine's state bound, and at the multiples of pi/2 where the
    argument reduction works hardest."""
    import mpmath
    from numba import njit

    @njit
    def both(x):
        s = np.empty_like(x)
        c = np.empty_like(x)
        for i in range(x.size):
            s[i], c[i] = sincos(x[i])
        return s, c

    x = np.r_[np.random.default_rng(1).uniform(-1e3, 1e3, 3_000), np.linspace(-7, 7, 1_001), 0.0, -0.0,
              np.pi / 2 * np.arange(-636, 637, 7)]
    s, c = both(x)
    with mpmath.workprec(100):
        exact_s = np.array([float(mpmath.sin(mpmath.mpf(v))) for v in x])
        exact_c = np.array([float(mpmath.cos(mpmath.mpf(v))) for v in x])
    assert np.abs(s - exact_s).max() <= 1.2e-16
    assert np.abs(c - exact_c).max() <= 1.2e-16


def test_abs_pow_matches_numpy():
    """|x|^alpha by bit-split log/exp: relative error <= 3e-14 against numpy.power (the error
    of alpha * log|x| for |log x| up to 30 is 30 ulp); 0 below the smallest normal double."""
    rng = np.random.default_rng(2)
    x = np.r_[rng.normal(size=50_000) * 10.0 ** rng.uniform(-12, 3, 50_000), 1.0, 2.0, np.sqrt(2.0), 0.0, -0.0, 1e-310]
    alpha = np.where(np.arange(x.size) % 2 == 0, 17 / 19, rng.uniform(0.05, 0.99, x.size))
    out = np.empty_like(x)
    work = np.empty_like(x)
    abs_pow(x, alpha, out, work, work.view(np.int64))
    ref = np.abs(x) ** alpha
    normal = np.abs(x) >= 2.2250738585072014e-308
    assert np.max(np.abs(out[normal] - ref[normal]) / ref[normal]) <= 3e-14
    assert np.all(out[~normal] == 0.0)


# The engines are compared over 65 s, not 500 s (issue 13: the Python engine made these 22 s of
# the suite).  On these stable loops the gap does not grow with time (measured max |q_c - q_p|:
# 1.1e-14 rad by 60 s and 3.1e-14 by 500 s, DSMC; 2.2e-15 both, ADITSMC; complex reference
# 4.9e-15 and 1.2e-14), and 65 s holds what the comparison needs: the start-up transient, three
# boundaries of the engine's 2048-sample noise chunks, a quarter period of the paper's reference
# (q1 to its 1 rad maximum, qd1 through zero) and the complex reference's pass of q2 = pi (56 s),
# where M(q) is at its extreme.  The tolerances are 30x the 500 s gaps.
HORIZON = 65.0


@pytest.mark.parametrize("law", [DSMC, DITSMC, ADITSMC])
def test_compiled_equals_python_reference(model, law):
    """Same trajectory to 1e-12 rad over 65 s with torque noise (measured: 3e-14)."""
    kw = dict(duration=HORIZON, disturbance=NOISE, seed=0)
    a = simulate(law(model), ditsmc.PaperReference(), engine="compiled", **kw)
    b = simulate(law(model), ditsmc.PaperReference(), engine="python", **kw)
    assert a.config["engine"] == "compiled" and b.config["engine"] == "python"
    assert np.abs(a.q - b.q).max() <= 1e-12
    assert np.abs(a.qd - b.qd).max() <= 1e-10
    for key in ("sigma", "s", "E", "D_hat"):
        assert np.abs(a.internals[key] - b.internals[key]).max() <= 1e-10, key


def test_compiled_equals_python_on_the_complex_reference(model):
    kw = dict(duration=HORIZON, disturbance=Disturbance(torque_noise_std=0.05, velocity_noise_std=1e-5), seed=4)
    a = simulate(ADITSMC(model), ditsmc.ComplexReference(), engine="compiled", **kw)
    b = simulate(ADITSMC(model), ditsmc.ComplexReference(), engine="python", **kw)
    assert np.abs(a.q[:, 1] - np.pi).min() < 0.05  # the run passes q2 = pi
    assert np.abs(a.q - b.q).max() <= 1e-12


@pytest.mark.parametrize("law", [DSMC, DITSMC, ADITSMC])
@pytest.mark.parametrize("reference", [ditsmc.PaperReference(), ditsmc.ComplexReference()])
def test_literal_diverges_at_the_same_step_in_both_engines(model, law, reference):
    """The literal runs grow by about 10x per step and amplify rounding alike, so they are held
    to 1e-10 relative (measured: 2e-12) until they stop -- at the same step."""
    kw = dict(duration=5.0, disturbance=NOISE, seed=0, on_divergence="return")
    a = simulate(law(model, formulation="literal"), reference, engine="compiled", **kw)
    b = simulate(law(model, formulation="literal"), reference, engine="python", **kw)
    assert a.status == b.status == "diverged" and a.diverged_at == b.diverged_at
    assert np.all(np.abs(a.x - b.x) <= 1e-10 * (1 + np.abs(b.x)))


def grid(model, arm):
    """Varied scenarios: laws, formulations, gains, noise, payloads, one that diverges."""
    out = []
    for i in range(24):
        law = (ADITSMC, DITSMC, DSMC)[i % 3]
        kw = {"c": 10.0 + i} if i % 4 else {}
        if i == 5:
            kw = {"formulation": "literal"}
        ctrl = law(model, **kw)
        plant = arm.with_payload(0.5 * (i % 5)) if i % 2 else None
        dist = Disturbance(torque_noise_std=0.01 * (i % 6), position_noise_std=1e-6 * (i % 3 == 0))
        out.append(Scenario(ctrl, plant=plant, disturbance=dist, seed=100 + i, label=f"run {i}"))
    return out


def test_one_scenario_of_a_batch_equals_it_run_alone_bit_for_bit(model, arm):
    scenarios = grid(model, arm)
    ref = ditsmc.PaperReference()
    batch = simulate_batch(scenarios, ref, duration=30.0, keep_trajectories=True, block_size=7, workers=2)
    other = simulate_batch(scenarios[::-1], ref, duration=30.0, block_size=24, workers=1)
    for i in (0, 5, 11, 23):
        alone = simulate_batch([scenarios[i]], ref, duration=30.0, keep_trajectories=True)
        for attr in ("mse", "iafv", "max_abs_error", "rms_error", "diverged_at"):
            np.testing.assert_array_equal(getattr(batch, attr)[i], getattr(alone, attr)[0])
            np.testing.assert_array_equal(getattr(batch, attr)[i], getattr(other, attr)[23 - i])
        np.testing.assert_array_equal(batch.results[i].x, alone.results[0].x)
        sc = scenarios[i]
        single = simulate(sc.controller, ref, duration=30.0, plant=sc.plant, disturbance=sc.disturbance,
                          seed=sc.seed, on_divergence="return")
        np.testing.assert_array_equal(batch.results[i].x, single.x)
        np.testing.assert_array_equal(batch.results[i].u, single.u)
        np.testing.assert_array_equal(batch.results[i].internals["D_hat"], single.internals["D_hat"])


def test_a_small_batch_is_split_evenly_over_the_workers_and_keeps_its_bits(model, arm, monkeypatch):
    """25 runs on 2 workers run as blocks of 13 and 12 (not one block of 25 on one core, as the
    default block_size of 256 would give), and every run's metrics and trajectory equal those of
    the same runs as one block (workers=1), bit for bit."""
    from ditsmc import batch as B

    scenarios = grid(model, arm) + [Scenario(ADITSMC(model), disturbance=NOISE, seed=7)]
    ref = ditsmc.PaperReference()
    sizes = []
    real = B.run_block

    def spy(params, *args, **kwargs):
        sizes.append(params.shape[1])
        return real(params, *args, **kwargs)

    monkeypatch.setattr(B, "run_block", spy)
    split = simulate_batch(scenarios, ref, duration=20.0, transient=10.0, keep_trajectories=True, workers=2)
    assert sorted(sizes) == [12, 13]
    sizes.clear()
    whole = simulate_batch(scenarios, ref, duration=20.0, transient=10.0, keep_trajectories=True, workers=1)
    assert sizes == [25]
    assert B.block_split(200, 2, 256) == 100 and B.block_split(1000, 2, 256) == 256
    assert B.block_split(3, 8, 256) == 1
    for attr in ("mse", "iafv", "max_abs_error", "rms_error", "diverged_at", "n_kept"):
        np.testing.assert_array_equal(getattr(split, attr), getattr(whole, attr))
    assert split.status == whole.status and split.cause == whole.cause
    for a, b in zip(split.results, whole.results):
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.d, b.d)
        for k in a.internals:
            np.testing.assert_array_equal(a.internals[k], b.internals[k])


def test_batch_metrics_equal_evaluate(model, arm):
    """Running sums in the kernel against evaluate() on the trajectory: equal to 1e-12 relative
    (only the order of summation differs)."""
    scenarios = grid(model, arm)
    batch = simulate_batch(scenarios, ditsmc.PaperReference(), duration=30.0, keep_trajectories=True)
    for i, res in enumerate(batch.results):
        if not res.ok:
            continue
        m = ditsmc.evaluate(res, transient=20.0)
        assert batch.mse[i] == pytest.approx(m.mse, rel=1e-12)
        assert batch.iafv[i] == pytest.approx(m.iafv, rel=1e-12)
        np.testing.assert_allclose(batch.max_abs_error[i], m.max_abs_error, rtol=0)
        np.testing.assert_allclose(batch.rms_error[i], m.rms_error, rtol=1e-12)


def test_a_diverged_scenario_is_marked_and_the_others_finish(model, arm):
    batch = simulate_batch(grid(model, arm), ditsmc.PaperReference(), duration=30.0)
    assert batch.status[5] == "diverged" and 0 < batch.diverged_at[5] < 100
    assert "passed the state bound" in batch.cause[5] or "not finite" in batch.cause[5]
    assert np.isnan(batch.max_abs_error[5]).all()  # stopped before the 20 s transient ended
    others = [i for i in range(len(batch)) if i != 5]
    assert all(batch.status[i] == "ok" for i in others)
    assert np.all(np.isfinite(batch.max_abs_error[others]))
    integral = [i for i in others if i % 3 != 2]  # DSMC (i % 3 == 2) has no integral: 1e-2 rad
    assert np.all(batch.max_abs_error[integral] < 1e-3)
    rows = batch.rows()
    assert rows[5]["status"] == "diverged" and rows[0]["label"] == "run 0"


def test_disturbance_stream_chunks_equal_one_draw():
    dist = Disturbance(torque_noise_std=(0.1, 0.2), velocity_noise_std=1e-3, load=3.0, load_time=0.37)
    whole = dist.sample(n_steps=1000, n_joints=2, Ts=0.01, seed=9)
    stream = dist.stream(n_joints=2, Ts=0.01, seed=9)
    parts = [stream.draw(k0, min(128, 1000 - k0)) for k0 in range(0, 1000, 128)]
    np.testing.assert_array_equal(np.concatenate([p.d for p in parts]), whole.d)
    np.testing.assert_array_equal(np.concatenate([p.noise for p in parts]), whole.noise)
    with pytest.raises(ValueError, match="in order"):
        stream.draw(0, 10)


def test_engine_selection(model):
    class StockArm(ditsmc.TwoLinkArm):  # a subclass that keeps eq. 57-60 as they are
        pass

    res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=1.0, plant=StockArm())
    assert res.config["engine"] == "compiled"

    class OtherController(ditsmc.Controller):
        n_joints, Ts = 2, 0.01

        def reset(self):
            pass

        def step(self, x, xr, xr_next):
            return np.zeros(2)

    res = simulate(OtherController(), ditsmc.PaperReference(), duration=0.1, plant=ditsmc.TwoLinkArm(),
                   on_divergence="return")
    assert res.config["engine"] == "python"
    with pytest.raises(ValueError, match="engine='compiled' cannot run this"):
        simulate(OtherController(), ditsmc.PaperReference(), duration=0.1, plant=ditsmc.TwoLinkArm(),
                 engine="compiled")
    with pytest.raises(ValueError, match="^engine must be"):
        simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.1, engine="fast")
    # far state bounds would leave the engine's sin/cos accuracy: the Python engine takes them
    res = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.1, state_bound=1e9)
    assert res.config["engine"] == "python"
    with pytest.raises(ValueError, match="state_bound above"):
        simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.1, state_bound=1e9, engine="compiled")


def test_an_arm_that_overrides_its_dynamics_is_simulated_with_them(model):
    """Both fast paths (compiled kernel, scalar RK4) hard-code eq. 57-60; a subclass that
    changes the dynamics must get the generic path, which calls its forward_dynamics."""

    class FrictionArm(ditsmc.TwoLinkArm):
        def forward_dynamics(self, x, tau):
            return super().forward_dynamics(x, tau - 50.0 * x[2:])

    kw = dict(duration=2.0, disturbance=NOISE, seed=1)
    plain = simulate(ADITSMC(model), ditsmc.PaperReference(), **kw)
    friction = simulate(ADITSMC(model), ditsmc.PaperReference(), plant=FrictionArm(), **kw)
    assert friction.config["engine"] == "python"
    # The delay estimate absorbs the friction: D_hat(k) sees the friction torque of the last
    # sample, -b qd averaged over it, and the law adds it back, so after the 1 s start-up
    # Delta u(k) = b (qd(k-1) + qd(k))/2 to 0.02 N*m (measured 5e-3 and 2e-3 per joint; the rest
    # is the two runs' slightly different paths), where b qd is 1.3-1.4 N*m (joint 1) and
    # 0.08-0.18 N*m (joint 2).  The largest |Delta u| is 5.47 N*m, at step 2.
    du = friction.u - plain.u
    mid = 0.5 * (friction.qd[99:-1] + friction.qd[100:])
    np.testing.assert_allclose(du[100:], 50.0 * mid, rtol=0, atol=0.02)
    assert np.abs(50.0 * mid[:, 0]).min() > 1.0 and np.abs(50.0 * mid[:, 1]).min() > 0.05
    assert np.abs(du).max() == pytest.approx(5.47, abs=0.01)
    with pytest.raises(ValueError, match="overrides its dynamics"):
        simulate_batch([Scenario(ADITSMC(model), plant=FrictionArm())], ditsmc.PaperReference(), duration=1.0)


def test_errors_inside_a_user_arm_are_not_called_divergence(model):
    class BrokenArm(ditsmc.TwoLinkArm):
        def forward_dynamics(self, x, tau):
            raise ValueError("shape bug in the user's arm")

    with pytest.raises(ValueError, match="shape bug"):
        simulate(ADITSMC(model), ditsmc.PaperReference(), duration=0.1, plant=BrokenArm())


def test_bad_batches_name_the_problem(model):
    with pytest.raises(ValueError, match="at least one"):
        simulate_batch([], ditsmc.PaperReference())
    other_ts = ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.005))
    with pytest.raises(ValueError, match=r"scenarios\[1\] has Ts"):
        simulate_batch([Scenario(ADITSMC(model)), Scenario(other_ts)], ditsmc.PaperReference(), duration=1.0)
    with pytest.raises(ValueError, match=r"scenarios\[0\].seed"):
        simulate_batch([Scenario(ADITSMC(model), seed=-3)], ditsmc.PaperReference(), duration=1.0)
    with pytest.raises(ValueError, match="block_size"):
        simulate_batch([Scenario(ADITSMC(model))], ditsmc.PaperReference(), duration=1.0, block_size=0)
    with pytest.raises(ValueError, match="^workers must"):
        simulate_batch([Scenario(ADITSMC(model))], ditsmc.PaperReference(), duration=1.0, workers="a")
    with pytest.raises(ValueError, match=r"^scenarios\[1\].disturbance: load must"):
        simulate_batch([Scenario(ADITSMC(model)), Scenario(ADITSMC(model), disturbance=Disturbance(load=[1, 2, 3]))],
                       ditsmc.PaperReference(), duration=1.0)
    with pytest.raises(ValueError, match=r"^scenarios\[0\].disturbance must"):
        simulate_batch([Scenario(ADITSMC(model), disturbance=0.1)], ditsmc.PaperReference(), duration=1.0)
    with pytest.raises(ValueError, match=r"^substeps = 1,000,000,000 is more than 10,000"):
        simulate_batch([Scenario(ADITSMC(model))], ditsmc.PaperReference(), duration=0.01, substeps=10**9)
    # a transient no sample passes: refused (it scored NaN max |e| and RMS for finished runs); a
    # duration is a whole number of samples now, so the transient lies past the last one
    for kw in ({"duration": 1.0}, {"duration": 1.0, "transient": 1.5}, {"duration": 0.02, "transient": 0.021}):
        with pytest.raises(ValueError, match=r"^transient = [\d.]+ s leaves no sample: the run ends at t = "):
            simulate_batch([Scenario(ADITSMC(model))], ditsmc.PaperReference(), **kw)
    three = ditsmc.FunctionReference(lambda t: np.zeros((t.size, 3)), n_joints=3)
    with pytest.raises(ValueError, match="3 joints"):
        simulate_batch([Scenario(ADITSMC(model))], three, duration=1.0)


@pytest.mark.parametrize("law", [DSMC, DITSMC, ADITSMC])
@pytest.mark.parametrize("formulation", ["corrected", "literal"])
def test_compiled_contract_step_equals_step_reference(model, law, formulation):
    """``step()`` (compiled) against ``step_reference()`` (NumPy) on the same measurements:
    torque to 1e-10 relative (measured 4e-11: (S B)^-1 ~ 1e4 amplifies rounding), internals
    to 1e-10 absolute."""
    fast, slow = law(model, formulation=formulation), law(model, formulation=formulation)
    q, qd = ditsmc.PaperReference()(np.arange(201) * 0.01)
    xr = np.hstack([q, qd])
    rng = np.random.default_rng(0)
    assert fast.last is None
    for k in range(200):
        x = xr[k] + rng.normal(size=4) * 1e-3
        ua, ub = fast.step(x, xr[k], xr[k + 1]), slow.step_reference(x, xr[k], xr[k + 1])
        assert np.all(np.abs(ua - ub) <= 1e-10 * (1 + np.abs(ub)))
        for key in ("sigma", "s", "E", "beta_hat", "switching", "D_hat"):
            np.testing.assert_allclose(getattr(fast.last, key), getattr(slow.last, key), atol=1e-10, rtol=0)
    assert fast._fast is not None  # the compiled path really ran
    fast.reset()
    assert fast.last is None
    np.testing.assert_array_equal(fast.step(list(xr[0]), xr[0], xr[1]), law(model, formulation=formulation).step(xr[0], xr[0], xr[1]))


def test_the_control_phase_vectorizes_across_runs():
    """The law's control phase, compiled afresh (a cached kernel shows no assembly), runs on
    packed vector instructions: the alias-check limit of ``ditsmc._vectorize`` is in force.
    Without it LLVM gives up ("too many memory checks needed", about 1,050) and emits scalar
    code only: counted on this machine (AVX2 ymm add/sub/mul/div), 0 before, 116 after."""
    import re

    import llvmlite.binding as llvm
    from numba import njit

    from ditsmc.controllers import _compiled as law

    if "+avx2" not in llvm.get_host_cpu_features().flatten().split(","):
        pytest.skip("no AVX2 on this CPU")
    fresh = njit(error_model="numpy", nogil=True)(law._control_phase.py_func)
    R = 16
    fresh(0, np.ones((law.N_LAW_PARAMS, R)), np.zeros((law.N_STATE, R)), np.ones((law.N_WORK, R)),
          np.zeros((law.N_OUT, R)), np.zeros((2, 4)), 1.0, 0.01)
    (asm,) = fresh.inspect_asm().values()
    packed = len(re.findall(r"^\s+v(?:mul|add|sub|div)pd\s+%[yz]mm", asm, flags=re.MULTILINE))
    assert packed >= 50, packed


def test_compiled_step_reuses_the_engines_control_phase_and_compiles_no_error_formatting():
    """Cold-start guard: ``contract_step`` calls ``_control_phase`` with an int64 k (a literal 0
    compiled a second copy, about 1 s) and copies its columns element by element (a slice
    assignment compiled numba's shape-mismatch message, about 2 s).  Oracle: the signatures
    numba records for the callee, and the names in the compiled module, of a fresh uncached
    compilation of contract_step's own source."""
    from numba import njit, types

    from ditsmc.controllers import _compiled

    probe = njit(nogil=True, error_model="numpy")(_compiled.contract_step.py_func)
    P = np.zeros((_compiled.N_LAW_PARAMS, 1))
    S, W, O = (np.zeros((n, 1)) for n in (_compiled.N_STATE, _compiled.N_WORK, _compiled.N_OUT))
    probe(np.zeros(4), np.zeros(4), np.zeros(4), P, S, W, O, np.zeros(1), 0.01)
    assert _compiled._control_phase.signatures
    assert all(not isinstance(sig[0], types.Literal) for sig in _compiled._control_phase.signatures)
    llvm = probe.inspect_llvm(probe.signatures[0])
    assert "shape_context" not in llvm and "unicode" not in llvm


_SPLIT_PROBE = """
import json, sys
import numpy as np
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, ev): pass
    def on_end(self, ev):
        f = ev.data["dispatcher"].py_func
        compiled.append(f.__module__.removeprefix("ditsmc.") + "." + f.__name__)
event.register("numba:compile", Listener())
from ditsmc import Scenario, simulate, simulate_batch
from ditsmc.engine import _kernel
from ditsmc.paper import make_controller, setup
ok = _kernel.compile_in_two_processes()
su = setup("paper", noise=0.039)
b = simulate_batch([Scenario(make_controller("ADITSMC"), disturbance=su.disturbance)], su.reference, duration=2.0,
                   transient=1.0, keep_trajectories=True)
r = simulate(make_controller("ADITSMC"), su.reference, duration=2.0, disturbance=su.disturbance, seed=0)
np.save(sys.argv[1], r.x)
np.save(sys.argv[2], b.results[0].x)
print(json.dumps({"ok": ok, "compiled": compiled}))
"""


def test_the_engine_compiled_in_two_processes_is_the_engine(tmp_path):
    """Cold start in a fresh process with an empty cache (NUMBA_CACHE_DIR of its own), as
    ``ditsmc reproduce`` runs it: the child compiles the plant, the parent does not (numba's
    compile events); a simulate after the batch does not compile the single-run kernel either
    (``engine.single_kernel_pays``: it runs on the batch kernel, loaded); and both runs give the
    bits of a run on the engine compiled the usual way (this process's single-run kernel)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = str(Path(ditsmc.__file__).resolve().parents[1])
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", _SPLIT_PROBE, str(tmp_path / "x.npy"), str(tmp_path / "xb.npy")],
                         env=env, capture_output=True, text=True, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["ok"] is True
    assert {"engine._kernel.advance", "controllers._compiled.contract_step",
            "controllers._compiled._control_phase"} <= set(got["compiled"])
    assert "engine._kernel._plant_substep" not in got["compiled"]  # loaded from the child's cache entry
    assert "engine._single.advance" not in got["compiled"]  # simulate ran on the batch kernel
    from ditsmc.paper import make_controller, setup

    su = setup("paper", noise=0.039)
    r = simulate(make_controller("ADITSMC"), su.reference, duration=2.0, disturbance=su.disturbance, seed=0)
    np.testing.assert_array_equal(np.load(tmp_path / "xb.npy"), r.x)
    np.testing.assert_array_equal(np.load(tmp_path / "x.npy"), r.x)
    np.testing.assert_array_equal(np.load(tmp_path / "x.npy"), r.x)
