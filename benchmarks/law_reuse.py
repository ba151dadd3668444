"""What the n-joint law's reuse of M_model(q_r) saves per call (controllers/_compiled_arm.py ``control``).

    python benchmarks/law_reuse.py [--calls N] [--repeats R]    # prints only

The Panda, ADITSMC default, after the start-up fade (D_hat from the last prediction, no torque
clipped): CPU µs per ``control`` call in a compiled loop with M reused (model group 0, the same
q_r every call: what every run of a batch block but the first gets) against M computed (group
-1: kinematics + CRBA every call, as before the reuse and as in a single run, whose q_r changes
every sample), alternated ``--repeats`` times in one process; and kinematics + CRBA alone
(``arms._compiled.crba``).  The difference is what a run-step of a batch saves.  The load
average is printed: the machine is shared, give ranges.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from numba import njit

import ditsmc
from ditsmc import ADITSMC, robots
from ditsmc.arms import _compiled as rb
from ditsmc.controllers import _compiled_arm as law

HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])


@njit(cache=False)
def _law_loop(calls, P, T, S0, xm, xr, xn, K, Mm, Mw, Mk, zero, u, rec, ax, bu, y, tmp, Ts):
    S = S0.copy()
    acc = 0.0
    for k in range(calls):
        for i in range(S.shape[0]):  # the same memory every call: the same branch every call
            S[i] = S0[i]
        law.control(k + 1_000_000, P, T, S, xm, xr, xn, Ts, K, Mm, Mw, Mk, zero, u, rec, ax, bu, y, tmp)
        acc += u[0]
    return acc


@njit(cache=False)
def _crba_loop(calls, T, q, K, M):
    for _ in range(calls):
        q[0] += 1e-12
        rb.crba(T, q, K, M)


def per_call_us(calls: int, repeats: int) -> dict[str, list[float]]:
    arm = robots.load("panda")
    n = arm.n_joints
    P = law.law_params(ADITSMC(ditsmc.discretize(arm, 0.01)))
    T = rb.packed_tree(arm)
    xr = np.r_[HOME, np.zeros(n)]
    xm = xr + 1e-7
    S0 = np.zeros(law.n_state(n))
    S0[3 * n:5 * n] = xm  # the prediction: D_hat = 0
    S0[8 * n] = 1.0  # a previous step: no D_hat(0)

    def run(group: float, count: int) -> float:
        P[law.H_MGROUP] = group
        scratch = (np.zeros((n, rb.NK)), np.zeros((n, n)), np.zeros((n, n)), np.full(n + 1, -1.0), np.zeros(n),
                   np.zeros(n), np.zeros(8 * n), np.zeros(2 * n), np.zeros(n), np.zeros(n), np.zeros(4 * n))
        c0 = time.process_time()
        _law_loop(count, P, T, S0, xm, xr, xr.copy(), *scratch, 0.01)
        return (time.process_time() - c0) / count * 1e6

    def crba(count: int) -> float:
        q, K, M = HOME.copy(), np.zeros((n, rb.NK)), np.zeros((n, n))
        c0 = time.process_time()
        _crba_loop(count, T, q, K, M)
        return (time.process_time() - c0) / count * 1e6

    run(0.0, 10), run(-1.0, 10), crba(10)  # compile
    out: dict[str, list[float]] = {"reused": [], "computed": [], "kinematics + CRBA": []}
    for _ in range(repeats):
        out["reused"].append(run(0.0, calls))
        out["computed"].append(run(-1.0, calls))
        out["kinematics + CRBA"].append(crba(calls))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    load0 = os.getloadavg()
    res = per_call_us(args.calls, args.repeats)
    print(f"Panda control() per call, CPU µs (median, range over {args.repeats} alternations):")
    for name, v in res.items():
        print(f"  {name:18s} {statistics.median(v):.3f}  ({min(v):.3f}-{max(v):.3f})")
    saved = [c - r for c, r in zip(res["computed"], res["reused"])]
    print(f"  saved per call     {statistics.median(saved):.3f}  ({min(saved):.3f}-{max(saved):.3f})")
    print(f"load {load0[0]:.1f} before, {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
