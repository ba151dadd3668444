"""The compiled closed loop for any loaded arm: the n-joint law, RK4 plant over the exported tree.

The control phase is the controllers' compiled n-joint law
(:func:`ditsmc.controllers._compiled_arm.control`, the laws' one implementation generic in n,
with its parameter row, memory layout and equations); the plant is RK4 x substeps of
(M + diag a) qdd = tau - C qd - G - b qd - f sign(qd) over the plant's tree, by the
articulated-body algorithm (:func:`ditsmc.arms._compiled.aba_x`; cheaper per call here than
RNEA + CRBA + Cholesky, :func:`~ditsmc.arms._compiled.forward_dynamics`), torque u(k) + d(k)
held over the sample.

Numba's cache keys a compiled function on its own file only (numba/numba#1833), and
:func:`advance` compiles the kernels of ``arms/_compiled.py`` and ``controllers/_compiled_arm.py``
into itself: after editing either, clear the ``__pycache__`` directories or ``advance`` keeps
the old code.

Runs are independent: the loop is over runs, then samples, and each run reads only its own
row of every array, so a run's bits do not depend on the batch it is in.  :func:`advance_lanes`
is the same loop for a block of up to 32 runs whose plants share a tree structure, samples
outermost and the plant's RK4 stages over all the block's runs at once
(:func:`ditsmc.arms._compiled_soa.aba_lanes`, which gives the scalar ABA's bits run by run); it
compiles ``arms/_compiled_soa.py`` into itself too (clear the caches after editing it).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._vectorize import prefer_512_bit_vectors
from ..arms import _compiled as rb
from ..arms import _compiled_soa as soa
from ..controllers._compiled_arm import (  # noqa: F401 -- the parameter row's layout, re-exported
    H_ALPHA,
    H_BOUND,
    H_DGRAV,
    H_END,
    H_FADE,
    H_LATE,
    H_LINREF,
    H_MGROUP,
    H_SAT,
    H_VS,
    H_W,
    control,
    n_params,
    n_state,
    offsets,
)

# status codes: the two-link kernel's, so that one chunk loop (engine.drive_chunks) reads both
from ._kernel import OK, STATE_BOUND, STATE_NONFINITE, TORQUE_NONFINITE
from ._sensor import sense

# accumulators: squared error, IAFV, samples, late samples; then per joint max |e|, late e^2, clips
A_SE2, A_IAFV, A_N, A_NLATE, A_END = 0, 1, 2, 3, 4

REC_KEYS = ("x", "u", "sigma", "s", "E", "beta_hat", "switching", "D_hat", "saturated")


def rec_fields(n: int) -> dict[str, tuple[int, int]]:
    """Columns of each recorded channel in a run's record row (width ``11 n``; with a sensor
    ``13 n``, the measured state [q_m, qd_m] in the last 2n columns, :func:`sensed_field`)."""
    widths = {"x": 2 * n, "u": n, "sigma": n, "s": n, "E": n, "beta_hat": n, "switching": n,
              "D_hat": 2 * n, "saturated": n}
    out, a = {}, 0
    for key in REC_KEYS:
        out[key] = (a, a + widths[key])
        a += widths[key]
    return out


def sensed_field(n: int) -> tuple[str, tuple[int, int]]:
    """The record's measured-state columns with a sensor: ``("measured", (11 n, 13 n))``."""
    return "measured", (11 * n, 13 * n)


def n_acc(n: int) -> int:
    return A_END + 3 * n


@njit(inline="always", cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _score(k, r, n, x, u, inner, XR, late, acc, Sr):
    """Run r's metrics of sample k into ``acc[r]`` (squared error, late max |e| and e^2, clips,
    IAFV from the previous torque), then u(k) kept as that previous torque in ``Sr``: the one
    copy for :func:`advance` and :func:`advance_lanes` (arrays passed whole, no row views)."""
    S_UP, S_HASPREV = 5 * n, 8 * n
    a_max, a_lse, a_clip = A_END, A_END + n, A_END + 2 * n
    se = 0.0
    for i in range(n):
        e = x[i] - XR[k, i]
        se += e * e
        if k >= late:
            acc[r, a_max + i] = max(acc[r, a_max + i], abs(e))
            acc[r, a_lse + i] += e * e
        acc[r, a_clip + i] += inner[7 * n + i]
    acc[r, A_SE2] += se
    acc[r, A_N] += 1.0
    if k >= late:
        acc[r, A_NLATE] += 1.0
    if Sr[S_HASPREV] != 0.0:
        dv = 0.0
        for i in range(n):
            dv += abs(u[i] - Sr[S_UP + i])
        acc[r, A_IAFV] += dv
    Sr[S_HASPREV] = 1.0
    for i in range(n):
        Sr[S_UP + i] = u[i]


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def advance(k0, k1, P, TM, TP, S, status, stop, aux, acc, XR, D, NZ, Ts, substeps, rec, sensor=None):
    """Advance every live run from sample k0 to k1 (the chunk's arrays hold samples k0..k1-1).

    Parameters
    ----------
    P : (R, n_params(n)) float64 -- H_MGROUP: runs of one group (>= 0) have byte-equal model
        trees and share M_model(q_r) where their q_r(k) are equal (:func:`control`); -1: never
    TM, TP : (R, n + 1, NT) float64 -- packed model and plant trees
    S : (R, n_state(n)) float64, updated (plant state in the first 2n entries)
    status, stop : (R,) int64, updated
    aux : (R, 2) float64, updated (for STATE_BOUND: component, value)
    acc : (R, n_acc(n)) float64, updated
    XR : (N + 1, 2n) float64 -- reference states, shared
    D : (R, K, n) -- torque disturbance for the chunk; NZ : (R, K, 2n) or (0, 0, 0)
    rec : (R, K, 11 n) or (0, 0, 0); (R, K, 13 n) with a sensor (the measured state last)
    sensor : tuple (SP, SS, SN), optional
        The runs' sensors (:mod:`._sensor`: rows (R, N_SP), memory (R, 1 + 2n), updated, noise
        (R, K, 2n) or (0, 0, 0)), applied to x + NZ before the law.  Omitted (not ``None``
        passed: another numba type), numba prunes the sensor's branches: the kernel is the
        one without a sensor.
    """
    R = S.shape[0]
    n = TM.shape[1] - 1
    m = 2 * n
    h = Ts / substeps
    has_noise = NZ.shape[0] > 0
    record = rec.shape[0] > 0
    K = np.zeros((n, rb.NK))
    Mm = np.zeros((n, n))
    Mw = np.zeros((n, n))
    Mk = np.full(n + 1, -1.0)  # the key of the M_model(q_r) in Mm (control): none yet
    zero = np.zeros(n)
    u = np.zeros(n)
    tau = np.zeros(n)
    xm = np.zeros(m)
    ax = np.zeros(m)
    bu = np.zeros(n)
    y = np.zeros(n)
    tmp = np.zeros(2 * m)
    ks = np.zeros(4 * m)  # the RK4 stages' derivatives, one after another
    xs = np.zeros(m)
    inner = np.zeros(8 * n)
    xr0 = np.zeros(m)  # x_r(k), x_r(k+1): copies, not views of XR (a view costs a reference count)
    xr1 = np.zeros(m)
    for r in range(R):
        if status[r] != OK:
            continue
        Pr = P[r]
        Sr = S[r]
        Tmr = TM[r]  # the model's and the plant's trees: one view per run, not per sample
        Tr = TP[r]
        x = Sr[:m]
        late = Pr[H_LATE]
        bound = Pr[H_BOUND]
        for k in range(k0, k1):
            j = k - k0
            for i in range(m):
                xm[i] = x[i] + NZ[r, j, i] if has_noise else x[i]
                xr0[i] = XR[k, i]
                xr1[i] = XR[k + 1, i]
            if sensor is not None:
                sense(xm, r, j, sensor[0], sensor[1], sensor[2], Ts)
            control(k, Pr, Tmr, Sr, xm, xr0, xr1, Ts, K, Mm, Mw, Mk, zero, u, inner, ax, bu, y, tmp)
            finite = True
            for i in range(n):
                if not math.isfinite(u[i]):
                    finite = False
            if not finite:
                status[r] = TORQUE_NONFINITE
                stop[r] = k
                break
            if record:
                for i in range(m):
                    rec[r, j, i] = x[i]
                for i in range(n):
                    rec[r, j, m + i] = u[i]
                for i in range(8 * n):
                    rec[r, j, m + n + i] = inner[i]
                if sensor is not None:
                    for i in range(m):
                        rec[r, j, 11 * n + i] = xm[i]
            _score(k, r, n, x, u, inner, XR, late, acc, Sr)
            for i in range(n):
                tau[i] = u[i] + D[r, j, i]
            # RK4 x substeps of the plant's eq. 1, the torque held; NaN state where M + diag a is
            # not positive definite.  The plant's qdd by the articulated-body algorithm, for every
            # n: per call 6-13 % cheaper than RNEA + CRBA + Cholesky on the Panda, 5-15 % on the
            # paper's arm and an 8-joint chain, about equal on planar3, never dearer
            # (benchmarks/arm_bench.py --panda, RESULTS.md); one path for all n.  It costs about
            # 4-5 s more compilation on a first run (RESULTS.md).  One call of the dynamics in a loop over the stages (each
            # call site of a compiled function is compiled again: numba links and LLVM inlines it)
            for _ in range(substeps):
                ok = True
                for i in range(m):
                    xs[i] = x[i]
                for st in range(4):
                    ko = st * m
                    for i in range(n):
                        ks[ko + i] = xs[n + i]
                    # whole arrays and offsets, no slices: a view costs a reference count up and down
                    ok &= rb.aba_x(Tr, xs, tau, K, ks, ko + n)
                    if st < 3:
                        c = h if st == 2 else 0.5 * h
                        for i in range(m):
                            xs[i] = x[i] + c * ks[ko + i]
                for i in range(m):
                    x[i] = x[i] + h / 6.0 * (ks[i] + 2.0 * ks[m + i] + 2.0 * ks[2 * m + i] + ks[3 * m + i])
                if not ok:
                    for i in range(m):
                        x[i] = np.nan
            big = 0
            val = 0.0
            nonfinite = False
            for i in range(m):
                if not math.isfinite(x[i]):
                    nonfinite = True
                elif abs(x[i]) > val:
                    big = i
                    val = abs(x[i])
            if nonfinite:
                status[r] = STATE_NONFINITE
                stop[r] = k + 1
                break
            if val > bound:
                status[r] = STATE_BOUND
                stop[r] = k + 1
                aux[r, 0] = big
                aux[r, 1] = val
                break


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def advance_lanes(k0, k1, P, TM, TL, S, status, stop, aux, acc, XR, D, NZ, Ts, substeps, rec, sensor=None):
    """:func:`advance` for W <= ``soa.LANES`` runs whose plants share one tree structure, the
    plant integrated for all W at once (:func:`ditsmc.arms._compiled_soa.aba_lanes`).

    The same arithmetic as :func:`advance`, run by run: the law (:func:`control`), the record and
    the metrics are the same code per run; the RK4 stages are the same expressions with the run
    as the innermost index, and the lanes' ABA computes what the scalar ABA computes, bit for
    bit (the same expressions, contraction only, in both).  So a run gives the same bits here as alone.  A stopped run's
    lane integrates a zero state (its own state is kept as it stopped), so it costs a lane but
    touches neither its results nor the other lanes.

    Parameters as :func:`advance` (``sensor`` too: the block's W rows), except ``TL`` -- the
    plants' lane table (:func:`ditsmc.arms._compiled_soa.lane_trees`, W columns) in place of ``TP``.
    """
    prefer_512_bit_vectors()
    W = S.shape[0]
    n = TM.shape[1] - 1
    m = 2 * n
    h = Ts / substeps
    has_noise = NZ.shape[0] > 0
    record = rec.shape[0] > 0
    K = np.zeros((n, rb.NK))
    Mm = np.zeros((n, n))
    Mw = np.zeros((n, n))
    Mk = np.full(n + 1, -1.0)  # the key of the M_model(q_r) in Mm (control): none yet
    zero = np.zeros(n)
    u = np.zeros(n)
    xm = np.zeros(m)
    ax = np.zeros(m)
    bu = np.zeros(n)
    y = np.zeros(n)
    tmp = np.zeros(2 * m)
    inner = np.zeros(8 * n)
    KL = np.zeros((n + 1) * soa.NKS * soa.LANES)  # soa.lane_workspace(n)
    XL = np.zeros(soa.NX * soa.LANES)  # soa.lane_scratch()
    x = np.zeros((m, W))  # the lanes' state, live runs' copied from S each sample
    xs = np.zeros((m, W))
    ks = np.zeros((4, m, W))
    tau = np.zeros((n, W))
    ok = np.ones(W)
    for k in range(k0, k1):
        j = k - k0
        live = 0
        for r in range(W):
            if status[r] != OK:
                for i in range(m):
                    x[i, r] = 0.0
                for i in range(n):
                    tau[i, r] = 0.0
                continue
            Pr = P[r]
            Sr = S[r]
            xr_ = Sr[:m]
            late = Pr[H_LATE]
            for i in range(m):
                xm[i] = xr_[i] + NZ[r, j, i] if has_noise else xr_[i]
            if sensor is not None:
                sense(xm, r, j, sensor[0], sensor[1], sensor[2], Ts)
            control(k, Pr, TM[r], Sr, xm, XR[k], XR[k + 1], Ts, K, Mm, Mw, Mk, zero, u, inner, ax, bu, y, tmp)
            finite = True
            for i in range(n):
                if not math.isfinite(u[i]):
                    finite = False
            if not finite:
                status[r] = TORQUE_NONFINITE
                stop[r] = k
                for i in range(m):
                    x[i, r] = 0.0
                for i in range(n):
                    tau[i, r] = 0.0
                continue
            live += 1
            if record:
                o = rec[r, j]
                for i in range(m):
                    o[i] = xr_[i]
                for i in range(n):
                    o[m + i] = u[i]
                for i in range(8 * n):
                    o[m + n + i] = inner[i]
                if sensor is not None:
                    for i in range(m):
                        o[11 * n + i] = xm[i]
            _score(k, r, n, xr_, u, inner, XR, late, acc, Sr)
            for i in range(n):
                tau[i, r] = u[i] + D[r, j, i]
            for i in range(m):
                x[i, r] = xr_[i]
        if live == 0:
            break
        # RK4 x substeps over the lanes: advance's expressions, the run innermost
        for _ in range(substeps):
            for r in range(W):
                ok[r] = 1.0
            for i in range(m):
                for r in range(W):
                    xs[i, r] = x[i, r]
            for st in range(4):
                ksi = ks[st]
                for i in range(n):
                    for r in range(W):
                        ksi[i, r] = xs[n + i, r]
                soa.aba_lanes(TL, xs[:n], xs[n:], tau, KL, XL, ksi[n:], ok)
                if st < 3:
                    c = h if st == 2 else 0.5 * h
                    for i in range(m):
                        for r in range(W):
                            xs[i, r] = x[i, r] + c * ksi[i, r]
            for i in range(m):
                for r in range(W):
                    x[i, r] = x[i, r] + h / 6.0 * (ks[0, i, r] + 2.0 * ks[1, i, r] + 2.0 * ks[2, i, r] + ks[3, i, r])
            for r in range(W):
                if ok[r] == 0.0:
                    for i in range(m):
                        x[i, r] = np.nan
        for r in range(W):
            if status[r] != OK:
                continue
            Sr = S[r]
            bound = P[r, H_BOUND]
            big = 0
            val = 0.0
            nonfinite = False
            for i in range(m):
                v = x[i, r]
                Sr[i] = v
                if not math.isfinite(v):
                    nonfinite = True
                elif abs(v) > val:
                    big = i
                    val = abs(v)
            if nonfinite:
                status[r] = STATE_NONFINITE
                stop[r] = k + 1
            elif val > bound:
                status[r] = STATE_BOUND
                stop[r] = k + 1
                aux[r, 0] = big
                aux[r, 1] = val


def compile_in_two_processes(n: int) -> bool:
    """Compile the arm engine on two cores (the two-link engine's
    :func:`~ditsmc.engine._kernel.compile_in_two_processes`, for :func:`advance`): a forked child
    compiles the plant's ABA (:func:`ditsmc.arms._compiled.aba_x`, about a third of the
    compilation, into numba's on-disk cache) while this process compiles the law
    (:func:`ditsmc.controllers._compiled_arm.control`); then :func:`advance`, compiled on the
    first run, loads the ABA from the cache instead of compiling it.

    The two share one kernel, :func:`~ditsmc.arms._compiled.kinematics`: it is compiled here
    before the fork (the child inherits it), so that the two processes never write the same
    cache file (numba caches each function in files of its own).  The types compiled are the
    ones :func:`advance` passes (C-contiguous float64 arrays, int64, float64) for an arm of ``n``
    joints (the compiled code does not depend on n).

    For a cold cache only: it does nothing (and returns False) where the platform cannot fork,
    another thread runs, or the ABA or the law is compiled or cached already.  The child ignores
    Ctrl-C and is killed if this process is interrupted or fails while it runs; if the child
    fails, the first run compiles the ABA itself, as without this call.  Returns whether the
    child compiled the ABA.
    """
    from numba import typeof

    from .._compile_notice import will_compile
    from .._forked import can_fork, compile_beside

    if not can_fork():
        return False
    if not (will_compile(rb.aba_x) and will_compile(control)):
        return False
    m = 2 * n
    T, K, M = np.zeros((n + 1, rb.NT)), np.zeros((n, rb.NK)), np.zeros((n, n))
    vn, vm = np.zeros(n), np.zeros(m)

    def sig(*args: object) -> tuple:
        return tuple(typeof(a) for a in args)

    rb.kinematics.compile(sig(T, vm, K))
    return compile_beside(
        lambda: rb.aba_x.compile(sig(T, vm, vn, K, np.zeros(4 * m), n)),
        lambda: control.compile(sig(0, np.zeros(n_params(n)), T, np.zeros(n_state(n)), vm, vm, vm, 0.01, K, M,
                                    M, np.zeros(n + 1), vn, vn, np.zeros(8 * n), vm, vn, vn, np.zeros(2 * m))))
