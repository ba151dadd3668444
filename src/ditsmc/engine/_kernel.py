"""The compiled closed loop: R runs advanced together over a chunk of samples.

Each run is one column of the parameter, state and accumulator arrays (see ``pack.py`` for the
layout).  The three laws and both formulations are written as one arithmetic form, so every run
takes the same instructions:

    sigma = cS e + vS e_dot                     (S = [cS I, vS I]; literal cS = 1, vS = 0)
    s     = l1 sigma + l2 E(k-1)                (DSMC: l1 = 1, l2 = 0, w = 0)
    E(k)  = E(k-1) + w sig(sigma)^alpha
    J     = beta_eff sgn(s) + kz s              (ADITSMC: beta_eff = 0, kz = Ts/zeta)
    target = (s - l2 E(k)) / l1 - J
    u     = (S B)^-1 [target + S x_r(k+1) - S A x - S D_hat],   D_hat = x - x_pred(k-1)

which is what :mod:`ditsmc.controllers` computes term by term (the equality tests hold the two
to 1e-12 rad over 500 s).  A run that diverges is marked with its step and cause, its state is
parked at zero, and the other runs go on.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._fastmath import abs_pow, sincos

# parameter rows
(P_CS, P_VS, P_L1, P_L2, P_ALPHA, P_W, P_KZ, P_BETA, P_LINREF,
 P_MV, P_MQ01, P_MQ02, P_MK11) = range(13)
P_A = 13  # 16 entries, row-major
P_B = 29  # 8 entries, row-major (4 x 2)
(P_PV, P_PQ01, P_PQ02, P_PG, P_PG1, P_PG2, P_PK11, P_BOUND, P_LATE) = range(37, 46)
N_PARAMS = 46
# state rows
S_X = 0  # 4: true plant state
S_E = 4  # 2: E(k-1)
S_XP = 6  # 4: x_pred = A x(k-1) + B u(k-1)
S_HASPREV = 10
S_UP = 11  # 2: u(k-1)
N_STATE = 13
# accumulator rows
M_SE2, M_IAFV, M_MAX1, M_MAX2, M_LSE1, M_LSE2, M_NLATE, M_N = range(8)
N_ACC = 8
# work rows: measured state, sigma, |sigma|^alpha
W_M, W_SG, W_PW, N_WORK = 0, 4, 6, 8
# control outputs: u, s, E, beta_hat, J, D_hat (the recorded internals, in that order), x_pred
O_U, O_S, O_E, O_BH, O_J, O_D, O_XP, N_OUT = 0, 2, 4, 6, 8, 10, 14, 18
# status codes
OK, TORQUE_NONFINITE, STATE_NONFINITE, STATE_BOUND = 0, 1, 2, 3
# recorded channels (per run, per step) and their columns in the record
REC_FIELDS = {"x": (0, 4), "u": (4, 6), "sigma": (6, 8), "s": (8, 10), "E": (10, 12),
              "beta_hat": (12, 14), "switching": (14, 16), "D_hat": (16, 20)}
REC_WIDTH = 20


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
def _sliding_error(k, j, P, S, XR, NZ, has_noise, W):
    """Measured state (x + noise) and sigma = S (x - x_r) for every run (eq. 10 / departure 1)."""
    R = S.shape[1]
    xr0 = XR[k, 0]
    xr1 = XR[k, 1]
    xr2 = XR[k, 2]
    xr3 = XR[k, 3]
    for r in range(R):
        m0 = S[S_X, r]
        m1 = S[S_X + 1, r]
        m2 = S[S_X + 2, r]
        m3 = S[S_X + 3, r]
        if has_noise:
            m0 += NZ[r, j, 0]
            m1 += NZ[r, j, 1]
            m2 += NZ[r, j, 2]
            m3 += NZ[r, j, 3]
        W[W_M, r] = m0
        W[W_M + 1, r] = m1
        W[W_M + 2, r] = m2
        W[W_M + 3, r] = m3
        cS = P[P_CS, r]
        vS = P[P_VS, r]
        W[W_SG, r] = cS * (m0 - xr0) + vS * (m2 - xr2)
        W[W_SG + 1, r] = cS * (m1 - xr1) + vS * (m3 - xr3)


@njit(cache=True, nogil=True, error_model="numpy")
def _control_phase(k, P, S, W, O, XR, cq, Ts):
    """u(k) for every run (eq. 11-21, 61-62 in the one form of the module docstring).

    Branch-free, and writing one array only (``O``; LLVM gives up vectorizing when it must
    check many arrays for overlap), so the loop vectorizes across runs; stopped runs are
    computed too and ignored.  ``W`` holds the measured state, sigma and |sigma|^alpha.
    """
    R = S.shape[1]
    half_ts2 = 0.5 * Ts * Ts
    xn0 = XR[k + 1, 0]
    xn1 = XR[k + 1, 1]
    xn2 = XR[k + 1, 2]
    xn3 = XR[k + 1, 3]
    for r in range(R):
        m0 = W[W_M, r]
        m1 = W[W_M + 1, r]
        m2 = W[W_M + 2, r]
        m3 = W[W_M + 3, r]
        # model at this step: A fixed; B fixed or from M_model(q_r(k))^-1 (reference)
        mq01 = P[P_MQ01, r]
        mq02 = P[P_MQ02, r]
        mm11 = P[P_MV, r] + mq01 + P[P_MK11, r] * mq02 * cq
        mm12 = mq01 + mq02 * cq
        mdet = mm11 * mq01 - mm12 * mm12
        i11 = mq01 / mdet
        i12 = -mm12 / mdet
        i22 = mm11 / mdet
        ref = P[P_LINREF, r] != 0.0
        b00 = half_ts2 * i11 if ref else P[P_B, r]
        b01 = half_ts2 * i12 if ref else P[P_B + 1, r]
        b10 = half_ts2 * i12 if ref else P[P_B + 2, r]
        b11 = half_ts2 * i22 if ref else P[P_B + 3, r]
        b20 = Ts * i11 if ref else P[P_B + 4, r]
        b21 = Ts * i12 if ref else P[P_B + 5, r]
        b30 = Ts * i12 if ref else P[P_B + 6, r]
        b31 = Ts * i22 if ref else P[P_B + 7, r]
        ax0 = P[P_A, r] * m0 + P[P_A + 1, r] * m1 + P[P_A + 2, r] * m2 + P[P_A + 3, r] * m3
        ax1 = P[P_A + 4, r] * m0 + P[P_A + 5, r] * m1 + P[P_A + 6, r] * m2 + P[P_A + 7, r] * m3
        ax2 = P[P_A + 8, r] * m0 + P[P_A + 9, r] * m1 + P[P_A + 10, r] * m2 + P[P_A + 11, r] * m3
        ax3 = P[P_A + 12, r] * m0 + P[P_A + 13, r] * m1 + P[P_A + 14, r] * m2 + P[P_A + 15, r] * m3
        # delay estimate, eq. 16 (D_hat(0) = 0)
        prev = S[S_HASPREV, r] != 0.0
        d0 = m0 - S[S_XP, r] if prev else 0.0
        d1 = m1 - S[S_XP + 1, r] if prev else 0.0
        d2 = m2 - S[S_XP + 2, r] if prev else 0.0
        d3 = m3 - S[S_XP + 3, r] if prev else 0.0
        cS = P[P_CS, r]
        vS = P[P_VS, r]
        l1 = P[P_L1, r]
        l2 = P[P_L2, r]
        wE = P[P_W, r]
        kz = P[P_KZ, r]
        beta = P[P_BETA, r]
        sg0 = W[W_SG, r]
        sg1 = W[W_SG + 1, r]
        E0p = S[S_E, r]
        E1p = S[S_E + 1, r]
        s0 = l1 * sg0 + l2 * E0p
        s1 = l1 * sg1 + l2 * E1p
        E0 = E0p + wE * (((sg0 > 0.0) - (sg0 < 0.0)) * W[W_PW, r])
        E1 = E1p + wE * (((sg1 > 0.0) - (sg1 < 0.0)) * W[W_PW + 1, r])
        sgn_s0 = (s0 > 0.0) - (s0 < 0.0)
        sgn_s1 = (s1 > 0.0) - (s1 < 0.0)
        J0 = beta * sgn_s0 + (kz * abs(s0)) * sgn_s0
        J1 = beta * sgn_s1 + (kz * abs(s1)) * sgn_s1
        t0 = (s0 - l2 * E0) / l1 - J0
        t1 = (s1 - l2 * E1) / l1 - J1
        rhs0 = t0 + (cS * xn0 + vS * xn2) - (cS * ax0 + vS * ax2) - (cS * d0 + vS * d2)
        rhs1 = t1 + (cS * xn1 + vS * xn3) - (cS * ax1 + vS * ax3) - (cS * d1 + vS * d3)
        sb00 = cS * b00 + vS * b20
        sb01 = cS * b01 + vS * b21
        sb10 = cS * b10 + vS * b30
        sb11 = cS * b11 + vS * b31
        det = sb00 * sb11 - sb01 * sb10
        u0 = (sb11 * rhs0 - sb01 * rhs1) / det
        u1 = (sb00 * rhs1 - sb10 * rhs0) / det
        O[O_U, r] = u0
        O[O_U + 1, r] = u1
        O[O_S, r] = s0
        O[O_S + 1, r] = s1
        O[O_E, r] = E0
        O[O_E + 1, r] = E1
        O[O_BH, r] = kz * abs(s0) + beta
        O[O_BH + 1, r] = kz * abs(s1) + beta
        O[O_J, r] = J0
        O[O_J + 1, r] = J1
        O[O_D, r] = d0
        O[O_D + 1, r] = d1
        O[O_D + 2, r] = d2
        O[O_D + 3, r] = d3
        # controller memory for the next step
        O[O_XP, r] = ax0 + (b00 * u0 + b01 * u1)
        O[O_XP + 1, r] = ax1 + (b10 * u0 + b11 * u1)
        O[O_XP + 2, r] = ax2 + (b20 * u0 + b21 * u1)
        O[O_XP + 3, r] = ax3 + (b30 * u0 + b31 * u1)


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _remember(S, O):
    """E(k) and the prediction A x(k) + B u(k) become the controller's memory."""
    R = S.shape[1]
    for r in range(R):
        S[S_E, r] = O[O_E, r]
        S[S_E + 1, r] = O[O_E + 1, r]
    for i in range(4):
        for r in range(R):
            S[S_XP + i, r] = O[O_XP + i, r]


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
def advance(k0, k1, P, S, status, stop, aux, M, XR, CQR, D, NZ, Ts, substeps, rec):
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
    """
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
    for k in range(k0, k1):
        j = k - k0
        _sliding_error(k, j, P, S, XR, NZ, has_noise, W)
        abs_pow(W[W_SG], alpha, W[W_PW], work_f, work_i)
        abs_pow(W[W_SG + 1], alpha, W[W_PW + 1], work_f, work_i)
        _control_phase(k, P, S, W, O, XR, CQR[k], Ts)
        if record:
            _record(j, S, status, W, O, rec)
        _remember(S, O)
        _metrics_phase(k, j, P, S, status, stop, O, TQ, XR, D, M)
        for _ in range(substeps):
            _plant_substep(S, TQ, P, h)
        _check_phase(k, P, S, status, stop, aux)


def empty3() -> np.ndarray:
    """The (0, 0, 0) array that tells :func:`advance` 'no noise' or 'no record'."""
    return np.zeros((0, 0, 0))


@njit(cache=True, nogil=True, error_model="numpy")
def contract_step(x, xr, xn, P, S, W, O, work_f, Ts):
    """One ``Controller.step`` for one run: the batch kernel's phases with R = 1.

    ``S[S_X:S_X+4]`` receives the measured state; returns u(k), shape (2,).
    """
    for i in range(4):
        S[S_X + i, 0] = x[i]
    XR = np.empty((2, 4))
    for i in range(4):
        XR[0, i] = xr[i]
        XR[1, i] = xn[i]
    empty = np.zeros((0, 0, 0))
    _sliding_error(0, 0, P, S, XR, empty, False, W)
    alpha = P[P_ALPHA]
    work_i = work_f.view(np.int64)
    abs_pow(W[W_SG], alpha, W[W_PW], work_f, work_i)
    abs_pow(W[W_SG + 1], alpha, W[W_PW + 1], work_f, work_i)
    _control_phase(0, P, S, W, O, XR, math.cos(xr[1]), Ts)
    _remember(S, O)
    S[S_HASPREV, 0] = 1.0
    u = np.empty(2)
    u[0] = O[O_U, 0]
    u[1] = O[O_U + 1, 0]
    return u
