"""Stage 6 -- the design checker: predict, before a run, whether a design is internally stable.

``check_design(controller, reference, plant=..., disturbance=...)`` returns a
:class:`DesignCheck` (``.verdict``, ``.reasons``, ``.as_dict()``, ``.format()``) with

(a) the eigenvalues of the sampled closed loop linearized along the reference -- the plant's
    zero-order-hold model at x_r(k) (eq. 3-7 with the *plant's* parameters, gravity, Coriolis
    terms, damping and the feed-forward torque, which holds the plant's damping and dry friction
    too: :func:`.sampling._feedforward`), the delay estimate's memory x(k-1), u(k-1) (eq. 16) and
    the controller's linear part -- and the zeros of the sliding variable;
(b) the delay-estimation margin rho(I - (S B_model)^-1 S B_plant) and its inertia form
    rho(I - Mbar M_plant(q)^-1) over the reference;
(c) the quasi-sliding band eps = kappa + beta (eq. 22, 51) and the reaching-step bound of
    eq. 23/43 with eq. 42 corrected to s_i(0)^2, kappa estimated from the disturbance
    and the plant's dry friction reversing (a step seen once by the eq. 16 estimate);
(d) the terminal term's discrete 2-cycle, the loop linearized about it, and the (-1)^k chatter
    it forces in velocity and torque;
(e) the verdict, with its reasons in words;
(f) the tracking offset a weak reaching law leaves (sigma holds the one-sample disturbance the
    delay estimate applies a sample late, and e -> sigma / c), and (b)'s margin along
    q_r + offset: DSMC with c = 0.3 reaches 1 at 35 s and diverges at 48 s (:mod:`.offset`).

``ditsmc check`` (:func:`add_arguments`, :func:`run`) does the same for the paper's setups.

One module per part: :mod:`.sampling` (the reference and the models along it),
:mod:`.closed_loop` (a), :mod:`.sliding_zeros` (a), :mod:`.sliding_hold` (a, the reaching
law's hold on a mode outside), :mod:`.delay_margin` (b),
:mod:`.quasi_sliding` (c), :mod:`.two_cycle` (d), :mod:`.offset` (f), :mod:`.verdict` (e), :mod:`.output` (text and
JSON), :mod:`.design` (:func:`check_design` and :class:`DesignCheck`), :mod:`.cli` (``ditsmc check``).

Per-joint gains
---------------
The laws take every gain scalar or one per joint.  The checker keeps the arm's parts coupled (the
5n-state loop, its eigenvalues, the zeros, the delay margins) with target = diag(G) sigma, and
takes each sliding variable's parts per joint (G_i, the 2-cycle a_i and G_c,i, the band, the
reaching law's restoring gain, the zero (1 - c_i Ts/2)/(1 + c_i Ts/2)); the reasons name the
joint whose channel carries the worst mode.  ``tests/test_check.py`` holds a per-joint design to
the scalar checker run per joint where the channels decouple (a weightless arm at rest) and to
simulations where one joint's gain is unstable.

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
  (rho of (b), along the reference or along the offset of (f)) is outside the unit circle (|lambda| > 1 + tol) long enough to amplify a
  perturbation by more than ``growth_limit`` (1e6) within the horizon -- unless, for the linear
  part, the reaching law holds the mode (below);
* **marginal** -- otherwise, if a mode (the sliding-variable modes excepted) sits on the unit
  circle within tol, a loop leaves it only briefly, the reaching law holds it only weakly, the margin of (b) is within 10 tol of 1, a
  zero of (a) is on or outside it, the 2-cycle's chatter meets a mode at z = -1, or the loop is
  no longer stable with the plant linearized at the chattering velocity (the linear prediction
  does not hold at the amplitude it predicts);
* **stable** -- none of these.

The sliding-variable modes are exempt from the "on the unit circle" test (a mode at G = 1 is the
equivalent control's Delta s = 0; s converges through the reaching law of (c) and (d)), not from
the "outside" test.

A mode of the linear part outside the unit circle can be the sliding variable itself: with the
terminal term and the switching removed, sigma integrates the model error the delay estimate
leaves (gravity's gradient, for the double-integrator model), and for a slow surface (c = 0.01/s)
that drags the slow zero outside (|lambda| = 1.004).  The law does not let sigma integrate: its
terminal term (DSMC: its relay) pulls sigma back with a secant gain that grows as sigma -> 0.
:mod:`.sliding_hold` finds the restoring gain gamma_crit that brings the loop inside and compares
it with the law's weakest gain over the amplitudes sigma passes through (sigma(0), the 2-cycle,
the disturbance's spread): at least 2 gamma_crit -- the mode is held and does not count (a
remark says so); between 1 and 2 gamma_crit -- marginal; below -- the mode counts as above.
That the frozen-time growth itself is sound for these loops was checked against the product of
the 50,000 per-sample transition matrices of DITSMC with c = 0.01 over 500 s: e^56 against the
frozen-time e^51.
"""

from __future__ import annotations

from .cli import (
    EXIT_MARGINAL,
    EXIT_STABLE,
    EXIT_UNSTABLE,
    EXIT_USAGE,
    add_arguments,
    run,
)
from .closed_loop import LoopReport, closed_loop_matrix, linear_part_gain
from .delay_margin import DelayMarginReport, delay_loop_radius
from .offset import OffsetReport
from .design import DesignCheck, check_design
from .quasi_sliding import QuasiSlidingReport
from .sliding_hold import SlidingHoldReport
from .sliding_zeros import ZeroDynamicsReport, sliding_zeros
from .two_cycle import ChatterReport, CycleReport, two_cycle_amplitude
from .verdict import VERDICTS

__all__ = [
    "EXIT_MARGINAL",
    "EXIT_STABLE",
    "EXIT_UNSTABLE",
    "EXIT_USAGE",
    "VERDICTS",
    "ChatterReport",
    "CycleReport",
    "DelayMarginReport",
    "DesignCheck",
    "LoopReport",
    "OffsetReport",
    "QuasiSlidingReport",
    "SlidingHoldReport",
    "ZeroDynamicsReport",
    "add_arguments",
    "check_design",
    "closed_loop_matrix",
    "delay_loop_radius",
    "linear_part_gain",
    "run",
    "sliding_zeros",
    "two_cycle_amplitude",
]
