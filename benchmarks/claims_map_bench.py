"""What the claims map costs ``ditsmc reproduce`` (issue 11 §7: about 8 s warm on 2 cores).

    python benchmarks/claims_map_bench.py              # the map reproduce runs, median of 3
    python benchmarks/claims_map_bench.py --repeats 5

Times, after one warm-up (numba's cache loaded, matplotlib and scipy imported), the three
stages ``ditsmc reproduce`` adds: the sweeps into fresh stores (:func:`ditsmc.claims_map.run_map`),
reading and judging them (:func:`~ditsmc.claims_map.read_map`: the paired tests) and the six
figures (:func:`~ditsmc.claims_map.draw`), with the load average before and after (the machine's
cores are shared: quote the load with the numbers).  Prints only.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from ditsmc import claims_map as cm


def once(root: Path) -> dict[str, float]:
    shutil.rmtree(root, ignore_errors=True)
    t0 = time.perf_counter()
    cm.run_map(root / "claims_map")
    t1 = time.perf_counter()
    cmap = cm.read_map(root / "claims_map")
    t2 = time.perf_counter()
    cm.draw(cmap, root / "figures")
    t3 = time.perf_counter()
    return {"sweeps": t1 - t0, "read and judge": t2 - t1, "figures": t3 - t2, "total": t3 - t0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="claims-map-bench-") as tmp:
        root = Path(tmp)
        once(root)  # warm-up
        load0 = os.getloadavg()
        times = [once(root) for _ in range(args.repeats)]
        load1 = os.getloadavg()
    s = cm.MapSettings()
    print(f"claims map: {s.describe()}; median of {args.repeats} after a warm-up")
    for key in times[0]:
        values = [t[key] for t in times]
        print(f"  {key:<15} {statistics.median(values):6.2f} s  (min {min(values):.2f}, max {max(values):.2f})")
    print(f"  load average {load0[0]:.1f} before, {load1[0]:.1f} after; {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
