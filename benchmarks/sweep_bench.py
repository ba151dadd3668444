"""What a sweep costs beyond its simulations (issue 11 §8).

    python benchmarks/sweep_bench.py           # full sizes; replaces its own section of RESULTS.md
    python benchmarks/sweep_bench.py --quick   # small sizes, prints only

Two measurements, both with the local executor (this process, both cores) into a fresh store:

1. Overhead per run: sweeps of runs one sample long (the simulation itself is then a few
   microseconds), minus one ``simulate_batch`` of the same scenarios, divided by the number of
   runs.  Two shapes: a Monte-Carlo (one grid point, N seeds: one controller) and a grid of N
   points (N controllers to build).  Everything is counted: reading and checking the file,
   building every grid point, planning, the store (manifest, ``runs.jsonl`` with one fsync per
   block, ``metrics.csv``).  Target <= 1 ms per run.
2. 10,000 runs of the paper's arm at 50 s each (ADITSMC, torque noise 0.039 N*m, 10 seeds x
   1,000 values of lambda1) through ``run_sweep`` against one ``simulate_batch`` of the same
   10,000 scenarios.  Target <= 1.5x.

Each time is the median of ``--repeats`` runs after one warm-up (numba's cache loaded).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _results import write_section  # this folder: run as a script

from ditsmc import simulate_batch
from ditsmc.batch import Scenario
from ditsmc.experiments import load, make_plan, run_sweep

HERE = Path(__file__).resolve().parent
START, END = "<!-- sweep-bench:start -->", "<!-- sweep-bench:end -->"


def experiment(folder: Path, *, duration: float, points: int, seeds: int) -> Path:
    values = ", ".join(repr(float(v)) for v in np.round(np.linspace(0.90, 0.99, points), 9)) if points > 1 else None
    grid = f'grid = {{ "controller.lambda1" = [{values}] }}\n' if values else ""
    text = (
        '[arm]\nname = "paper"\n[controller]\nlaw = "ADITSMC"\n[disturbance]\ntorque_noise_std = 0.039\n'
        f"[run]\nduration = {duration!r}\ntransient = 0.0\n[sweep]\n{grid}seeds = {seeds}\n"
    )
    path = folder / f"exp_{points}x{seeds}_{duration:g}.toml"
    path.write_text(text)
    return path


def time_sweep(path: Path, folder: Path) -> tuple[float, object]:
    store = folder / "store"
    shutil.rmtree(store, ignore_errors=True)
    t0 = time.perf_counter()
    exp, builder = load(path)
    summary = run_sweep(exp, builder, store)
    return time.perf_counter() - t0, summary


def time_batch(path: Path) -> float:
    """One simulate_batch of exactly the sweep's scenarios (built outside the timing)."""
    exp, builder = load(path)
    plan = make_plan(exp)
    points = [builder.point(s.point) for s in plan]
    scenarios = [Scenario(controller=p.controller, plant=p.plant, disturbance=p.disturbance, seed=s.seed)
                 for s, p in zip(plan, points)]
    run = points[0].run
    t0 = time.perf_counter()
    simulate_batch(scenarios, points[0].reference, duration=run["duration"], transient=run["transient"],
                   substeps=run["substeps"], state_bound=run["state_bound"])
    return time.perf_counter() - t0


def median(fn, repeats: int) -> float:
    fn()  # warm-up
    return statistics.median(fn() for _ in range(repeats))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, print only")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    n_over = 2_000 if args.quick else 10_000
    n_big = 1_000 if args.quick else 10_000
    rows = []
    load_before = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for label, points, seeds in (("Monte-Carlo, 1 point x N seeds", 1, n_over),
                                     ("grid, N points x 1 seed", n_over, 1)):
            path = experiment(folder, duration=0.01, points=points, seeds=seeds)
            t_sweep = median(lambda: time_sweep(path, folder)[0], args.repeats)
            t_batch = median(lambda: time_batch(path), args.repeats)
            rows.append((f"overhead, {label}, N = {n_over:,}, runs of 1 sample", t_sweep, t_batch,
                         f"{(t_sweep - t_batch) / n_over * 1e3:.3f} ms per run"))
            print(rows[-1], flush=True)
        path = experiment(folder, duration=50.0, points=n_big // 10, seeds=10)
        t_sweep = median(lambda: time_sweep(path, folder)[0], args.repeats)
        t_batch = median(lambda: time_batch(path), args.repeats)
        rows.append((f"{n_big:,} runs x 50 s (5,000 steps), {n_big // 10:,} values of lambda1 x 10 seeds",
                     t_sweep, t_batch, f"{t_sweep / t_batch:.3f}x one simulate_batch"))
        print(rows[-1], flush=True)
    load_after = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    import numba
    import scipy

    from ditsmc._vectorize import describe_width
    from ditsmc.study import _cpu_count, _cpu_model

    machine = (f"{platform.system()} {platform.machine()}, {_cpu_model()}, {_cpu_count()} cores; Python "
               f"{platform.python_version()}, NumPy {np.__version__}, SciPy {scipy.__version__}, numba {numba.__version__}; "
               f"{describe_width()}")
    lines = [
        START,
        "## Sweeps: overhead per run and 10,000 runs against one batch (issue 11 §8)",
        "",
        f"Produced by `python benchmarks/sweep_bench.py` on {time.strftime('%Y-%m-%d')}.",
        f"Machine: {machine}. Load average while measuring: {load_before} before, {load_after} after "
        "(the 2 cores are shared with other jobs: times scale with the load).",
        "",
        "`ditsmc.experiments.run_sweep` with the local executor (this process, both cores) into a fresh "
        "store, from reading the file to the last line of `metrics.csv`, against one `simulate_batch` of "
        f"the same scenarios (built outside its timing). Median of {args.repeats} after a warm-up.",
        "",
        "| case | sweep (s) | one simulate_batch (s) | result |",
        "|---|---:|---:|---:|",
        *(f"| {c} | {a:.3f} | {b:.3f} | {r} |" for c, a, b, r in rows),
        "",
        "Targets: overhead <= 1 ms per run; 10,000 runs x 50 s within 1.5x one `simulate_batch`.",
        END,
    ]
    section = "\n".join(lines)
    print(section)
    if not args.quick:
        write_section(section, START, END)
    return 0


if __name__ == "__main__":
    sys.exit(main())
