"""The check itself: :func:`check_design` runs parts (a)-(e) and returns a :class:`DesignCheck`."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from .._validation import NonFiniteResult, positive_float, sample_count, vector
from ..controllers.base import SlidingModeController
from ..disturbances import Disturbance
from ..model import Arm
from ..references import Reference
from .closed_loop import LoopReport, _loop_report, closed_loop_matrix, linear_part_gain
from .delay_margin import DelayMarginReport, _margin_report
from .offset import OffsetReport, _offset_report, left_out
from .output import (
    _arm_dict,
    _disturbance_text,
    _plant_text,
    _S_text,
    check_as_dict,
    format_check,
)
from .quasi_sliding import QuasiSlidingReport, _quasi_sliding
from .sampling import (
    _controller_models,
    _feedforward,
    _law,
    _plant_zoh,
    _reference_derivatives,
    _step_weights,
)
from .sliding_hold import SlidingHoldReport, sliding_hold
from .sliding_zeros import ZeroDynamicsReport, _zero_report
from .two_cycle import ChatterReport, CycleReport, _chatter_report, _cycle_report
from .verdict import VERDICTS, _verdict

#: The longest horizon in samples: beyond 2**53 the sample index k is no longer exact in a float.
_MAX_SAMPLES = 2**53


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
    sliding_hold : SlidingHoldReport or None
        Part (a) continued, when the linear part has a mode outside the unit circle: whether the
        reaching law's nonlinear term holds the sliding variable there
        (:mod:`ditsmc.check.sliding_hold`).
    offset : OffsetReport or None
        Part (f): the tracking offset the reaching law leaves and part (b)'s margin along it
        (:mod:`ditsmc.check.offset`).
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
    sliding_hold: SlidingHoldReport | None = None
    offset: OffsetReport | None = None

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    def as_dict(self, *, profile: bool = False) -> dict[str, Any]:
        """Plain, JSON-serialisable values (complex numbers as ``[re, im]``).

        Parameters
        ----------
        profile : bool
            Also include the per-time arrays (t, spectral radii, margins).
        """
        return check_as_dict(self, profile=profile)

    def format(self) -> str:
        """The report as terminal text."""
        return format_check(self)


# The matrices here are 2n x 2n: BLAS threads only cost time (an 8 x 8 expm took 57 us on one
# OpenBLAS thread, 700 us on two, on this project's 2-core machine); the report spends its time here.
@threadpool_limits.wrap(limits=1, user_api="blas")
def _gains_text(controller: SlidingModeController) -> str:
    """The design's gains as ``name=value`` (what ``ditsmc check`` matches to its options)."""
    names = ("lambda1", "lambda2", "alpha", "zeta", "beta", "c")
    parts = [f"{k}={_plain(getattr(controller, k))}" for k in names if getattr(controller, k, None) is not None]
    return ", ".join(parts) or type(controller).__name__


def _plain(v: object) -> str:
    if isinstance(v, np.ndarray):
        return "[" + ", ".join(f"{x:g}" for x in v.tolist()) + "]"
    return f"{v:g}" if isinstance(v, float) else str(v)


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
        Any built design (any gains, formulation, S, model, linearization), scalar gains or one
        per joint.  With per-joint gains the parts that are the arm's -- the loop of (a) and its
        eigenvalues, the zeros of sigma, the delay margin (b), the loop about the 2-cycles (d),
        S D(k) and the margin along the offset (f) -- stay the coupled 2n-state system, with
        target = diag(G) sigma; the parts that are each sliding variable's -- G_i, the 2-cycle
        a_i and its gain G_c,i, the switching band beta_i + kappa (c), the reaching law's
        restoring gain (a, hold; f) and the zero (1 - c_i Ts/2)/(1 + c_i Ts/2) -- are per joint
        (S = [diag(c), I] keeps sigma_i = c_i e_i + e_dot_i on its joint).  The worst mode of a
        loop is assigned to the joint whose angles and velocities carry most of its eigenvector
        (``LoopReport.joint_worst``), and the reasons name it.  A per-joint gain with one value
        on every joint reports as the scalar design.
    reference : Reference
        Sampled at k Ts like :func:`ditsmc.simulate` does, k = 0..duration/Ts (a whole number).
    plant : Arm, optional
        The arm being controlled (default: the controller's model arm, no mismatch).  Its ZOH
        model at x_r(k), with gravity, Coriolis terms, damping and the feed-forward torque (its
        damping and dry friction included), is the plant of the linear analysis.
    disturbance : Disturbance, optional
        Sets kappa (part (c)); no effect on the eigenvalues.
    duration : float
        Horizon in s (default 500, as :func:`ditsmc.simulate`).
    n_points : int
        Reference points checked, evenly spaced over the horizon (>= 2; at most the N + 1
        samples are used).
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
    N = sample_count("duration", duration, Ts)
    if N > _MAX_SAMPLES:
        count = f"{N:.3g}" if N < 2**1023 else f"more than 1e{len(str(N)) - 1}"  # an int past a float's range
        raise ValueError(
            f"duration={duration:g} s is {count} samples of Ts={Ts} s, more than 2**53: the sample "
            "times k Ts would no longer be distinct"
        )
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
    # at most every sample once (more points would repeat samples; the settings record how many)
    ks = np.unique(np.round(np.linspace(0, N, min(int(n_points), N + 1))).astype(int))
    t = ks * Ts
    weights = _step_weights(ks)
    qr, qdr, qddr = _reference_derivatives(reference, Ts, ks, N)
    if x0 is None:
        x0 = np.concatenate([qr[0], np.zeros(n)])
    else:
        x0 = vector("x0", x0, 2 * n)

    try:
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

        # ---------------------------------------------------------------- (f) the offset the law
        # leaves, and (b) along it
        off = _offset_report(controller, law, plant, S, A_c, B_c, ks, t, qr, qdr, qddr, x0, weights)
        off = replace(off, left_out=left_out(disturbance))

        # ---------------------------------------------------------------- (c) band, reaching
        qs = _quasi_sliding(
            controller, law, plant, disturbance, S, A_c, B_p, G, reference, Ts, ks, N, x0, qr, qdr,
            kappa_quantile,
        )

        # ---------------------------------------------------------------- (d) 2-cycle, chatter
        cy = _cycle_report(controller, law, qs, S, A_p, B_p, A_c, B_c, n, t, qr, weights, tol)

        # ---------------------------------------------------------------- (a) continued: does the
        # reaching law hold a mode of the linear part that is outside the unit circle?
        hold = None
        if loop.max_radius > 1 + tol:
            hold = sliding_hold(
                controller, law, S, A_p, B_p, A_c, B_c, G, tol, kappa=qs.kappa,
                cycle_amplitude=cy.amplitude, sigma0=qs.s0 / getattr(controller, "lambda1", 1.0),
            )
        # the chatter's robustness is judged on the loop the verdict stands on
        if loop.max_radius <= 1 + tol:
            gain_robust: float | None = G
        elif hold is not None and (hold.holds or hold.holds_weakly):
            gain_robust = hold.gain_held
        else:
            gain_robust = None
        ch = _chatter_report(
            controller, law, cy, G, phi, S, plant, B_p, A_c, B_c, qr, qdr, u_ff, t, weights, tol, n, Ts,
            gain_robust=gain_robust,
        )
    except np.linalg.LinAlgError as exc:  # a model or loop matrix became inf/NaN: eigvals refuses it
        raise ValueError(f"{_gains_text(controller)}: the linear analysis overflows (a matrix of the model or "
                         f"closed loop is not finite: {exc})") from None
    except NonFiniteResult as exc:  # the plant's ZOH along the offset the gains leave, say
        raise ValueError(f"{_gains_text(controller)}: the linear analysis overflows ({exc})") from None

    # ---------------------------------------------------------------- (e) verdict
    verdict, reasons = _verdict(loop, zd, dm, qs, cy, ch, tol, growth_limit, hold, off)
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
        zero_dynamics=zd, delay_margin=dm, quasi_sliding=qs, cycle=cy, chatter=ch, sliding_hold=hold,
        offset=off,
    )
