"""The three laws in one compiled form for an arm of n joints: ``step()``'s kernel and the engine's
control phase.

One implementation of DSMC, DITSMC and ADITSMC, generic in n (the arithmetic form of
:mod:`._compiled`, here with per-joint gains, torque limits with conditional-integration
anti-windup, D_hat(0) from gravity and the start-up fade, as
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
B = [Ts^2/2 M^-1; Ts M^-1] with M = M_model(q_r(k)) from the compiled CRBA
(:mod:`ditsmc.arms._compiled`), so that S B = diag(cS Ts^2/2 + vS Ts) M^-1 and
u = M (rhs / d) needs no factorization; M^-1 u is rhs / d, and a Cholesky solve only where the
torque was clipped (or for D_hat(0) from G).  M is computed again only when its inputs change:
:func:`control` keeps the last one with its key (model group, q_r(k) bit for bit), so that the
runs of a batch block, which share the reference, share one CRBA per sample after the start-up
fade (a departure in cost only: the same bits).  With ``"fixed"`` A, B and (S B)^-1 come with
the parameters.

:meth:`SlidingModeController.step` calls :func:`contract_step` here for a controller whose model
is a stock :class:`~ditsmc.arms.RigidBodyArm`; the arm engine (:mod:`ditsmc.engine._arm_kernel`)
calls :func:`control` from its closed loop, and packs the law's parameters with
:func:`law_params`.  The model's rigid-body algorithms sit below, in :mod:`ditsmc.arms._compiled`
(beside the loader that exports the tree), so that neither side imports the other.

Numba's cache keys a compiled function on its own file only (numba/numba#1833): after editing
this file or ``arms/_compiled.py``, clear the ``__pycache__`` directories, or the cached callers
keep the old code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..arms._compiled import (
    NK,
    NT,
    _crba_after_kinematics,
    _rnea_after_kinematics,
    cholesky_solve,
    is_stock_rigid_body,
    kinematics,
    packed_tree,
)
from .._vectorize import pin_256_bit_vectors
from ._compiled import (
    STEP_OK,
    STEP_OVERFLOW,
    refused_measurement,
)

__all__ = ["contract_step", "control", "law_params", "n_params", "n_state", "offsets", "step_array", "unsupported_reason"]

# law/run header of the parameter row; per-joint blocks follow from H_END.  H_BOUND and H_LATE
# are the engine's (state bound, first sample of the late-error metrics), unused by the law.
# H_MGROUP: the run's model group for the reuse of M_model(q_r) (control's docstring), set by the
# engine and by step_array; law_params leaves it -1 (never reused)
(H_VS, H_ALPHA, H_W, H_LINREF, H_SAT, H_DGRAV, H_FADE, H_BOUND, H_LATE, H_MGROUP) = range(10)
H_END = 16


def n_params(n: int) -> int:
    """Length of the parameter row of an n-joint law."""
    return H_END + 6 * n + 7 * n * n


def n_state(n: int) -> int:
    """Length of the memory row: plant state (2n, the engine's), E (n), x_pred (2n), u(k-1) (n),
    the fade's offset (2n), has-previous and has-offset flags."""
    return 8 * n + 2


def offsets(n: int) -> tuple[int, ...]:
    """Start of each per-joint block of the parameter row (as ``_offsets`` in compiled code)."""
    return _offsets.py_func(n)


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _offsets(n):
    """Start of each per-joint block of the parameter row: cS, l1, l2, kz, beta, limit, A, B, SB^-1."""
    c = H_END
    return c, c + n, c + 2 * n, c + 3 * n, c + 4 * n, c + 5 * n, c + 6 * n, c + 6 * n + 4 * n * n, \
        c + 6 * n + 6 * n * n


def unsupported_reason(controller: object) -> str | None:
    """Why :func:`contract_step` (and so the arm engine) cannot run this controller's law
    (``None`` if it can): a built-in law with the delay estimate on a stock RigidBodyArm model,
    linearized in closed form."""
    if "_compiled_form" not in type(controller).__dict__:
        return f"the compiled engine runs DSMC, DITSMC and ADITSMC, not {type(controller).__name__}"
    if getattr(controller, "estimator", "tde") != "tde":
        return (f"the compiled engine runs the one-step delay estimate (eq. 16) only, not "
                f"estimator={controller.estimator!r}")
    model = controller.model
    if not is_stock_rigid_body(model.arm):
        return (f"the compiled arm engine needs a RigidBodyArm model (ditsmc.load_arm) with its own "
                f"dynamics, not {type(model.arm).__name__}")
    if controller.linearization == "reference" and not model._closed_form:
        return ("linearization='reference' with gravity, qd_op or u_op re-linearizes by a matrix "
                "exponential each step; the compiled engine supports the closed form only")
    return None


def _per_joint(value, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (n,))


def law_params(controller) -> np.ndarray:
    """The parameter row (n_params(n),) of a built controller; H_BOUND and H_LATE left 0, H_MGROUP
    -1 (M never reused: the caller that knows which runs share a model tree sets it)."""
    reason = unsupported_reason(controller)
    if reason:
        raise ValueError(reason)
    model = controller.model
    n = model.n_joints
    p = np.zeros(n_params(n))
    o_cs, o_l1, o_l2, o_kz, o_beta, o_lim, o_A, o_B, o_SBi = offsets(n)
    literal = controller.formulation == "literal"
    form = controller._compiled_form()
    p[H_VS] = 0.0 if literal else 1.0
    p[H_ALPHA] = form["alpha"]
    p[H_W] = form["w"]
    ref = controller.linearization == "reference"
    p[H_LINREF] = 1.0 if ref else 0.0
    limits = controller.torque_limits
    p[H_SAT] = 0.0 if limits is None else 1.0
    p[H_DGRAV] = 1.0 if controller.d_hat0 == "gravity" else 0.0
    p[H_FADE] = controller.startup_time
    p[H_MGROUP] = -1.0
    p[o_cs:o_cs + n] = 1.0 if literal else _per_joint(controller.c, n)
    p[o_l1:o_l1 + n] = _per_joint(form["l1"], n)
    p[o_l2:o_l2 + n] = _per_joint(form["l2"], n)
    p[o_kz:o_kz + n] = _per_joint(form["kz"], n)
    p[o_beta:o_beta + n] = _per_joint(form["beta"], n)
    p[o_lim:o_lim + n] = np.inf if limits is None else limits
    if not ref:
        p[o_A:o_B] = model.A.ravel()
        p[o_B:o_SBi] = model.B.ravel()
        p[o_SBi:] = np.linalg.inv(controller.S @ model.B).ravel()
    return p


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def control(k, P, Tm, S, xm, xr, xn, Ts, K, Mm, Mw, Mk, zero, out_u, out_rec, ax, bu, y, tmp):
    """u(k) of the law in the module docstring for one run; S (memory) updated.

    With ``linearization="reference"``, M = M_model(q_r(k)) is reused from ``Mm`` when it was
    computed there for the same inputs: the same model group (``P[H_MGROUP]``, >= 0; runs share a
    group only if their packed model trees are byte-equal) and a faded q_r(k) equal bit for bit
    (``==`` and, for zeros, the sign; NaN never equals, so it is recomputed).  The CRBA is a
    function of those bits only, so reuse gives the bits a fresh CRBA would.  In a batch block
    the runs share the reference, so after the start-up fade one CRBA per sample serves the block.

    Parameters
    ----------
    k : int
        Sample index since the start (for the fade).
    P : (n_params(n),) float64
    Tm : (n + 1, NT) float64 -- the model arm's packed tree
    S : (n_state(n),) float64 -- memory, updated: E, x_pred, the fade's offset (not u(k-1) or
        the has-previous flag, which the caller sets once the step is kept)
    xm, xr, xn : (2n,) -- measured state, x_r(k), x_r(k+1)
    K : (n, NK), Mw : (n, n), zero : (n,) zeros -- scratch
    Mm : (n, n), Mk : (n + 1,) -- M_model(q_r) and its key, updated: Mk[0] the model group the
        M in Mm was computed for (-1: none, so Mk starts at -1), Mk[1:] its q_r.  Only this
        function writes them; they must be reset to -1 (Mk[0]) when Tm changes within a group.
    out_u : (n,) -- u(k)
    out_rec : (8n,) -- sigma, s, E, beta_hat, J, D_hat (2n), clipped (0/1)
    ax : (2n,), bu, y : (n,), tmp : (4n,) -- scratch
    """
    pin_256_bit_vectors()  # the RNEA's and CRBA's reassociated sums may be inlined here (_vectorize)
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
    # x_r(k) + [p, p'] in tmp[:m], x_r(k+1) + [p, p'] in tmp[m:2m]; the internals in out_rec at
    # the offsets R_*.  Whole arrays and offsets, no slices: a view costs a reference count up
    # and down (the engine calls this every sample)
    R_SIG, R_S, R_E, R_BH, R_J, R_D, R_CLIP = 0, n, 2 * n, 3 * n, 4 * n, 5 * n, 7 * n
    if Tf > 0.0 and S[S_HASOFF] == 0.0:
        for i in range(m):
            S[S_OFF + i] = xm[i] - xr[i]
        S[S_HASOFF] = 1.0
    # x_r(k), x_r(k+1) + [p, p'] (SlidingModeController._faded): p = h(tau) dq with the quintic
    # smoothstep, only the position offset faded; the two samples in one loop (one copy of the code)
    for j in range(2):
        ref = xr if j == 0 else xn
        o = j * m
        tau = (k + j) * Ts / Tf if Tf > 0.0 else 1.0
        if tau >= 1.0:
            for i in range(m):
                tmp[o + i] = ref[i]
        else:
            h = 1 - tau**3 * (10 - 15 * tau + 6 * tau**2)
            hd = -30 * tau**2 * (1 - tau) ** 2
            for i in range(n):
                tmp[o + i] = ref[i] + h * S[S_OFF + i]
                tmp[o + n + i] = ref[n + i] + (hd / Tf) * S[S_OFF + i]
    half_ts2 = 0.5 * Ts * Ts
    # A x: double integrator (reference) or the fixed A
    if linref:
        g = P[H_MGROUP]
        fresh = g < 0.0 or Mk[0] != g
        if not fresh:
            for i in range(n):
                a = tmp[i]
                b = Mk[1 + i]
                # bit for bit: == is false for NaN, true for 0.0 == -0.0 (the sign then decides)
                if a != b or (a == 0.0 and math.copysign(1.0, a) != math.copysign(1.0, b)):
                    fresh = True
                    break
        if fresh:
            # K holds nothing else of this call's: D_hat(0) from G runs its own kinematics
            kinematics(Tm, tmp, K)  # reads q_r(k) = tmp[:n]
            _crba_after_kinematics(Tm, K, Mm)
            for i in range(n):
                Mk[1 + i] = tmp[i]
            Mk[0] = g if g >= 0.0 else -1.0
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
    if S[S_HASPREV] != 0.0:
        for i in range(m):
            out_rec[R_D + i] = xm[i] - S[S_XP + i]
    elif P[H_DGRAV] != 0.0:
        kinematics(Tm, xm, K)  # q(0) = xm[:n] (M(q_r) is in Mm already)
        _rnea_after_kinematics(Tm, zero, zero, True, K, y)  # y = G(q(0))
        if linref:  # -B G = -[Ts^2/2; Ts] M^-1 G
            for i in range(n):
                for j in range(n):
                    Mw[i, j] = Mm[i, j]
            cholesky_solve(Mw, y)
            for i in range(n):
                out_rec[R_D + i] = -(half_ts2 * y[i])
                out_rec[R_D + n + i] = -(Ts * y[i])
        else:
            for i in range(m):
                acc = 0.0
                for j in range(n):
                    acc += P[o_B + i * n + j] * y[j]
                out_rec[R_D + i] = -acc
    else:
        for i in range(m):
            out_rec[R_D + i] = 0.0
    # sliding variable, integral, switching, target, rhs
    for i in range(n):
        cS = P[o_cs + i]
        sg = cS * (xm[i] - tmp[i]) + vS * (xm[n + i] - tmp[n + i])
        out_rec[R_SIG + i] = sg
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
        out_rec[R_S + i] = s
        out_rec[R_E + i] = E
        out_rec[R_BH + i] = kz * abs(s) + beta
        out_rec[R_J + i] = J
        target = (s - l2 * E) / l1 - J
        bu[i] = target + (cS * tmp[m + i] + vS * tmp[m + n + i]) - (cS * ax[i] + vS * ax[n + i]) \
            - (cS * out_rec[R_D + i] + vS * out_rec[R_D + n + i])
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
        out_rec[R_CLIP + i] = 0.0
    if P[H_SAT] != 0.0:
        for i in range(n):
            lim = P[o_lim + i]
            u = out_u[i]
            a = min(max(u, -lim), lim)
            if a != u:
                clipped = True
                out_rec[R_CLIP + i] = 1.0
                out_rec[R_E + i] = S[S_E + i]
                out_u[i] = a
    # prediction A x + B u
    if linref:
        if clipped:
            for i in range(n):
                y[i] = out_u[i]
                for j in range(n):
                    Mw[i, j] = Mm[i, j]
            cholesky_solve(Mw, y)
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
        S[S_E + i] = out_rec[R_E + i]


# contract_step's one array (one argument: numba's dispatch costs about 0.2 us per argument):
# Ts, k (samples stepped since reset), then P, the model's tree, S, the internals I, scratch
B_TS, B_K, B_P = 0, 1, 2


def blob_layout(n: int) -> tuple[int, ...]:
    """Start of each block of :func:`contract_step`'s array, and its length: P, T, S, I, W, K, M2
    (Mm, Mw), Mk, end."""
    return _blob_layout.py_func(n)


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _blob_layout(n):
    o_T = B_P + H_END + 6 * n + 7 * n * n
    o_S = o_T + (n + 1) * NT
    o_I = o_S + 8 * n + 2
    o_W = o_I + 8 * n
    o_K = o_W + 8 * n + 2 + 17 * n
    o_M = o_K + n * NK
    o_Mk = o_M + 2 * n * n
    return B_P, o_T, o_S, o_I, o_W, o_K, o_M, o_Mk, o_Mk + n + 1


def step_array(controller) -> np.ndarray:
    """:func:`contract_step`'s array for a controller, as after ``reset()``."""
    n = controller.n_joints
    o_P, o_T, o_S, _, _, _, _, o_Mk, end = blob_layout(n)
    B = np.zeros(end)
    B[B_TS] = controller.Ts
    B[o_P:o_T] = law_params(controller)
    B[o_P + H_MGROUP] = 0.0  # one model tree per array: M_model(q_r) reused while q_r repeats
    B[o_T:o_S] = packed_tree(controller.model.arm).ravel()
    B[o_Mk] = -1.0  # no M computed yet
    return B


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def contract_step(x, xr, xn, B):
    """One ``Controller.step`` of an n-joint law: :func:`control` on a copy of the memory.

    Parameters
    ----------
    x, xr, xn : (2n,) float64 -- measurement, x_r(k), x_r(k+1)
    B : float64 array of :func:`step_array` -- Ts, k, the law's parameters, the model's packed
        tree, the memory S (its first 2n entries hold the last accepted measurement), the
        internals I of the last accepted step (``control``'s ``out_rec``), scratch, and
        M_model(q_r) with its key (``control``'s Mm, Mk: reused while q_r(k) repeats bit for bit)

    Returns ``(code, u)``.  ``code == STEP_OK``: u(k), shape (n,), and ``B`` holds this step
    (k + 1, S, I).  Otherwise the call is refused and ``B``'s k, S and I are exactly as before
    it: ``STEP_BAD_X``, ``STEP_BAD_XR``, ``STEP_BAD_XN`` for an entry of x, x_r(k), x_r(k+1)
    that is not finite or exceeds ``MEASUREMENT_LIMIT``; ``STEP_OVERFLOW`` when finite
    measurements give a non-finite torque, internal or prediction.
    """
    pin_256_bit_vectors()  # the RNEA's and CRBA's reassociated sums may be inlined here (_vectorize)
    m = x.shape[0]
    n = m // 2
    u = np.empty(n)
    code = refused_measurement(x, xr, xn)
    if code != STEP_OK:
        return code, u
    o_P, o_T, o_S, o_I, o_W, o_K, o_M, o_Mk, end = _blob_layout(n)
    P = B[o_P:o_T]
    Tm = B[o_T:o_S].reshape((n + 1, NT))
    S = B[o_S:o_I]
    I = B[o_I:o_W]
    W = B[o_W:o_K]
    K = B[o_K:o_M].reshape((n, NK))
    Mm = B[o_M:o_M + n * n].reshape((n, n))
    Mw = B[o_M + n * n:o_Mk].reshape((n, n))
    Mk = B[o_Mk:end]
    ns = S.shape[0]
    S2 = W[:ns]
    for i in range(ns):
        S2[i] = S[i]
    for i in range(m):
        S2[i] = x[i]
    a = ns
    zero = W[a:a + n]
    a += n
    ax = W[a:a + m]
    a += m
    bu = W[a:a + n]
    a += n
    y = W[a:a + n]
    a += n
    tmp = W[a:a + 2 * m]
    a += 2 * m
    rec = W[a:a + 8 * n]
    for i in range(n):
        zero[i] = 0.0
    control(int(B[B_K]), P, Tm, S2, S2[:m], xr, xn, B[B_TS], K, Mm, Mw, Mk, zero, u, rec, ax, bu, y, tmp)
    for i in range(n):
        if not math.isfinite(u[i]):
            return STEP_OVERFLOW, u
    for i in range(8 * n):
        if not math.isfinite(rec[i]):
            return STEP_OVERFLOW, u
    for i in range(2 * n, 5 * n):  # E and the prediction
        if not math.isfinite(S2[i]):
            return STEP_OVERFLOW, u
    S2[8 * n] = 1.0  # has a previous step
    for i in range(n):
        S2[5 * n + i] = u[i]
    for i in range(ns):
        S[i] = S2[i]
    for i in range(8 * n):
        I[i] = rec[i]
    B[B_K] += 1.0
    return STEP_OK, u
