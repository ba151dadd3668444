"""The compiled closed loop for one run: the batch kernel's arithmetic in a scalar loop.

:func:`ditsmc.simulate` runs the paper's arm here; :func:`ditsmc.simulate_batch` runs
:func:`ditsmc.engine._kernel.advance`.  With one run, the batch layout costs about as much as
the arithmetic (RESULTS.md): the state, the law's work and outputs kept in (rows x runs) arrays
written and reread phase by phase, the law and the RK4 substep called over those arrays.  This
kernel keeps the run's state, memory and metric accumulators in local variables.  It calls the batch kernel's inline pieces -- the law
(:func:`ditsmc.controllers._compiled._law` and ``_sigma``; |sigma|^alpha by ``abs_pow1``, the
batch's ``abs_pow`` for one number) and eq. 57-60 (``_rhs``) -- and writes out the rest as the
batch kernel's phases do (RK4 as ``_plant_substep``, the scores of ``_metrics_phase``, the
checks of ``_check_phase``), in the same order, so it gives the batch kernel's bits for the same
scenario (no fast-math in either kernel: nothing is reassociated or contracted; tested over every
option in ``tests/test_single_kernel.py``).  Why written out: shared through inline helpers,
numba took 3-4 s longer to compile the batch kernel (nested inlining: the plant 2 s, the phases
1-2 s), which ``ditsmc reproduce`` pays on a cold start.  RK4's last three stages are a loop
here (one inlined copy of eq. 57-60 for them, not three: a third less to compile; LLVM unrolls
it), which the batch kernel cannot afford (its loop over runs would vectorize less well).

It takes the batch kernel's state, parameter and output arrays with R = 1, so the outputs are
the same; unlike the batch kernel it runs a whole run in one call (:func:`ditsmc.engine.run_single`)
and does inside its loop what the batch path does in passes before it: the disturbance is drawn
sample by sample on the run's own generators, the paper's reference sampled, cos q_r2 taken.
The loop's time is the latency of one serial chain (the law's |sigma|^alpha, then RK4's eight
evaluations of eq. 57-60, each waiting on the last), which leaves most of the core idle: work
that does not wait on the chain runs in its shadow.  Numba's cache keys a function on its own
file only: after editing ``_kernel.py``, ``controllers/_compiled.py`` or ``_fastmath.py``,
clear the ``__pycache__`` directories.
"""

from __future__ import annotations

import math

from numba import njit

from .._fastmath import abs_pow1
from ..controllers._compiled import _law, _sigma
from ._kernel import (
    M_IAFV,
    M_LSE1,
    M_LSE2,
    M_MAX1,
    M_MAX2,
    M_N,
    M_NLATE,
    M_SE2,
    OK,
    P_ALPHA,
    P_BOUND,
    P_LATE,
    P_PG,
    P_PG1,
    P_PG2,
    P_PK11,
    P_PQ01,
    P_PQ02,
    P_PV,
    S_E,
    S_HASPREV,
    S_UP,
    S_X,
    S_XP,
    STATE_BOUND,
    STATE_NONFINITE,
    TORQUE_NONFINITE,
    _rhs,
)


@njit(cache=True, nogil=True, error_model="numpy")
def advance(k0, k1, P, S, status, stop, aux, M, XR, paper, omega, gen_d, sd_d, load, load_start, gen_nz, sd_nz,
            Ts, substeps, rec, DR, last_d):
    """Advance the one run (column 0 of the arrays) from sample k0 to k1, or until it stops,
    drawing its disturbance sample by sample as it goes.

    ``P``, ``S``, ``status``, ``stop``, ``aux``, ``M``, ``XR``, ``Ts`` and ``substeps`` are
    :func:`ditsmc.engine._kernel.advance`'s with R = 1, and so are the updates of what a run
    reports: ``status``, ``stop``, ``aux``, ``M``, the record and the last torque
    ``S[S_UP:S_UP + 2]``, bit for bit.  Where the run stops, this kernel stops (state parked at
    zero); the batch kernel goes on computing a stopped run and ignores it, so the rest of ``S``
    differs after a stop, and nothing reads it.

    The disturbance is drawn here, in the shadow of the closed loop's serial arithmetic (RK4's
    chain of eq. 57-60 leaves most of the core idle), as
    :meth:`ditsmc.disturbances.DisturbanceStream.draw_into` draws it: torque noise
    ``gen_d.standard_normal() * sd_d[j]`` for joint j of sample k (0.0 where ``sd_d`` is empty,
    no torque noise), plus ``load`` from sample ``load_start`` on (``load`` empty: none); the
    measurement noise of the four state components from ``gen_nz`` times ``sd_nz`` (empty: none).
    Those are the numbers ``_fill_scaled_normals`` draws chunk by chunk on the same generators
    (one draw after another: chunking does not change them), so the bits are the batch kernel's.

    The reference: with ``paper`` true it is the paper's (:class:`ditsmc.PaperReference`), and
    this kernel samples it as :func:`ditsmc.references.sample` does, writing row k + 1 of ``XR``
    at sample k (row k0 must hold x_r(k0)): t = float(k + 1) * Ts, q_r = (sin(omega t),
    cos(omega t)), qd_r = (omega cos, -omega sin); otherwise ``XR`` holds every row.
    cos q_r2(k), which the batch kernel reads from ``np.cos(XR[:, 1])``, is taken here
    (``math.cos``).  Both are libm's sin and cos, which NumPy calls for float64 (measured on
    this machine: 0 of 3.3e7 samples differ; ``tests/test_single_kernel.py`` holds a 500 s
    run's rows to ``sample``'s and the whole run to the batch kernel's): computed here, they
    run in the shadow of RK4's chain instead of in two passes before it.

    ``rec`` (n, REC_WIDTH) and ``DR`` (n, 2) take sample k's record and disturbance at row k
    (both empty (0, ...): no record); ``last_d`` (2,) takes the disturbance of the sample after
    which the state stopped the run.
    """
    if status[0] != OK:
        return
    h = Ts / substeps
    half_ts2 = 0.5 * Ts * Ts
    torque_noise = sd_d.shape[0] > 0
    has_load = load.shape[0] > 0
    has_noise = sd_nz.shape[0] > 0
    record = rec.shape[0] > 0
    sdd0 = sd_d[0] if torque_noise else 0.0
    sdd1 = sd_d[1] if torque_noise else 0.0
    ld0 = load[0] if has_load else 0.0
    ld1 = load[1] if has_load else 0.0
    sdn0 = sd_nz[0] if has_noise else 0.0
    sdn1 = sd_nz[1] if has_noise else 0.0
    sdn2 = sd_nz[2] if has_noise else 0.0
    sdn3 = sd_nz[3] if has_noise else 0.0
    # the plant's and the run's parameters, read once
    pv = P[P_PV, 0]
    pq01 = P[P_PQ01, 0]
    pq02 = P[P_PQ02, 0]
    pg = P[P_PG, 0]
    pg1 = P[P_PG1, 0]
    pg2 = P[P_PG2, 0]
    pk11 = P[P_PK11, 0]
    bound = P[P_BOUND, 0]
    late = P[P_LATE, 0]
    alpha = P[P_ALPHA, 0]
    # the run's state, memory and accumulators, in registers for the chunk
    q1 = S[S_X, 0]
    q2 = S[S_X + 1, 0]
    w1 = S[S_X + 2, 0]
    w2 = S[S_X + 3, 0]
    E0p = S[S_E, 0]
    E1p = S[S_E + 1, 0]
    p0 = S[S_XP, 0]
    p1 = S[S_XP + 1, 0]
    p2 = S[S_XP + 2, 0]
    p3 = S[S_XP + 3, 0]
    prev = S[S_HASPREV, 0] != 0.0
    up0 = S[S_UP, 0]
    up1 = S[S_UP + 1, 0]
    se2 = M[M_SE2, 0]
    iafv = M[M_IAFV, 0]
    max1 = M[M_MAX1, 0]
    max2 = M[M_MAX2, 0]
    lse1 = M[M_LSE1, 0]
    lse2 = M[M_LSE2, 0]
    nlate = M[M_NLATE, 0]
    n = M[M_N, 0]
    code = OK
    k_stop = k1
    big = 0
    val = 0.0
    for k in range(k0, k1):
        # this sample's disturbance (DisturbanceStream.draw_into's arithmetic)
        da = 0.0
        db = 0.0
        if torque_noise:
            da = gen_d.standard_normal() * sdd0
            db = gen_d.standard_normal() * sdd1
        if has_load and k >= load_start:
            da += ld0
            db += ld1
        # measured state and sigma (the batch's _sliding_error)
        m0 = q1
        m1 = q2
        m2 = w1
        m3 = w2
        if has_noise:
            m0 += gen_nz.standard_normal() * sdn0
            m1 += gen_nz.standard_normal() * sdn1
            m2 += gen_nz.standard_normal() * sdn2
            m3 += gen_nz.standard_normal() * sdn3
        if paper:  # x_r(k + 1): sample()'s arithmetic for PaperReference
            wt = omega * (float(k + 1) * Ts)
            sn = math.sin(wt)
            cn = math.cos(wt)
            xn0 = sn
            xn1 = cn
            xn2 = omega * cn
            xn3 = -omega * sn
            XR[k + 1, 0] = xn0
            XR[k + 1, 1] = xn1
            XR[k + 1, 2] = xn2
            XR[k + 1, 3] = xn3
        else:
            xn0 = XR[k + 1, 0]
            xn1 = XR[k + 1, 1]
            xn2 = XR[k + 1, 2]
            xn3 = XR[k + 1, 3]
        sg0, sg1 = _sigma(P, 0, m0, m1, m2, m3, XR[k, 0], XR[k, 1], XR[k, 2], XR[k, 3])
        (u0, u1, s0, s1, E0, E1, bh0, bh1, J0, J1, d0, d1, d2, d3, xp0, xp1, xp2, xp3) = _law(
            P, 0, m0, m1, m2, m3, sg0, sg1, abs_pow1(sg0, alpha), abs_pow1(sg1, alpha), E0p, E1p, prev, p0, p1, p2, p3,
            xn0, xn1, xn2, xn3, math.cos(XR[k, 1]), Ts, half_ts2)
        if record:  # element by element: a row view would cost a reference count per step
            rec[k, 0] = q1
            rec[k, 1] = q2
            rec[k, 2] = w1
            rec[k, 3] = w2
            rec[k, 4] = u0
            rec[k, 5] = u1
            rec[k, 6] = sg0
            rec[k, 7] = sg1
            rec[k, 8] = s0
            rec[k, 9] = s1
            rec[k, 10] = E0
            rec[k, 11] = E1
            rec[k, 12] = bh0
            rec[k, 13] = bh1
            rec[k, 14] = J0
            rec[k, 15] = J1
            rec[k, 16] = d0
            rec[k, 17] = d1
            rec[k, 18] = d2
            rec[k, 19] = d3
        # the memory (the batch's _remember)
        E0p = E0
        E1p = E1
        p0 = xp0
        p1 = xp1
        p2 = xp2
        p3 = xp3
        # check u(k), score sample k (the batch's _metrics_phase)
        if not (math.isfinite(u0) and math.isfinite(u1)):
            code = TORQUE_NONFINITE
            k_stop = k
            break
        e0 = q1 - XR[k, 0]
        e1 = q2 - XR[k, 1]
        se2 += e0 * e0 + e1 * e1
        n += 1.0
        if prev:
            iafv += abs(u0 - up0) + abs(u1 - up1)
        if k >= late:
            max1 = max(max1, abs(e0))
            max2 = max(max2, abs(e1))
            lse1 += e0 * e0
            lse2 += e1 * e1
            nlate += 1.0
        prev = True
        up0 = u0
        up1 = u1
        if record:
            DR[k, 0] = da
            DR[k, 1] = db
        ta = u0 + da
        tb = u1 + db
        for _ in range(substeps):  # RK4, the arithmetic of the batch's _plant_substep, stages 2-4 as a loop
            ka, kb, kc, kd = _rhs(q1, q2, w1, w2, ta, tb, pv, pq01, pq02, pg, pg1, pg2, pk11)
            sa = ka
            sb = kb
            sc = kc
            sd = kd
            for stage in range(1, 4):
                c = 0.5 if stage < 3 else 1.0  # (1.0 * h) * k is h * k exactly
                ka, kb, kc, kd = _rhs(q1 + c * h * ka, q2 + c * h * kb, w1 + c * h * kc, w2 + c * h * kd,
                                      ta, tb, pv, pq01, pq02, pg, pg1, pg2, pk11)
                wt = 2.0 if stage < 3 else 1.0  # and 1.0 * k is k: k1 + 2 k2 + 2 k3 + k4, summed left to right
                sa = sa + wt * ka
                sb = sb + wt * kb
                sc = sc + wt * kc
                sd = sd + wt * kd
            q1 = q1 + h / 6.0 * sa
            q2 = q2 + h / 6.0 * sb
            w1 = w1 + h / 6.0 * sc
            w2 = w2 + h / 6.0 * sd
        # the new state x(k+1) (the batch's _check_phase)
        if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(w1) and math.isfinite(w2)):
            code = STATE_NONFINITE
            k_stop = k + 1
            break
        big = 0
        val = abs(q1)
        if abs(q2) > val:
            big = 1
            val = abs(q2)
        if abs(w1) > val:
            big = 2
            val = abs(w1)
        if abs(w2) > val:
            big = 3
            val = abs(w2)
        if val > bound:
            code = STATE_BOUND
            k_stop = k + 1
            break
    if code != OK:  # parked, as the batch kernel leaves a stopped run
        status[0] = code
        stop[0] = k_stop
        if code == STATE_BOUND:
            aux[0, 0] = big
            aux[1, 0] = val
        if code != TORQUE_NONFINITE:  # the state stopped it after sample k_stop - 1's torque
            last_d[0] = da
            last_d[1] = db
        q1 = q2 = w1 = w2 = 0.0
    S[S_X, 0] = q1
    S[S_X + 1, 0] = q2
    S[S_X + 2, 0] = w1
    S[S_X + 3, 0] = w2
    S[S_E, 0] = E0p
    S[S_E + 1, 0] = E1p
    S[S_XP, 0] = p0
    S[S_XP + 1, 0] = p1
    S[S_XP + 2, 0] = p2
    S[S_XP + 3, 0] = p3
    S[S_HASPREV, 0] = 1.0 if prev else 0.0
    S[S_UP, 0] = up0
    S[S_UP + 1, 0] = up1
    M[M_SE2, 0] = se2
    M[M_IAFV, 0] = iafv
    M[M_MAX1, 0] = max1
    M[M_MAX2, 0] = max2
    M[M_LSE1, 0] = lse1
    M[M_LSE2, 0] = lse2
    M[M_NLATE, 0] = nlate
    M[M_N, 0] = n
