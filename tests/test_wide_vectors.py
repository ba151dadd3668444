"""512-bit vectors in the paper's batch kernels (ditsmc._vectorize.prefer_512_bit_vectors): who
gets them, that LLVM receives the request, what numba's cache does with it, and that no result
bit moves; and the n-joint law's pin at 256 bits (pin_256_bit_vectors).

Oracle for the bits: the same runs compiled at 256 bits (``+prefer-256-bit`` in
``NUMBA_CPU_FEATURES``, which the marker honours; LLVM's own choice on Intel's AVX-512 cores, where
AMD's Zen 4 and 5 take 512 bits unasked, hence the n-joint law's pin at 256), in another process,
compared with ``array_equal`` -- the paper's arm in a batch of 13 runs (six laws, torque and
velocity noise, two of them diverging; lanes in the 8-wide vector body, its epilogue and the
scalar remainder) and alone, the Panda in a batch of 5 (the lane kernel) and alone.  Each
process has a numba cache of its own, kept between sessions under pytest's cache (only the first
session after a kernel changes compiles: about a minute of CPU per process, the two in
parallel), and reports the features it compiled for.  The decision is tested on fake feature
strings and in a process whose target has no AVX-512.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import textwrap

import llvmlite.binding as llvm
import numpy as np
import pytest
from numba import njit

from ditsmc._vectorize import PIN_256, PREFER_512, pin_256_bit_vectors, prefer_512_bit_vectors, wants_512_bit

HOST = llvm.get_host_cpu_features().flatten()
HAS_AVX512 = wants_512_bit(HOST)
NARROW = HOST + ",+prefer-256-bit"  # LLVM's own choice on this CPU, under a cache key of its own
NO_AVX512 = ",".join("-" + f[1:] if f.startswith("+avx512") else f for f in HOST.split(","))
needs_avx512 = pytest.mark.skipif(not HAS_AVX512, reason="the marker does nothing without AVX-512")


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_FEATURES", "NUMBA_CPU_NAME")}
    return {**env, **extra}


# ---------------------------------------------------------------- the decision
@pytest.mark.parametrize(("features", "wide"), [
    ("+64bit,+avx,+avx2,+avx512bw,+avx512f,+avx512vl,+fma,-sse4a", True),
    ("+avx2,+avx512f,-prefer-256-bit", True),  # the process-wide setting: 512 bits anyway
    ("+64bit,+avx,+avx2,-avx512bw,-avx512f,+fma", False),  # an AVX2 host
    ("+avx2,-avx512f,+avx512fp16", False),  # the F must be there, not a longer name
    ("+avx2,+avx512f,+prefer-256-bit", False),  # the user's 256 bits
    ("+avx2,+avx512f,-evex512", False),  # AVX10/256: no 512-bit registers
    ("", False),  # NUMBA_CPU_NAME=generic
])
def test_wants_512_bit(features, wide):
    assert wants_512_bit(features) is wide


@njit(cache=False)
def _marked(a, b, out):
    prefer_512_bit_vectors()
    for i in range(a.shape[0]):
        out[i] = a[i] * b[i] + 1.0


@njit(cache=False)
def _unmarked(a, b, out):
    for i in range(a.shape[0]):
        out[i] = a[i] * b[i] + 1.0


def _compile_both():
    a = np.linspace(0.0, 1.0, 101)
    for f in (_marked, _unmarked):
        out = np.zeros_like(a)
        f(a, a, out)
        assert np.array_equal(out, a * a + 1.0)
    return [(next(iter(f.inspect_llvm().values())), next(iter(f.inspect_asm().values()))) for f in (_marked, _unmarked)]


def test_the_marker_reaches_llvm_and_zmm_registers_come_out():
    (ir_m, asm_m), (ir_u, asm_u) = _compile_both()
    assert PREFER_512 not in ir_u
    if HAS_AVX512:
        assert PREFER_512 in ir_m
        # unmarked, LLVM's tuning decides: 256 bits on Intel's AVX-512 cores, 512 on AMD's Zen 4 and 5
        assert "zmm" in asm_m
    else:
        assert PREFER_512 not in ir_m


_PROBE_MARKER = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[1])
    import test_wide_vectors as t
    (ir_m, asm_m), _ = t._compile_both()
    print(t.PREFER_512 in ir_m, "zmm" in asm_m)
""")


@needs_avx512
@pytest.mark.parametrize("features", ["no AVX-512", "+prefer-256-bit"])
def test_a_target_without_avx512_or_asking_for_256_bits_gets_nothing(features):
    value = NO_AVX512 if features == "no AVX-512" else NARROW
    out = subprocess.run([sys.executable, "-c", _PROBE_MARKER, os.path.dirname(__file__)], capture_output=True,
                         text=True, env=_env(NUMBA_CPU_FEATURES=value), timeout=120, check=True)
    assert out.stdout.split() == ["False", "False"]


# ---------------------------------------------------------------- the pin at 256 bits
@njit(cache=False, fastmath={"reassoc", "contract"})
def _pinned(a):
    pin_256_bit_vectors()
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * a[i]
    return s


@njit(cache=False, fastmath={"reassoc", "contract"})
def _unpinned(a):
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * a[i]
    return s


_PROBE_PIN = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[1])
    import numpy as np
    import test_wide_vectors as t
    a = np.linspace(0.0, 1.0, 1001)
    for f in (t._pinned, t._unpinned):
        assert abs(f(a) - float(a @ a)) < 1e-10
    (ir_p,), (asm_p,), (asm_u,) = t._pinned.inspect_llvm().values(), t._pinned.inspect_asm().values(), t._unpinned.inspect_asm().values()
    print(t.PIN_256 in ir_p, "zmm" in asm_p, "zmm" in asm_u, "ymm" in asm_p)
""")


@needs_avx512
def test_the_pin_keeps_a_reassociated_sum_at_256_bits_where_everything_else_is_512():
    """A reduction compiled with reassociation, pinned, in a process asking for 512 bits in every
    function (``-prefer-256-bit``): the pinned copy stays at 256 (ymm, no zmm), the unpinned one
    goes to 512 -- as it did unasked on an AMD Zen 5 host, where this moved the Panda's bits."""
    out = subprocess.run([sys.executable, "-c", _PROBE_PIN, os.path.dirname(__file__)], capture_output=True,
                         text=True, env=_env(NUMBA_CPU_FEATURES=HOST + ",-prefer-256-bit"), timeout=120, check=True)
    assert out.stdout.split() == ["True", "False", "True", "True"]


# ---------------------------------------------------------------- numba's cache
_CACHED = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[1])
    import numpy as np
    from ditsmc._compile_notice import will_compile
    import kmod
    before = will_compile(kmod.twice)
    kmod.twice(np.ones(64))
    print(before, sum(kmod.twice.stats.cache_hits.values()), sum(kmod.twice.stats.cache_misses.values()))
""")


@needs_avx512
def test_numba_cache_keeps_both_widths_side_by_side_and_never_mixes_them(tmp_path):
    """A marked kernel cached at one width is not loaded at the other: numba's index key holds
    the feature string the marker decides from.  The other width compiles once (and
    ``will_compile`` says so, though the index is not empty); then both are cache hits."""
    (tmp_path / "kmod.py").write_text(
        "from numba import njit\nfrom ditsmc._vectorize import prefer_512_bit_vectors\n\n"
        "@njit(cache=True)\ndef twice(a):\n    prefer_512_bit_vectors()\n"
        "    for i in range(a.shape[0]):\n        a[i] = 2.0 * a[i] + 1.0\n    return a\n")
    cache = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def run(**features):
        out = subprocess.run([sys.executable, "-c", _CACHED, str(tmp_path)], capture_output=True, text=True,
                             env=_env(**cache, **features), timeout=120, check=True)
        return out.stdout.split()

    assert run() == ["True", "0", "1"]  # cold: compiles
    assert run(NUMBA_CPU_FEATURES=NARROW) == ["True", "0", "1"]  # the other width compiles
    assert run() == ["False", "1", "0"]
    assert run(NUMBA_CPU_FEATURES=NARROW) == ["False", "1", "0"]
    (index,) = (tmp_path / "cache").rglob("*.nbi")
    with open(index, "rb") as f:
        pickle.load(f)
        _, overloads = pickle.loads(f.read())
    assert sorted(wants_512_bit(key[1][2]) for key in overloads) == [False, True]
    assert len(set(overloads.values())) == 2  # two object files


# ---------------------------------------------------------------- the bits
_PROBE = textwrap.dedent("""
    import sys
    import numpy as np
    import ditsmc
    from ditsmc import ADITSMC, DITSMC, DSMC, Disturbance, FunctionReference, Scenario, robots
    from ditsmc._vectorize import wants_512_bit
    from numba.core.registry import cpu_target

    out = {"wide": np.array(wants_512_bit(cpu_target.target_context.codegen().magic_tuple()[2]))}

    def keep(prefix, r):
        out[prefix + "/x"], out[prefix + "/u"], out[prefix + "/d"] = r.x, r.u, r.d
        out[prefix + "/diverged_at"] = np.array(-1 if r.diverged_at is None else r.diverged_at)
        for k, v in r.internals.items():
            out[prefix + "/int/" + k] = np.asarray(v)

    def batch(prefix, b):
        for key in ("mse", "iafv", "max_abs_error", "rms_error", "diverged_at", "n_kept"):
            out[prefix + "/" + key] = np.asarray(getattr(b, key))
        out[prefix + "/status"] = np.array(b.status)
        for i, r in enumerate(b.results):
            out[f"{prefix}{i}/x"], out[f"{prefix}{i}/u"], out[f"{prefix}{i}/d"] = r.x, r.u, r.d

    # the paper's arm: 13 runs in one block, six laws, torque and velocity noise
    model = ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)
    laws = [ADITSMC(model), DITSMC(model), DSMC(model), ADITSMC(model, formulation="literal"),
            DITSMC(model, c=15.0), DSMC(model, linearization="fixed", c=8.0)]
    sc = [Scenario(laws[i % 6], seed=i, disturbance=Disturbance(torque_noise_std=0.039 * (1 + i % 3),
                                                                 velocity_noise_std=1e-4 * (i % 2))) for i in range(13)]
    batch("paper", ditsmc.simulate_batch(sc, ditsmc.PaperReference(), duration=25.0, transient=5.0,
                                         keep_trajectories=True, block_size=13))
    keep("paper-single", ditsmc.simulate(ADITSMC(model), ditsmc.ComplexReference(), duration=25.0,
                                         disturbance=Disturbance(torque_noise_std=0.039), seed=3))
    # the Panda: 5 runs on the lane kernel, and one alone
    panda = ditsmc.discretize(robots.load("panda"), 0.01)
    home = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    w = np.linspace(0.2, 0.6, 7)
    ref = FunctionReference(lambda t: (home + 0.3 * np.sin(w * t[:, None]), 0.3 * w * np.cos(w * t[:, None])),
                            n_joints=7)
    plaws = [ADITSMC(panda), DITSMC(panda), DSMC(panda), ADITSMC(panda, saturate=False, startup_time=0.0),
             ADITSMC(panda)]
    sc = [Scenario(plaws[i], seed=i, disturbance=Disturbance(torque_noise_std=0.02 * (1 + i % 2))) for i in range(5)]
    batch("panda", ditsmc.simulate_batch(sc, ref, duration=1.5, transient=0.5, keep_trajectories=True))
    keep("panda-single", ditsmc.simulate(ADITSMC(panda), ref, duration=1.5,
                                         disturbance=Disturbance(torque_noise_std=0.02, velocity_noise_std=1e-3), seed=4))
    np.savez(sys.argv[1], **out)
""")


def _cache_dir(request, name):
    cache = getattr(request.config, "cache", None)
    return str(cache.mkdir(name)) if cache is not None else None


@needs_avx512
def test_512_bit_vectors_change_no_result_bit(tmp_path, request):
    procs = {}
    for name, features in (("wide", None), ("narrow", NARROW)):
        env = _env(**({"NUMBA_CPU_FEATURES": features} if features else {}))
        cache = _cache_dir(request, f"numba-vectors-{name}")  # each its own, kept warm between sessions
        if cache:
            env["NUMBA_CACHE_DIR"] = cache
        procs[name] = subprocess.Popen([sys.executable, "-c", _PROBE, str(tmp_path / f"{name}.npz")], env=env,
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for proc in procs.values():
        _, err = proc.communicate(timeout=1200)
        assert proc.returncode == 0, err
    wide, narrow = (dict(np.load(tmp_path / f"{name}.npz")) for name in ("wide", "narrow"))
    assert wide.pop("wide") and not narrow.pop("wide")
    assert wide.keys() == narrow.keys() and len(wide) > 80
    assert (wide["paper/diverged_at"] >= 0).any() and (wide["paper/diverged_at"] < 0).any()  # both kinds of run
    differ = [k for k in wide if wide[k].shape != narrow[k].shape or not np.array_equal(wide[k], narrow[k], equal_nan=wide[k].dtype.kind == "f")]
    assert not differ, differ
