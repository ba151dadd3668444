"""Closed-loop speed, side by side in one process: the usual ways against ditsmc's engines.

    python benchmarks/bench.py            # full run (about 5 minutes on 2 cores), writes RESULTS.md
    python benchmarks/bench.py --quick    # small sizes, prints only (a smoke test)

Every way runs the same closed loop: the paper's arm (eq. 57-60), ADITSMC with Table 1 gains
(corrected formulation), the §4.2 reference, white torque noise of 0.039 N*m, Ts = 10 ms.  Each
way is timed ``--repeats`` times and the median is reported as microseconds per control step;
the ratio column is that time over our compiled single run's.  Where a way needs a controller,
it uses ``ctrl.step()`` (the package's public contract), except the plain NumPy loop, which is
written the way a user would write the whole loop in NumPy.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ditsmc
from ditsmc.mjcf import two_link_mjcf
from ditsmc.paper import PAPER_TORQUE_NOISE_STD, make_controller

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import hand_loop  # benchmarks/hand_loop.py, beside this file

TS = 0.01


def timed(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls, s."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def noise(n: int, seed: int = 0) -> np.ndarray:
    return ditsmc.Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD).sample(
        n_steps=n, n_joints=2, Ts=TS, seed=seed).d


def reference(n: int) -> np.ndarray:
    q, qd = ditsmc.PaperReference()(np.arange(n + 1) * TS)
    return np.hstack([q, qd])


# ---------------------------------------------------------------- the usual ways
def plain_numpy_loop(n: int) -> None:
    """Everything in NumPy arrays: M via np.array, np.linalg.solve, RK4 x1, the law in arrays."""
    arm = ditsmc.TwoLinkArm()
    xr, d = reference(n), noise(n)
    lam1, lam2, alpha, kz, c = 0.975, 1.135, 17 / 19, TS / 100, 20.0
    S = np.hstack([c * np.eye(2), np.eye(2)])
    A = np.block([[np.eye(2), TS * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])
    x = np.r_[xr[0, :2], 0.0, 0.0]
    E = np.zeros(2)
    prev = None

    def f(x, tau):
        q, qd = x[:2], x[2:]
        return np.concatenate([qd, np.linalg.solve(arm.mass_matrix(q), tau - arm.coriolis_matrix(q, qd) @ qd - arm.gravity(q))])

    for k in range(n):
        minv = np.linalg.inv(arm.mass_matrix(xr[k, :2]))
        B = np.vstack([0.5 * TS**2 * minv, TS * minv])
        D = np.zeros(4) if prev is None else x - prev
        sigma = S @ (x - xr[k])
        s = lam1 * sigma + lam2 * E
        E = E + TS * np.sign(sigma) * np.abs(sigma) ** alpha
        target = (s - lam2 * E) / lam1 - kz * s
        u = np.linalg.solve(S @ B, target + S @ xr[k + 1] - S @ A @ x - S @ D)
        prev = A @ x + B @ u
        tau = u + d[k]
        k1 = f(x, tau)
        k2 = f(x + 0.5 * TS * k1, tau)
        k3 = f(x + 0.5 * TS * k2, tau)
        k4 = f(x + TS * k3, tau)
        x = x + TS / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def solve_ivp_per_sample(n: int) -> None:
    """scipy.integrate.solve_ivp (RK45, default tolerances) over each sample, torque held."""
    from scipy.integrate import solve_ivp

    arm = ditsmc.TwoLinkArm()
    ctrl = make_controller("ADITSMC")
    xr, d = reference(n), noise(n)
    x = np.r_[xr[0, :2], 0.0, 0.0]
    for k in range(n):
        u = ctrl.step(x, xr[k], xr[k + 1])
        tau = u + d[k]
        x = solve_ivp(lambda _t, y: arm.forward_dynamics(y, tau), (0.0, TS), x).y[:, -1]


def python_control_plant(n: int) -> None:
    """python-control: the arm as a discrete-time ``nlsys`` (RK4 x1 in its update function),
    advanced with ``sys.dynamics`` each sample, as a user wiring an external controller would."""
    import control as ct

    arm = ditsmc.TwoLinkArm()

    def upd(_t, x, u, _params):
        def f(x):
            return arm.forward_dynamics(x, u)
        k1 = f(x)
        k2 = f(x + 0.5 * TS * k1)
        k3 = f(x + 0.5 * TS * k2)
        k4 = f(x + TS * k3)
        return x + TS / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    plant = ct.nlsys(upd, None, inputs=2, states=4, outputs=4, dt=TS)
    ctrl = make_controller("ADITSMC")
    xr, d = reference(n), noise(n)
    x = np.r_[xr[0, :2], 0.0, 0.0]
    for k in range(n):
        u = ctrl.step(x, xr[k], xr[k + 1])
        x = plant.dynamics(k * TS, x, u + d[k])




def mujoco_plant(n: int) -> None:
    """MuJoCo as the plant: mj_step with RK4 at Ts/2 (two physics steps per control step)."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(two_link_mjcf(timestep=TS / 2))
    dat = mujoco.MjData(m)
    ctrl = make_controller("ADITSMC")
    xr, d = reference(n), noise(n)
    dat.qpos[:] = xr[0, :2]
    x = np.empty(4)
    for k in range(n):
        x[:2] = dat.qpos
        x[2:] = dat.qvel
        dat.qfrc_applied[:] = ctrl.step(x, xr[k], xr[k + 1]) + d[k]
        mujoco.mj_step(m, dat, nstep=2)


def ours(engine: str, n: int) -> None:
    ditsmc.simulate(make_controller("ADITSMC"), ditsmc.PaperReference(), duration=n * TS, engine=engine,
                    disturbance=ditsmc.Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD))


def ours_batch(runs: int, n: int, substeps: int) -> None:
    ctrl = make_controller("ADITSMC")
    dist = ditsmc.Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD)
    scenarios = [ditsmc.Scenario(ctrl, disturbance=dist, seed=i) for i in range(runs)]
    ditsmc.simulate_batch(scenarios, ditsmc.PaperReference(), duration=n * TS, transient=0.0, substeps=substeps)


def contract_step_us(calls: int) -> float:
    ctrl = make_controller("ADITSMC")
    xr = reference(2)
    x = xr[0].copy()
    ctrl.step(x, xr[0], xr[1])
    t0 = time.perf_counter()
    for _ in range(calls):
        ctrl.step(x, xr[0], xr[1])
    return (time.perf_counter() - t0) / calls * 1e6


# ---------------------------------------------------------------- whole processes
def reproduce_wall(cache_dir: str | None) -> float:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "ditsmc.cli", "reproduce", "--out", out], env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t0


def batch_memory_mb(runs: int, n: int) -> tuple[float, float]:
    """Peak RSS (MB) and wall time (s) of a child process running a metrics-only batch."""
    code = (
        "import resource, time, ditsmc\n"
        "from ditsmc.paper import make_controller\n"
        f"c = make_controller('ADITSMC'); sc = [ditsmc.Scenario(c, disturbance=ditsmc.Disturbance(torque_noise_std=0.039), seed=i) for i in range({runs})]\n"
        "t0 = time.perf_counter()\n"
        f"b = ditsmc.simulate_batch(sc, ditsmc.PaperReference(), duration={n * TS}, transient=0.0, substeps=1)\n"
        "print(time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.split()
    return float(out[1]), float(out[0])


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import scipy

    from ditsmc._vectorize import describe_width

    return (f"{platform.system()} {platform.machine()}, {cpu}, {os.cpu_count()} cores; Python "
            f"{platform.python_version()}, NumPy {np.__version__}, SciPy {scipy.__version__}, numba {numba.__version__}; "
            f"{describe_width()}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes; print only")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    quick = args.quick
    n_fast = 5_000 if quick else 50_000  # steps for the fast ways
    n_slow = 500 if quick else 5_000  # steps for the slow ways (per-step cost is what is compared)
    runs = 50 if quick else 1_000
    reps = 1 if quick else args.repeats

    ours("compiled", 100)  # load the compile cache before timing
    hand_loop.run_hand(100)
    ours_batch(2, 100, 1)
    rows: list[tuple[str, int, float]] = []  # (way, steps timed, seconds)

    def add(name: str, steps: int, fn) -> None:
        sec = timed(fn, reps)
        rows.append((name, steps, sec))
        print(f"{name:55s} {sec / steps * 1e6:10.3f} us/step", flush=True)

    add("plain NumPy loop (arrays, np.linalg.solve, RK4 x1)", n_slow, lambda: plain_numpy_loop(n_slow))
    add("scipy solve_ivp per sample (RK45, default tol)", n_slow // 5, lambda: solve_ivp_per_sample(n_slow // 5))
    try:
        import control  # noqa: F401
        add("python-control nlsys plant (RK4 x1) + ctrl.step", n_slow, lambda: python_control_plant(n_slow))
    except ImportError:
        print("python-control not installed: skipped (pip install '.[bench]')")
    try:
        import mujoco  # noqa: F401
        add("MuJoCo plant (mj_step RK4, 2 x Ts/2) + ctrl.step", n_fast // 5, lambda: mujoco_plant(n_fast // 5))
    except ImportError:
        print("mujoco not installed: skipped")
    add("ditsmc Python reference (engine='python')", n_slow, lambda: ours("python", n_slow))
    add("ditsmc compiled single run (RK4 x2, every step recorded)", n_fast, lambda: ours("compiled", n_fast))
    add("hand-written @njit loop, same law and integrator (hand_loop.py; x, u recorded)", n_fast,
        lambda: hand_loop.run_hand(n_fast))
    for sub in (2, 1):
        add(f"ditsmc batch, {runs} runs, 2 threads, RK4 x{sub} (per run-step)", runs * n_fast,
            lambda sub=sub: ours_batch(runs, n_fast, sub))
    step_us = statistics.median(contract_step_us(20_000 if quick else 200_000) for _ in range(reps))
    print(f"{'ctrl.step() through the public contract':55s} {step_us:10.3f} us/call")

    base = next(sec / steps for name, steps, sec in rows if name.startswith("ditsmc compiled"))
    table = ["| way | µs per step | steps per second | × our compiled single run |", "|---|---:|---:|---:|"]
    for name, steps, sec in rows:
        per = sec / steps
        table.append(f"| {name} | {per * 1e6:.3f} | {1 / per:,.0f} | {per / base:.2f} |")
    table.append(f"| `ctrl.step()` through the public contract (one call) | {step_us:.2f} | {1e6 / step_us:,.0f} | — |")

    hand_per = next(sec / steps for name, steps, sec in rows if name.startswith("hand-written"))
    extra = [(f"- Our compiled single run over the hand-written loop (issue 10's target: <= 1.2x): "
              f"**{base / hand_per:.2f}x** (wall, table above). Timed again below, interleaved, with CPU times "
              "and where the difference goes:"), ""]
    extra += hand_loop.summary(hand_loop.compare(n_fast, 3 if quick else 5))
    extra.append("")
    if not quick:
        with tempfile.TemporaryDirectory() as cold:
            t_cold = reproduce_wall(cold)
            t_warm = reproduce_wall(cold)
        extra.append(f"- `ditsmc reproduce` whole process: **{t_cold:.1f} s cold** (empty numba cache), "
                     f"**{t_warm:.1f} s warm** (figures and report included).")
        mem, wall = batch_memory_mb(10_000, 50_000)
        extra.append(f"- Batch of 10,000 runs × 50,000 steps keeping only metrics: peak RSS **{mem:.0f} MB**, "
                     f"{wall:.1f} s ({10_000 * 50_000 / wall / 1e6:.1f} M run-steps/s, RK4 x1).")
    text = "\n".join([
        "# Benchmark results",
        "",
        f"Produced by `python benchmarks/bench.py` on {time.strftime('%Y-%m-%d')}.",
        f"Machine: {machine()}.",
        "",
        "Loop: the paper's arm, ADITSMC (corrected, Table 1 gains), the §4.2 reference, white torque noise "
        f"0.039 N·m, Ts = 10 ms. Median of {reps} repeats. Fast ways timed over {n_fast:,} steps, slow ways "
        f"over {n_slow:,} (or fewer, see the table): the cost per step does not depend on the length. "
        "Batch rows count run-steps (runs × steps) per second of wall time on both cores.",
        "",
        *table,
        "",
        *extra,
        "",
        "Integration accuracy (from `tests/test_simulation.py`): RK4 x2 stays within 3e-12 rad of a DOP853 "
        "integration at 1e-12, RK4 x1 within 5e-11 rad, over closed-loop runs on both references.",
        "",
    ])
    print("\n" + text)
    if not quick:
        path = HERE / "RESULTS.md"
        old = path.read_text() if path.exists() else ""
        # the other scripts' sections (arm_bench.py, sweep_bench.py) follow this one: kept as they are
        starts = [old.index(m) for m in ("<!-- arm-engine: written by benchmarks/arm_bench.py -->",
                                         "<!-- sweep-bench:start -->") if m in old]
        if starts:
            text = text.rstrip("\n") + "\n\n" + old[min(starts):]
        path.write_text(text)


if __name__ == "__main__":
    main()
