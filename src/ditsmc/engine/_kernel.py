"""The compiled closed loop: R runs advanced together over a chunk of samples.

Each run is one column of the parameter, state and accumulator arrays (see ``pack.py`` for the
layout).  The control phase is the laws' one compiled arithmetic form, which lives beside the
laws in :mod:`ditsmc.controllers._compiled` (``Controller.step`` runs it too); this module adds
the plant (eq. 57-60 by RK4), the metrics, the per-step record and the divergence checks.  A
run that diverges is marked with its step and cause, its state is parked at zero, and the
other runs go on.  ``simulate`` runs one run on :mod:`._single` instead, which does this
kernel's arithmetic in a scalar loop (the same bits); ``simulate_batch`` runs this one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._fastmath import abs_pow, sincos
from .._vectorize import prefer_512_bit_vectors
from ..controllers._compiled import (  # noqa: F401  (the law's layout, re-exported)
    N_LAW_PARAMS,
    N_OUT,
    N_STATE,
    N_WORK,
    O_BH,
    O_D,
    O_E,
    O_J,
    O_S,
    O_U,
    O_XP,
    P_A,
    P_ALPHA,
    P_B,
    P_BETA,
    P_CS,
    P_KZ,
    P_L1,
    P_L2,
    P_LINREF,
    P_MK11,
    P_MQ01,
    P_MQ02,
    P_MV,
    P_VS,
    P_W,
    S_E,
    S_HASPREV,
    S_UP,
    S_X,
    S_XP,
    W_M,
    W_PW,
    W_SG,
    _control_phase,
    _remember,
    _sigma,
    _sliding_error,
)
from ._sensor import sense

# parameter rows of the plant and the run, after the law's (controllers._compiled)
(P_PV, P_PQ01, P_PQ02, P_PG, P_PG1, P_PG2, P_PK11, P_BOUND, P_LATE) = range(N_LAW_PARAMS, N_LAW_PARAMS + 9)
N_PARAMS = N_LAW_PARAMS + 9
# accumulator rows
M_SE2, M_IAFV, M_MAX1, M_MAX2, M_LSE1, M_LSE2, M_NLATE, M_N = range(8)
N_ACC = 8
# status codes
OK, TORQUE_NONFINITE, STATE_NONFINITE, STATE_BOUND = 0, 1, 2, 3
# recorded channels (per run, per step) and their columns in the record
REC_FIELDS = {"x": (0, 4), "u": (4, 6), "sigma": (6, 8), "s": (8, 10), "E": (10, 12),
              "beta_hat": (12, 14), "switching": (14, 16), "D_hat": (16, 20)}
REC_WIDTH = 20
# with a sensor, the record also holds what the controller measured, [q_m, qd_m] (4 columns)
SENSED_FIELD = ("measured", (20, 24))
SENSED_WIDTH = 24


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _rhs(q1, q2, w1, w2, t1, t2, v, q01, q02, g, g1, g2, k11):
    """Eq. 57-60 (the arithmetic of ``plant._two_link_rhs``, with the engine's sincos)."""
    s1, c1 = sincos(q1)
    s2, c2 = sincos(q2)
    c12 = c1 * c2 - s1 * s2
    m11 = v + q01 + k11 * q02 * c2
    m12 = q01 + q02 * c2
    m22 = q01
    h = q02 * s2
    r1 = t1 + h * (2.0 * w1 * w2 + w2 * w2) - g * (g1 * c1 + g2 * c12)
    r2 = t2 - h * w1 * w1 - g * g2 * c12
    det = m11 * m22 - m12 * m12
    return w1, w2, (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _record(j, S, status, W, O, rec):
    """Copy this step's state, torque and internals of the live runs into ``rec[:, j]``."""
    R = S.shape[1]
    for r in range(R):
        if status[r] != OK:
            continue
        o = rec[r, j]
        for i in range(4):
            o[i] = S[S_X + i, r]
        o[4] = O[O_U, r]
        o[5] = O[O_U + 1, r]
        o[6] = W[W_SG, r]
        o[7] = W[W_SG + 1, r]
        for i in range(12):
            o[8 + i] = O[O_S + i, r]


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _sensed_error(k, j, P, S, XR, NZ, has_noise, W, SP, SS, SN, Ts, m):
    """:func:`~ditsmc.controllers._compiled._sliding_error` with each run's sensor
    (:func:`._sensor.sense`) applied to x + noise before sigma is formed; ``m`` (4,) scratch."""
    _sliding_error(k, j, P, S, XR, NZ, has_noise, W)  # x + noise into W_M (its sigma replaced below)
    for r in range(S.shape[1]):
        for i in range(4):
            m[i] = W[W_M + i, r]
        sense(m, r, j, SP, SS, SN, Ts)
        for i in range(4):
            W[W_M + i, r] = m[i]
        W[W_SG, r], W[W_SG + 1, r] = _sigma(P, r, m[0], m[1], m[2], m[3], XR[k, 0], XR[k, 1], XR[k, 2], XR[k, 3])


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _record_measured(j, status, W, rec):
    """This step's measured state of the live runs into ``rec[:, j, 20:24]`` (with a sensor)."""
    R = status.shape[0]
    for r in range(R):
        if status[r] != OK:
            continue
        for i in range(4):
            rec[r, j, REC_WIDTH + i] = W[W_M + i, r]


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _metrics_phase(k, j, P, S, status, stop, O, TQ, XR, D, M):
    """Check u(k); score sample k; form the held torque u(k) + d(k) for the plant."""
    R = S.shape[1]
    xr0 = XR[k, 0]
    xr1 = XR[k, 1]
    for r in range(R):
        if status[r] != OK:
            TQ[0, r] = 0.0
            TQ[1, r] = 0.0
            continue
        u0 = O[O_U, r]
        u1 = O[O_U + 1, r]
        if not (math.isfinite(u0) and math.isfinite(u1)):
            status[r] = TORQUE_NONFINITE
            stop[r] = k
            for i in range(4):
                S[S_X + i, r] = 0.0
            TQ[0, r] = 0.0
            TQ[1, r] = 0.0
            continue
        e0 = S[S_X, r] - xr0
        e1 = S[S_X + 1, r] - xr1
        M[M_SE2, r] += e0 * e0 + e1 * e1
        M[M_N, r] += 1.0
        if S[S_HASPREV, r] != 0.0:
            M[M_IAFV, r] += abs(u0 - S[S_UP, r]) + abs(u1 - S[S_UP + 1, r])
        if k >= P[P_LATE, r]:
            M[M_MAX1, r] = max(M[M_MAX1, r], abs(e0))
            M[M_MAX2, r] = max(M[M_MAX2, r], abs(e1))
            M[M_LSE1, r] += e0 * e0
            M[M_LSE2, r] += e1 * e1
            M[M_NLATE, r] += 1.0
        S[S_HASPREV, r] = 1.0
        S[S_UP, r] = u0
        S[S_UP + 1, r] = u1
        TQ[0, r] = u0 + D[r, j, 0]
        TQ[1, r] = u1 + D[r, j, 1]


@njit(cache=True, nogil=True, error_model="numpy")
def _plant_substep(S, TQ, P, h):
    """One RK4 step of eq. 57-60 for every run, torque held.  Branch-free, so LLVM vectorizes
    it across runs; a stopped run is restarted from x = 0 with zero torque each step (it swings
    under gravity, finite and ignored)."""
    prefer_512_bit_vectors()
    R = S.shape[1]
    for r in range(R):
        q1 = S[S_X, r]
        q2 = S[S_X + 1, r]
        w1 = S[S_X + 2, r]
        w2 = S[S_X + 3, r]
        ta = TQ[0, r]
        tb = TQ[1, r]
        pv = P[P_PV, r]
        pq01 = P[P_PQ01, r]
        pq02 = P[P_PQ02, r]
        pg = P[P_PG, r]
        pg1 = P[P_PG1, r]
        pg2 = P[P_PG2, r]
        pk11 = P[P_PK11, r]
        k1a, k1b, k1c, k1d = _rhs(q1, q2, w1, w2, ta, tb, pv, pq01, pq02, pg, pg1, pg2, pk11)
        k2a, k2b, k2c, k2d = _rhs(q1 + 0.5 * h * k1a, q2 + 0.5 * h * k1b, w1 + 0.5 * h * k1c,
                                  w2 + 0.5 * h * k1d, ta, tb, pv, pq01, pq02, pg, pg1, pg2, pk11)
        k3a, k3b, k3c, k3d = _rhs(q1 + 0.5 * h * k2a, q2 + 0.5 * h * k2b, w1 + 0.5 * h * k2c,
                                  w2 + 0.5 * h * k2d, ta, tb, pv, pq01, pq02, pg, pg1, pg2, pk11)
        k4a, k4b, k4c, k4d = _rhs(q1 + h * k3a, q2 + h * k3b, w1 + h * k3c, w2 + h * k3d,
                                  ta, tb, pv, pq01, pq02, pg, pg1, pg2, pk11)
        S[S_X, r] = q1 + h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        S[S_X + 1, r] = q2 + h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
        S[S_X + 2, r] = w1 + h / 6.0 * (k1c + 2.0 * k2c + 2.0 * k3c + k4c)
        S[S_X + 3, r] = w2 + h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d)


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _check_phase(k, P, S, status, stop, aux):
    """Stop runs whose new state x(k+1) is not finite or past the bound; park them at 0."""
    R = S.shape[1]
    for r in range(R):
        if status[r] != OK:
            continue
        q1 = S[S_X, r]
        q2 = S[S_X + 1, r]
        w1 = S[S_X + 2, r]
        w2 = S[S_X + 3, r]
        if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(w1) and math.isfinite(w2)):
            status[r] = STATE_NONFINITE
            stop[r] = k + 1
        else:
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
            if val <= P[P_BOUND, r]:
                continue
            status[r] = STATE_BOUND
            stop[r] = k + 1
            aux[0, r] = big
            aux[1, r] = val
        for i in range(4):
            S[S_X + i, r] = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def advance(k0, k1, P, S, status, stop, aux, M, XR, CQR, D, NZ, Ts, substeps, rec, sensor=None):
    """Advance every live run from sample k0 to k1.

    Parameters
    ----------
    k0, k1 : int
        Global sample indices; the chunk arrays hold samples k0..k1-1.
    P : (N_PARAMS, R) float64
    S : (N_STATE, R) float64, updated
    status, stop : (R,) int64, updated (cause code, step at which the run stopped)
    aux : (2, R) float64, updated (for STATE_BOUND: component index, value)
    M : (N_ACC, R) float64, updated (metric accumulators)
    XR : (N + 1, 4) float64 -- reference states, shared
    CQR : (N + 1,) float64 -- cos q_r2(k), shared
    D : (R, K, 2) float64 -- torque disturbance for the chunk
    NZ : (R, K, 4) float64 or (0, 0, 0) -- measurement noise for the chunk
    Ts : float
    substeps : int
    rec : (R, K, REC_WIDTH) float64 or (0, 0, 0) -- per-step record when non-empty
        (``(R, K, SENSED_WIDTH)`` with a sensor: the measured state in the last 4 columns)
    sensor : tuple (SP, SS, SN), optional
        The runs' sensors (:mod:`._sensor`: rows (R, N_SP), memory (R, 5), updated, noise
        (R, K, 4) or (0, 0, 0)).  Without it (omitted, not ``None`` passed: another numba
        type) numba prunes the sensor's branches: the kernel is the one without a sensor.
    """
    prefer_512_bit_vectors()
    R = S.shape[1]
    h = Ts / substeps
    has_noise = NZ.shape[0] > 0
    record = rec.shape[0] > 0
    TQ = np.zeros((2, R))
    W = np.zeros((N_WORK, R))
    O = np.zeros((N_OUT, R))
    alpha = P[P_ALPHA].copy()
    work_f = np.zeros(R)
    work_i = work_f.view(np.int64)
    if sensor is not None:
        m = np.zeros(4)  # a run's measured state, for the sensor
    for k in range(k0, k1):
        j = k - k0
        if sensor is None:
            _sliding_error(k, j, P, S, XR, NZ, has_noise, W)
        else:
            _sensed_error(k, j, P, S, XR, NZ, has_noise, W, sensor[0], sensor[1], sensor[2], Ts, m)
        abs_pow(W[W_SG], alpha, W[W_PW], work_f, work_i)
        abs_pow(W[W_SG + 1], alpha, W[W_PW + 1], work_f, work_i)
        _control_phase(k, P, S, W, O, XR, CQR[k], Ts)
        if record:
            _record(j, S, status, W, O, rec)
            if sensor is not None:
                _record_measured(j, status, W, rec)
        _remember(S, O)
        _metrics_phase(k, j, P, S, status, stop, O, TQ, XR, D, M)
        for _ in range(substeps):
            _plant_substep(S, TQ, P, h)
        _check_phase(k, P, S, status, stop, aux)


def empty3() -> np.ndarray:
    """The (0, 0, 0) array that tells :func:`advance` 'no noise' or 'no record'."""
    return np.zeros((0, 0, 0))


def compile_in_two_processes() -> bool:
    """Compile the engine on two cores: a forked child compiles the plant (``_plant_substep``,
    the largest piece, into numba's on-disk cache) while this process compiles the law
    (``_control_phase``, ``abs_pow``) and ``Controller.step``'s ``contract_step``; then
    ``advance``, compiled on the first run, loads the plant from the cache instead of compiling
    it.  The pieces go to different cache files, so the two processes never write the same one.

    For a cold start only (``ditsmc reproduce`` calls it when the cache is empty): it forks, so
    it does nothing (and returns False) where the platform cannot or another thread runs.  If
    the child fails, the first run compiles the plant itself, as without this call.  Returns
    whether the child compiled the plant.
    """
    from .._forked import can_fork, compile_beside
    from ..controllers._compiled import contract_step

    if not can_fork():
        return False
    S, TQ, P = np.zeros((N_STATE, 1)), np.zeros((2, 1)), np.zeros((N_PARAMS, 1))
    # the types advance and Controller.step pass (float64 C arrays, one column)
    return compile_beside(
        lambda: _plant_substep(S, TQ, P, 0.005),
        lambda: contract_step(np.zeros(4), np.zeros(4), np.zeros(4), P[:N_LAW_PARAMS].copy(), S.copy(),
                              np.zeros((N_WORK, 1)), np.zeros((N_OUT, 1)), np.zeros(1), 0.01))
