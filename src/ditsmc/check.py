"""Stage 6 -- the design checker: predict, before a run, whether a design is internally stable.

``check_design(controller, reference, plant=..., disturbance=...)`` returns a
:class:`DesignCheck` (``.verdict``, ``.reasons``, ``.as_dict()``, ``.format()``) with

(a) the eigenvalues of the sampled closed loop linearized along the reference -- the plant's
    zero-order-hold model at x_r(k) (eq. 3-7 with the *plant's* parameters, gravity, Coriolis
    terms and the feed-forward torque), the delay estimate's memory x(k-1), u(k-1) (eq. 16) and
    the controller's linear part -- and the zeros of the sliding variable;
(b) the delay-estimation margin rho(I - (S B_model)^-1 S B_plant) and its inertia form
    rho(I - Mbar M_plant(q)^-1) over the reference;
(c) the quasi-sliding band eps = kappa + beta (eq. 22, 51) and the reaching-step bound of
    eq. 23/43 with eq. 42 corrected to s_i(0)^2, kappa estimated from the disturbance;
(d) the terminal term's discrete 2-cycle, the loop linearized about it, and the (-1)^k chatter
    it forces in velocity and torque;
(e) the verdict, with its reasons in words.

``ditsmc check`` (:func:`add_arguments`, :func:`run`) does the same for the paper's setups.

The linear part
---------------
Every law of the package picks u(k) so that (eq. 15-17, 20, 61, with S in place of C)

    sigma(k+1) = target(k) + F(k),        F(k) = S [D(k) - D_hat(k)]             (eq. 24-26)
    u(k) = (S B)^-1 [target(k) + S x_r(k+1) - S A x(k) - S D_hat(k)],
    D_hat(k) = x(k) - A x(k-1) - B u(k-1)                                          (eq. 16)

and, with E eliminated (E(k) - E(k-1) = w sig(sigma(k))^alpha, eq. 12, w the integral weight:
1 literal, Ts corrected), the three targets read

    DSMC     sigma - beta sgn(s)                                                  (eq. 61-62)
    DITSMC   sigma - g sig(sigma)^alpha - beta sgn(s)                             (eq. 17-18)
    ADITSMC  sigma - g sig(sigma)^alpha - (Ts/zeta) s                             (eq. 19-21)

with g = lambda2 w / lambda1 and s = lambda1 sigma + lambda2 E(k-1) (eq. 11).  sig^alpha
(alpha < 1) and sgn are not differentiable at sigma = 0, so the *linear part* is taken with the
lambda2 terms and the switching removed: target = G sigma, G = 1 for DSMC and DITSMC and
G = 1 - lambda1 Ts/zeta for ADITSMC (its J = (Ts/zeta) s is linear).  In deviations from the
reference, z(k) = [dx(k), dx(k-1), du(k-1)] (5n states) and z(k+1) = Phi z(k) with
(:func:`closed_loop_matrix`; K = (S B_c)^-1, so K S B_c = I)

    du(k)   = L_x dx(k) + L_p dx(k-1) + du(k-1),   L_x = K (G S - S A_c - S),  L_p = K S A_c,
    dx(k+1) = A_p dx(k) + B_p du(k),

A_c, B_c the controller's model (fixed, or re-linearized at q_r(k)) and A_p, B_p the plant's.
With model = plant the spectrum is: n *sliding-variable modes* at G (the equivalent control holds
s, eq. 13; for G = 1 they stay at exactly 1 under any mismatch, because the delay estimate
absorbs any constant offset), the n zeros of S (zI - A)^-1 B -- (1 - c Ts/2)/(1 + c Ts/2) for
S = [c I, I], the ZOH sampling zero -1 for the literal S = [I 0] -- and 3n modes at 0 (the
delay estimate's memory).  ``tests/test_check.py`` holds Phi to the controllers' own ``step``
on a mismatched linear plant.

The loop about the terminal 2-cycle
-----------------------------------
With Delta s = 0 the terminal term gives sigma(k+1) = sigma(k) - g sig(sigma(k))^alpha.  A
symmetric 2-cycle +-a needs -a = a - g a^alpha, i.e. 2a = g a^alpha:

    a0 = (lambda2 w / (2 lambda1))^(1/(1-alpha))        (5.85e-3 rad for Table 1, literal w = 1)

With DITSMC's switching and F = 0, s(k+1) = s(k) - lambda1 beta sgn(s(k)) (eq. 25 corrected)
locks s into a 2-cycle {p, p - lambda1 beta}.  A 2-cycle of E then needs sig(sigma_1)^alpha =
-sig(sigma_2)^alpha, so sigma = +-a, and eq. 11 at the two phases, lambda1 a = p - lambda2 E_a
and -lambda1 a = p - lambda1 beta - lambda2 (E_a + w a^alpha), give

    2a - g a^alpha = beta          (a > a0, independent of p; beta -> 0 gives a0).

ADITSMC has no constant beta: J = (Ts/zeta) s decays s geometrically, leaving a0.  DSMC has no
terminal term: sigma alternates between p and p - beta.  On the cycle sigma != 0, where sig^alpha
is differentiable, the incremental target gain is G_c = G - alpha g a^(alpha-1) (1 - 2 alpha on
the pure cycle, 1 - alpha (2 - beta/a) with the switching); part (d) repeats (a) with G_c when
the cycle is larger than kappa (else the disturbance keeps sigma away from it).  The cycle feeds
a (-1)^k input of amplitude (1 + G) a (DSMC: beta) into the linear part; its response at z = -1
is the predicted chatter of velocity and torque -- unbounded when a loop mode sits at -1.

The verdict
-----------
Frozen-time eigenvalues of a slowly varying loop (the references' periods are 70-250 s,
Ts = 10 ms) predict divergence only where they stay outside the unit circle long enough, so each
loop's *growth* is the largest sum of log rho(k) over a stretch of the horizon.

* **unstable** -- the linear part, the loop about the 2-cycle, or the delay estimate's loop
  (rho of (b)) is outside the unit circle (|lambda| > 1 + tol) long enough to amplify a
  perturbation by more than ``growth_limit`` (1e6) within the horizon;
* **marginal** -- otherwise, if a mode (the sliding-variable modes excepted) sits on the unit
  circle within tol, a loop leaves it only briefly, the margin of (b) is within 10 tol of 1, a
  zero of (a) is on or outside it, the 2-cycle's chatter meets a mode at z = -1, or the loop is
  no longer stable with the plant linearized at the chattering velocity (the linear prediction
  does not hold at the amplitude it predicts);
* **stable** -- none of these.

The sliding-variable modes are exempt from the "on the unit circle" test (a mode at G = 1 is the
equivalent control's Delta s = 0; s converges through the reaching law of (c) and (d)), not from
the "outside" test.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ._validation import positive_float, vector
from .controllers import ADITSMC, DITSMC, DSMC
from .controllers.base import SlidingModeController
from .discretize import zoh
from .disturbances import Disturbance
from .model import Arm, is_stock_two_link
from .plant import make_sample_map
from .references import Reference

__all__ = [
    "ChatterReport",
    "CycleReport",
    "DelayMarginReport",
    "DesignCheck",
    "LoopReport",
    "QuasiSlidingReport",
    "ZeroDynamicsReport",
    "add_arguments",
    "check_design",
    "closed_loop_matrix",
    "linear_part_gain",
    "run",
    "two_cycle_amplitude",
]

VERDICTS = ("stable", "marginal", "unstable")


# ====================================================================== building blocks
def linear_part_gain(controller: SlidingModeController) -> float:
    """Target gain G of the law's linear part: target = G sigma with the lambda2 terms and the
    switching removed (see the module docstring).

    Returns
    -------
    float
        1 for DSMC (eq. 61) and DITSMC (eq. 17); 1 - lambda1 Ts / zeta for ADITSMC (eq. 19-21:
        J = (Ts/zeta) s = (Ts/zeta) lambda1 sigma without the lambda2 E term).
    """
    _law(controller)
    if isinstance(controller, ADITSMC):
        return 1.0 - controller.lambda1 * controller.Ts / controller.zeta
    return 1.0


def closed_loop_matrix(
    S: np.ndarray, A_p: np.ndarray, B_p: np.ndarray, A_c: np.ndarray, B_c: np.ndarray, gain: float
) -> np.ndarray:
    """The sampled closed loop in deviations from the reference, z(k+1) = Phi z(k).

    z(k) = [dx(k), dx(k-1), du(k-1)]: the plant's state error, the delay estimate's memory
    x(k-1) and u(k-1) (eq. 16).  The controller's law is u = (S B_c)^-1 [G sigma + S x_r(k+1)
    - S A_c x(k) - S D_hat(k)] (eq. 17/20/61 with the lambda2 terms and switching removed and
    target gain G); the plant is x(k+1) = A_p x(k) + B_p u(k) (its ZOH model, eq. 7).

    Parameters
    ----------
    S : ndarray, shape (n, 2n)
        Sliding-variable matrix (literal [I 0], corrected [c I, I]).
    A_p, B_p : ndarray, shape (..., 2n, 2n) and (..., 2n, n)
        The plant's sampled model; leading axes are broadcast (one matrix per reference point).
    A_c, B_c : ndarray, shape (..., 2n, 2n) and (..., 2n, n)
        The controller's model.
    gain : float
        Target gain G (see :func:`linear_part_gain`; the loop about the 2-cycle uses G_c).

    Returns
    -------
    ndarray, shape (..., 5n, 5n)
    """
    S = np.asarray(S, dtype=float)
    A_p, B_p, A_c, B_c = (np.asarray(a, dtype=float) for a in (A_p, B_p, A_c, B_c))
    n, n2 = S.shape
    lead = np.broadcast_shapes(A_p.shape[:-2], B_p.shape[:-2], A_c.shape[:-2], B_c.shape[:-2])
    A_p, A_c = (np.broadcast_to(a, lead + (n2, n2)) for a in (A_p, A_c))
    B_p, B_c = (np.broadcast_to(b, lead + (n2, n)) for b in (B_p, B_c))
    K = np.linalg.inv(S @ B_c)
    SA = S @ A_c
    L_x = K @ (gain * S - SA - S)
    L_p = K @ SA
    phi = np.zeros(lead + (5 * n, 5 * n))
    phi[..., :n2, :n2] = A_p + B_p @ L_x
    phi[..., :n2, n2 : 2 * n2] = B_p @ L_p
    phi[..., :n2, 2 * n2 :] = B_p
    phi[..., n2 : 2 * n2, :n2] = np.eye(n2)
    phi[..., 2 * n2 :, :n2] = L_x
    phi[..., 2 * n2 :, n2 : 2 * n2] = L_p
    phi[..., 2 * n2 :, 2 * n2 :] = np.eye(n)
    return phi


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
    a0 = (g / 2.0) ** (1.0 / (1.0 - alpha))
    if beta == 0.0:
        return a0

    def h(a: float) -> float:
        return 2.0 * a - g * a**alpha - beta

    hi = max(a0, beta)
    while h(hi) <= 0.0:
        hi *= 2.0
    from scipy.optimize import brentq  # imported here: scipy.optimize costs 0.4 s to import

    return float(brentq(h, a0, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500))


# ====================================================================== reports
@dataclass(frozen=True)
class LoopReport:
    """Eigenvalues of one linearized closed loop along the reference (part (a)).

    Attributes
    ----------
    name : str
        ``"linear part"`` or ``"2-cycle"``.
    gain : float
        Target gain G used (dimensionless).
    t : ndarray, shape (N,)
        Reference times checked, s.
    spectral_radius : ndarray, shape (N,)
        max |lambda| of the loop at each time.
    critical_radius : ndarray, shape (N,)
        max |lambda| over the modes tested for "on the unit circle": all but the n
        sliding-variable modes in the linear part (those sit at G by design, and a mode at
        G = 1 is the reaching law's business); all modes about the 2-cycle.  A mode outside the
        unit circle counts in ``spectral_radius`` whichever it is.
    eigenvalues_start, eigenvalues_worst : ndarray, shape (5n,), complex
        At t = 0 and at the worst time (largest spectral radius if it exceeds 1 + tol, else the
        largest critical radius).
    sliding_modes_worst : ndarray, shape (n,), complex
        The n eigenvalues nearest G at that time (linear part only; empty otherwise).
    t_worst : float
        s.
    q_worst : ndarray, shape (n,)
        Reference angles there, rad.
    growth : float
        Natural log of the largest amplification exp(sum_k log rho(k)) over any stretch of the
        run (frozen-time estimate, rho the spectral radius; 0 if it never exceeds 1).
    growth_window : tuple of float
        Start and end of that stretch, s.
    first_outside : float or None
        First time the critical radius exceeds 1 + tol, s.
    """

    name: str
    gain: float
    t: np.ndarray
    spectral_radius: np.ndarray
    critical_radius: np.ndarray
    eigenvalues_start: np.ndarray
    eigenvalues_worst: np.ndarray
    sliding_modes_worst: np.ndarray
    t_worst: float
    q_worst: np.ndarray
    growth: float
    growth_window: tuple[float, float]
    first_outside: float | None

    @property
    def max_radius(self) -> float:
        """max |lambda| over every mode and time."""
        return float(self.spectral_radius.max())

    @property
    def max_critical(self) -> float:
        """max |lambda| over the modes tested for "on the unit circle" (sliding modes excepted)."""
        return float(self.critical_radius.max())


@dataclass(frozen=True)
class ZeroDynamicsReport:
    """Zeros of the sliding variable, S (zI - A_p)^-1 B_p, along the reference (part (a)).

    Attributes
    ----------
    expected : float or None
        Analytic zero for the ZOH double integrator: (1 - c Ts/2)/(1 + c Ts/2) for S = [c I, I];
        -1 (the sampling zero) for S = [I 0]; None for another S.
    zeros_start, zeros_worst : ndarray, shape (n,), complex
        At t = 0 and where the largest modulus occurs.
    max_modulus : float
    t_worst : float
        s.
    on_or_outside : bool
        Whether a zero reaches |z| >= 1 - tol: then sigma -> 0 does not bring x -> x_r.
    """

    expected: float | None
    zeros_start: np.ndarray
    zeros_worst: np.ndarray
    max_modulus: float
    t_worst: float
    on_or_outside: bool


@dataclass(frozen=True)
class DelayMarginReport:
    """The one-step delay estimate's own loop (part (b)).

    With the model's input gain B_c and the plant's B_p, D_hat feeds back (S B_p - S B_c) u(k-1):
    the torque obeys v(k) = -(P - I) v(k-1) + ..., P = (S B_c)^-1 S B_p, stable only if
    rho(I - P) < 1.  For the ZOH double integrator P = M_plant(q)^-1 Mbar, similar to
    Mbar M_plant(q)^-1.

    Attributes
    ----------
    t : ndarray, shape (N,)
        s.
    discrete : ndarray, shape (N,)
        rho(I - (S B_c)^-1 S B_p) at each time.
    inertia : ndarray, shape (N,)
        rho(I - Mbar M_plant(q_r)^-1), Mbar = the model's M at its linearization point
        (``fixed``) or at q_r (``reference``).
    max_discrete, max_inertia : float
    t_worst : float
        s, where ``discrete`` is largest.
    q_worst : ndarray, shape (n,)
        rad.
    growth : float
        Natural log of the largest amplification exp(sum log rho) over a stretch of the run.
    """

    t: np.ndarray
    discrete: np.ndarray
    inertia: np.ndarray
    max_discrete: float
    max_inertia: float
    t_worst: float
    q_worst: np.ndarray
    growth: float


@dataclass(frozen=True)
class QuasiSlidingReport:
    """Quasi-sliding band and reaching steps of Theorem 1 (eq. 22-23, 42-43), part (c).

    kappa bounds |F_i(k)| = |(S [D(k) - D_hat(k)])_i| (eq. 26, 29), estimated as

        kappa = kappa_noise + kappa_model + kappa_load,

    kappa_noise = z_q * max_i,k std(F_i) for the white torque noise d (F = S B_p (d(k) - d(k-1)))
    and the measurement noise n (F = -S (A_c + (1 - G) I) n(k) + S A_c n(k-1)), z_q the two-sided
    Gaussian quantile ``quantile``; kappa_model = max_k |S (D_nom(k) - D_nom(k-1))| for the
    deterministic model error along the reference, D_nom(k) = x_plant(k+1) - A_c x_r(k) - B_c
    u_ff(k + 1/2) (u_ff = M q_r'' + C q_r' + G of the plant, x_plant(k+1) the plant's RK4 step from
    x_r(k)); kappa_load = max_i |(S B_p L)_i| for a step load L (it enters F once).

    All values are in sliding-error units (rad literal, rad/s corrected); the reaching bound uses
    s = lambda1 sigma + lambda2 E(k-1), for which the corrected eq. 25 reads s(k+1) = s(k) -
    lambda1 beta sgn(s(k)) + lambda1 F(k), so s-units are lambda1 times sigma-units.

    Attributes
    ----------
    kappa, kappa_noise, kappa_model, kappa_load : float
    quantile : float
    beta : float or None
        The switching gain in sigma-units (``beta_eff``); None for ADITSMC (beta_hat = (Ts/zeta)|s|).
    band : float
        eps = kappa + beta (eq. 22), sigma-units; ADITSMC: zeta kappa / (lambda1 Ts) -- the |sigma|
        below which beta_hat = (Ts/zeta)|s| no longer exceeds kappa.
    s0 : ndarray, shape (n,)
        s(0) = lambda1 sigma(0) (E(-1) = 0), s-units.
    r_hat : ndarray, shape (n,)
        Corrected eq. 42: (s_i(0)^2 - (kappa_s + beta_s)^2) / (beta_s^2 - kappa_s^2); NaN if void.
    steps : int or None
        Eq. 43: max_i floor(r_hat_i) + 1, at least 0; None if void.
    void : bool
        beta <= kappa: eq. 32's kappa - beta < 0 fails and the bound says nothing.
    note : str
    """

    kappa: float
    kappa_noise: float
    kappa_model: float
    kappa_load: float
    quantile: float
    beta: float | None
    band: float
    s0: np.ndarray
    r_hat: np.ndarray
    steps: int | None
    void: bool
    note: str


@dataclass(frozen=True)
class CycleReport:
    """The terminal term's discrete 2-cycle (part (d)).

    Attributes
    ----------
    law_has_terminal : bool
        DITSMC and ADITSMC; False for DSMC.
    amplitude_pure : float or None
        a0 = (lambda2 w / (2 lambda1))^(1/(1-alpha)), sigma-units.
    amplitude : float
        The amplitude the law settles to: with DITSMC's switching the root of 2a - g a^alpha =
        beta; ADITSMC a0 (its J term decays s geometrically, so Delta s -> 0); DSMC the switching
        2-cycle's half peak-to-peak beta/2 (sigma alternates between p and p - beta).
    weight : float
        Integral weight w.
    gain_at_cycle : float or None
        Incremental target gain G_c on the cycle.
    above_band : bool
        Whether the cycle is larger than kappa (the disturbance keeps sigma away from a smaller one).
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
    input_amplitude : float
        Amplitude of the (-1)^k target input, sigma-units: (1 + G) a for the terminal cycle,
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
        Whether the linear part stays inside the unit circle with the plant linearized at the
        chattering velocity qd_r +- velocity (all sign patterns); None when the chatter is
        negligible or unbounded.
    """

    input_amplitude: float
    velocity: np.ndarray
    torque: np.ndarray
    t_worst: float
    resonant: bool
    robust: bool | None


@dataclass(frozen=True)
class DesignCheck:
    """What :func:`check_design` found.

    Attributes
    ----------
    verdict : {"stable", "marginal", "unstable"}
        See the module docstring for the rules.
    reasons : list of str
        Why, one sentence each: the reasons for an unstable verdict first, then those for
        marginal, then remarks (sliding modes, void bound, chatter).
    design : dict
        The controller's settings (``describe()``), its S, integral weight and beta_eff.
    settings : dict
        Plant, reference, disturbance, horizon, points and tolerances of the check.
    closed_loop : LoopReport
        Part (a), the linear part.
    zero_dynamics : ZeroDynamicsReport
        Part (a), zeros of the sliding variable.
    delay_margin : DelayMarginReport
        Part (b).
    quasi_sliding : QuasiSlidingReport
        Part (c).
    cycle : CycleReport
        Part (d), the 2-cycle and the loop about it.
    chatter : ChatterReport
        Part (d), the chatter the cycle forces.
    """

    verdict: str
    reasons: list[str]
    design: dict[str, Any]
    settings: dict[str, Any]
    closed_loop: LoopReport
    zero_dynamics: ZeroDynamicsReport
    delay_margin: DelayMarginReport
    quasi_sliding: QuasiSlidingReport
    cycle: CycleReport
    chatter: ChatterReport

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    # ------------------------------------------------------------------ output
    def as_dict(self, *, profile: bool = False) -> dict[str, Any]:
        """Plain, JSON-serialisable values (complex numbers as ``[re, im]``).

        Parameters
        ----------
        profile : bool
            Also include the per-time arrays (t, spectral radii, margins).
        """
        cl = self.closed_loop
        out: dict[str, Any] = {
            "verdict": self.verdict,
            "reasons": list(self.reasons),
            "design": _plain(self.design),
            "settings": _plain(self.settings),
            "closed_loop": _loop_dict(cl, profile),
            "zero_dynamics": {
                "expected": self.zero_dynamics.expected,
                "zeros_start": _cplx(self.zero_dynamics.zeros_start),
                "zeros_worst": _cplx(self.zero_dynamics.zeros_worst),
                "max_modulus": self.zero_dynamics.max_modulus,
                "t_worst": self.zero_dynamics.t_worst,
                "on_or_outside": self.zero_dynamics.on_or_outside,
            },
            "delay_margin": {
                "max_discrete": self.delay_margin.max_discrete,
                "max_inertia": self.delay_margin.max_inertia,
                "t_worst": self.delay_margin.t_worst,
                "q_worst": self.delay_margin.q_worst.tolist(),
                "growth": self.delay_margin.growth,
            },
            "quasi_sliding": {
                "kappa": self.quasi_sliding.kappa,
                "kappa_noise": self.quasi_sliding.kappa_noise,
                "kappa_model": self.quasi_sliding.kappa_model,
                "kappa_load": self.quasi_sliding.kappa_load,
                "quantile": self.quasi_sliding.quantile,
                "beta": self.quasi_sliding.beta,
                "band": self.quasi_sliding.band,
                "s0": self.quasi_sliding.s0.tolist(),
                "r_hat": [None if not np.isfinite(r) else float(r) for r in self.quasi_sliding.r_hat],
                "steps": self.quasi_sliding.steps,
                "void": self.quasi_sliding.void,
                "note": self.quasi_sliding.note,
            },
            "two_cycle": {
                "law_has_terminal": self.cycle.law_has_terminal,
                "amplitude_pure": self.cycle.amplitude_pure,
                "amplitude": self.cycle.amplitude,
                "weight": self.cycle.weight,
                "gain_at_cycle": self.cycle.gain_at_cycle,
                "above_band": self.cycle.above_band,
                "loop": None if self.cycle.loop is None else _loop_dict(self.cycle.loop, profile),
            },
            "chatter": {
                "input_amplitude": self.chatter.input_amplitude,
                "velocity": _floats(self.chatter.velocity),
                "torque": _floats(self.chatter.torque),
                "t_worst": self.chatter.t_worst,
                "resonant": self.chatter.resonant,
                "robust": self.chatter.robust,
            },
        }
        if profile:
            out["delay_margin"]["t"] = self.delay_margin.t.tolist()
            out["delay_margin"]["discrete"] = self.delay_margin.discrete.tolist()
            out["delay_margin"]["inertia"] = self.delay_margin.inertia.tolist()
        return out

    def format(self) -> str:
        """The report as terminal text."""
        d, st = self.design, self.settings
        cl, zd, dm, qs, cy, ch = (
            self.closed_loop, self.zero_dynamics, self.delay_margin, self.quasi_sliding,
            self.cycle, self.chatter,
        )
        u = "rad" if d["formulation"] == "literal" else "rad/s"
        lin = d["linearization"]
        lin_txt = (
            f"fixed at q* = {_vec(d['q_op'])} rad" if lin == "fixed" else "re-linearized at q_r(k) each step"
        )
        lines = [
            f"{d['controller']} ({d['formulation']}; S = {d['S_text']}; model {lin_txt})",
            f"  plant: {st['plant_text']}; reference: {st['reference']} over 0-{st['duration']:g} s "
            f"({st['n_points']} points); disturbance: {st['disturbance_text']}",
            f"Verdict: {self.verdict.upper()}",
        ]
        lines += [f"  - {r}" for r in self.reasons]
        lines.append(f"(a) closed loop, linear part (lambda2 terms and switching removed, target gain G = {cl.gain:.6g}):")
        lines.append(
            f"    max |lambda| = {cl.max_radius:.6g} (all modes), {cl.max_critical:.6g} with the sliding-variable "
            f"modes excepted; worst at t = {cl.t_worst:.2f} s, q_r = {_vec(cl.q_worst)} rad"
            + (f"; first > 1 + tol at t = {cl.first_outside:.2f} s" if cl.first_outside is not None else "")
        )
        lines.append(f"    eigenvalues there: {_eigs(cl.eigenvalues_worst)}")
        lines.append(f"    sliding-variable modes there (n nearest G): {_eigs(cl.sliding_modes_worst)}")
        if cl.growth > 0:
            lines.append(
                f"    frozen-time growth over {cl.growth_window[0]:.2f}-{cl.growth_window[1]:.2f} s: x{_exp(cl.growth)}"
            )
        exp_txt = "" if zd.expected is None else f" (expected {zd.expected:.6g})"
        lines.append(
            f"    zero dynamics of sigma: zeros at t = 0 {_eigs(zd.zeros_start)}{exp_txt}; max |z| = "
            f"{zd.max_modulus:.6g} at t = {zd.t_worst:.2f} s" + ("  <- on/outside the unit circle" if zd.on_or_outside else "")
        )
        lines.append(
            f"(b) delay-estimation margin rho(I - (S B_model)^-1 S B_plant): max {dm.max_discrete:.4g} at "
            f"t = {dm.t_worst:.2f} s, q_r = {_vec(dm.q_worst)} rad; inertia form rho(I - Mbar M(q)^-1): "
            f"max {dm.max_inertia:.4g} (stable below 1)"
        )
        beta_txt = "beta_hat = (Ts/zeta)|s|" if qs.beta is None else f"beta = {qs.beta:.3g}"
        lines.append(
            f"(c) quasi-sliding band: kappa = {qs.kappa:.3g} {u} (noise {qs.kappa_noise:.3g} at the "
            f"{100 * qs.quantile:g}% quantile, model {qs.kappa_model:.3g}, load {qs.kappa_load:.3g}); "
            f"{beta_txt}; band = {qs.band:.3g} {u}"
        )
        steps = "void (beta <= kappa)" if qs.void else f"{qs.steps} steps"
        lines.append(f"    reaching bound (eq. 42-43, s_i(0)^2): s(0) = {_vec(qs.s0, '.3g')}; {steps}. {qs.note}")
        if cy.law_has_terminal:
            lines.append(
                f"(d) terminal 2-cycle: a0 = (lambda2 w/(2 lambda1))^(1/(1-alpha)) = {cy.amplitude_pure:.4g} {u} "
                f"(w = {cy.weight:g}); with the law's switching/adaptation the cycle is +-{cy.amplitude:.4g} {u}; "
                f"incremental gain there G_c = {cy.gain_at_cycle:.4g}"
            )
            if cy.loop is not None:
                lines.append(
                    f"    loop about the cycle: max |lambda| = {cy.loop.max_radius:.6g} at t = {cy.loop.t_worst:.2f} s"
                    + (f" (growth x{_exp(cy.loop.growth)})" if cy.loop.growth > 0 else "")
                )
            else:
                lines.append(f"    the cycle lies inside the disturbance band (kappa = {qs.kappa:.3g}): not reached")
        else:
            lines.append(f"(d) no terminal term; the switching 2-cycle has amplitude {cy.amplitude:.4g} {u}")
        rob = {None: "", True: "; the loop stays stable at that velocity", False: "; the loop is NOT stable at that velocity"}[ch.robust]
        lines.append(
            f"    forced (-1)^k chatter (input {ch.input_amplitude:.3g} {u}): velocity {_vec(ch.velocity, '.3g')} rad/s, "
            f"torque {_vec(ch.torque, '.3g')} N*m" + (" -- resonant (mode at z = -1)" if ch.resonant else "") + rob
        )
        return "\n".join(lines)


# ====================================================================== the check
def check_design(
    controller: SlidingModeController,
    reference: Reference,
    *,
    plant: Arm | None = None,
    disturbance: Disturbance | None = None,
    duration: float = 500.0,
    n_points: int = 501,
    x0: np.ndarray | None = None,
    tol: float = 1e-3,
    growth_limit: float = 1e6,
    kappa_quantile: float = 0.999,
) -> DesignCheck:
    """Predict whether ``controller`` stays internally stable on ``plant`` along ``reference``.

    Parameters
    ----------
    controller : DSMC, DITSMC or ADITSMC
        Any built design (any gains, formulation, S, model, linearization).
    reference : Reference
        Sampled at k Ts like :func:`ditsmc.simulate` does, k = 0..round(duration/Ts).
    plant : Arm, optional
        The arm being controlled (default: the controller's model arm, no mismatch).  Its ZOH
        model at x_r(k), with gravity, Coriolis terms and the feed-forward torque, is the plant
        of the linear analysis.
    disturbance : Disturbance, optional
        Sets kappa (part (c)); no effect on the eigenvalues.
    duration : float
        Horizon in s (default 500, as :func:`ditsmc.simulate`).
    n_points : int
        Reference points checked, evenly spaced over the horizon (>= 2).
    x0 : array_like, shape (2n,), optional
        Initial state for s(0) (default [q_r(0), 0], as the simulator).
    tol : float
        A mode with | |lambda| - 1 | <= tol is "on the unit circle" (default 1e-3 per sample: an
        e-folding time of 1/tol samples, 10 s at Ts = 10 ms).
    growth_limit : float
        A loop is called unstable when its frozen-time amplification over some stretch of the
        horizon exceeds this factor (default 1e6: from noise level to divergence); briefer
        excursions outside the unit circle make the design marginal.
    kappa_quantile : float
        Two-sided Gaussian quantile for kappa_noise (default 0.999).

    Returns
    -------
    DesignCheck

    Raises
    ------
    ValueError
        Naming the argument: a controller that is not DSMC, DITSMC or ADITSMC, a reference or
        plant with the wrong number of joints, bad numbers.
    """
    law = _law(controller)
    n = controller.n_joints
    Ts = controller.Ts
    if plant is None:
        plant = controller.model.arm
    if not isinstance(plant, Arm):
        raise ValueError(f"plant must be an Arm (e.g. TwoLinkArm), got {type(plant).__name__}")
    if plant.n_joints != n:
        raise ValueError(f"plant has {plant.n_joints} joints, the controller {n}")
    if not callable(reference) or getattr(reference, "n_joints", None) != n:
        raise ValueError(f"reference must be a Reference with n_joints = {n}, got {reference!r}")
    disturbance = Disturbance() if disturbance is None else disturbance
    if not isinstance(disturbance, Disturbance):
        raise ValueError(f"disturbance must be a Disturbance, got {type(disturbance).__name__}")
    duration = positive_float("duration", duration)
    N = int(round(duration / Ts))
    if N < 1:
        raise ValueError(f"duration={duration} s is shorter than one sample (Ts={Ts} s)")
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 2:
        raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")
    tol = positive_float("tol", tol)
    if tol >= 0.5:
        raise ValueError(f"tol must be < 0.5, got {tol}")
    growth_limit = positive_float("growth_limit", growth_limit)
    if growth_limit <= 1:
        raise ValueError(f"growth_limit must be > 1, got {growth_limit}")
    kappa_quantile = positive_float("kappa_quantile", kappa_quantile)
    if not 0 < kappa_quantile < 1:
        raise ValueError(f"kappa_quantile must lie in (0, 1), got {kappa_quantile}")

    # ---------------------------------------------------------------- the reference, sampled
    ks = np.unique(np.round(np.linspace(0, N, int(n_points))).astype(int))
    t = ks * Ts
    weights = _step_weights(ks)
    qr, qdr, qddr = _reference_derivatives(reference, Ts, ks, N)
    if x0 is None:
        x0 = np.concatenate([qr[0], np.zeros(n)])
    else:
        x0 = vector("x0", x0, 2 * n)

    # ---------------------------------------------------------------- models
    S = np.asarray(controller.S, dtype=float)
    u_ff = np.stack([_feedforward(plant, qr[j], qdr[j], qddr[j]) for j in range(len(ks))])
    A_p, B_p = _plant_zoh(plant, qr, qdr, u_ff, Ts)
    A_c, B_c = _controller_models(controller, qr)
    G = linear_part_gain(controller)

    # ---------------------------------------------------------------- (a) linear part
    phi = closed_loop_matrix(S, A_p, B_p, A_c, B_c, G)
    loop = _loop_report("linear part", phi, G, n, t, qr, weights, tol, exempt_sliding=True)
    zd = _zero_report(controller, S, A_p, B_p, t, tol)

    # ---------------------------------------------------------------- (b) delay margin
    dm = _margin_report(controller, plant, S, B_p, B_c, qr, t, weights)

    # ---------------------------------------------------------------- (c) band, reaching
    qs = _quasi_sliding(
        controller, law, plant, disturbance, S, A_c, B_p, G, reference, Ts, ks, N, x0, qr, qdr,
        kappa_quantile,
    )

    # ---------------------------------------------------------------- (d) 2-cycle, chatter
    cy = _cycle_report(controller, law, qs, S, A_p, B_p, A_c, B_c, n, t, qr, weights, tol)
    ch = _chatter_report(
        controller, law, cy, G, phi, S, plant, B_p, A_c, B_c, qr, qdr, u_ff, t, weights, tol, n, Ts,
    )

    # ---------------------------------------------------------------- (e) verdict
    verdict, reasons = _verdict(loop, zd, dm, qs, cy, ch, tol, growth_limit)
    design = dict(controller.describe())
    design["S"] = S.tolist()
    design["S_text"] = _S_text(controller, S)
    design["integral_weight"] = getattr(controller, "integral_weight", None)
    design["beta_eff"] = getattr(controller, "beta_eff", None)
    settings = {
        "plant": _arm_dict(plant),
        "plant_text": _plant_text(plant, controller.model.arm),
        "reference": getattr(reference, "name", type(reference).__name__),
        "disturbance": disturbance.describe(),
        "disturbance_text": _disturbance_text(disturbance),
        "duration": duration,
        "n_points": int(len(ks)),
        "tol": tol,
        "growth_limit": growth_limit,
        "x0": x0.tolist(),
    }
    return DesignCheck(
        verdict=verdict, reasons=reasons, design=design, settings=settings, closed_loop=loop,
        zero_dynamics=zd, delay_margin=dm, quasi_sliding=qs, cycle=cy, chatter=ch,
    )


# ====================================================================== pieces of the check
def _law(controller: Any) -> str:
    for cls in (ADITSMC, DITSMC, DSMC):
        if isinstance(controller, cls):
            return cls.__name__
    raise ValueError(
        "controller must be a DSMC, DITSMC or ADITSMC instance (the laws whose linear part the "
        f"checker knows), got {type(controller).__name__}"
    )


def _step_weights(ks: np.ndarray) -> np.ndarray:
    """Samples each checked point stands for (half the gap to each neighbour)."""
    if len(ks) == 1:
        return np.ones(1)
    edges = np.concatenate([[ks[0]], 0.5 * (ks[1:] + ks[:-1]), [ks[-1]]])
    w = np.diff(edges)
    return np.maximum(w, 1.0)


def _reference_derivatives(reference: Reference, Ts: float, ks: np.ndarray, N: int):
    """q_r, qd_r at k Ts and qdd_r by central differences of qd_r over k +- 1 (one-sided at the
    ends), all at sample times within [0, N Ts] as the simulator samples them."""
    lo = np.maximum(ks - 1, 0)
    hi = np.minimum(ks + 1, N)
    q, qd = (np.asarray(a, float) for a in reference(ks * Ts))
    _, qd_hi = reference(hi * Ts)
    _, qd_lo = reference(lo * Ts)
    qdd = (np.asarray(qd_hi, float) - np.asarray(qd_lo, float)) / ((hi - lo)[:, None] * Ts)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
        raise ValueError("reference is not finite on the horizon")
    return q, qd, qdd


def _feedforward(plant: Arm, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """u_ff = M(q) qdd + C(q, qd) qd + G(q): the torque that moves the plant along the reference
    (eq. 1 with d = 0), N*m."""
    return plant.mass_matrix(q) @ qdd + plant.coriolis_matrix(q, qd) @ qd + plant.gravity(q)


def _plant_zoh(plant: Arm, q: np.ndarray, qd: np.ndarray, u: np.ndarray, Ts: float):
    """The plant's Jacobian (eq. 3-4, with gravity) at each (x_r, u_ff), sampled by an exact
    ZOH (eq. 7) -- batched augmented matrix exponentials."""
    jac = [plant.dynamics_jacobian(np.concatenate([qj, qdj]), uj, include_gravity=True)
           for qj, qdj, uj in zip(q, qd, u)]
    return zoh(np.stack([a for a, _ in jac]), np.stack([b for _, b in jac]), Ts)


def _controller_models(controller: SlidingModeController, q: np.ndarray):
    """The A, B the controller uses at each reference point (its ``_model_at`` rule)."""
    if controller.linearization == "fixed":
        A, B = controller.model.A, controller.model.B
        return np.broadcast_to(A, (len(q),) + A.shape), np.broadcast_to(B, (len(q),) + B.shape)
    models = [controller.model.at(qj) for qj in q]
    return np.stack([m.A for m in models]), np.stack([m.B for m in models])


def _max_window(logs: np.ndarray) -> tuple[float, int, int]:
    """Kadane: the largest sum of a contiguous run of ``logs`` (0 if all <= 0) and its ends."""
    best, best_i, best_j = 0.0, 0, -1
    cur, start = 0.0, 0
    for j, v in enumerate(logs):
        if cur <= 0.0:
            cur, start = v, j
        else:
            cur += v
        if cur > best:
            best, best_i, best_j = cur, start, j
    return best, best_i, best_j


def _growth(radius: np.ndarray, weights: np.ndarray, t: np.ndarray) -> tuple[float, tuple[float, float]]:
    """Largest frozen-time amplification (natural log) over a stretch, and the stretch in s.

    Radii within 1e-9 of 1 (a mode at exactly 1 plus rounding) count as 1."""
    r = np.where(np.abs(radius - 1.0) <= 1e-9, 1.0, np.maximum(radius, 1e-300))
    logs = weights * np.log(r)
    g, i, j = _max_window(logs)
    if j < i:
        return 0.0, (float(t[0]), float(t[0]))
    pos = np.nonzero(logs[i : j + 1] > 0)[0]
    return float(g), (float(t[i + pos[0]]), float(t[i + pos[-1]]))


def _loop_report(name, phi, gain, n, t, qr, weights, tol, *, exempt_sliding) -> LoopReport:
    ev = np.linalg.eigvals(phi)
    radius = np.abs(ev).max(axis=1)
    if exempt_sliding:
        order = np.argsort(np.abs(ev - gain), axis=1)
        sliding = np.take_along_axis(ev, order[:, :n], axis=1)
        rest = np.take_along_axis(ev, order[:, n:], axis=1)
        critical = np.abs(rest).max(axis=1)
    else:
        sliding = np.zeros((len(t), 0), dtype=complex)
        critical = radius
    # the worst point: the largest radius if any mode is outside, else the largest critical one
    j = int(np.argmax(radius)) if radius.max() > 1 + tol else int(np.argmax(critical))
    outside = np.nonzero(radius > 1 + tol)[0]
    growth, window = _growth(radius, weights, t)
    return LoopReport(
        name=name, gain=float(gain), t=t, spectral_radius=radius, critical_radius=critical,
        eigenvalues_start=_sort_eigs(ev[0]), eigenvalues_worst=_sort_eigs(ev[j]),
        sliding_modes_worst=_sort_eigs(sliding[j]), t_worst=float(t[j]), q_worst=qr[j].copy(),
        growth=growth, growth_window=window,
        first_outside=None if len(outside) == 0 else float(t[outside[0]]),
    )


def sliding_zeros(S: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Invariant zeros of the sliding variable sigma = S x through x(k+1) = A x + B u (eq. 7).

    With S B invertible, sigma = 0 forces u = -(S B)^-1 S A x and x(k+1) = (I - B (S B)^-1 S)
    A x, a map of ker S into itself; its eigenvalues on ker S are the zeros.

    Parameters
    ----------
    S : ndarray, shape (n, 2n)
    A : ndarray, shape (..., 2n, 2n)
    B : ndarray, shape (..., 2n, n)
        A stack of models (leading dimensions) gives a stack of zeros.

    Returns
    -------
    ndarray, shape (..., n), complex
    """
    n = S.shape[0]
    _, _, vt = np.linalg.svd(S)
    Nk = vt[n:].T  # orthonormal basis of ker S, (2n, n)
    Z = A - B @ np.linalg.solve(S @ B, S @ A)
    return np.linalg.eigvals(Nk.T @ Z @ Nk)


def _zero_report(controller, S, A_p, B_p, t, tol) -> ZeroDynamicsReport:
    """The zeros of sigma (:func:`sliding_zeros`) along the reference, the worst flagged."""
    n, n2 = S.shape
    zeros = sliding_zeros(S, A_p, B_p)
    mod = np.abs(zeros).max(axis=1)
    j = int(np.argmax(mod))
    expected = None
    eye = np.eye(n)
    if controller.formulation == "literal" and np.allclose(S, np.hstack([eye, 0 * eye])):
        expected = -1.0
    elif controller.c is not None and np.allclose(S, np.hstack([controller.c * eye, eye])):
        ct = controller.c * controller.Ts
        expected = (1 - ct / 2) / (1 + ct / 2)
    return ZeroDynamicsReport(
        expected=expected, zeros_start=_sort_eigs(zeros[0]), zeros_worst=_sort_eigs(zeros[j]),
        max_modulus=float(mod[j]), t_worst=float(t[j]), on_or_outside=bool(mod[j] >= 1 - tol),
    )


def delay_loop_radius(model_arm: Arm, q_model: np.ndarray, plant: Arm, q_plant: np.ndarray) -> np.ndarray:
    """rho(I - M_model(q_model) M_plant(q_plant)^-1) per sample: the one-step delay estimate's
    loop (eq. 16) is stable only while this stays below 1.

    Parameters
    ----------
    model_arm, plant : Arm
        The controller's model and the simulated arm (the same arm for no mismatch).
    q_model : ndarray, shape (N, n) or (n,)
        Where the model is linearized, rad.
    q_plant : ndarray, shape (N, n)
        The plant's joint angles, rad.

    Returns
    -------
    ndarray, shape (N,)
    """
    q_plant = np.atleast_2d(np.asarray(q_plant, dtype=float))
    q_model = np.broadcast_to(np.asarray(q_model, dtype=float), q_plant.shape)
    n = q_plant.shape[1]
    loop = np.eye(n) - _mass_stack(model_arm, q_model) @ np.linalg.inv(_mass_stack(plant, q_plant))
    return np.max(np.abs(np.linalg.eigvals(loop)), axis=1)


def _mass_stack(arm: Arm, q: np.ndarray) -> np.ndarray:
    """M(q) for each row of q: in one call for TwoLinkArm's own mass_matrix (it takes stacks),
    one configuration at a time for any other arm (the Arm protocol takes one)."""
    if is_stock_two_link(arm):
        return arm.mass_matrix(q)
    return np.stack([arm.mass_matrix(qj) for qj in q])


def _margin_report(controller, plant, S, B_p, B_c, qr, t, weights) -> DelayMarginReport:
    n = S.shape[0]
    P = np.linalg.solve(S @ B_c, S @ B_p)
    disc = np.abs(np.linalg.eigvals(np.eye(n) - P)).max(axis=1)
    model_arm = controller.model.arm
    if controller.linearization == "fixed":
        q_bar = np.broadcast_to(controller.model.x_op[:n], qr.shape)
    else:
        q_bar = qr
    inertia = delay_loop_radius(model_arm, q_bar, plant, qr)
    j = int(np.argmax(disc))
    growth, _ = _growth(disc, weights, t)
    return DelayMarginReport(
        t=t, discrete=disc, inertia=inertia, max_discrete=float(disc.max()),
        max_inertia=float(inertia.max()), t_worst=float(t[j]), q_worst=qr[j].copy(), growth=growth,
    )


def _quasi_sliding(
    controller, law, plant, disturbance, S, A_c, B_p, G, reference, Ts, ks, N, x0, qr, qdr, quantile,
) -> QuasiSlidingReport:
    n = S.shape[0]
    from scipy.special import ndtri  # the standard normal quantile

    z = float(ndtri(0.5 + quantile / 2))

    def per_joint(name: str) -> np.ndarray:
        v = np.asarray(getattr(disturbance, name), dtype=float)
        return np.full(n, float(v)) if v.ndim == 0 else v

    sd_d = per_joint("torque_noise_std")
    sd_n = np.concatenate([per_joint("position_noise_std"), per_joint("velocity_noise_std")])
    SBp = S @ B_p  # (N, n, n)
    var = 2.0 * np.einsum("kij,j->ki", SBp**2, sd_d**2)
    if sd_n.any():
        SA = S @ A_c
        M1 = SA + (1.0 - G) * S  # S (A_c + (1 - G) I)
        var = var + np.einsum("kij,j->ki", M1**2, sd_n**2) + np.einsum("kij,j->ki", SA**2, sd_n**2)
    kappa_noise = z * float(np.sqrt(var).max())

    # deterministic model error along the reference
    kappa_model = _kappa_model(controller, plant, S, reference, Ts, ks, N)

    load = np.asarray(disturbance.load, dtype=float)
    load = np.full(n, float(load)) if load.ndim == 0 else load
    kappa_load = float(np.abs(SBp @ load).max()) if load.any() else 0.0
    kappa = kappa_noise + kappa_model + kappa_load

    lam1 = getattr(controller, "lambda1", 1.0)
    sigma0 = S @ (x0 - np.concatenate([qr[0], qdr[0]]))
    s0 = lam1 * sigma0
    if law == "ADITSMC":
        rate = lam1 * Ts / controller.zeta
        contraction = abs(1.0 - rate)  # s(k+1) = (1 - lambda1 Ts/zeta) s(k) + lambda1 F(k)
        band = controller.zeta * kappa / (lam1 * Ts)
        band_s = lam1 * band
        if contraction < 1.0:
            above = np.abs(s0) > band_s
            ratio = np.where(above, np.abs(s0) / max(band_s, 1e-300), 1.0)
            r_hat = np.log(ratio) / -np.log(contraction) if contraction > 0 else np.where(above, 1.0, 0.0)
            steps = int(np.ceil(r_hat.max()))
            how = f"the reaching is geometric, |s| shrinking by |1 - lambda1 Ts/zeta| = {contraction:.6g} per step, not eq. 43"
        else:
            r_hat = np.full(n, np.nan)
            steps = None
            how = (f"|1 - lambda1 Ts/zeta| = {contraction:.4g} >= 1: the J term overshoots and s grows; "
                   "there is no reaching")
        note = (
            f"ADITSMC's beta_hat = (Ts/zeta)|s| exceeds kappa only while |sigma| > zeta kappa/(lambda1 Ts) "
            f"= {band:.3g}; Theorem 1's beta > kappa (eq. 56) cannot hold down to a band of O(Ts^2), "
            f"and {how}."
        )
        return QuasiSlidingReport(
            kappa=kappa, kappa_noise=kappa_noise, kappa_model=kappa_model, kappa_load=kappa_load,
            quantile=quantile, beta=None, band=band, s0=s0, r_hat=r_hat, steps=steps, void=steps is None,
            note=note,
        )
    beta = float(controller.beta_eff)
    band = kappa + beta
    void = beta <= kappa
    if void:
        r_hat = np.full(n, np.nan)
        steps = None
        note = (
            f"beta = {beta:.3g} <= kappa = {kappa:.3g}: eq. 32 (kappa - beta < 0) fails, so Theorem 1 "
            "gives neither the band nor the step count; the switching term is weaker than the "
            "disturbance it is meant to dominate."
        )
    else:
        ks_, bs_ = lam1 * kappa, lam1 * beta
        r_hat = (s0**2 - (ks_ + bs_) ** 2) / (bs_**2 - ks_**2)
        steps = max(int(np.floor(r_hat.max())) + 1, 0)
        note = "s(0) already lies in the band." if steps == 0 else (
            "Eq. 42 as corrected: (s_i(0)^2 - (kappa+beta)^2)/(beta^2 - kappa^2)."
        )
    return QuasiSlidingReport(
        kappa=kappa, kappa_noise=kappa_noise, kappa_model=kappa_model, kappa_load=kappa_load,
        quantile=quantile, beta=beta, band=band, s0=s0, r_hat=r_hat, steps=steps, void=void,
        note=note,
    )


def _kappa_model(controller, plant, S, reference, Ts, ks, N) -> float:
    """max_k |S (D_nom(k) - D_nom(k-1))| along the reference (see :class:`QuasiSlidingReport`)."""
    n = S.shape[0]
    kk = np.clip(ks, 1, N - 1) if N >= 2 else np.zeros_like(ks)
    if N < 2:
        return 0.0
    step = make_sample_map(plant, Ts)
    idx = np.unique(np.concatenate([kk - 1, kk, kk + 1]))
    q, qd = (np.asarray(a, float) for a in reference(idx * Ts))
    pos = {k: i for i, k in enumerate(idx)}

    def d_nom(k: int) -> np.ndarray:
        i, i1 = pos[k], pos[k + 1]
        xr, xr1 = np.concatenate([q[i], qd[i]]), np.concatenate([q[i1], qd[i1]])
        qm, qdm = 0.5 * (q[i] + q[i1]), 0.5 * (qd[i] + qd[i1])
        u = _feedforward(plant, qm, qdm, (qd[i1] - qd[i]) / Ts)
        A, B = _controller_models(controller, q[i][None, :])
        return step(xr, u) - A[0] @ xr - B[0] @ u

    worst = 0.0
    for k in np.unique(kk):
        F = S @ (d_nom(int(k)) - d_nom(int(k) - 1))
        worst = max(worst, float(np.abs(F).max()))
    return worst


def _cycle_report(controller, law, qs, S, A_p, B_p, A_c, B_c, n, t, qr, weights, tol) -> CycleReport:
    if law == "DSMC":
        return CycleReport(
            law_has_terminal=False, amplitude_pure=None, amplitude=0.5 * float(controller.beta_eff),
            weight=0.0, gain_at_cycle=None, above_band=False, loop=None,
        )
    lam1, lam2, alpha, w = controller.lambda1, controller.lambda2, controller.alpha, controller.integral_weight
    g = lam2 * w / lam1
    a0 = two_cycle_amplitude(lam1, lam2, alpha, w)
    G = linear_part_gain(controller)
    if law == "DITSMC":
        beta = float(controller.beta_eff)
        a = two_cycle_amplitude(lam1, lam2, alpha, w, beta)
    else:
        a = a0
    gc = G - alpha * g * a ** (alpha - 1.0)
    above = a > qs.kappa
    loop = None
    if above:
        phi_c = closed_loop_matrix(S, A_p, B_p, A_c, B_c, gc)
        loop = _loop_report("2-cycle", phi_c, gc, n, t, qr, weights, tol, exempt_sliding=False)
    return CycleReport(
        law_has_terminal=True, amplitude_pure=a0, amplitude=a, weight=w, gain_at_cycle=float(gc),
        above_band=bool(above), loop=loop,
    )


def _chatter_report(
    controller, law, cy, G, phi, S, plant, B_p, A_c, B_c, qr, qdr, u_ff, t, weights, tol, n, Ts,
) -> ChatterReport:
    """Response of the linear part at z = -1 to the reaching law's (-1)^k target input."""
    if law == "DSMC":
        w_in = float(controller.beta_eff)
    else:
        w_in = (1.0 + G) * cy.amplitude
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
    vel = np.abs(X[:, n:n2, :]).sum(axis=2) * w_in  # (m, n)
    tq = np.abs(X[:, 2 * n2 :, :]).sum(axis=2) * w_in
    j = int(np.argmax(vel.max(axis=1)))
    v_max = vel.max(axis=0)
    robust: bool | None = None
    if np.all(np.isfinite(v_max)) and v_max.max() > 0.0 and not resonant:
        robust = True
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * n)).reshape(n, -1).T
        for sg in signs:
            qd_pert = qdr + sg * vel
            A_q, B_q = _plant_zoh(plant, qr, qd_pert, u_ff, Ts)
            phi_q = closed_loop_matrix(S, A_q, B_q, A_c, B_c, G)
            rep = _loop_report("chatter", phi_q, G, n, t, qr, weights, tol, exempt_sliding=True)
            if rep.max_radius > 1 + tol:
                robust = False
                break
    return ChatterReport(
        input_amplitude=float(w_in), velocity=v_max, torque=tq.max(axis=0), t_worst=float(t[j]),
        resonant=resonant, robust=robust,
    )


def _verdict(loop, zd, dm, qs, cy, ch, tol, growth_limit) -> tuple[str, list[str]]:
    """The rules of the module docstring, each finding as one sentence."""
    unstable: list[str] = []
    marginal: list[str] = []
    notes: list[str] = []
    lg = math.log(growth_limit)
    # (a) linear part
    if loop.max_radius > 1 + tol:
        txt = (
            f"the sampled closed loop (linear part) has a mode outside the unit circle, |lambda| = "
            f"{loop.max_radius:.4g} at t = {loop.t_worst:.2f} s (q_r = {_vec(loop.q_worst)} rad), "
            f"first at t = {loop.first_outside:.2f} s"
        )
        if loop.growth >= lg:
            unstable.append(f"{_cap(txt)}; a perturbation grows by x{_exp(loop.growth)} over "
                            f"{loop.growth_window[0]:.2f}-{loop.growth_window[1]:.2f} s.")
        else:
            marginal.append(f"{_cap(txt)}, but {_brief(loop.growth, loop.spectral_radius, tol, growth_limit)}.")
    elif loop.max_critical >= 1 - tol:
        marginal.append(
            f"A closed-loop mode sits on the unit circle (|lambda| = {loop.max_critical:.6g}, within tol = {tol:g}) "
            f"at t = {loop.t_worst:.2f} s: eigenvalues {_eigs(loop.eigenvalues_worst)}."
        )
    else:
        notes.append(
            f"The linear part is inside the unit circle along the whole reference (max |lambda| = "
            f"{loop.max_critical:.4g} with the sliding-variable modes at G = {loop.gain:.6g} excepted)."
        )
    if abs(loop.gain - 1.0) <= tol:
        notes.append(
            f"The {len(loop.sliding_modes_worst)} sliding-variable modes sit at z = {loop.gain:.6g}: the "
            "equivalent control holds s (Delta s = 0, eq. 13), and s converges only through the "
            "reaching law (parts (c), (d))."
        )
    # zero dynamics
    if zd.on_or_outside:
        if zd.expected == -1.0:
            marginal.append(
                f"The sliding variable e = q - q_r has the ZOH sampling zero at -1 (|z| up to "
                f"{zd.max_modulus:.6g}): the one-step-ahead law cancels it, which leaves an undamped "
                "(-1)^k mode in velocity and torque that sigma does not see; sigma -> 0 does not make "
                "x -> x_r, and any inertia mismatch moves that mode."
            )
        else:
            marginal.append(
                f"The sliding variable's zero dynamics has a zero with |z| = {zd.max_modulus:.6g}, on or "
                "outside the unit circle: sigma -> 0 does not make x -> x_r."
            )
    # (b) delay margin
    if dm.max_discrete >= 1.0:
        txt = (f"The delay estimate's loop is unstable where rho(I - (S B_model)^-1 S B_plant) = "
               f"{dm.max_discrete:.4g} >= 1 (t = {dm.t_worst:.2f} s, q_r = {_vec(dm.q_worst)} rad; "
               f"inertia form {dm.max_inertia:.4g})")
        if dm.growth >= lg:
            unstable.append(txt + ".")
        else:
            marginal.append(txt + f", but {_brief(dm.growth, dm.discrete, 0.0, growth_limit)}.")
    elif dm.max_discrete >= 1.0 - 10 * tol:
        marginal.append(f"The delay-estimation margin is close to 1 (max {dm.max_discrete:.4g}).")
    # (d) cycle
    if cy.loop is not None:
        cl = cy.loop
        if cl.max_radius > 1 + tol:
            txt = (f"about the terminal term's 2-cycle (+-{cy.amplitude:.3g}, incremental gain "
                   f"G_c = {cy.gain_at_cycle:.3g}) the loop has |lambda| = {cl.max_radius:.4g} at "
                   f"t = {cl.t_worst:.2f} s: the cycle is not a stable operating point and the chatter grows")
            if cl.growth >= lg:
                unstable.append(_cap(txt) + ".")
            else:
                marginal.append(_cap(txt) + f", but {_brief(cl.growth, cl.spectral_radius, tol, growth_limit)}.")
        elif cl.max_radius >= 1 - tol:
            marginal.append(f"About the terminal 2-cycle a mode sits on the unit circle (|lambda| = {cl.max_radius:.6g}).")
    elif cy.law_has_terminal:
        notes.append(
            f"The terminal 2-cycle (+-{cy.amplitude:.3g}) lies inside the disturbance band (kappa = "
            f"{qs.kappa:.3g}), so it is not reached."
        )
    # chatter
    if ch.resonant or not np.all(np.isfinite(ch.velocity)):
        marginal.append(
            f"The reaching law's (-1)^k chatter (input {ch.input_amplitude:.3g}) meets a closed-loop mode "
            "at z = -1: the linear part's response to it is unbounded, so the chatter is limited only by "
            "effects the linear analysis leaves out."
        )
    elif ch.robust is False:
        marginal.append(
            f"The predicted chatter ({_vec(ch.velocity, '.3g')} rad/s, {_vec(ch.torque, '.3g')} N*m) moves "
            "the plant's linearization enough to destabilize the loop: the linear prediction does not "
            "hold at that amplitude."
        )
    if np.all(np.isfinite(ch.torque)) and ch.torque.max() > 1.0:
        notes.append(
            f"The reaching law keeps a (-1)^k chatter of about {_vec(ch.velocity, '.3g')} rad/s in velocity "
            f"and {_vec(ch.torque, '.3g')} N*m in torque (predicted, part (d))."
        )
    # (c) band
    if qs.void:
        notes.append(qs.note)
    if unstable:
        return "unstable", unstable + marginal + notes
    if marginal:
        return "marginal", marginal + notes
    return "stable", notes


def _brief(growth: float, radius: np.ndarray, tol: float, limit: float) -> str:
    """Why a loop outside the unit circle is not called unstable."""
    amp = f"a perturbation grows only x{_exp(growth)} (< {limit:g})"
    if radius[-1] > 1 + tol:
        return amp + " before the horizon ends with the mode still outside (check a longer horizon)"
    return amp + " before the loop returns inside"


# ====================================================================== formatting helpers
def _sort_eigs(ev: np.ndarray) -> np.ndarray:
    ev = np.asarray(ev)
    return ev[np.lexsort((ev.imag, -np.abs(ev)))]


def _cplx(ev: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in np.asarray(ev, dtype=complex)]


def _floats(a: np.ndarray) -> list[float | None]:
    return [float(v) if np.isfinite(v) else None for v in np.asarray(a, float)]


def _loop_dict(loop: LoopReport, profile: bool) -> dict[str, Any]:
    out = {
        "name": loop.name,
        "gain": loop.gain,
        "max_radius": loop.max_radius,
        "t_worst": loop.t_worst,
        "q_worst": loop.q_worst.tolist(),
        "eigenvalues_start": _cplx(loop.eigenvalues_start),
        "eigenvalues_worst": _cplx(loop.eigenvalues_worst),
        "sliding_modes_worst": _cplx(loop.sliding_modes_worst),
        "growth": loop.growth,
        "growth_window": list(loop.growth_window),
        "first_outside": loop.first_outside,
    }
    if profile:
        out["t"] = loop.t.tolist()
        out["spectral_radius"] = loop.spectral_radius.tolist()
        out["critical_radius"] = loop.critical_radius.tolist()
    return out


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


def _exp(log_growth: float) -> str:
    if log_growth > 700:
        return f"e^{log_growth:.0f}"
    return f"{math.exp(log_growth):.3g}"


def _cap(s: str) -> str:
    return s[:1].upper() + s[1:]


def _vec(v: Any, fmt: str = ".4g") -> str:
    vals = np.asarray(v, float).ravel()
    return "(" + ", ".join(format(0.0 if abs(x) < 1e-12 else float(x), fmt) for x in vals) + ")"


def _eigs(ev: np.ndarray) -> str:
    parts = []
    for z in np.asarray(ev, dtype=complex):
        if abs(z) < 1e-6:
            continue
        parts.append(f"{z.real:.4g}" if abs(z.imag) < 1e-9 else f"{z.real:.4g}{z.imag:+.4g}j")
    zeros = sum(abs(z) < 1e-6 for z in np.asarray(ev))
    if zeros:
        parts.append(f"{zeros} x ~0")
    return "[" + ", ".join(parts) + "]"


def _S_text(controller, S) -> str:
    if controller.formulation == "literal":
        return "[I 0]"
    return f"[c I, I], c = {controller.c:g}/s" if controller.c is not None else np.array2string(S)


def _arm_dict(arm: Arm) -> dict[str, Any]:
    from dataclasses import asdict, is_dataclass

    if is_dataclass(arm):
        return {"type": type(arm).__name__, **{k: v for k, v in asdict(arm).items()}}
    return {"type": type(arm).__name__}


def _plant_text(plant: Arm, model_arm: Arm) -> str:
    if plant == model_arm:
        return f"{type(plant).__name__} (the model's own parameters)"
    d = _arm_dict(plant)
    keys = [k for k in ("v", "q01", "q02", "g1", "g2") if k in d]
    return f"{type(plant).__name__}(" + ", ".join(f"{k}={d[k]:.4g}" for k in keys) + ") -- differs from the model"


def _disturbance_text(dist: Disturbance) -> str:
    d = dist.describe()
    parts = []
    for key, label, unit in (
        ("torque_noise_std", "torque noise std", "N*m"),
        ("position_noise_std", "position noise std", "rad"),
        ("velocity_noise_std", "velocity noise std", "rad/s"),
        ("load", "load", "N*m"),
    ):
        v = np.asarray(d[key], float)
        if v.any():
            parts.append(f"{label} {np.array2string(v, precision=4) if v.ndim else f'{float(v):g}'} {unit}")
    return ", ".join(parts) if parts else "none"


# ====================================================================== command line
#: Exit codes of ``ditsmc check``.
EXIT_STABLE, EXIT_UNSTABLE, EXIT_USAGE, EXIT_MARGINAL = 0, 1, 2, 3
_GAINS = {  # option -> the laws that take it
    "lambda1": ("DITSMC", "ADITSMC"),
    "lambda2": ("DITSMC", "ADITSMC"),
    "alpha": ("DITSMC", "ADITSMC"),
    "zeta": ("ADITSMC",),
    "beta": ("DSMC", "DITSMC"),
    "beta_scaling": ("DSMC", "DITSMC"),
}
_EPILOG = """\
exit status:
  0  every design checked is stable
  1  at least one design is unstable
  3  none is unstable, at least one is marginal
  2  bad arguments

The plant is the paper's arm (eq. 57-60), with --payload KG added on link 2 as a mismatch the
controller does not know.  --q-op applies with --linearization fixed (the literal formulation's
default); the corrected formulation re-linearizes at q_r(k) unless told otherwise.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ditsmc check`` (see ``ditsmc check --help``)."""
    from .paper import CONTROLLERS, PAPER_TORQUE_NOISE_STD

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("--setup", choices=("paper", "complex"), default="paper",
                        help="reference: §4.2's sin/cos ('paper', default) or §4.3's 3 sin + 2 cos ('complex')")
    parser.add_argument("--controller", nargs="+", choices=tuple(CONTROLLERS), default=None,
                        metavar="{ADITSMC,DITSMC,DSMC}", help="laws to check (default: all three)")
    parser.add_argument("--formulation", choices=("corrected", "literal"), default="corrected",
                        help="sliding variable: corrected S = [c I, I] (default) or the paper's literal e = q - q_r")
    parser.add_argument("--lambda1", type=float, help="eq. 11 (Table 1: 0.975)")
    parser.add_argument("--lambda2", type=float, help="eq. 11 (Table 1: 1.135)")
    parser.add_argument("--alpha", type=str, help="eq. 12, a ratio of odd integers such as 17/19 (Table 1)")
    parser.add_argument("--zeta", type=float, help="eq. 19, ADITSMC (Table 1: 100)")
    parser.add_argument("--beta", type=float, help="eq. 18/62, DSMC and DITSMC (Table 1: 0.05)")
    parser.add_argument("--beta-scaling", dest="beta_scaling", choices=("ts2", "none"),
                        help="beta in units of Ts^2 (corrected default) or as printed (literal default)")
    parser.add_argument("--c", type=float, help="corrected sliding variable's position weight, 1/s (default 20)")
    parser.add_argument("--linearization", choices=("reference", "fixed"),
                        help="re-linearize at q_r(k) each step, or keep the model at --q-op "
                             "(default: reference for corrected, fixed for literal)")
    parser.add_argument("--q-op", dest="q_op", nargs=2, type=float, metavar=("Q1", "Q2"),
                        help="linearization point in rad for --linearization fixed (default 0 0)")
    parser.add_argument("--payload", type=float, default=0.0, metavar="KG",
                        help="point mass on link 2 of the plant only (model mismatch), kg (default 0)")
    parser.add_argument("--noise", type=float, default=PAPER_TORQUE_NOISE_STD, metavar="NM",
                        help=f"white torque-noise std, N*m, for kappa (default {PAPER_TORQUE_NOISE_STD}, the calibrated level)")
    parser.add_argument("--duration", type=float, default=500.0, metavar="S", help="horizon, s (default 500)")
    parser.add_argument("--n-points", dest="n_points", type=int, default=501, metavar="N",
                        help="reference points checked (default 501)")
    parser.add_argument("--tol", type=float, default=1e-3, help="unit-circle tolerance (default 1e-3)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.set_defaults(_check_parser=parser)


def run(args: argparse.Namespace) -> int:
    """Run ``ditsmc check``; print the reports; return the exit status (see the epilog)."""
    from .discretize import discretize
    from .model import TwoLinkArm
    from .paper import CONTROLLERS, PAPER_TS
    from .references import reference_by_name

    parser: argparse.ArgumentParser | None = getattr(args, "_check_parser", None)

    def fail(option: str, message: str) -> int:
        text = f"argument --{option.replace('_', '-')}: {message}"
        if parser is not None:
            parser.error(text)  # exits with status 2
        raise ValueError(text)

    names = list(dict.fromkeys(args.controller or CONTROLLERS))
    given = {k: getattr(args, k) for k in _GAINS if getattr(args, k) is not None}
    for key, laws in _GAINS.items():
        if key in given and not set(laws) & set(names):
            return fail(key, f"applies only to {' and '.join(laws)}, not to {', '.join(names)}")
    if args.c is not None and args.formulation == "literal":
        return fail("c", "applies only to --formulation corrected (the literal sliding error is e = q - q_r)")
    linearization = args.linearization or ("fixed" if args.formulation == "literal" else "reference")
    if args.q_op is not None and linearization != "fixed":
        return fail("q_op", "applies only with --linearization fixed (the model is re-linearized at q_r(k))")
    try:
        plant = TwoLinkArm().with_payload(args.payload)
    except ValueError as exc:
        return fail("payload", str(exc))
    try:
        disturbance = Disturbance(torque_noise_std=args.noise)
    except ValueError as exc:
        return fail("noise", str(exc))
    try:
        model = discretize(TwoLinkArm(), PAPER_TS, q_op=args.q_op)
    except ValueError as exc:
        return fail("q_op", str(exc))
    reference = reference_by_name(args.setup)
    checks: list[DesignCheck] = []
    skipped: dict[str, list[str]] = {}
    for name in names:
        kw = {k: v for k, v in given.items() if name in _GAINS[k]}
        skipped[name] = [f"--{k.replace('_', '-')}" for k in given if k not in kw]
        try:
            ctrl = CONTROLLERS[name](
                model, formulation=args.formulation, c=args.c, linearization=linearization, **kw
            )
        except ValueError as exc:
            return fail(_option_in(str(exc), ("lambda1", "lambda2", "alpha", "zeta", "beta_scaling", "beta", "c"), "controller"), str(exc))
        try:
            checks.append(check_design(
                ctrl, reference, plant=plant, disturbance=disturbance, duration=args.duration,
                n_points=args.n_points, tol=args.tol,
            ))
        except ValueError as exc:
            return fail(_option_in(str(exc), ("duration", "n_points", "tol"), "setup"), str(exc))
    verdicts = [c.verdict for c in checks]
    status = (
        EXIT_UNSTABLE if "unstable" in verdicts else EXIT_MARGINAL if "marginal" in verdicts else EXIT_STABLE
    )
    if args.json:
        payload = {
            "setup": args.setup,
            "exit_status": status,
            "checks": [
                {**c.as_dict(), "options_not_applied": skipped[n]} for n, c in zip(names, checks)
            ],
        }
        print(json.dumps(payload, indent=2, allow_nan=False))
    else:
        for n, c in zip(names, checks):
            print(c.format())
            if skipped[n]:
                print(f"  (not applicable to {n}: {', '.join(skipped[n])})")
            print()
        print("summary: " + ", ".join(f"{n} {v}" for n, v in zip(names, verdicts)) + f" -> exit {status}")
    return status


def _option_in(message: str, options: Sequence[str], default: str) -> str:
    """The option a ValueError's message names (messages start with the argument's name)."""
    for opt in options:
        if message.startswith(opt + " ") or message.startswith(opt + "=") or f" {opt} " in message[:40]:
            return opt
    return default
