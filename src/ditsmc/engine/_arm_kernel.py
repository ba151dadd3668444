"""The compiled closed loop for any loaded arm: n-joint law, RK4 plant over the exported tree.

One implementation of the three laws, generic in n (the arithmetic form of
:mod:`ditsmc.controllers._compiled`, here with per-joint gains, torque limits with
conditional-integration anti-windup, D_hat(0) from gravity and the start-up fade, as
:meth:`SlidingModeController.step_reference` computes them term by term):

    x_r, x_r'  -> + [p, p'], p = h(k Ts / T) (q(0) - q_r(0)) while k Ts < T  (startup_time)
    sigma  = cS (q - q_r) + vS (qd - qd_r)                               (departure 1 / eq. 10)
    s      = l1 sigma + l2 E(k-1)                                        (eq. 11)
    E(k)   = E(k-1) + w sig(sigma)^alpha                                 (eq. 12)
    J      = beta sgn(s) + kz |s| sgn(s)                                 (eq. 18, 19, 21, 62)
    target = (s - l2 E(k)) / l1 - J                                      (eq. 17, 20, 61)
    D_hat  = x - [A x(k-1) + B u(k-1)]   (0 or -B G(q) at k = 0)         (eq. 16)
    u      = (S B)^-1 [target + S x_r(k+1) - S A x - S D_hat]
    u      = clip(u, -L, L); E_i(k) = E_i(k-1) where joint i was clipped  (anti-windup)

With ``linearization="reference"`` (the closed-form case) A is the double integrator and
B = [Ts^2/2 M^-1; Ts M^-1] with M = M_model(q_r(k)) from the compiled CRBA, so that
S B = diag(cS Ts^2/2 + vS Ts) M^-1 and u = M (rhs / d) needs no factorization; M^-1 u is
rhs / d, and a Cholesky solve only where the torque was clipped (or for D_hat(0) from G).
With ``"fixed"`` A, B and (S B)^-1 come with the parameters.

The plant is RK4 x substeps of (M + diag a) qdd = tau - C qd - G - b qd - f sign(qd) over the
plant's tree (:mod:`ditsmc.engine.rigid_body`), torque u(k) + d(k) held over the sample.

Numba's cache keys a compiled function on its own file only (numba/numba#1833), and
:func:`advance` compiles the kernels of :mod:`.rigid_body` into itself: after editing
``rigid_body.py``, clear the ``__pycache__`` directories or ``advance`` keeps the old dynamics.

Runs are independent: the loop is over runs, then samples, and each run reads only its own
row of every array, so a run's bits do not depend on the batch it is in.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import rigid_body as rb

# law/run header of the parameter row; per-joint blocks follow from H_END
(H_VS, H_ALPHA, H_W, H_LINREF, H_SAT, H_DGRAV, H_FADE, H_BOUND, H_LATE) = range(9)
H_END = 16

# status codes (as the two-link kernel's)
OK, TORQUE_NONFINITE, STATE_NONFINITE, STATE_BOUND = 0, 1, 2, 3

# accumulators: squared error, IAFV, samples, late samples; then per joint max |e|, late e^2, clips
A_SE2, A_IAFV, A_N, A_NLATE, A_END = 0, 1, 2, 3, 4

REC_KEYS = ("x", "u", "sigma", "s", "E", "beta_hat", "switching", "D_hat", "saturated")


def rec_fields(n: int) -> dict[str, tuple[int, int]]:
    """Columns of each recorded channel in a run's record row (width ``11 n``)."""
    widths = {"x": 2 * n, "u": n, "sigma": n, "s": n, "E": n, "beta_hat": n, "switching": n,
              "D_hat": 2 * n, "saturated": n}
    out, a = {}, 0
    for key in REC_KEYS:
        out[key] = (a, a + widths[key])
        a += widths[key]
    return out


def n_params(n: int) -> int:
    return H_END + 6 * n + 7 * n * n


def n_state(n: int) -> int:
    return 8 * n + 2


def n_acc(n: int) -> int:
    return A_END + 3 * n


def offsets(n: int) -> tuple[int, ...]:
    """Start of each per-joint block of the parameter row (as ``_offsets`` in compiled code)."""
    return _offsets.py_func(n)


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _offsets(n):
    """Start of each per-joint block of the parameter row: cS, l1, l2, kz, beta, limit, A, B, SB^-1."""
    c = H_END
    return c, c + n, c + 2 * n, c + 3 * n, c + 4 * n, c + 5 * n, c + 6 * n, c + 6 * n + 4 * n * n, \
        c + 6 * n + 6 * n * n


@njit(cache=True, nogil=True, error_model="numpy")
def _rhs(T, x, tau, K, Mw, zero, out):
    """out = [qd, qdd] of the plant's eq. 1; False if M + diag a is not positive definite."""
    n = T.shape[0] - 1
    q = x[:n]
    qd = x[n:]
    for i in range(n):
        out[i] = qd[i]
    return rb.forward_dynamics(T, q, qd, tau, K, Mw, zero, out[n:])


@njit(cache=True, nogil=True, error_model="numpy")
def _rk4(T, x, tau, h, K, Mw, zero, k1, k2, k3, k4, xs):
    """One RK4 step of the plant, x updated in place; NaN state where the dynamics fail."""
    m = x.shape[0]
    ok = _rhs(T, x, tau, K, Mw, zero, k1)
    for i in range(m):
        xs[i] = x[i] + 0.5 * h * k1[i]
    ok &= _rhs(T, xs, tau, K, Mw, zero, k2)
    for i in range(m):
        xs[i] = x[i] + 0.5 * h * k2[i]
    ok &= _rhs(T, xs, tau, K, Mw, zero, k3)
    for i in range(m):
        xs[i] = x[i] + h * k3[i]
    ok &= _rhs(T, xs, tau, K, Mw, zero, k4)
    for i in range(m):
        x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    if not ok:
        for i in range(m):
            x[i] = np.nan


@njit(cache=True, nogil=True, error_model="numpy")
def _faded(k, Ts, Tf, off, ref, out):
    """out = ref + [p, p'] at sample k: the start-up fade of ``SlidingModeController._faded``."""
    m = ref.shape[0]
    n = m // 2
    tau = k * Ts / Tf
    if tau >= 1.0:
        for i in range(m):
            out[i] = ref[i]
        return
    # p = h(tau) dq, the quintic smoothstep (only the position offset is faded)
    h = 1 - tau**3 * (10 - 15 * tau + 6 * tau**2)
    hd = -30 * tau**2 * (1 - tau) ** 2
    for i in range(n):
        out[i] = ref[i] + h * off[i]
        out[n + i] = ref[n + i] + (hd / Tf) * off[i]


@njit(cache=True, nogil=True, error_model="numpy")
def _control(k, P, Tm, S, xm, xr, xn, Ts, K, Mm, Mw, zero, out_u, out_rec, ax, bu, y, tmp):
    """u(k) of the law in the module docstring for one run; S (memory) updated.

    ``xm`` is the measured state; ``out_rec`` receives sigma, s, E, beta_hat, J, D_hat, clipped
    (8 n entries, the record row after x and u).
    """
    m = xm.shape[0]
    n = m // 2
    o_cs, o_l1, o_l2, o_kz, o_beta, o_lim, o_A, o_B, o_SBi = _offsets(n)
    vS = P[H_VS]
    alpha = P[H_ALPHA]
    wE = P[H_W]
    linref = P[H_LINREF] != 0.0
    S_E, S_XP, S_OFF = 2 * n, 3 * n, 6 * n
    S_HASPREV, S_HASOFF = 8 * n, 8 * n + 1
    Tf = P[H_FADE]
    xr_f = tmp[:m]
    xn_f = tmp[m:2 * m]
    if Tf > 0.0:
        if S[S_HASOFF] == 0.0:
            for i in range(m):
                S[S_OFF + i] = xm[i] - xr[i]
            S[S_HASOFF] = 1.0
        _faded(k, Ts, Tf, S[S_OFF:S_OFF + m], xr, xr_f)
        _faded(k + 1, Ts, Tf, S[S_OFF:S_OFF + m], xn, xn_f)
    else:
        for i in range(m):
            xr_f[i] = xr[i]
            xn_f[i] = xn[i]
    half_ts2 = 0.5 * Ts * Ts
    # A x: double integrator (reference) or the fixed A
    if linref:
        rb.crba(Tm, xr_f[:n], K, Mm)
        for i in range(n):
            ax[i] = xm[i] + Ts * xm[n + i]
            ax[n + i] = xm[n + i]
    else:
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += P[o_A + i * m + j] * xm[j]
            ax[i] = acc
    # D_hat (eq. 16)
    sig_ = out_rec[:n]
    s_ = out_rec[n:2 * n]
    E_ = out_rec[2 * n:3 * n]
    bh_ = out_rec[3 * n:4 * n]
    J_ = out_rec[4 * n:5 * n]
    D_ = out_rec[5 * n:7 * n]
    clip_ = out_rec[7 * n:8 * n]
    if S[S_HASPREV] != 0.0:
        for i in range(m):
            D_[i] = xm[i] - S[S_XP + i]
    elif P[H_DGRAV] != 0.0:
        rb.rnea(Tm, xm[:n], zero, zero, True, K, y)  # y = G(q(0))
        if linref:  # -B G = -[Ts^2/2; Ts] M^-1 G
            for i in range(n):
                for j in range(n):
                    Mw[i, j] = Mm[i, j]
            rb.cholesky_solve(Mw, y)
            for i in range(n):
                D_[i] = -(half_ts2 * y[i])
                D_[n + i] = -(Ts * y[i])
        else:
            for i in range(m):
                acc = 0.0
                for j in range(n):
                    acc += P[o_B + i * n + j] * y[j]
                D_[i] = -acc
    else:
        for i in range(m):
            D_[i] = 0.0
    # sliding variable, integral, switching, target, rhs
    for i in range(n):
        cS = P[o_cs + i]
        sg = cS * (xm[i] - xr_f[i]) + vS * (xm[n + i] - xr_f[n + i])
        sig_[i] = sg
        l1 = P[o_l1 + i]
        l2 = P[o_l2 + i]
        Ep = S[S_E + i]
        s = l1 * sg + l2 * Ep
        sgn_sg = (sg > 0.0) - (sg < 0.0)
        E = Ep + wE * (sgn_sg * abs(sg) ** alpha)
        sgn_s = (s > 0.0) - (s < 0.0)
        kz = P[o_kz + i]
        beta = P[o_beta + i]
        J = beta * sgn_s + (kz * abs(s)) * sgn_s
        s_[i] = s
        E_[i] = E
        bh_[i] = kz * abs(s) + beta
        J_[i] = J
        target = (s - l2 * E) / l1 - J
        bu[i] = target + (cS * xn_f[i] + vS * xn_f[n + i]) - (cS * ax[i] + vS * ax[n + i]) \
            - (cS * D_[i] + vS * D_[n + i])
    # u = (S B)^-1 rhs
    if linref:
        for i in range(n):
            y[i] = bu[i] / (P[o_cs + i] * half_ts2 + vS * Ts)  # M^-1 u
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += Mm[i, j] * y[j]
            out_u[i] = acc
    else:
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += P[o_SBi + i * n + j] * bu[j]
            out_u[i] = acc
    # torque limits, anti-windup
    clipped = False
    for i in range(n):
        clip_[i] = 0.0
    if P[H_SAT] != 0.0:
        for i in range(n):
            lim = P[o_lim + i]
            u = out_u[i]
            a = min(max(u, -lim), lim)
            if a != u:
                clipped = True
                clip_[i] = 1.0
                E_[i] = S[S_E + i]
                out_u[i] = a
    # prediction A x + B u
    if linref:
        if clipped:
            for i in range(n):
                y[i] = out_u[i]
                for j in range(n):
                    Mw[i, j] = Mm[i, j]
            rb.cholesky_solve(Mw, y)
        for i in range(n):
            S[S_XP + i] = ax[i] + half_ts2 * y[i]
            S[S_XP + n + i] = ax[n + i] + Ts * y[i]
    else:
        for i in range(m):
            acc = 0.0
            for j in range(n):
                acc += P[o_B + i * n + j] * out_u[j]
            S[S_XP + i] = ax[i] + acc
    for i in range(n):
        S[S_E + i] = E_[i]


@njit(cache=True, nogil=True, error_model="numpy")
def advance(k0, k1, P, TM, TP, S, status, stop, aux, acc, XR, D, NZ, Ts, substeps, rec):
    """Advance every live run from sample k0 to k1 (the chunk's arrays hold samples k0..k1-1).

    Parameters
    ----------
    P : (R, n_params(n)) float64
    TM, TP : (R, n + 1, NT) float64 -- packed model and plant trees
    S : (R, n_state(n)) float64, updated (plant state in the first 2n entries)
    status, stop : (R,) int64, updated
    aux : (R, 2) float64, updated (for STATE_BOUND: component, value)
    acc : (R, n_acc(n)) float64, updated
    XR : (N + 1, 2n) float64 -- reference states, shared
    D : (R, K, n) -- torque disturbance for the chunk; NZ : (R, K, 2n) or (0, 0, 0)
    rec : (R, K, 11 n) or (0, 0, 0)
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
    zero = np.zeros(n)
    u = np.zeros(n)
    tau = np.zeros(n)
    xm = np.zeros(m)
    ax = np.zeros(m)
    bu = np.zeros(n)
    y = np.zeros(n)
    tmp = np.zeros(2 * m)
    k1_ = np.zeros(m)
    k2_ = np.zeros(m)
    k3_ = np.zeros(m)
    k4_ = np.zeros(m)
    xs = np.zeros(m)
    inner = np.zeros(8 * n)
    S_UP, S_HASPREV = 5 * n, 8 * n
    a_max, a_lse, a_clip = A_END, A_END + n, A_END + 2 * n
    for r in range(R):
        if status[r] != OK:
            continue
        Pr = P[r]
        Sr = S[r]
        x = Sr[:m]
        late = Pr[H_LATE]
        bound = Pr[H_BOUND]
        for k in range(k0, k1):
            j = k - k0
            for i in range(m):
                xm[i] = x[i] + NZ[r, j, i] if has_noise else x[i]
            _control(k, Pr, TM[r], Sr, xm, XR[k], XR[k + 1], Ts, K, Mm, Mw, zero, u, inner, ax, bu, y, tmp)
            finite = True
            for i in range(n):
                if not math.isfinite(u[i]):
                    finite = False
            if not finite:
                status[r] = TORQUE_NONFINITE
                stop[r] = k
                break
            if record:
                o = rec[r, j]
                for i in range(m):
                    o[i] = x[i]
                for i in range(n):
                    o[m + i] = u[i]
                for i in range(8 * n):
                    o[m + n + i] = inner[i]
            # metrics of sample k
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
                tau[i] = u[i] + D[r, j, i]
            for _ in range(substeps):
                _rk4(TP[r], x, tau, h, K, Mw, zero, k1_, k2_, k3_, k4_, xs)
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
