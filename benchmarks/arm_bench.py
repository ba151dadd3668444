"""The compiled engine for loaded arms (issue 10), side by side in one process.

    python benchmarks/arm_bench.py          # full run (a few minutes on 2 cores), writes its section of RESULTS.md
    python benchmarks/arm_bench.py --quick  # small sizes, prints only
    python benchmarks/arm_bench.py --panda  # the Panda single run and ABA vs Cholesky per call, prints only

Panda (the shipped 7-joint URDF), default ADITSMC (per-joint limits, D_hat(0) from G, start-up
fade), q_r = q_home + 0.3 sin(w_i t), w_i in [0.2, 0.6] rad/s, torque noise 0.02 N*m,
Ts = 10 ms, RK4 x 2 substeps.  Each way is timed ``--repeats`` times; the median is reported.
Wall time and process CPU time are both given: the machine is shared, and CPU time is the
closer estimate of what the code costs when it has a core to itself.  The load average is
recorded.  The section of RESULTS.md between the ``arm-engine`` markers is replaced; the
rest of the file is left as it is.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _results import write_section  # this folder: run as a script

import ditsmc
from ditsmc import ADITSMC, Disturbance, FunctionReference, robots
from ditsmc._vectorize import describe_width

HERE = Path(__file__).resolve().parent
TS = 0.01
HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
NOISE = Disturbance(torque_noise_std=0.02)
BEGIN, END = "<!-- arm-engine: written by benchmarks/arm_bench.py -->", "<!-- /arm-engine -->"


def sines(home: np.ndarray) -> FunctionReference:
    w = np.linspace(0.2, 0.6, home.size)
    return FunctionReference(lambda t: (home + 0.3 * np.sin(w * t[:, None]), 0.3 * w * np.cos(w * t[:, None])),
                             n_joints=home.size)


def timed(fn, repeats: int) -> tuple[float, float]:
    """Median (wall, process CPU) seconds of ``fn()`` over ``repeats`` calls."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


# ---------------------------------------------------------------- Panda single run
def panda_compiled(n: int) -> None:
    arm = robots.load("panda")
    ditsmc.simulate(ADITSMC(ditsmc.discretize(arm, TS)), sines(HOME), duration=n * TS, disturbance=NOISE)


def panda_python_loop(n: int) -> None:
    """The package's own pieces in a Python loop: ctrl.step and arm.forward_dynamics (pinocchio
    aba) in RK4 x 2."""
    arm = robots.load("panda")
    ctrl = ADITSMC(ditsmc.discretize(arm, TS))
    t = np.arange(n + 1) * TS
    q, qd = sines(HOME)(t)
    xr = np.hstack([q, qd])
    d = NOISE.sample(n_steps=n, n_joints=7, Ts=TS, seed=0).d
    x = np.concatenate([xr[0, :7], np.zeros(7)])
    h = TS / 2
    f = arm.forward_dynamics
    for k in range(n):
        tau = ctrl.step(x, xr[k], xr[k + 1]) + d[k]
        for _ in range(2):
            k1 = f(x, tau)
            k2 = f(x + 0.5 * h * k1, tau)
            k3 = f(x + 0.5 * h * k2, tau)
            k4 = f(x + h * k3, tau)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def panda_mujoco_loop(n: int) -> None:
    """MuJoCo as the plant (the Panda MJCF, RK4 at its 2 ms timestep: 5 mj_step per sample)
    with ctrl.step as the controller."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(robots.path("panda", "mjcf")))
    dat = mujoco.MjData(m)
    ctrl = ADITSMC(ditsmc.discretize(robots.load("panda"), TS))
    t = np.arange(n + 1) * TS
    q, qd = sines(HOME)(t)
    xr = np.hstack([q, qd])
    d = NOISE.sample(n_steps=n, n_joints=7, Ts=TS, seed=0).d
    dat.qpos[:] = xr[0, :7]
    nstep = round(TS / m.opt.timestep)
    x = np.empty(14)
    for k in range(n):
        x[:7] = dat.qpos
        x[7:] = dat.qvel
        dat.qfrc_applied[:] = ctrl.step(x, xr[k], xr[k + 1]) + d[k]
        mujoco.mj_step(m, dat, nstep=nstep)


def ctrl_step_us(calls: int, method: str = "step") -> float:
    """CPU µs per call of ``ctrl.step`` (the compiled n-joint law) or ``ctrl.step_reference``
    (the NumPy law) on the Panda, ADITSMC defaults, along the moving reference (the arm on it):
    a constant one would let the law reuse M(q_r) after the start-up fade."""
    ctrl = ADITSMC(ditsmc.discretize(robots.load("panda"), TS))
    q, qd = sines(HOME)(np.arange(calls + 2) * TS)
    xr = np.hstack([q, qd])
    step = getattr(ctrl, method)
    step(xr[0].copy(), xr[0], xr[1])
    rows = [(xr[k].copy(), xr[k], xr[k + 1]) for k in range(1, calls + 1)]
    t0 = time.process_time()
    for x, a, b in rows:
        step(x, a, b)
    return (time.process_time() - t0) / calls * 1e6


def dynamics_floor_us(evals: int) -> dict[str, float]:
    """CPU µs per compiled evaluation (forward dynamics, CRBA, RNEA) in a compiled loop, and
    pinocchio's aba called from Python."""
    import pinocchio as pin
    from numba import njit

    from ditsmc.arms import _compiled as rb

    @njit(cache=False)
    def fd_loop(T, q, qd, tau, K, M, z, qdd, n):
        for _ in range(n):
            q[0] += 1e-12
            rb.forward_dynamics(T, q, qd, tau, K, M, z, qdd)

    @njit(cache=False)
    def crba_loop(T, q, K, M, n):
        for _ in range(n):
            q[0] += 1e-12
            rb.crba(T, q, K, M)

    arm = robots.load("panda")
    T = rb.pack_tree(arm.tree())
    rng = np.random.default_rng(0)
    q, qd, tau = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7), rng.uniform(-5, 5, 7)
    K, M, z, qdd = rb.workspace(7), np.zeros((7, 7)), np.zeros(7), np.zeros(7)
    fd_loop(T, q, qd, tau, K, M, z, qdd, 10)
    crba_loop(T, q, K, M, 10)
    out = {}
    c0 = time.process_time()
    fd_loop(T, q, qd, tau, K, M, z, qdd, evals)
    out["fd"] = (time.process_time() - c0) / evals * 1e6
    c0 = time.process_time()
    crba_loop(T, q, K, M, evals)
    out["crba"] = (time.process_time() - c0) / evals * 1e6
    model = arm.pinocchio_model
    data = model.createData()
    c0 = time.process_time()
    for _ in range(evals // 10):
        pin.aba(model, data, q, qd, tau)
    out["pin_aba"] = (time.process_time() - c0) / (evals // 10) * 1e6
    return out


def random_chain(n: int, seed: int = 108):
    """A random spatial chain of n joints (revolute and prismatic, random axes, offsets, inertias,
    armature, damping, friction), as tests/test_rigid_body.py builds them, loaded from MJCF."""
    from ditsmc.arms import Body, ChainSpec, JointSpec, write_mjcf

    rng = np.random.default_rng(seed)
    bodies, parent = [], None
    for i in range(n):
        kind = "prismatic" if rng.random() < 0.3 else "revolute"
        axis = rng.normal(size=3)
        joint = JointSpec(f"j{i}", kind, axis=tuple(axis / np.linalg.norm(axis)), lower=-2.5, upper=2.5,
                          damping=0.1, friction=0.05, armature=0.1)
        m = rng.uniform(0.5, 3.0)
        a, b, c = rng.uniform(0.05, 0.4, size=3)
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        I = Q @ np.diag(m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])) @ Q.T
        bodies.append(Body(f"b{i}", parent=parent, joint=joint, xyz=tuple(rng.uniform(-0.3, 0.3, 3)),
                           rpy=tuple(rng.uniform(-np.pi, np.pi, 3)), mass=m, com=tuple(rng.uniform(-0.1, 0.1, 3)),
                           inertia=(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])))
        parent = f"b{i}"
    spec = ChainSpec(name=f"chain{n}", bodies=tuple(bodies), gravity=(0.0, 0.0, -9.81))
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "chain.xml"
        path.write_text(write_mjcf(spec))
        return ditsmc.arms.load_arm(path)


def aba_vs_cholesky_us(evals: int, repeats: int) -> dict[str, tuple[float, float]]:
    """CPU µs per compiled forward-dynamics evaluation, (RNEA + CRBA + Cholesky, ABA), median of
    ``repeats`` interleaved pairs (the order alternating), for the Panda, planar3, the paper's arm
    (URDF) and a random 8-joint chain; each evaluation at a slightly different q (so nothing is hoisted)."""
    from numba import njit

    from ditsmc.arms import _compiled as rb
    from ditsmc.arms import _compiled_soa as soa

    @njit(cache=False)
    def fd_loop(T, q, qd, tau, K, M, z, qdd, n):
        for _ in range(n):
            q[0] += 1e-12
            rb.forward_dynamics(T, q, qd, tau, K, M, z, qdd)

    @njit(cache=False)
    def aba_loop(T, q, qd, tau, K, qdd, n):
        x = np.concatenate((q, qd))
        for _ in range(n):
            x[0] += 1e-12
            rb.aba_x(T, x, tau, K, qdd, 0)  # the engine's call (aba() allocates the state vector)

    @njit(cache=False)
    def lanes_loop(T, q, qd, tau, K, X, qdd, ok, n):
        for _ in range(n):
            q[0, 0] += 1e-12
            soa.aba_lanes(T, q, qd, tau, K, X, qdd, ok)

    W = soa.LANES
    out = {}
    for name, arm in (("panda", robots.load("panda")), ("planar3", robots.load("planar3")),
                      ("paper", robots.load("paper")), ("chain8", random_chain(8))):
        T = rb.pack_tree(arm.tree())
        n = arm.n_joints
        rng = np.random.default_rng(0)
        q, qd, tau = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-5, 5, n)
        K, M, z, qdd = rb.workspace(n), np.zeros((n, n)), np.zeros(n), np.zeros(n)

        def chol(T=T, q=q, qd=qd, tau=tau, K=K, M=M, z=z, qdd=qdd):
            fd_loop(T, q, qd, tau, K, M, z, qdd, evals)

        def ab(T=T, q=q, qd=qd, tau=tau, K=K, qdd=qdd):
            aba_loop(T, q, qd, tau, K, qdd, evals)

        TL = soa.lane_trees([T] * W)
        qL, qdL, tauL = (np.ascontiguousarray(np.repeat(v[:, None], W, axis=1)) for v in (q, qd, tau))
        KL, XL, qddL, okL = soa.lane_workspace(n), soa.lane_scratch(), np.zeros((n, W)), np.ones(W)

        def lanes(TL=TL, qL=qL, qdL=qdL, tauL=tauL, KL=KL, XL=XL, qddL=qddL, okL=okL):
            lanes_loop(TL, qL, qdL, tauL, KL, XL, qddL, okL, evals // W)  # evals run-calls

        fd_loop(T, q, qd, tau, K, M, z, qdd, 10)
        aba_loop(T, q, qd, tau, K, qdd, 10)
        lanes_loop(TL, qL, qdL, tauL, KL, XL, qddL, okL, 2)
        times = {"chol": [], "aba": [], "lanes": []}
        order = (("chol", chol), ("aba", ab), ("lanes", lanes))
        for r in range(repeats):
            for key, fn in (order if r % 2 == 0 else order[::-1]):
                c0 = time.process_time()
                fn()
                times[key].append((time.process_time() - c0) / (evals // W * W if key == "lanes" else evals) * 1e6)
        out[name] = tuple(statistics.median(times[key]) for key in ("chol", "aba", "lanes"))
    return out


def aba_table(per_call: dict[str, tuple[float, float]], repeats: int) -> list[str]:
    """The per-call comparison as markdown lines (and printed)."""
    names = {"panda": "Panda (7 revolute, principal axes)", "planar3": "planar3 (3 revolute)",
             "paper": "paper's arm, URDF (2 revolute)", "chain8": "random 8-joint chain (revolute and prismatic, random axes)"}
    out = [("Plant forward dynamics per call, compiled, CPU µs (median of "
            f"{repeats} interleaved pairs of 200,000 calls in a compiled loop at load "
            f"{os.getloadavg()[0]:.1f}); the engine integrates the plant with the ABA:"), "",
           "| arm | RNEA + CRBA + Cholesky | ABA | ABA / Cholesky path | lane ABA, per run (32 runs per call) | lane / ABA |",
           "|---|---:|---:|---:|---:|---:|"]
    for key, (chol, ab, lanes) in per_call.items():
        out.append(f"| {names[key]} | {chol:.3f} | {ab:.3f} | {ab / chol:.2f} | {lanes:.3f} | {lanes / ab:.2f} |")
        print(f"per call {key:8s} cholesky {chol:.3f} us  aba {ab:.3f} us  ratio {ab / chol:.3f}  "
              f"lanes {lanes:.3f} us per run  ratio {lanes / ab:.3f}", flush=True)
    return out + ["", "The lane ABA (`arms/_compiled_soa.py`) integrates the plant of a batch block (4 or more "
                  "runs of one tree structure); it gives the scalar ABA's bits, lane by lane.", ""]


# ---------------------------------------------------------------- batches
def panda_batch(runs: int, n: int) -> None:
    model = ditsmc.discretize(robots.load("panda"), TS)
    ctrl = ADITSMC(model)
    scenarios = [ditsmc.Scenario(ctrl, disturbance=NOISE, seed=i) for i in range(runs)]
    ditsmc.simulate_batch(scenarios, sines(HOME), duration=n * TS, transient=0.0)


def paper_batch(runs: int, n: int, substeps: int = 2) -> None:
    from ditsmc.paper import PAPER_TORQUE_NOISE_STD, make_controller

    ctrl = make_controller("ADITSMC")
    dist = Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD)
    scenarios = [ditsmc.Scenario(ctrl, disturbance=dist, seed=i) for i in range(runs)]
    ditsmc.simulate_batch(scenarios, ditsmc.PaperReference(), duration=n * TS, transient=0.0, substeps=substeps)


def paper_setup_us(runs: int) -> tuple[float, float]:
    """Set-up per scenario (wall, CPU µs): simulate_batch of one sample (validation, packing,
    noise streams)."""
    from ditsmc.paper import PAPER_TORQUE_NOISE_STD, make_controller

    ctrl = make_controller("ADITSMC")
    dist = Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD)
    scenarios = [ditsmc.Scenario(ctrl, disturbance=dist, seed=i) for i in range(runs)]
    ditsmc.simulate_batch(scenarios[:2], ditsmc.PaperReference(), duration=TS, transient=0.0)
    t0, c0 = time.perf_counter(), time.process_time()
    ditsmc.simulate_batch(scenarios, ditsmc.PaperReference(), duration=TS, transient=0.0)
    return (time.perf_counter() - t0) / runs * 1e6, (time.process_time() - c0) / runs * 1e6


def seeding_us(count: int) -> tuple[float, float]:
    """CPU µs to seed one run's torque generator: NumPy's way, as DisturbanceStream does
    (``SeedSequence(seed).spawn(2)``, ``default_rng``), and the batch's way (the same PCG64
    states, computed for all seeds at once: ``disturbances.spawned_generators``)."""
    from ditsmc.disturbances import spawned_generators

    c0 = time.process_time()
    for seed in range(count):
        a, _b = np.random.SeedSequence(seed).spawn(2)
        np.random.default_rng(a)
    numpy_way = (time.process_time() - c0) / count * 1e6
    c0 = time.process_time()
    spawned_generators(range(count), 0)
    return numpy_way, (time.process_time() - c0) / count * 1e6


def paper_kernel_profile(runs: int = 256, n: int = 8_192) -> dict[str, float]:
    """CPU ns per run-step of the paper's arm batch, by stage: the kernel (``_kernel.advance``,
    RK4 x2, metrics only, one block of ``runs``) on noise drawn beforehand, and the torque
    noise (2 draws per run-step) drawn compiled (the engine's way) and by NumPy's
    ``standard_normal(out=)`` then ``*= sd``."""
    from ditsmc.disturbances import _scaled_normals
    from ditsmc.engine import CHUNK, pack_params
    from ditsmc.engine import _kernel as K
    from ditsmc.paper import PAPER_TORQUE_NOISE_STD, make_controller
    from ditsmc.references import sample

    ctrl = make_controller("ADITSMC")
    _, xr = sample(ditsmc.PaperReference(), TS, n, n_joints=2)
    P = np.ascontiguousarray(np.repeat(pack_params(ctrl, ctrl.model.arm, state_bound=1e3, late_step=2_000)[:, None],
                                       runs, axis=1))
    cqr, empty = np.cos(xr[:, 1]), K.empty3()
    sd = np.full(2, PAPER_TORQUE_NOISE_STD)
    gens = [np.random.default_rng(i) for i in range(runs)]
    D = np.empty((runs, CHUNK, 2))
    out = {}
    for label, draw in (("draws_compiled", _scaled_normals),
                        ("draws_numpy", lambda g, s, o: (g.standard_normal(out=o), o.__imul__(s)))):
        draw(gens[0], sd, D[0])
        c0 = time.process_time()
        for _ in range(n // CHUNK):
            for r in range(runs):
                draw(gens[r], sd, D[r])
        out[label] = (time.process_time() - c0) / (runs * n) * 1e9
    S = np.zeros((K.N_STATE, runs))
    S[K.S_X:K.S_X + 2] = xr[0, :2, None]
    status, stop = np.zeros(runs, np.int64), np.full(runs, n, np.int64)
    aux, acc = np.zeros((2, runs)), np.zeros((K.N_ACC, runs))
    K.advance(0, 1, P, S, status, stop, aux, acc, xr, cqr, D, empty, TS, 2, empty)
    c0 = time.process_time()
    for k0 in range(1, n - CHUNK, CHUNK):
        K.advance(k0, k0 + CHUNK, P, S, status, stop, aux, acc, xr, cqr, D, empty, TS, 2, empty)
    out["kernel"] = (time.process_time() - c0) / (runs * CHUNK * ((n - CHUNK - 1) // CHUNK + 1)) * 1e9
    return out


def paper_single(arm_kind: str, n: int) -> None:
    from ditsmc.paper import PAPER_TORQUE_NOISE_STD

    arm = ditsmc.TwoLinkArm() if arm_kind == "two_link" else robots.load("paper")
    opts = {} if arm_kind == "two_link" else {"zeta": 100.0, "d_hat0": "zero", "startup_time": 0.0, "saturate": False}
    ctrl = ADITSMC(ditsmc.discretize(arm, TS), **opts)
    ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=n * TS,
                    disturbance=Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD))


# ---------------------------------------------------------------- cold start
COLD = """
import time
t0 = time.perf_counter()
import numpy as np, ditsmc
from ditsmc import ADITSMC, robots
arm = robots.load("panda")
home = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
w = np.linspace(0.2, 0.6, 7)
ref = ditsmc.FunctionReference(lambda t: (home + 0.3 * np.sin(w * t[:, None]), 0.3 * w * np.cos(w * t[:, None])), n_joints=7)
res = ditsmc.simulate(ADITSMC(ditsmc.discretize(arm, 0.01)), ref, duration=1.0)
assert res.config["engine"] == "compiled"
cpu, wall = time.process_time(), time.perf_counter() - t0
ctrl = ADITSMC(ditsmc.discretize(arm, 0.01))
x = np.concatenate([home, np.zeros(7)])
t1, c1 = time.perf_counter(), time.process_time()
ctrl.step(x, x, x)
print(cpu, wall, time.process_time() - c1, time.perf_counter() - t1)
"""
NOTICE = "ditsmc: compiling the arm engine"


def first_panda_run(cache_dir: str) -> tuple[float, float, float, float, bool]:
    """(wall, CPU) seconds of a fresh process's first Panda run, (wall, CPU) of its first
    ``ctrl.step`` after it, and whether it said on stderr that it was compiling the engine."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", COLD], env=env, check=True, capture_output=True, text=True)
    cpu, wall, step_cpu, step_wall = map(float, out.stdout.split()[-4:])
    return wall, cpu, step_wall, step_cpu, NOTICE in out.stderr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes; print only")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--panda", action="store_true",
                    help="only the Panda single run and the ABA / Cholesky per-call table; print only")
    args = ap.parse_args()
    if args.panda:
        load0 = os.getloadavg()
        panda_compiled(10)
        n = 50_000
        w, c = timed(lambda: panda_compiled(n), args.repeats)
        print(f"Panda single run, {n * TS:.0f} s: {w / n * 1e6:.3f} µs/step wall, {c / n * 1e6:.3f} µs/step CPU "
              f"(median of {args.repeats}; load {load0[0]:.1f} before, {os.getloadavg()[0]:.1f} after)")
        print("\n".join(aba_table(aba_vs_cholesky_us(200_000, max(args.repeats, 5)), max(args.repeats, 5))))
        return
    quick = args.quick
    reps = 1 if quick else args.repeats
    n_single = 5_000 if quick else 50_000  # 500 s
    n_py = 200 if quick else 2_000
    load0 = os.getloadavg()

    panda_compiled(10)
    panda_batch(2, 10)
    panda_batch(8, 10)  # 4 or more runs: the lane kernel (engine._arm_kernel.advance_lanes)
    paper_batch(2, 10)
    paper_single("paper_urdf", 10)
    paper_single("two_link", 10)
    lines: list[str] = []

    def row(name: str, steps: int, wall_cpu: tuple[float, float], unit: str = "step") -> tuple[float, float]:
        w, c = wall_cpu[0] / steps * 1e6, wall_cpu[1] / steps * 1e6
        lines.append(f"| {name} | {w:.3f} | {c:.3f} | {1e6 / w:,.0f} |")
        print(f"{name:70s} {w:9.3f} us/{unit} wall {c:9.3f} cpu", flush=True)
        return w, c

    lines += ["### Panda, one run (ADITSMC default, RK4 x2, Ts = 10 ms)", "",
              "| way | µs per step (wall) | µs per step (CPU) | steps per second (wall) |", "|---|---:|---:|---:|"]
    single = row(f"ditsmc compiled, `simulate` ({n_single * TS:.0f} s, every step recorded)", n_single,
                 timed(lambda: panda_compiled(n_single), reps))
    py = row("Python loop: `ctrl.step` + `arm.forward_dynamics` (pinocchio aba), RK4 x2", n_py,
             timed(lambda: panda_python_loop(n_py), reps))
    try:
        mj = row("MuJoCo loop: `ctrl.step` + `mj_step` (Panda MJCF, RK4 at 2 ms, 5 per sample)", n_py,
                 timed(lambda: panda_mujoco_loop(n_py), reps))
    except ImportError:
        mj = None
    step_us = statistics.median(ctrl_step_us(5_000 if quick else 50_000) for _ in range(reps))
    lines.append(f"| `ctrl.step` alone on the Panda (one call, compiled n-joint law) | — | {step_us:.2f} | — |")
    ref_us = statistics.median(ctrl_step_us(200 if quick else 2_000, "step_reference") for _ in range(reps))
    lines.append(f"| `ctrl.step_reference` alone on the Panda (one call, NumPy law) | — | {ref_us:.2f} | — |")
    floor = dynamics_floor_us(20_000 if quick else 200_000)
    per_call = aba_vs_cholesky_us(20_000 if quick else 200_000, max(reps, 5))
    fd_aba = per_call["panda"][1]
    lane_aba = per_call["panda"][2]
    lines += ["", f"Floor of the compiled single run: one forward-dynamics evaluation of the plant (the "
              f"articulated-body algorithm over the exported tree) costs **{fd_aba:.2f} µs** CPU, the "
              f"controller's CRBA {floor['crba']:.2f} µs; RK4 x2 needs 8 evaluations and the law one CRBA "
              f"per step: {8 * fd_aba + floor['crba']:.1f} µs of the {single[1]:.1f} µs CPU per step. "
              f"(pinocchio's `aba` called from Python: {floor['pin_aba']:.2f} µs per call.) "
              f"Compiled vs Python loop: {py[1] / single[1]:.0f}× less CPU"
              + (f"; vs MuJoCo loop: {mj[1] / single[1]:.1f}×." if mj else "."), ""]
    lines += aba_table(per_call, max(reps, 5))

    runs_panda = 100 if quick else 1_000
    n_batch = 100 if quick else 1_000
    lines += ["### Batches", "", "| batch | run-steps per second (wall) | µs per run-step (CPU, both threads) |",
              "|---|---:|---:|"]
    w, c = timed(lambda: panda_batch(runs_panda, n_batch), reps)
    rs = runs_panda * n_batch
    lines.append(f"| Panda, {runs_panda:,} runs × {n_batch:,} steps, 2 threads | {rs / w:,.0f} | {c / rs * 1e6:.2f} |")
    print(f"panda batch {rs / w:,.0f} run-steps/s", flush=True)
    n_paper = 5_000 if quick else 50_000
    for runs in ((50, 200) if quick else (200, 1_000, 2_000)):
        w, c = timed(lambda runs=runs: paper_batch(runs, n_paper), reps)
        rs = runs * n_paper
        lines.append(f"| paper's arm (TwoLinkArm kernel), {runs:,} runs × {n_paper:,} steps, RK4 x2, 2 threads "
                     f"| {rs / w:,.0f} | {c / rs * 1e6:.3f} |")
        print(f"paper batch {runs}: {rs / w:,.0f} run-steps/s", flush=True)
    n_setup = 500 if quick else 2_000
    setups = [paper_setup_us(n_setup) for _ in range(reps)]
    setup, setup_cpu = statistics.median(s[0] for s in setups), statistics.median(s[1] for s in setups)
    seeds = [seeding_us(2_000) for _ in range(reps)]
    seed_numpy, seed_ours = statistics.median(s[0] for s in seeds), statistics.median(s[1] for s in seeds)
    prof = [paper_kernel_profile() for _ in range(reps)]
    kern = {k: statistics.median(p[k] for p in prof) for k in prof[0]}
    lines += ["", (f"Floor of a Panda batch run-step: the plant's 8 evaluations by the lane ABA, "
                   f"{8 * lane_aba:.1f} µs CPU ({lane_aba:.2f} µs per run per call), plus the law, which runs "
                   f"per run with its CRBA ({floor['crba']:.2f} µs): {8 * lane_aba + floor['crba']:.1f} µs; "
                   f"1 M run-steps/s on 2 cores needs 2 µs.")]
    lines += ["", (f"Where a run-step of the paper's arm batch goes (CPU, one block of 256 runs on one thread): "
              f"the kernel (control law, metrics, RK4 x2, checks) **{kern['kernel']:.0f} ns**; the torque noise "
              f"(2 draws) {kern['draws_compiled']:.0f} ns drawn compiled (the engine's way), "
              f"{kern['draws_numpy']:.0f} ns by NumPy's `standard_normal(out=)`. 20 M run-steps/s on 2 cores "
              f"needs 100 ns."), ""]
    lines += [(f"Set-up per scenario of the paper's arm, {n_setup:,} scenarios sharing one controller and one "
              f"Disturbance (a batch of one sample: validation, packing, noise streams): **{setup:.1f} µs** "
              f"wall, {setup_cpu:.1f} µs CPU. Seeding a run's torque generator costs {seed_ours:.1f} µs CPU "
              f"there (the PCG64 states of `SeedSequence(seed).spawn(2)` computed for all seeds at once), "
              f"{seed_numpy:.1f} µs through NumPy's `SeedSequence` and `default_rng`."), ""]
    lines += ["### The paper's arm: specialised kernel beside the n-joint one", "",
              "| single run, 50,000 steps recorded | µs per step (wall) | µs per step (CPU) | steps per second |",
              "|---|---:|---:|---:|"]
    row("TwoLinkArm, specialised kernel (eq. 57-60 unrolled)", n_paper, timed(lambda: paper_single("two_link", n_paper), reps))
    row("`robots.load('paper')` (URDF), n-joint kernel", n_paper, timed(lambda: paper_single("paper_urdf", n_paper), reps))
    if not quick:
        with tempfile.TemporaryDirectory() as cold:
            t_cold = first_panda_run(cold)
            t_warm = first_panda_run(cold)
        said = "said so on stderr" if t_cold[4] else "did NOT say so on stderr"
        lines += ["", (f"Cold start, a first Panda run in a fresh process (import, load, 1 s simulated): "
                  f"**{t_cold[0]:.1f} s** wall ({t_cold[1]:.1f} s CPU) with an empty numba cache (compilation "
                  f"included; it {said}), **{t_warm[0]:.1f} s** wall ({t_warm[1]:.1f} s CPU) with the cache "
                  f"filled. The first `ctrl.step` after it (compiling the n-joint step): {t_cold[2]:.1f} s "
                  f"wall ({t_cold[3]:.1f} s CPU) cold, {t_warm[2] * 1e3:.0f} ms with the cache filled.")]
    load1 = os.getloadavg()
    head = ["## Arms of n joints: the compiled engine (issue 10)", "",
            (f"Produced by `python benchmarks/arm_bench.py` on {time.strftime('%Y-%m-%d %H:%M')} UTC; "
            f"load average (1, 5, 15 min) {load0[0]:.1f}, {load0[1]:.1f}, {load0[2]:.1f} at the start, "
            f"{load1[0]:.1f}, {load1[1]:.1f}, {load1[2]:.1f} at the end (2 cores, shared with other work: "
            f"wall times are pessimistic, CPU times closer to an idle machine's). Median of {reps}. "
            f"Vector width: {describe_width()}."), ""]
    text = "\n".join(head + lines) + "\n"
    print("\n" + text)
    if not quick:
        write_section(f"{BEGIN}\n{text.rstrip()}\n{END}\n", BEGIN, END)


if __name__ == "__main__":
    main()
