"""Part (a), continued: whether the reaching law's nonlinear terms hold a mode of the linear part
that lies outside the unit circle.

The linear part takes target = G sigma with the lambda2 terms and the switching removed, so for
G = 1 the sliding variable is an integrator of the model error: sigma(k+1) = sigma(k) +
S (D(k) - D_hat(k)).  With the double-integrator model the delay estimate leaves a residual
S (A_p - A_c)(dx(k) - dx(k-1)) (gravity's and the Coriolis terms' gradients), and an
integrator summing it telescopes into a shifted surface, sigma - S (A_p - A_c) dx = const.  When
c is small (c = 0.01/s: the zero of sigma sits at 0.9999) that shift moves the surface's slow
zero outside the unit circle -- the "mode at 1.004" the linear part reports -- while the law
itself never lets sigma integrate: its terminal term g sig(sigma)^alpha (DSMC: the relay
beta sgn(sigma)) pulls sigma back with the secant gain

    gamma(a) = g a^(alpha - 1)        (DSMC: beta / a)

at every |sigma| <= a, because sig(sigma)^alpha / sigma = |sigma|^(alpha-1) only grows as
sigma -> 0 (alpha < 1).  The check therefore finds gamma_crit, the smallest restoring gain that
puts the loop at target gain G - gamma inside the unit circle along the whole reference
(bisection; None when even G - gamma = 0, a dead-beat sigma, leaves a mode outside -- then the
mode is not sigma's), and compares it with the law's weakest secant gain over the amplitudes
sigma must pass through: sigma(0) for the reaching, the 2-cycle, and the spread the disturbance
keeps sigma at against the restoring term (an AR(1) estimate, :class:`SlidingHoldReport`).  A
relay is weak there: against noise it lets sigma wander to kappa^2 / (2 beta).  The mode is held
when that gain exceeds gamma_crit by HOLD_MARGIN (2).

This is a sector (describing-function) argument, not a proof; ``tests/test_check.py`` holds it
against simulation on both sides of the line: DITSMC and ADITSMC with c = 0.01 and the paper's
gains (held, bounded in simulation), the same DITSMC with lambda2 = 0.1 and DSMC with c = 0.01
and 0.1 (not held, divergent).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..controllers.base import SlidingModeController
from .closed_loop import closed_loop_matrix
from .sampling import _one_or_per_joint

#: The law's restoring gain must exceed gamma_crit by this factor for the mode to be held; between
#: 1 and this factor the verdict is marginal (the sector argument is an estimate: DITSMC with
#: c = 0.01 and lambda2 = 0.2, a margin of 1.02, diverges in simulation).
HOLD_MARGIN = 2.0


@dataclass(frozen=True)
class SlidingHoldReport:
    """Whether the reaching law holds the linear part's modes outside the unit circle.

    All amplitudes in sigma-units (rad literal, rad/s corrected).

    Attributes
    ----------
    term : str
        The restoring term, in words (``"terminal term g sig(sigma)^alpha"`` or ``"relay beta
        sgn(sigma)"``).
    gamma_crit : float or None
        Smallest restoring gain per sample that brings the loop at target gain G - gamma inside
        the unit circle (|lambda| <= 1 + tol) at every reference point; None when no gain in
        [0, G] does (the outside mode is not the sliding variable's).  With per-joint gains each
        joint restores its own sigma_i with its own law's secant gain gamma_law,i: the coupled
        loop is taken at G_i - s gamma_law,i, s_crit the smallest s that brings it inside, and
        gamma_crit = s_crit gamma_law of the weakest joint (so that margin = 1 / s_crit).
    a_noise : float
        The amplitude the disturbance keeps sigma at against the law's restoring term: sigma
        behaves as an AR(1) process with pole 1 - gamma(a), whose stationary spread at kappa's
        quantile is kappa / sqrt(2 gamma(a)); a solves a = kappa / sqrt(2 gamma(a)) (terminal:
        a = (kappa^2 / (2 g))^(1/(1+alpha)); relay: a = kappa^2 / (2 beta)), at least kappa.
    a_span : float
        max(a_noise, the 2-cycle, max_i |sigma_i(0)|): the amplitudes sigma must pass through.
    sigma0 : float
        max_i |sigma_i(0)|, the start of the reaching.
    gamma_law : float
        The law's secant gain at ``a_span``: the weakest restoring gain it exerts for
        |sigma| <= a_span.
    margin : float
        gamma_law / gamma_crit (0 when gamma_crit is None, inf when it is 0).
    a_hold : float
        |sigma| below which the law's secant gain is at least gamma_crit (0 when gamma_crit
        is None).
    gain_held : float or ndarray, shape (n,)
        G - gamma_law (at least 0): the loop's target gain with the law's restoring term (per
        joint, each joint's own gamma_law, with per-joint gains).
    radius_held : float
        max |lambda| of the loop at ``gain_held``.
    holds : bool
        margin >= HOLD_MARGIN: the mode does not count.
    holds_weakly : bool
        1 <= margin < HOLD_MARGIN: held, by too little to rely on (marginal).
    joint : int or None
        With per-joint gains, the joint (0-based) whose law exerts the weakest restoring gain:
        ``a_noise``, ``a_span``, ``sigma0`` and ``gamma_law`` are that joint's.  None with scalar
        gains (every joint alike; sigma0 is then the largest).
    """

    term: str
    gamma_crit: float | None
    a_noise: float
    a_span: float
    sigma0: float
    gamma_law: float
    margin: float
    a_hold: float
    gain_held: float
    radius_held: float
    holds: bool
    holds_weakly: bool
    joint: int | None = None


def _max_radius(S: np.ndarray, A_p: np.ndarray, B_p: np.ndarray, A_c: np.ndarray, B_c: np.ndarray,
                gain: float) -> float:
    """max |lambda| of the loop at target gain ``gain`` over the stack of models."""
    phi = closed_loop_matrix(S, A_p, B_p, A_c, B_c, gain)
    return float(np.abs(np.linalg.eigvals(phi)).max())


def critical_restoring_gain(
    S: np.ndarray, A_p: np.ndarray, B_p: np.ndarray, A_c: np.ndarray, B_c: np.ndarray,
    gain: float, tol: float, *, rtol: float = 1e-3,
) -> tuple[float | None, float | None]:
    """Smallest gamma in [0, gain] with the loop at target gain ``gain - gamma`` inside the unit
    circle (max |lambda| <= 1 + tol over the stack of models), by bisection to relative ``rtol``.

    Returns
    -------
    gamma_crit : float or None
        None when ``gain - gamma = 0`` (sigma dead-beat) is not inside either.  With a per-joint
        ``gain`` the same gamma is taken off every joint's G_i, in [0, min_i G_i].
    radius : float or None
        max |lambda| at ``gain - gamma_crit``.
    """
    gain = np.asarray(gain, dtype=float)
    g_min = float(gain.min())
    r_top = _max_radius(S, A_p, B_p, A_c, B_c, gain - g_min)
    if g_min <= 0.0 or r_top > 1.0 + tol:
        return None, None
    lo, hi, r_hi = 0.0, g_min, r_top
    if _max_radius(S, A_p, B_p, A_c, B_c, gain) <= 1.0 + tol:
        return 0.0, _max_radius(S, A_p, B_p, A_c, B_c, gain)
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        r = _max_radius(S, A_p, B_p, A_c, B_c, gain - mid)
        if r <= 1.0 + tol:
            hi, r_hi = mid, r
        else:
            lo = mid
    return hi, r_hi


def _critical_scale(S, A_p, B_p, A_c, B_c, gain: np.ndarray, d: np.ndarray, tol: float, *,
                    rtol: float = 1e-3) -> float | None:
    """Smallest s >= 0 with the loop at target gains gain - s d inside the unit circle, by
    bisection to relative ``rtol``, s up to min(gain / d) (a dead-beat sigma on the first joint
    to reach it); None when that is not inside either."""
    with np.errstate(divide="ignore"):
        s_max = float(np.min(np.where(d > 0, gain / np.where(d > 0, d, 1.0), np.inf)))
    if not np.isfinite(s_max) or s_max <= 0:
        return None
    if _max_radius(S, A_p, B_p, A_c, B_c, gain - s_max * d) > 1.0 + tol:
        return None
    if _max_radius(S, A_p, B_p, A_c, B_c, gain) <= 1.0 + tol:
        return 0.0
    lo, hi = 0.0, s_max
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if _max_radius(S, A_p, B_p, A_c, B_c, gain - mid * d) <= 1.0 + tol:
            hi = mid
        else:
            lo = mid
    return hi


def sliding_hold(
    controller: SlidingModeController, law: str, S: np.ndarray, A_p: np.ndarray, B_p: np.ndarray,
    A_c: np.ndarray, B_c: np.ndarray, gain: float, tol: float, *, kappa: float,
    cycle_amplitude: float, sigma0: np.ndarray,
) -> SlidingHoldReport:
    """:class:`SlidingHoldReport` for a law whose linear part has a mode outside the unit circle.

    Parameters
    ----------
    controller : DSMC, DITSMC or ADITSMC
    law : str
        Its class name.
    S : ndarray, shape (n, 2n)
    A_p, B_p, A_c, B_c : ndarray, shape (N, 2n, 2n) and (N, 2n, n)
        The plant's and the controller's models along the reference.
    gain : float or ndarray, shape (n,)
        The linear part's target gain G (per joint with per-joint gains).
    tol : float
        Unit-circle tolerance.
    kappa : float
        Disturbance bound (part (c)), sigma-units.
    cycle_amplitude : float or ndarray, shape (n,)
        The 2-cycle's amplitude (part (d)), sigma-units, per joint with per-joint gains.
    sigma0 : ndarray, shape (n,)
        sigma(0), sigma-units.
    """
    kappa = float(kappa)
    n = S.shape[0]
    # kappa^2 past a float's range (a torque noise of 1e300 N*m, say) is an unbounded noise band:
    # inf, not Python's OverflowError; other kappas keep the arithmetic as it was, bit for bit
    kappa2 = kappa**2 if abs(kappa) < 1e154 else math.inf
    # per joint: gains that differ between joints (one value on every joint is the scalar design)
    per_joint = any(np.ptp(np.atleast_1d(np.asarray(getattr(controller, k), float))) > 0
                    for k in ("lambda1", "lambda2", "beta_eff", "zeta", "c") if getattr(controller, k, None) is not None)
    if not per_joint:
        gamma, _ = critical_restoring_gain(S, A_p, B_p, A_c, B_c, gain, tol)
    if law == "DSMC":
        term = "relay beta sgn(sigma)"
        beta = np.broadcast_to(np.asarray(controller.beta_eff, float), (n,))

        def secant(a: np.ndarray) -> np.ndarray:
            return beta / a

        def hold_amplitude(g_crit: float) -> np.ndarray:
            return beta / g_crit

        a_noise = kappa2 / (2.0 * beta)
    else:
        term = "terminal term g sig(sigma)^alpha"
        alpha = float(controller.alpha)
        g = np.broadcast_to(np.asarray(controller.lambda2 * controller.integral_weight / controller.lambda1, float), (n,))

        def secant(a: np.ndarray) -> np.ndarray:
            return g * a ** (alpha - 1.0)

        def hold_amplitude(g_crit: float) -> np.ndarray:
            # g a^(alpha-1) = gamma  <=>  a = (g / gamma)^(1/(1-alpha)), in logs (it overflows)
            return np.exp(np.minimum(np.log(g / g_crit) / (1.0 - alpha), 700.0))

        a_noise = (kappa2 / (2.0 * g)) ** (1.0 / (1.0 + alpha))
    a_noise = np.maximum(a_noise, kappa)
    s0_j = np.abs(np.asarray(sigma0, float))
    # scalar gains: every joint alike, sigma0 the largest (as before per-joint gains)
    s0_j = s0_j if per_joint else np.full(n, s0_j.max())
    cyc = np.broadcast_to(np.asarray(cycle_amplitude, float), (n,))
    a_span = np.maximum(np.maximum(a_noise, cyc), s0_j)
    with np.errstate(divide="ignore"):
        gamma_law_j = np.where(a_span > 0, secant(np.where(a_span > 0, a_span, 1.0)), np.inf)
    j = int(np.argmin(gamma_law_j))  # the weakest joint, reported
    gamma_law = float(gamma_law_j[j])
    if per_joint:
        # each joint's law restores its own sigma_i: the coupled loop at G_i - s gamma_law_i, and
        # the smallest s in [0, 1/margin] that brings it inside; gamma_crit = s gamma_law (weakest
        # joint), so that margin = gamma_law / gamma_crit as with scalar gains
        d = np.minimum(gamma_law_j, np.asarray(gain, float))
        s_crit = _critical_scale(S, A_p, B_p, A_c, B_c, np.asarray(gain, float), d, tol)
        gamma = None if s_crit is None else s_crit * gamma_law
    if gamma is None:
        a_hold, margin = 0.0, 0.0
    elif gamma == 0.0:
        a_hold, margin = np.inf, np.inf
    else:
        a_hold, margin = float(hold_amplitude(gamma)[j]), gamma_law / gamma
    gain_held_j = np.maximum(np.asarray(gain, float) - gamma_law_j, 0.0)
    return SlidingHoldReport(
        term=term, gamma_crit=gamma, a_noise=float(a_noise[j]), a_span=float(a_span[j]), sigma0=float(s0_j[j]),
        gamma_law=gamma_law, margin=float(margin), a_hold=float(a_hold),
        gain_held=_one_or_per_joint(gain_held_j, n),
        radius_held=_max_radius(S, A_p, B_p, A_c, B_c, gain_held_j),
        holds=bool(margin >= HOLD_MARGIN), holds_weakly=bool(1.0 <= margin < HOLD_MARGIN),
        joint=j if per_joint else None,
    )
