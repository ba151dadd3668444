"""The numbers the reproduction report quotes, computed (:mod:`ditsmc.report` renders them):
:func:`formulation_facts` (the sampling zero, the terminal term's 2-cycle, the delay estimate's
condition, the printed M11, the size of a switch), :func:`startup_peak` (a run's peak error and
its first torques) and :func:`design_checks` (:func:`ditsmc.check.check_design` on the paper's
laws).  Each is cheap beside the runs; the first and the last once per process."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .check import DesignCheck, check_design, delay_loop_radius, sliding_zeros, two_cycle_amplitude
from .controllers.base import sig
from .discretize import discretize
from .model import TwoLinkArm
from .paper import PAPER_DURATION, PAPER_TABLE2, PAPER_TS, make_controller
from .references import PaperReference, sample
from .study import Run

__all__ = ["CHECK_POINTS", "Facts", "StartupPeak", "design_checks", "formulation_facts", "iterate_terminal_map",
           "startup_peak"]


def iterate_terminal_map(lambda1: float, lambda2: float, alpha: float, weight: float = 1.0, *,
                         e0: float = 0.1, steps: int = 20_000) -> float:
    """Iterate e(k+1) = e(k) - w (lambda2/lambda1) sig(e(k))^alpha from ``e0`` and return the
    final |e| (the 2-cycle's amplitude, found numerically, to check the closed form)."""
    e = np.float64(e0)
    r = weight * lambda2 / lambda1
    for _ in range(steps):
        e = e - r * sig(e, alpha)
    return float(abs(e))


@dataclass(frozen=True)
class Facts:
    """Numbers the report quotes about the formulations and the printed equations.

    Attributes
    ----------
    zeros_literal, zeros_corrected : ndarray
        Invariant zeros of y = q and of sigma = c e + e_dot through the ZOH model at q = (0, 0).
    c : float
        The corrected sliding error's position weight, 1/s.
    cycle_literal, cycle_corrected : float
        Closed-form 2-cycle amplitude of the terminal term, unscaled and Ts-scaled E, rad.
    cycle_literal_iterated, cycle_corrected_iterated : float
        The same found by iterating the map.
    rho_fixed_max_q2 : float
        max over q2 in [0, 2 pi] of rho(I - M(0, 0) M(q)^-1) (a fixed linearization at (0, 0)).
    rho_fixed_paper : float
        The same over the q2 range of §4.2's reference.
    printed_det_q2_0 : float
        det M at q2 = 0 with the printed M11 (eq. 58), kg^2 m^4.
    printed_indefinite_below : float
        The printed M is indefinite for |q2| below this, rad.
    skew_residual_consistent, skew_residual_printed : float
        max |N + N^T| with N = Mdot - 2C at a test state, for the two M11.
    numpy_power_negative : float
        What NumPy returns for (-1e-3) ** (17/19) (NaN).
    ts_over_zeta : float
        The gain of ADITSMC's J = (Ts/zeta) s (eq. 19 with Table 1).
    switch_torque : dict of str to float
        Largest torque step (N*m) one flip of beta sgn(s) causes, by formulation / scaling
        (||(S B)^-1||_inf times 2 beta at q = (0, 1)).
    implied_switch_amplitude : float
        The switching amplitude in s that the paper's IAFV gap DITSMC - ADITSMC implies
        (flip every sample on both joints, 500 s), in sigma units.
    beta_ts2 : float
        beta Ts^2, for comparison.
    lambda1, lambda2, alpha, beta, zeta : float
        Table 1's gains as the controllers hold them.
    """

    zeros_literal: np.ndarray
    zeros_corrected: np.ndarray
    c: float
    cycle_literal: float
    cycle_corrected: float
    cycle_literal_iterated: float
    cycle_corrected_iterated: float
    rho_fixed_max_q2: float
    rho_fixed_paper: float
    printed_det_q2_0: float
    printed_indefinite_below: float
    skew_residual_consistent: float
    skew_residual_printed: float
    numpy_power_negative: float
    ts_over_zeta: float
    switch_torque: dict[str, float]
    implied_switch_amplitude: float
    beta_ts2: float
    lambda1: float
    lambda2: float
    alpha: float
    beta: float
    zeta: float


def _skew_residual(arm: TwoLinkArm) -> float:
    q, qd = np.array([0.3, 1.0]), np.array([0.7, -0.4])
    h = 1e-6
    dM = (arm.mass_matrix(q + [0, h]) - arm.mass_matrix(q - [0, h])) / (2 * h) * qd[1]
    N = dM - 2 * arm.coriolis_matrix(q, qd)
    return float(np.max(np.abs(N + N.T)))


@functools.cache
def formulation_facts() -> Facts:
    """Compute the :class:`Facts` (cheap: no closed-loop run; once per process, as they depend on
    nothing but the paper's arm and gains: ``ditsmc reproduce`` computes them while it waits for
    its forked runs, :func:`render` then finds them)."""
    arm = TwoLinkArm()
    ts = PAPER_TS
    model = discretize(arm, ts)
    lit = make_controller("DITSMC", formulation="literal")
    cor = make_controller("DITSMC")
    adi = make_controller("ADITSMC")
    z_lit = sliding_zeros(lit.S, model.A, model.B)
    z_cor = sliding_zeros(cor.S, model.A, model.B)
    l1, l2, a = cor.lambda1, cor.lambda2, cor.alpha
    q2 = np.linspace(0, 2 * np.pi, 2001)
    grid = np.stack([np.zeros_like(q2), q2], axis=1)
    rho_all = delay_loop_radius(arm, np.zeros(2), arm, grid)
    _, xr = sample(PaperReference(), ts, int(round(PAPER_DURATION / ts)))
    rho_paper = delay_loop_radius(arm, np.zeros(2), arm, xr[:, :2])
    printed = TwoLinkArm(m11="printed")
    det0 = float(np.linalg.det(printed.mass_matrix(np.zeros(2))))
    # det of the printed M: v q01 - q01 q02 c - q02^2 c^2 (c = cos q2) > 0  <=>  c < c*
    p = printed
    c_star = (-p.q01 * p.q02 + math.sqrt((p.q01 * p.q02) ** 2 + 4 * p.q02**2 * p.v * p.q01)) / (2 * p.q02**2)
    with np.errstate(invalid="ignore"):
        npow = float(np.float64(-1e-3) ** (17 / 19))
    q_mid = np.array([0.0, 1.0])
    switch: dict[str, float] = {}
    m_mid = model.at(q_mid)
    for label, ctrl, scale in (("literal, as printed", lit, 1.0), ("corrected, as printed", cor, 1.0),
                               ("corrected, beta Ts^2", cor, ts**2)):
        inv = np.linalg.inv(ctrl.S @ m_mid.B)
        switch[label] = float(2 * ctrl.beta * scale * np.max(np.sum(np.abs(inv), axis=1)))
    # Implied amplitude: IAFV gap = N * sum_ij |(S B(q_r))^-1|_ij * 2 a  (flip every sample, both joints).
    n = int(round(PAPER_DURATION / ts))
    sums = np.array([np.sum(np.abs(np.linalg.inv(cor.S @ model.at(q).B))) for q in xr[:: 50, :2]])
    gap = PAPER_TABLE2["DITSMC"][1] - PAPER_TABLE2["ADITSMC"][1]
    implied = gap / (n * 2 * float(np.mean(sums)))
    return Facts(
        zeros_literal=z_lit, zeros_corrected=z_cor, c=float(cor.c),
        cycle_literal=two_cycle_amplitude(l1, l2, a, 1.0),
        cycle_corrected=two_cycle_amplitude(l1, l2, a, ts),
        cycle_literal_iterated=iterate_terminal_map(l1, l2, a, 1.0),
        cycle_corrected_iterated=iterate_terminal_map(l1, l2, a, ts),
        rho_fixed_max_q2=float(rho_all.max()), rho_fixed_paper=float(rho_paper.max()),
        printed_det_q2_0=det0, printed_indefinite_below=float(math.acos(c_star)),
        skew_residual_consistent=_skew_residual(arm), skew_residual_printed=_skew_residual(printed),
        numpy_power_negative=npow, ts_over_zeta=adi.Ts / adi.zeta, switch_torque=switch,
        implied_switch_amplitude=implied, beta_ts2=cor.beta * ts**2,
        lambda1=l1, lambda2=l2, alpha=a, beta=cor.beta, zeta=adi.zeta,
    )


@dataclass(frozen=True)
class StartupPeak:
    """The whole run's peak tracking error and what the first torque was (a finished run).

    Attributes
    ----------
    peak : float
        max |e| over every joint and sample, rad.
    joint : int
        Where it occurs (0-based).
    t : float
        When, s.
    settled : float or None
        From this time on |e| <= ``bound`` on every joint, s (None: never within it again).
    u0, u1 : ndarray, shape (n,)
        The first two torques, N*m.
    gravity0 : ndarray, shape (n,)
        G(q(0)) of the arm, N*m: what the first torque would need just to hold the arm.
    """

    peak: float
    joint: int
    t: float
    settled: float | None
    u0: np.ndarray
    u1: np.ndarray
    gravity0: np.ndarray


def startup_peak(run: "Run", bound: float, arm: TwoLinkArm | None = None) -> StartupPeak:
    """:class:`StartupPeak` of ``run`` (its arm: ``arm``, default the paper's), from its samples."""
    res = run.result
    arm = TwoLinkArm() if arm is None else arm
    e = np.abs(res.e)
    k, j = np.unravel_index(int(np.argmax(e)), e.shape)
    over = np.nonzero((e > bound).any(axis=1))[0]
    if len(over) == 0:
        settled: float | None = float(res.t[0])
    elif over[-1] + 1 < len(res.t):
        settled = float(res.t[over[-1] + 1])
    else:
        settled = None
    return StartupPeak(peak=float(e[k, j]), joint=int(j), t=float(res.t[k]), settled=settled,
                       u0=res.u[0].copy(), u1=res.u[1].copy() if len(res.u) > 1 else np.full(res.n_joints, np.nan),
                       gravity0=arm.gravity(res.q[0]))


CHECK_POINTS = 101  # samples of the reference the report's design checks use (``--n-points``)


@functools.cache
def design_checks(noise: float) -> dict[tuple[str, str], DesignCheck]:
    """:func:`ditsmc.check.check_design` for the three laws in both formulations on §4.2's
    reference at torque-noise level ``noise`` (N*m), as ``ditsmc check --n-points 101`` runs it
    (once per process and noise level, like :func:`formulation_facts`)."""
    from .disturbances import Disturbance

    dist = Disturbance(torque_noise_std=noise)
    return {
        (name, form): check_design(make_controller(name, formulation=form), PaperReference(),
                                   disturbance=dist, n_points=CHECK_POINTS)
        for form in ("literal", "corrected") for name in ("ADITSMC", "DITSMC", "DSMC")
    }
