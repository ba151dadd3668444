"""Sweeps of loaded arms: blocks of runs on simulate_batch's n-joint kernel against one run after
another through ditsmc.simulate (how a sweep ran a loaded RigidBodyArm before; issue 11).

    python benchmarks/sweep_arms_bench.py           # replaces its own section of RESULTS.md
    python benchmarks/sweep_arms_bench.py --quick   # shorter runs, prints only

Each case is one experiment file (ADITSMC with Table 1's gains, a sinusoidal reference, torque
noise 0.01 N*m, a grid over lambda1 x seeds) run by ``run_sweep`` with the local executor (this
process, both cores) into a fresh store, from reading the file to ``metrics.csv``: once as it
runs now, once with every run sent through ``ditsmc.simulate`` (``batch_route`` patched to
``None``).  Both stores are checked to hold the same trajectories' scores (to 1e-12 relative:
the kernel sums the scores in another order than ``ditsmc.evaluate``).  Each time is the median
of ``--repeats`` after one warm-up (numba's cache loaded).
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
from unittest import mock

import numpy as np
from _results import write_section  # this folder: run as a script

from ditsmc.experiments import Store, load, run_sweep

HERE = Path(__file__).resolve().parent
START, END = "<!-- sweep-arms-bench:start -->", "<!-- sweep-arms-bench:end -->"
NOTE = ("One by one, every run is a single run on the scalar n-joint kernel; in blocks, 4 or more runs of one "
        "arm run on the lane kernel (engine._arm_kernel.advance_lanes: the plant of up to 32 runs per vectorized "
        "call, the same bits), so blocks save CPU per run besides adding the second core (simulate_batch's "
        "threads), which shows in wall time only as far as other jobs leave it free (load average above; not "
        "measured on an idle machine).")
CASES = {  # arm: (amplitude per joint, rad)
    "planar3": "[0.3, 0.2, 0.1]",
    "panda": "[0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2]",
}


def experiment(folder: Path, arm: str, *, duration: float, points: int, seeds: int) -> Path:
    values = ", ".join(repr(float(v)) for v in np.round(np.linspace(0.95, 0.99, points), 9))
    text = (f'[arm]\nname = "{arm}"\n[controller]\nlaw = "ADITSMC"\n[reference]\nkind = "sinusoid"\n'
            f"amplitude = {CASES[arm]}\nomega = 0.5\n[disturbance]\ntorque_noise_std = 0.01\n"
            f"[run]\nduration = {duration!r}\ntransient = 1.0\n"
            f'[sweep]\ngrid = {{ "controller.lambda1" = [{values}] }}\nseeds = {seeds}\n')
    path = folder / f"{arm}.toml"
    path.write_text(text)
    return path


def time_sweep(path: Path, store: Path, *, one_by_one: bool) -> tuple[float, float]:
    """Wall and CPU seconds (all threads of this process) of one sweep."""
    shutil.rmtree(store, ignore_errors=True)
    t0, c0 = time.perf_counter(), time.process_time()
    exp, builder = load(path)
    if one_by_one:
        with mock.patch("ditsmc.experiments.execute.batch_route", lambda *a, **k: None):
            run_sweep(exp, builder, store)
    else:
        run_sweep(exp, builder, store)
    return time.perf_counter() - t0, time.process_time() - c0


def scores(store: Path) -> tuple[np.ndarray, list[str]]:
    recs = sorted(Store.read(store).records().values(), key=lambda r: r["run_key"])
    return np.array([[r["metrics"][k] for k in sorted(r["metrics"])] for r in recs], dtype=float), [
        r["status"] for r in recs]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs, print only")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    duration = 5.0 if args.quick else 20.0
    points, seeds = 4, 10
    rows = []
    load_before = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for arm in CASES:
            path = experiment(folder, arm, duration=duration, points=points, seeds=seeds)
            times: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
            for mode in (False, True):
                time_sweep(path, folder / f"{arm}-{mode}", one_by_one=mode)  # warm-up
            for _ in range(args.repeats):  # interleaved: a change of the machine's load hits both
                for mode in (False, True):
                    times[mode].append(time_sweep(path, folder / f"{arm}-{mode}", one_by_one=mode))
            t = {m: statistics.median(w for w, _ in v) for m, v in times.items()}
            c = {m: statistics.median(x for _, x in v) for m, v in times.items()}
            (a, sa), (b, sb) = scores(folder / f"{arm}-False"), scores(folder / f"{arm}-True")
            assert sa == sb, "the two ways disagree on a run's status"
            np.testing.assert_allclose(a, b, rtol=1e-12)
            n = points * seeds
            steps = round(duration / 0.01)
            rows.append((f"{arm}: {n} runs x {duration:g} s ({steps:,} steps), {points} values of lambda1 x {seeds} seeds, "
                         f"{sa.count('ok')} ok", t[True], c[True], t[False], c[False], f"{t[True] / t[False]:.2f}x",
                         f"{c[True] / c[False]:.2f}x"))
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
        "## Sweeps of loaded arms: blocks on the n-joint batch kernel vs one run after another (issue 11)",
        "",
        f"Produced by `python benchmarks/sweep_arms_bench.py` on {time.strftime('%Y-%m-%d')}.",
        f"Machine: {machine}. Load average while measuring: {load_before} before, {load_after} after "
        "(the 2 cores are shared with other jobs: times scale with the load).",
        "",
        "`run_sweep` with the local executor into a fresh store, from reading the file to `metrics.csv`; "
        "ADITSMC (Table 1), sinusoidal reference, torque noise 0.01 N·m. \"one by one\": every run through "
        f"`ditsmc.simulate` (the compiled n-joint engine, one run at a time). Median of {args.repeats}, the two ways "
        "interleaved, after a warm-up; CPU time counts both threads; the two stores' scores agree to 1e-12 relative.",
        "",
        "| case | one by one: wall, CPU (s) | blocks on simulate_batch: wall, CPU (s) | wall ratio | CPU ratio |",
        "|---|---:|---:|---:|---:|",
        *(f"| {k} | {a:.3f}, {ac:.3f} | {b:.3f}, {bc:.3f} | {r} | {rc} |" for k, a, ac, b, bc, r, rc in rows),
        "",
        NOTE,
        END,
    ]
    section = "\n".join(lines)
    print(section)
    if not args.quick:
        write_section(section, START, END)
    return 0


if __name__ == "__main__":
    sys.exit(main())
