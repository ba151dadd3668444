"""The three laws in one compiled arithmetic form: ``step()``'s kernel and the engine's control phase.

Beside the laws it compiles (not in the engine) so that a controller never imports a stage above
it: :meth:`SlidingModeController.step` calls :func:`contract_step` here, and the batch engine
(:mod:`ditsmc.engine`) reads a controller's coefficients through :func:`law_params` and runs
:func:`_control_phase` over many runs at once.  Every law and both formulations are

    sigma = cS e + vS e_dot                     (S = [cS I, vS I]; literal cS = 1, vS = 0)
    s     = l1 sigma + l2 E(k-1)                (DSMC: l1 = 1, l2 = 0, w = 0)
    E(k)  = E(k-1) + w sig(sigma)^alpha
    J     = beta_eff sgn(s) + kz s              (ADITSMC: beta_eff = 0, kz = Ts/zeta)
    target = (s - l2 E(k)) / l1 - J
    u     = (S B)^-1 [target + S x_r(k+1) - S A x - S D_hat],   D_hat = x - x_pred(k-1)

which is what the laws' NumPy ``step_reference`` computes term by term (the equality tests
hold the two to 1e-12 rad over 500 s).  Each law class states its coefficients
(l1, l2, alpha, w, kz, beta_eff) in ``_compiled_form``; only a class that defines it itself
runs compiled, so a subclass that changes the law falls back to NumPy.

Numba's cache keys a compiled function on its own file only (numba/numba#1833): the engine's
``advance`` (``engine/_kernel.py``) inlines the phases below, and its single-run kernel
(``engine/_single.py``) the law itself (:func:`_law`, :func:`_sigma`), so after editing this file
(or ``_fastmath.py``) clear the ``__pycache__`` directories, or the engine may run the old law.

Arrays hold one run per column.  Rows of the parameter column ``P`` (the law's, then the
engine appends the plant's), of the memory ``S``, the work array ``W`` and the outputs ``O``
are defined below; the engine re-exports them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._fastmath import abs_pow
from .._vectorize import prefer_512_bit_vectors
from ..model import is_stock_two_link

__all__ = ["MEASUREMENT_LIMIT", "contract_step", "kernel_array", "law_params", "refused_measurement", "unsupported_reason"]

# parameter rows of the law (the engine's plant rows follow, from N_LAW_PARAMS)
(P_CS, P_VS, P_L1, P_L2, P_ALPHA, P_W, P_KZ, P_BETA, P_LINREF,
 P_MV, P_MQ01, P_MQ02, P_MK11) = range(13)
P_A = 13  # 16 entries, row-major
P_B = 29  # 8 entries, row-major (4 x 2)
N_LAW_PARAMS = 37
# memory rows (the engine keeps the plant state in S_X; step() the measured state)
S_X = 0  # 4: true plant state
S_E = 4  # 2: E(k-1)
S_XP = 6  # 4: x_pred = A x(k-1) + B u(k-1)
S_HASPREV = 10
S_UP = 11  # 2: u(k-1)
N_STATE = 13
# work rows: measured state, sigma, |sigma|^alpha
W_M, W_SG, W_PW, N_WORK = 0, 4, 6, 8
# control outputs: u, s, E, beta_hat, J, D_hat (the recorded internals, in that order), x_pred
O_U, O_S, O_E, O_BH, O_J, O_D, O_XP, N_OUT = 0, 2, 4, 6, 8, 10, 14, 18

# The largest |entry| step() takes in x, x_r(k), x_r(k+1): sqrt of the largest double, so that
# the law's products (gains times entries, up to 1e150 each) stay finite.  A 1e308 measurement
# that the law happened to survive would leave a memory from which every later step overflows.
MEASUREMENT_LIMIT = 1e150


def unsupported_reason(controller: object) -> str | None:
    """Why :func:`contract_step` and the engine cannot run this controller's law (``None`` if they can)."""
    if "_compiled_form" not in type(controller).__dict__:
        return f"the compiled engine runs DSMC, DITSMC and ADITSMC, not {type(controller).__name__}"
    model = controller.model
    if not is_stock_two_link(model.arm):
        return f"the compiled engine needs a TwoLinkArm model with its own dynamics, not {type(model.arm).__name__}"
    if controller.linearization == "reference" and not model._closed_form:
        return ("linearization='reference' with gravity, qd_op or u_op re-linearizes by a matrix "
                "exponential each step; the compiled engine supports the closed form only")
    gains = [getattr(controller, name, None) for name in ("c", "lambda1", "lambda2", "beta", "zeta")]
    if any(isinstance(g, np.ndarray) for g in gains):
        return "the compiled engine takes scalar gains; per-joint gains run in the Python engine"
    if getattr(controller, "torque_limits", None) is not None:
        return "the compiled engine has no torque limits; a model arm with torque_limits runs in the Python engine"
    if getattr(controller, "d_hat0", "zero") != "zero":
        return f"the compiled engine starts from D_hat(0) = 0, not d_hat0={controller.d_hat0!r}"
    if getattr(controller, "startup_time", 0.0) > 0:
        return "the compiled engine has no start-up fade (startup_time > 0)"
    if getattr(controller, "estimator", "tde") != "tde":
        return (f"the compiled engine has the one-step delay estimate (eq. 16) only, not "
                f"estimator={controller.estimator!r}")
    return None


def law_params(controller) -> np.ndarray:
    """The law's rows of the parameter column, shape (N_LAW_PARAMS,), read from the controller."""
    reason = unsupported_reason(controller)
    if reason:
        raise ValueError(reason)
    p = np.zeros(N_LAW_PARAMS)
    literal = controller.formulation == "literal"
    p[P_CS] = 1.0 if literal else controller.c
    p[P_VS] = 0.0 if literal else 1.0
    form = controller._compiled_form()
    p[P_L1], p[P_L2], p[P_ALPHA], p[P_W] = form["l1"], form["l2"], form["alpha"], form["w"]
    p[P_KZ], p[P_BETA] = form["kz"], form["beta"]
    model = controller.model
    ref = controller.linearization == "reference"
    p[P_LINREF] = 1.0 if ref else 0.0
    arm = model.arm
    p[P_MV], p[P_MQ01], p[P_MQ02], p[P_MK11] = arm.v, arm.q01, arm.q02, arm.k11
    if ref:  # B comes from M(q_r(k))^-1 each step; A is the double integrator's
        n = model.n_joints
        A = np.block([[np.eye(n), model.Ts * np.eye(n)], [np.zeros((n, n)), np.eye(n)]])
    else:
        A = model.A
    p[P_A:P_A + 16] = A.ravel()
    p[P_B:P_B + 8] = model.B.ravel()
    return p


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _sigma(P, r, m0, m1, m2, m3, xr0, xr1, xr2, xr3):
    """sigma = S (x - x_r) of run ``r`` for its measured state m (eq. 10 / departure 1)."""
    cS = P[P_CS, r]
    vS = P[P_VS, r]
    return cS * (m0 - xr0) + vS * (m2 - xr2), cS * (m1 - xr1) + vS * (m3 - xr3)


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
        W[W_SG, r], W[W_SG + 1, r] = _sigma(P, r, m0, m1, m2, m3, xr0, xr1, xr2, xr3)


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _law(P, r, m0, m1, m2, m3, sg0, sg1, pw0, pw1, E0p, E1p, prev, p0, p1, p2, p3,
         xn0, xn1, xn2, xn3, cq, Ts, half_ts2):
    """u(k) of run ``r`` (eq. 11-21, 61-62 in the one form of the module docstring): the law's
    arithmetic, shared by the batch's control phase and the single-run kernel
    (:mod:`ditsmc.engine._single`), so that the two give the same bits.

    Takes the measured state m, sigma and |sigma|^alpha, E(k-1), whether there is a previous
    step and the prediction p = x_pred(k-1), x_r(k+1), cos q_r2(k); returns u (2), s (2), E(k)
    (2), beta_hat (2), J (2), D_hat (4) and the prediction x_pred(k) (4), in the order of the
    output rows (``O_U`` ... ``O_XP``).
    """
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
    d0 = m0 - p0 if prev else 0.0
    d1 = m1 - p1 if prev else 0.0
    d2 = m2 - p2 if prev else 0.0
    d3 = m3 - p3 if prev else 0.0
    cS = P[P_CS, r]
    vS = P[P_VS, r]
    l1 = P[P_L1, r]
    l2 = P[P_L2, r]
    wE = P[P_W, r]
    kz = P[P_KZ, r]
    beta = P[P_BETA, r]
    s0 = l1 * sg0 + l2 * E0p
    s1 = l1 * sg1 + l2 * E1p
    E0 = E0p + wE * (((sg0 > 0.0) - (sg0 < 0.0)) * pw0)
    E1 = E1p + wE * (((sg1 > 0.0) - (sg1 < 0.0)) * pw1)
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
    # controller memory for the next step: the prediction A x(k) + B u(k)
    xp0 = ax0 + (b00 * u0 + b01 * u1)
    xp1 = ax1 + (b10 * u0 + b11 * u1)
    xp2 = ax2 + (b20 * u0 + b21 * u1)
    xp3 = ax3 + (b30 * u0 + b31 * u1)
    return (u0, u1, s0, s1, E0, E1, kz * abs(s0) + beta, kz * abs(s1) + beta, J0, J1,
            d0, d1, d2, d3, xp0, xp1, xp2, xp3)


@njit(cache=True, nogil=True, error_model="numpy")
def _control_phase(k, P, S, W, O, XR, cq, Ts):
    """u(k) for every run: :func:`_law` over the runs.

    Branch-free, and writing one array only (``O``; LLVM gives up vectorizing when it must
    check many arrays for overlap), so the loop vectorizes across runs; stopped runs are
    computed too and ignored.  ``W`` holds the measured state, sigma and |sigma|^alpha.
    """
    prefer_512_bit_vectors()
    R = S.shape[1]
    half_ts2 = 0.5 * Ts * Ts
    xn0 = XR[k + 1, 0]
    xn1 = XR[k + 1, 1]
    xn2 = XR[k + 1, 2]
    xn3 = XR[k + 1, 3]
    for r in range(R):
        out = _law(P, r, W[W_M, r], W[W_M + 1, r], W[W_M + 2, r], W[W_M + 3, r], W[W_SG, r], W[W_SG + 1, r],
                   W[W_PW, r], W[W_PW + 1, r], S[S_E, r], S[S_E + 1, r], S[S_HASPREV, r] != 0.0,
                   S[S_XP, r], S[S_XP + 1, r], S[S_XP + 2, r], S[S_XP + 3, r], xn0, xn1, xn2, xn3, cq, Ts, half_ts2)
        (O[O_U, r], O[O_U + 1, r], O[O_S, r], O[O_S + 1, r], O[O_E, r], O[O_E + 1, r],
         O[O_BH, r], O[O_BH + 1, r], O[O_J, r], O[O_J + 1, r], O[O_D, r], O[O_D + 1, r],
         O[O_D + 2, r], O[O_D + 3, r], O[O_XP, r], O[O_XP + 1, r], O[O_XP + 2, r], O[O_XP + 3, r]) = out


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


# contract_step's answers: accepted, or refused (and why) with the controller untouched
STEP_OK, STEP_BAD_X, STEP_BAD_XR, STEP_BAD_XN, STEP_OVERFLOW = 0, 1, 2, 3, 4


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _all_finite(a):
    for v in a:
        if not math.isfinite(v):
            return False
    return True


def kernel_array(a: np.ndarray) -> np.ndarray:
    """``a`` as a writable C-contiguous float64 array (copied only if it is not one), as the
    compiled kernels take their arrays: a read-only array is another numba type, which would
    compile a kernel a second time (seconds) for it."""
    if a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=np.float64, order="C")


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _measured(a):
    for v in a:
        if not abs(v) <= MEASUREMENT_LIMIT:  # false for NaN too
            return False
    return True


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def refused_measurement(x, xr, xn):
    """``STEP_BAD_X``, ``STEP_BAD_XR`` or ``STEP_BAD_XN`` for the first of the step's three
    measurements with an entry that is not finite or exceeds ``MEASUREMENT_LIMIT``, else
    ``STEP_OK`` (the check of both compiled steps, two-link and n-joint)."""
    if not _measured(x):
        return STEP_BAD_X
    if not _measured(xr):
        return STEP_BAD_XR
    if not _measured(xn):
        return STEP_BAD_XN
    return STEP_OK


@njit(cache=True, nogil=True, error_model="numpy")
def contract_step(x, xr, xn, P, S, W, O, work_f, Ts):
    """One ``Controller.step`` for one run: the batch kernel's phases with R = 1.

    Returns ``(code, u)``.  ``code == STEP_OK``: u(k), shape (2,), and the memory ``S`` and
    internals ``W``, ``O`` hold this step.  Otherwise the call is refused and ``S``, ``W``, ``O``
    are exactly as before it (the step runs on copies, kept only if everything is finite):
    ``STEP_BAD_X``, ``STEP_BAD_XR``, ``STEP_BAD_XN`` for an entry of x, x_r(k), x_r(k+1)
    that is not finite or exceeds ``MEASUREMENT_LIMIT``; ``STEP_OVERFLOW`` when finite measurements give a non-finite torque, internal
    or prediction (the law's arithmetic overflowed).
    """
    u = np.empty(2)
    code = refused_measurement(x, xr, xn)
    if code != STEP_OK:
        return code, u
    S2 = S.copy()
    W2 = np.empty_like(W)
    O2 = np.empty_like(O)
    for i in range(4):
        S2[S_X + i, 0] = x[i]
    XR = np.empty((2, 4))
    for i in range(4):
        XR[0, i] = xr[i]
        XR[1, i] = xn[i]
    empty = np.zeros((0, 0, 0))
    _sliding_error(0, 0, P, S2, XR, empty, False, W2)
    alpha = P[P_ALPHA]
    work_i = work_f.view(np.int64)
    abs_pow(W2[W_SG], alpha, W2[W_PW], work_f, work_i)
    abs_pow(W2[W_SG + 1], alpha, W2[W_PW + 1], work_f, work_i)
    # k as a plain int64, not the literal 0: a literal argument would compile a second copy of
    # _control_phase (about 1 s) instead of reusing the engine's (int64, ...) one
    _control_phase(np.int64(0), P, S2, W2, O2, XR, math.cos(xr[1]), Ts)
    if not (_all_finite(O2[:, 0]) and _all_finite(W2[:, 0])):
        return STEP_OVERFLOW, u
    _remember(S2, O2)
    S2[S_HASPREV, 0] = 1.0
    # element loops, not S[:, 0] = S2[:, 0]: a slice assignment compiles numba's shape-mismatch
    # error message (string formatting, about 2 s of compilation) for a mismatch that cannot occur
    for i in range(S.shape[0]):
        S[i, 0] = S2[i, 0]
    for i in range(W.shape[0]):
        W[i, 0] = W2[i, 0]
    for i in range(O.shape[0]):
        O[i, 0] = O2[i, 0]
    u[0] = O2[O_U, 0]
    u[1] = O2[O_U + 1, 0]
    return STEP_OK, u
