"""Cold start of ``ditsmc reproduce`` (issue 10): the whole command with an empty numba cache and
with the cache filled, wall and CPU time, and what each compiled function costs to compile.

    PYTHONPATH=src python benchmarks/cold_start.py            # print the table
    PYTHONPATH=src python benchmarks/cold_start.py --write    # and write it into RESULTS.md

"Empty cache" means numba's cache files of the ``ditsmc`` being measured (``*.nbi``, ``*.nbc``
under its ``__pycache__`` directories, numba's default place) are deleted before the run; with
``NUMBA_CACHE_DIR`` set the script refuses, as it would clear the wrong place.  Every command
runs in a fresh process (``python -m ditsmc reproduce --quiet --out <temporary>``); its CPU
time is the process's and its children's (the figure-drawing processes), from ``getrusage``.
The cores are shared on the project machine: the load average is printed beside every number.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _results import write_section  # this folder: run as a script

import ditsmc
from ditsmc._vectorize import describe_width

PACKAGE = Path(ditsmc.__file__).resolve().parent
RESULTS = Path(__file__).resolve().parent / "RESULTS.md"
START, END = "<!-- cold-start:start -->", "<!-- cold-start:end -->"

# Compiles the engine and the step() contract in a fresh process with the cache cleared, and
# reports numba's compile events: CPU seconds per function, nested ones inside their caller's.
_PROBE = r"""
import json, time, numpy as np
from numba.core import event
events, stack = [], []
class Listener(event.Listener):
    def on_start(self, ev):
        stack.append(time.process_time())
    def on_end(self, ev):
        t = time.process_time() - stack.pop()
        d = ev.data["dispatcher"]
        if d.py_func.__module__.startswith("ditsmc"):
            events.append([len(stack), d.py_func.__module__ + "." + d.py_func.__qualname__, t])
event.register("numba:compile", Listener())
from ditsmc import simulate
from ditsmc.paper import make_controller, setup
su = setup("paper", noise=0.039)
from ditsmc import Scenario, simulate_batch
c0 = time.process_time()
simulate(make_controller("ADITSMC"), su.reference, duration=0.1, disturbance=su.disturbance, seed=0)
c1 = time.process_time()
simulate_batch([Scenario(make_controller("ADITSMC"), disturbance=su.disturbance)], su.reference, duration=0.1, transient=0.0)
c2 = time.process_time()
make_controller("ADITSMC").step(np.zeros(4), np.zeros(4), np.zeros(4))
c3 = time.process_time()
print(json.dumps({"single": c1 - c0, "engine": c2 - c1, "step": c3 - c2, "events": events}))
"""


def clear_cache() -> int:
    if os.environ.get("NUMBA_CACHE_DIR"):
        raise SystemExit("NUMBA_CACHE_DIR is set: this script clears numba's default cache (__pycache__) only")
    files = [*PACKAGE.rglob("__pycache__/*.nbi"), *PACKAGE.rglob("__pycache__/*.nbc")]
    for f in files:
        f.unlink()
    return len(files)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE.parent), *filter(None, [env.get("PYTHONPATH")])])
    return env


def timed(args: list[str]) -> dict[str, float]:
    """Wall and CPU time (this child and its children) of ``python -m ditsmc reproduce ARGS``."""
    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "ditsmc", "reproduce", "--quiet", "--out",
                               str(Path(tmp) / "paper"), *args], env=_env(), capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"ditsmc reproduce {' '.join(args)} failed ({proc.returncode}): {proc.stderr}")
    total = re.search(r"^Total time .*$", proc.stdout, flags=re.MULTILINE)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall": wall, "cpu": cpu, "load0": load0, "load1": os.getloadavg()[0],
            "line": total.group(0) if total else ""}


def probe() -> dict:
    clear_cache()
    out = subprocess.run([sys.executable, "-c", _PROBE], env=_env(), capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cell(runs: list[dict[str, float]]) -> tuple[str, str, str]:
    walls, cpus = [r["wall"] for r in runs], [r["cpu"] for r in runs]
    loads = [v for r in runs for v in (r["load0"], r["load1"])]
    span = lambda xs: f"{min(xs):.1f}" if len(xs) == 1 else f"{statistics.median(xs):.1f} ({min(xs):.1f}-{max(xs):.1f})"
    return span(walls), span(cpus), f"{min(loads):.1f}-{max(loads):.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2, help="runs of each case (default 2)")
    parser.add_argument("--write", action="store_true", help=f"write the section into {RESULTS.name}")
    opts = parser.parse_args()
    cases = {"default (Table 2 over 100 seeds, beyond the paper)": [], "--seeds 0 --no-beyond": []}
    rows = []
    for label, extra in zip(cases, ([], ["--seeds", "0", "--no-beyond"])):
        cold = []
        for _ in range(opts.repeats):
            clear_cache()
            cold.append(timed(extra))
        warm = [timed(extra) for _ in range(opts.repeats)]
        rows.append((label, _cell(cold), _cell(warm), warm[-1]["line"]))
    compiled = probe()
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    lines = [START, "## Cold start: `ditsmc reproduce` with an empty numba cache (issue 10)", "",
             (f"Produced by `python benchmarks/cold_start.py` on {stamp}; {platform.machine()}, "
              f"{os.cpu_count()} CPUs, Python {platform.python_version()}. Each case {opts.repeats} times "
              "(median, and range); CPU = the process and its figure-drawing children, user + system. "
              "The 2 cores are shared with other work: the load average (1 min) is given beside each case. "
              f"Vector width: {describe_width()}."), "",
             "| command | cold wall (s) | cold CPU (s) | load | warm wall (s) | warm CPU (s) | load |",
             "|---|---:|---:|---|---:|---:|---|"]
    for label, (cw, cc, cl), (ww, wc, wl), _ in rows:
        lines.append(f"| `ditsmc reproduce` {label} | {cw} | {cc} | {cl} | {ww} | {wc} | {wl} |")
    lines += ["", "Last warm run's own account: " + "; ".join(f"{label}: `{line}`" for label, *_, line in rows), "",
              (f"Compilation in a fresh process with the cache cleared, CPU seconds (numba's compile events; "
               f"a nested function is compiled inside its caller's time): the single-run kernel (a first `simulate`) "
               f"**{compiled['single']:.1f} s**, the batch engine (a first `simulate_batch`, what `ditsmc reproduce` "
               f"compiles; its later `simulate` calls run on it) **{compiled['engine']:.1f} s**, then "
               f"`Controller.step`'s contract **{compiled['step']:.1f} s**."), "",
              "| function | compile CPU (s) |", "|---|---:|"]
    for depth, name, t in compiled["events"]:
        if t >= 0.05:
            lines.append(f"| {'&nbsp;&nbsp;' * depth}`{name.removeprefix('ditsmc.')}` | {t:.2f} |")
    lines.append(END)
    text = "\n".join(lines)
    print(text)
    if opts.write:
        write_section(text, START, END, RESULTS)


if __name__ == "__main__":
    main()
