"""Part (d): the terminal term's discrete 2-cycle, the loop linearized about it, and the
(-1)^k chatter it forces in velocity and torque (derivation in :mod:`ditsmc.check`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import positive_float
from ..discretize import zoh
from .closed_loop import LoopReport, _loop_report, closed_loop_matrix, linear_part_gain
from .sampling import _one_or_per_joint, _plant_jacobians


def two_cycle_amplitude(
    lambda1: float, lambda2: float, alpha: float, weight: float, beta: float = 0.0
) -> float:
    """Amplitude a of the terminal term's symmetric discrete 2-cycle sigma = +-a.

    Parameters
    ----------
    lambda1, lambda2 : float
        Surface gains of eq. 11 (> 0).
    alpha : float
        Terminal exponent of eq. 12, in (0, 1).
    weight : float
        Integral weight w of E(k) = E(k-1) + w sig(sigma)^alpha (1 literal, Ts corrected).
    beta : float
        Switching gain in sliding-error units (``beta_eff``); 0 for the pure terminal cycle.

    Returns
    -------
    float
        In the sliding error's units (rad literal).  beta = 0: a0 = (lambda2 w /
        (2 lambda1))^(1/(1-alpha)) (from 2a = g a^alpha, g = lambda2 w / lambda1); beta > 0: the
        root a > a0 of 2a - g a^alpha = beta (derivation in the module docstring).
    """
    lambda1 = positive_float("lambda1", lambda1)
    lambda2 = positive_float("lambda2", lambda2)
    alpha = positive_float("alpha", alpha)
    if not alpha < 1:
        raise ValueError(f"alpha must lie in (0, 1), got {alpha}")
    weight = positive_float("weight", weight)
    beta = positive_float("beta", beta, allow_zero=True)
    g = lambda2 * weight / lambda1
    log_a0 = math.log(lambda2 * weight / (2.0 * lambda1)) / (1.0 - alpha) if math.isfinite(g) else math.inf
    if log_a0 > 709.0:  # beyond the float range
        raise ValueError(
            f"lambda2={lambda2:g} (lambda1={lambda1:g}, weight={weight:g}, alpha={alpha:g}): the 2-cycle "
            "amplitude (lambda2 w/(2 lambda1))^(1/(1-alpha)) overflows a float"
        )
    a0 = math.exp(log_a0)
    if beta == 0.0:
        return a0

    def h(a: float) -> float:
        return 2.0 * a - g * a**alpha - beta

    hi = max(a0, beta)
    while h(hi) <= 0.0:
        hi *= 2.0
    from scipy.optimize import (
        brentq,  # imported here: scipy.optimize costs 0.4 s to import
    )

    return float(brentq(h, a0, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500))



@dataclass(frozen=True)
class CycleReport:
    """The terminal term's discrete 2-cycle (part (d)).

    Attributes
    ----------
    law_has_terminal : bool
        DITSMC and ADITSMC; False for DSMC.
    amplitude_pure : float, ndarray (n,) or None
        a0 = (lambda2 w / (2 lambda1))^(1/(1-alpha)), sigma-units (per joint with per-joint gains,
        as amplitude and gain_at_cycle).
    amplitude : float or ndarray (n,)
        The amplitude the law settles to: with DITSMC's switching the root of 2a - g a^alpha =
        beta; ADITSMC a0 (its J term decays s geometrically, so Delta s -> 0); DSMC the switching
        2-cycle's half peak-to-peak beta/2 (sigma alternates between p and p - beta).
    weight : float
        Integral weight w.
    gain_at_cycle : float, ndarray (n,) or None
        Incremental target gain G_c on the cycle.
    above_band : bool
        Whether the cycle (of any joint) is larger than kappa (the disturbance keeps sigma away from a smaller one).
    loop : LoopReport or None
        The loop linearized about the cycle (when ``above_band``).
    """

    law_has_terminal: bool
    amplitude_pure: float | None
    amplitude: float
    weight: float
    gain_at_cycle: float | None
    above_band: bool
    loop: LoopReport | None


@dataclass(frozen=True)
class ChatterReport:
    """The (-1)^k chatter the reaching law forces in the linear part (part (d)).

    Attributes
    ----------
    input_amplitude : float or ndarray (n,)
        Amplitude of the (-1)^k target input, sigma-units (per joint with per-joint gains): (1 + G) a for the terminal cycle,
        beta for DSMC's switching.
    velocity : ndarray, shape (n,)
        Largest predicted joint-velocity chatter along the reference, rad/s (inf: resonance).
    torque : ndarray, shape (n,)
        Largest predicted torque chatter, N*m (inf: resonance).
    t_worst : float
        s.
    resonant : bool
        A closed-loop mode within tol of z = -1 (the response grows without bound).
    robust : bool or None
        Whether the loop the verdict stands on stays inside the unit circle with the plant
        linearized at the chattering velocity qd_r +- velocity (all sign patterns); None when the
        chatter is zero or unbounded, or that loop is already outside without it.
    """

    input_amplitude: float
    velocity: np.ndarray
    torque: np.ndarray
    t_worst: float
    resonant: bool
    robust: bool | None



def _cycle_report(controller, law, qs, S, A_p, B_p, A_c, B_c, n, t, qr, weights, tol) -> CycleReport:
    """Per joint: each joint's sigma_i has its own cycle (lambda1_i, lambda2_i, beta_i); the
    loop about the cycles is the coupled arm's, with G_c,i on the joints whose cycle lies above
    kappa and the linear part's G_i on the others (the disturbance keeps those off their cycle)."""
    if law == "DSMC":
        return CycleReport(
            law_has_terminal=False, amplitude_pure=None,
            amplitude=_one_or_per_joint(0.5 * np.asarray(controller.beta_eff, float), n),
            weight=0.0, gain_at_cycle=None, above_band=False, loop=None,
        )
    alpha, w = controller.alpha, controller.integral_weight
    lam1, lam2 = (np.broadcast_to(np.asarray(v, float), (n,)) for v in (controller.lambda1, controller.lambda2))
    g = lam2 * w / lam1
    a0 = np.array([two_cycle_amplitude(lam1[i], lam2[i], alpha, w) for i in range(n)])
    G = np.broadcast_to(np.asarray(linear_part_gain(controller), float), (n,))
    if law == "DITSMC":
        beta = np.broadcast_to(np.asarray(controller.beta_eff, float), (n,))
        a = np.array([two_cycle_amplitude(lam1[i], lam2[i], alpha, w, beta[i]) for i in range(n)])
    else:
        a = a0
    gc = G - alpha * g * a ** (alpha - 1.0)
    above_j = a > qs.kappa
    above = bool(above_j.any())
    loop = None
    if above:
        gain_loop = np.where(above_j, gc, G)
        phi_c = closed_loop_matrix(S, A_p, B_p, A_c, B_c, gain_loop)
        loop = _loop_report("2-cycle", phi_c, gain_loop, n, t, qr, weights, tol, exempt_sliding=False)
    return CycleReport(
        law_has_terminal=True, amplitude_pure=_one_or_per_joint(a0, n), amplitude=_one_or_per_joint(a, n),
        weight=w, gain_at_cycle=_one_or_per_joint(gc, n), above_band=above, loop=loop,
    )


def _chatter_report(
    controller, law, cy, G, phi, S, plant, B_p, A_c, B_c, qr, qdr, u_ff, t, weights, tol, n, Ts,
    *, gain_robust: float | None,
) -> ChatterReport:
    """Response of the linear part at z = -1 to the reaching law's (-1)^k target input.

    ``gain_robust`` is the target gain of the loop the verdict stands on (G when the linear part
    is inside the unit circle, the held gain of :mod:`.sliding_hold` otherwise); None skips the
    robustness test (a loop already outside says nothing about what the chatter adds)."""
    # per joint: each joint's own (-1)^k input (its beta_i, or (1 + G_i) a_i)
    if law == "DSMC":
        w_in = np.broadcast_to(np.asarray(controller.beta_eff, float), (n,))
    else:
        w_in = (1.0 + np.asarray(G, float)) * np.asarray(cy.amplitude, float)
    w_in = np.broadcast_to(w_in, (n,))
    m = len(t)
    n2 = 2 * n
    K = np.linalg.inv(S @ B_c)
    gam = np.zeros((m, 5 * n, n))
    gam[:, :n2, :] = B_p @ K
    gam[:, 2 * n2 :, :] = K
    lhs = -np.eye(5 * n) - phi
    ev = np.linalg.eigvals(phi)
    near = np.abs(ev + 1.0).min(axis=1)
    resonant = bool((near <= tol).any())
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(lhs)
        X = np.linalg.solve(lhs, gam)  # (m, 5n, n): response per unit input on each joint
    X = np.where(np.isfinite(cond)[:, None, None] & (cond < 1e14)[:, None, None], X, np.inf)
    with np.errstate(invalid="ignore"):  # inf * 0 where a joint has no input
        vel = np.nan_to_num((np.abs(X[:, n:n2, :]) * w_in).sum(axis=2), nan=np.inf, posinf=np.inf)  # (m, n)
        tq = np.nan_to_num((np.abs(X[:, 2 * n2 :, :]) * w_in).sum(axis=2), nan=np.inf, posinf=np.inf)
    j = int(np.argmax(vel.max(axis=1)))
    v_max = vel.max(axis=0)
    robust: bool | None = None
    if gain_robust is not None and np.all(np.isfinite(v_max)) and v_max.max() > 0.0 and not resonant:
        robust = True
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * n)).reshape(n, -1).T
        for sg in signs:
            qd_pert = qdr + sg * vel
            # The chatter can be so large that the plant's Jacobian overflows there (the arm refuses
            # the state, or returns inf): the linear prediction does not hold at that amplitude.  The
            # Jacobian at the reference itself was taken above, so a refusal here is the chatter's.
            try:
                with np.errstate(over="ignore", invalid="ignore"):
                    A_l, B_l = _plant_jacobians(plant, qr, qd_pert, u_ff)
            except ValueError:
                robust = False
                break
            if not (np.all(np.isfinite(A_l)) and np.all(np.isfinite(B_l))):
                robust = False
                break
            A_q, B_q = zoh(A_l, B_l, Ts)
            phi_q = closed_loop_matrix(S, A_q, B_q, A_c, B_c, gain_robust)
            rep = _loop_report("chatter", phi_q, gain_robust, n, t, qr, weights, tol, exempt_sliding=True)
            if rep.max_radius > 1 + tol:
                robust = False
                break
    return ChatterReport(
        input_amplitude=_one_or_per_joint(w_in, n), velocity=v_max, torque=tq.max(axis=0), t_worst=float(t[j]),
        resonant=resonant, robust=robust,
    )
