"""The reproduction report (``report.md``): generated from a :class:`ditsmc.reproduce.Study`.

Every number in the report is computed -- from the study's runs, or by the small analyses of
:mod:`ditsmc.report_facts` (:func:`formulation_facts`: the sampling zero, the terminal term's
2-cycle, the delay estimate's condition, the printed M11, the size of a switch) -- never typed in.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from .check import delay_loop_radius
from .model import TwoLinkArm
from .paper import PAPER_DURATION, PAPER_TABLE2, PAPER_TORQUE_NOISE_STD, PAPER_TS
from .plant import DEFAULT_SUBSTEPS
# The analyses moved to report_facts keep their names here too (ditsmc.report.formulation_facts,
# .startup_peak, ... as before); the same objects, so their caches are shared.
from .report_facts import (
    CHECK_POINTS,
    Facts,
    StartupPeak,
    design_checks,
    formulation_facts,
    iterate_terminal_map,
    startup_peak,
)
from .study import (
    HEADLINE_BOUND,
    TABLE2_ORDER,
    Run,
    Study,
    check_claims,
    claims_statement,
    format_table2,
    md_cell,
)

__all__ = ["Facts", "design_checks", "formulation_facts", "render"]


# ====================================================================== the start-up, in words
def _startup_text(study: "Study", bound: float) -> str | None:
    """The paragraph beside the headline: the whole run's peak and why (None if nothing ran)."""
    adi, cx = study.table2["ADITSMC"], study.complex
    if not adi.ok or len(adi.result.t) < 2:
        return None
    p = startup_peak(adi, bound)
    transient = adi.metrics.transient
    vec = lambda v: "(" + ", ".join(f"{x:.3g}" for x in v) + ")"  # noqa: E731
    where = f"joint {p.joint + 1}, t = {p.t:.2f} s"
    if p.peak > bound:
        verdict = f"above the paper's {bound:g} rad"
        if p.settled is not None:
            verdict += f" (|e| is within {bound:g} rad on both joints from t = {p.settled:.2f} s on)"
    else:
        verdict = f"within the paper's {bound:g} rad as well"
    text = (f"**The headline excludes the start-up.** It is checked after the first {transient:g} s. Over the "
            f"whole run ADITSMC's peak |e| on §4.2's reference is {p.peak:.3g} rad ({where}), {verdict}")
    if cx.ok and len(cx.result.t) >= 2:
        pc = startup_peak(cx, bound)
        text += (f"; on the complex reference it is {pc.peak:.3g} rad (joint {pc.joint + 1}, t = {pc.t:.2f} s)")
    text += (f". The cause is the first sample: with D̂(0) = 0 (no measurement exists before k = 0, section 4) "
             f"the first torque is u(0) = {vec(p.u0)} N·m where gravity alone needs G(q(0)) = "
             f"{vec(p.gravity0)} N·m, so the arm sags until D̂(1) has measured the missing torque "
             f"(u(1) = {vec(p.u1)} N·m).")
    return text


# ====================================================================== rendering helpers
def _g(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits - 1}e}"


def _s(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}g}"


def _zeros(z: np.ndarray) -> str:
    return ", ".join(f"{v.real:.4g}" if abs(v.imag) < 1e-9 else f"{v:.4g}" for v in z)


def _table(head: list[str], rows: list[list[str]], align: str | None = None) -> str:
    """A Markdown table; every cell is escaped with :func:`md_cell`."""
    align = align or ("l" + "r" * (len(head) - 1))
    sep = "|" + "|".join("---:" if a == "r" else "---" for a in align) + "|"
    line = lambda cells: "| " + " | ".join(md_cell(c) for c in cells) + " |"  # noqa: E731
    return "\n".join([line(head), sep] + [line(r) for r in rows])


def _and(items: list[str]) -> str:
    """"a", "a and b", "a, b and c"."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _alternation(res: Any) -> tuple[float, float]:
    """Fraction of samples at which u1 changes sign, and the geometric-mean growth of |u1|
    per sample over the run (for the literal runs)."""
    u = res.u[:, 0]
    if len(u) < 3:
        return math.nan, math.nan
    flips = float(np.mean(np.sign(u[1:]) != np.sign(u[:-1])))
    a = np.abs(u[1:])
    growth = float(np.exp(np.mean(np.log(np.maximum(a, 1e-300) / np.maximum(np.abs(u[:-1]), 1e-300)))))
    return flips, growth


# ====================================================================== the report
def render(study: "Study", figures: Mapping[str, Path]) -> str:
    """The whole report as Markdown.

    Parameters
    ----------
    study : ditsmc.reproduce.Study
    figures : mapping of str to Path
        :data:`ditsmc.figures.FIGURES` key -> path of the PNG relative to the report.
    """
    from .figures import FIGURES

    facts = formulation_facts()
    s = study.settings
    m = study.machine
    claims = check_claims(study.table2, study.complex)
    adi = study.table2["ADITSMC"]
    out: list[str] = []
    w = out.append

    def fig(key: str) -> None:
        if key in figures:
            w(f"![{FIGURES[key][1]}]({Path(figures[key]).as_posix()})")
            w(f"*{FIGURES[key][1]}.*")
            w("")

    w("# Reproduction of the ADITSMC paper's simulation study (§4)")
    w("")
    w("*An Adaptive Discrete Integral Terminal Sliding Mode Control Method for a Two-Joint "
      "Manipulator*: Table 2, Figures 3-12, and where our implementation agrees with the paper and "
      "where it does not. Every number below was computed by the run that wrote this file.")
    w("")
    w(f"- **Machine:** {m.describe()}")
    w(f"- **Settings:** {s.describe()}; plant: the nonlinear arm (eq. 57-60) integrated by RK4 with "
      f"{DEFAULT_SUBSTEPS} substeps per sample, torque held over each sample")
    w(f"- **Simulations:** {len(_all_runs(study))} runs in {study.elapsed:.1f} s wall time"
      + (f", and {3 * len(study.seeds.seeds)} runs of Table 2 over seeds in {study.seeds.elapsed:.1f} s"
         if study.seeds is not None else ""))
    cmd = "ditsmc reproduce"
    if s.variant != "corrected":
        cmd += f" --variant {s.variant}"
    if s.horizon != PAPER_DURATION:
        cmd += f" --horizon {s.horizon:g}"
    if s.seed != 0:
        cmd += f" --seed {s.seed}"
    if s.noise != PAPER_TORQUE_NOISE_STD:
        cmd += f" --noise {s.noise:g}"
    n_seeds = 0 if study.seeds is None else len(study.seeds.seeds)
    if n_seeds != 100:  # ditsmc.reproduce.DEFAULT_SEEDS (report stands below reproduce)
        cmd += f" --seeds {n_seeds}"
    w(f"- **Command:** `{cmd}`")
    if not s.is_default:
        w(f"- **Note:** these are not the default settings (corrected, {PAPER_DURATION:g} s, seed 0, "
          f"noise {PAPER_TORQUE_NOISE_STD:g} N·m); MSE and IAFV depend on the run length, and the noise "
          "level was calibrated for the default run only.")
    w("")

    # ------------------------------------------------------------------ verdict
    w("## 1. Do the paper's claims hold?")
    w("")
    if study.seeds is None:
        w(claims_statement(claims, s))
    else:
        from .seed_stats import paired_claims

        w(claims_statement(claims, s, paired=paired_claims(study.seeds), n_seeds=len(study.seeds.seeds)))
    w("")
    startup = _startup_text(study, HEADLINE_BOUND)
    if startup:
        w(startup)
        w("")
    if all(r.ok for r in study.table2.values()):
        a, d = study.table2["ADITSMC"].metrics, study.table2["DITSMC"].metrics
        w(f"How close ADITSMC and DITSMC are: ADITSMC's MSE is {100 * (d.mse - a.mse) / d.mse:.2g} % below "
          f"DITSMC's and its IAFV {abs(d.iafv - a.iafv):.2g} N·m ({100 * abs(d.iafv - a.iafv) / d.iafv:.2g} %) "
          f"{'below' if a.iafv < d.iafv else 'above'}; in the paper the gaps are a factor "
          f"{PAPER_TABLE2['DITSMC'][0] / PAPER_TABLE2['ADITSMC'][0]:.3g} in MSE and "
          f"{PAPER_TABLE2['DITSMC'][1] / PAPER_TABLE2['ADITSMC'][1]:.3g} in IAFV. With β·Ts² the switching "
          "term of DITSMC is tiny, and ADITSMC's J(k) = (Ts/ζ)·s is a small linear term, so the two laws "
          "nearly coincide (section 7).")
        w("")

    # ------------------------------------------------------------------ table 2
    w("## 2. Table 2, the paper beside ours")
    w("")
    w(format_table2(study, markdown=True))
    w("")
    diverged_note = (" For a diverged run, MSE and IAFV cover the samples before the divergence, and "
                     "max |e| and the ratios are not defined."
                     if any(not r.ok for r in study.table2.values()) else "")
    w(f"MSE (eq. 65) and IAFV (eq. 66) exactly as printed, over the whole run of {s.horizon:g} s "
      f"({int(round(s.horizon / PAPER_TS))} samples); max |e| per joint after the first "
      f"{s.transient:g} s. Ratio = ours / paper.{diverged_note}")
    w("")
    if study.beyond is not None:
        w("Beside it, section 9 extends this table with baselines (computed torque, a PID, DSMC without "
          "an estimator) and with encoder noise and other disturbance estimators.")
        w("")
    if study.seeds is not None:
        out.extend(_seeds_section(study))
    c = study.complex
    if c.ok:
        w(f"Complex reference (§4.3, Figures 11-12), ADITSMC: MSE {_g(c.metrics.mse)} rad², "
          f"IAFV {_g(c.metrics.iafv)} N·m, max |e| after {c.metrics.transient:g} s = "
          f"({', '.join(_s(v) for v in c.metrics.max_abs_error)}) rad (the paper gives no numbers for it).")
    else:
        w(f"Complex reference (§4.3), ADITSMC: {c.divergence}.")
    w("")
    if adi.ok:
        w(f"**The noise level.** The paper does not state it. Rule: the torque-noise standard deviation "
          f"is chosen so that the default ADITSMC's IAFV over {PAPER_DURATION:g} s (seed 0) equals the "
          f"paper's {PAPER_TABLE2['ADITSMC'][1]:g} N·m (`ditsmc.paper.calibrate_noise()`), giving "
          f"{PAPER_TORQUE_NOISE_STD:g} N·m; everything else is then compared. In this run (noise "
          f"{s.noise:g} N·m) ADITSMC's IAFV is {adi.metrics.iafv:.4g} N·m, ratio "
          f"{adi.metrics.iafv / PAPER_TABLE2['ADITSMC'][1]:.3f} to the paper's: that ratio is the "
          "calibration, not a result. Section 8 shows how the table moves with the level.")
        w("")

    # ------------------------------------------------------------------ figures
    w("## 3. Figures")
    w("")
    w("Long series are drawn through a min/max envelope (every local extreme kept), so chatter "
      "shows as a band. The paper's enlarged intervals are [308, 320] s (joint 1) and "
      "[240, 260] s (joint 2); a shorter run enlarges a window at its end instead.")
    w("")
    for key in ("fig03", "fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig10", "fig11", "fig12"):
        fig(key)

    # ------------------------------------------------------------------ open choices
    w("## 4. Choices the paper leaves open")
    w("")
    beta_none = study.beta_none
    beta_note = ""
    if beta_none and all(r.ok for r in beta_none.values()):
        beta_note = (" With β as printed, DITSMC's IAFV is "
                     f"{_g(beta_none['DITSMC'].metrics.iafv)} and DSMC's {_g(beta_none['DSMC'].metrics.iafv)} "
                     "N·m (section 7).")
    rows = [
        ["Noise: level and where it enters",
         "\"white noise disturbances\" (§4.2); the abstract says \"measurement disturbances\"",
         f"white Gaussian torque d(k) (eq. 1), one draw per sample held over it, σ_d = {s.noise:g} N·m",
         "eq. 1 puts d on the torque; the level by the calibration rule of section 2"],
        ["Run length", "not stated",
         f"{PAPER_DURATION:g} s = two periods of the 250 s reference",
         "the figures reach t ≥ 320 s; MSE and IAFV depend on the length"],
        ["Linearization point (eq. 3-6)", "\"at the desired equilibrium point\"",
         "corrected: re-linearized at q_r(k) every step; literal: once at q = (0, 0)",
         f"the delay estimate needs ρ(I − M̄ M(q)⁻¹) < 1; a fixed M̄ = M(0, 0) reaches "
         f"{facts.rho_fixed_max_q2:.3g} over q2 ∈ [0, 2π] (section 6)"],
        ["Scaling of β (Table 1)", "β = 0.05, units not stated",
         "corrected: β·Ts² on s (`beta_scaling=\"ts2\"`); literal: as printed",
         f"eq. 22 and 51 make the band κ + β of order Ts²; the paper's IAFV gap DITSMC − ADITSMC implies "
         f"a switch of about {_s(facts.implied_switch_amplitude, 2)} in s, near β·Ts² = "
         f"{_s(facts.beta_ts2, 2)}.{beta_note}"],
        ["DSMC's sliding variable (eq. 61)", "not stated",
         "s = σ, the sliding error itself (no integral)", "eq. 61 is the reaching law s(k+1) = s(k) − Q(k) only for s = σ"],
        ["Initial D̂ and E", "not stated", "D̂(0) = 0, E(−1) = 0",
         "no measurement exists before k = 0"],
        ["y_r(k+1)", "not stated", "the analytic reference evaluated at (k+1)Ts",
         "both references are given in closed form"],
        ["Initial state", "\"initial positions set at 0 and 1\"", "x(0) = (q_r(0), 0), at rest",
         "the positions as stated; the velocities are not given"],
        ["ζ (eq. 19)", "\"of O(Ts²) magnitude\" vs Table 1's 100",
         f"ζ = {facts.zeta:g} (Table 1)",
         f"then β̂·sgn(s) = (Ts/ζ)·s = {facts.ts_over_zeta:g}·s, a linear term, not a switch"],
        ["Transient for max |e|", "\"within [−0.004, 0.004] rad\" read off the figures",
         f"the first {s.transient:g} s excluded", "the figures show a start-up before the band"],
        ["Plant integration", "not stated",
         f"RK4, {DEFAULT_SUBSTEPS} substeps per sample",
         "tests/test_simulation.py asserts agreement with DOP853 at 1e-12 to better than 1e-9 rad"],
    ]
    w(_table(["Choice", "The paper", "Our default", "Why"], rows, "llll"))
    w("")

    # ------------------------------------------------------------------ typos
    w("## 5. Typos in the printed equations, and what the code does")
    w("")
    rows = [
        ["eq. 58, M11", "v + q01 + q02 cos q2", "v + q01 + 2 q02 cos q2",
         f"uses the 2 (`TwoLinkArm(m11=\"printed\")` keeps the printed form). With the 2, "
         f"max|Ṁ − 2C + (Ṁ − 2C)ᵀ| = {facts.skew_residual_consistent:.1e} at a test state; printed: "
         f"{facts.skew_residual_printed:.3g}. The printed M has det = {facts.printed_det_q2_0:.3g} at q2 = 0 "
         f"and is indefinite for |q2| < {facts.printed_indefinite_below:.3f} rad"],
        ["eq. 2", "f omits G(q)", "eq. 1 and 57 include G",
         "the plant includes G; the linear model leaves it out and the delay estimate (eq. 16) absorbs it"],
        ["eq. 3-6", "linearize \"at the desired equilibrium\"",
         "at q̇ = 0, u = 0 only M(q*) matters: A_l = [[0, I], [0, 0]], B_l = [[0], [M(q*)⁻¹]]",
         "corrected: q* = q_r(k) each step; literal: q* = (0, 0)"],
        ["eq. 12", "(e(i))^α", "sig(e)^α = sign(e)·|e|^α",
         f"uses sig; NumPy's (−1e-3)**(17/19) is {facts.numpy_power_negative}"],
        ["eq. 15", "− C D(k)", "+ C D(k)", "adds S·D̂(k), as eq. 7 and 16-17 do"],
        ["eq. 25", "s(k+1) = s(k) − J(k) + F(k)", "s(k+1) = s(k) − λ1 J(k) + λ1 F(k)",
         "the law is eq. 17/20 as printed; the closed loop then has the factors λ1 (tested)"],
        ["eq. 19", "β̂_i = (Ts/ζ)|s_i|, ζ of O(Ts²)", f"with ζ = {facts.zeta:g}: {facts.ts_over_zeta:g}·|s_i|",
         "implemented as printed with Table 1's ζ; J = β̂ sgn(s) is then linear in s"],
        ["eq. 23 vs 41-42", "s_i(0) − (κ+β)²", "s_i(0)² − (κ+β)²",
         "not used by the code (a step bound of the proof)"],
        ["Table 1", "β = 0.05", "units and scaling not stated",
         "one flip of β·sgn(s) moves the torque by up to "
         + "; ".join(f"{k}: {_s(v)} N·m" for k, v in facts.switch_torque.items())
         + " (at q = (0, 1))"],
        ["§4.2", "\"white noise disturbances\"", "level and where it enters not stated",
         f"white Gaussian torque noise, σ_d = {s.noise:g} N·m (section 4)"],
    ]
    w(_table(["Where", "Printed", "What holds", "What the code does"], rows, "llll"))
    w("")

    # ------------------------------------------------------------------ literal
    w("## 6. The literal formulation beside the corrected one")
    w("")
    w("The **literal** formulation is the printed scheme: e = y − y_r with y = q (S = C = [I 0], "
      "eq. 10), E(k) = E(k−1) + sig(e(k))^α (eq. 12), β as printed, one linearization at q = (0, 0). "
      f"The **corrected** one (default) departs in four named places: σ = c·e + ė with c = {facts.c:g} 1/s "
      "in place of e (eq. 10, 15); E scaled by Ts (eq. 12); the model re-linearized at q_r(k) every step "
      "(eq. 3-6); β applied as β·Ts² (Table 1). Everything else (eq. 11, 13-21, 61-62, Table 1's gains) is "
      "the same code.")
    w("")
    if study.literal:
        w("**What the literal one does when run** (§4.2's reference, torque noise "
          f"{study.literal['ADITSMC'].spec.noise:g} N·m, seed {study.literal['ADITSMC'].spec.seed}, on the "
          "nonlinear arm):")
        w("")
        rows = []
        for name in TABLE2_ORDER:
            r = study.literal[name]
            res = r.result
            flips, growth = _alternation(res)
            cor = study.corrected.get(name)
            k = len(res.t)
            cor_u = (float(np.max(np.abs(cor.result.u[:max(k, 1)]))) if cor is not None and len(cor.result.t) else math.nan)
            rows.append([
                name,
                "finished" if r.ok else f"step {res.diverged_at} (t = {res.diverged_at * PAPER_TS:.2f} s)",
                res.cause or "-",
                _s(float(np.max(np.abs(res.u)))) if k else "-",
                f"{100 * flips:.0f} %" if math.isfinite(flips) else "-",
                _s(growth) if math.isfinite(growth) else "-",
                _s(cor_u) if math.isfinite(cor_u) else "-",
            ])
        w(_table(["Controller", "Diverged at", "Cause", "max |u| before (N·m)",
                  "u1 changes sign", "growth of |u1| per sample", "corrected: max |u| over the same samples (N·m)"],
                 rows, "lllrrrr"))
        w("")
        w("The partial runs are kept in `runs/` (status `diverged`, the samples before the step).")
        w("")
        fig("literal")
    checks = design_checks(s.noise)
    w("**Why.**")
    w("")
    w(f"1. *The sampling zero at z = −1.* With y = q, the zero-order-hold model (eq. 7) has its "
      f"invariant zeros at z = {_zeros(facts.zeros_literal)} (computed from A, B, C at q = (0, 0); "
      "they do not depend on M(q)). All three laws pick u(k) so that the position at k+1 lands on a "
      "target, which cancels these zeros: the velocity obeys v(k+1) = −v(k) + …, an undamped (−1)^k mode "
      "in velocity and torque (the sign flips in the table and figure). Any model error (the nonlinear "
      "arm, gravity, noise) feeds this mode and it grows. With σ = c·e + ė the zeros are at "
      f"z = {_zeros(facts.zeros_corrected)}, i.e. (1 − cTs/2)/(1 + cTs/2) = "
      f"{(1 - facts.c * PAPER_TS / 2) / (1 + facts.c * PAPER_TS / 2):.4g} for c = {facts.c:g} 1/s, "
      "inside the unit circle.")
    w(f"2. *The terminal term's 2-cycle.* With Δs = 0 the literal law gives e(k+1) = e(k) − (λ2/λ1)·sig(e(k))^α, "
      f"which for α < 1 cannot settle at zero: it settles into a 2-cycle of amplitude "
      f"(λ2/(2λ1))^(1/(1−α)) = {facts.cycle_literal:.3g} rad for Table 1 (λ1 = {facts.lambda1:g}, "
      f"λ2 = {facts.lambda2:g}, α = {Fraction(facts.alpha).limit_denominator(999)}); iterating the map gives {facts.cycle_literal_iterated:.3g} rad. "
      f"That is literal ADITSMC's cycle (its J = (Ts/ζ)·s decays s, leaving this one), and it already exceeds "
      f"the paper's own ±{HEADLINE_BOUND:g} rad claim for ADITSMC ({facts.cycle_literal / HEADLINE_BOUND:.2g} times "
      f"the bound). Literal DITSMC's is larger: its switching with β = {facts.beta:g} as printed locks s into "
      f"a 2-cycle of its own, and σ settles at ±a with 2a − (λ2/λ1)·a^α = β, a = "
      f"{checks[('DITSMC', 'literal')].cycle.amplitude:.3g} rad (the checker's table below). "
      f"With the integral scaled by Ts the amplitude is {facts.cycle_corrected:.2g} rad (iterated: "
      f"{facts.cycle_corrected_iterated:.2g} rad).")
    w(f"3. *The delay estimate's own condition.* The one-step delay estimate (eq. 16) with a model inertia M̄ "
      f"is stable only while ρ(I − M̄ M(q)⁻¹) < 1. With the literal M̄ = M(0, 0) this radius reaches "
      f"{facts.rho_fixed_paper:.3g} on §4.2's reference and {facts.rho_fixed_max_q2:.3g} over all q2 "
      "(the complex reference sweeps every angle).")
    if c.ok:
        rho = delay_loop_radius(TwoLinkArm(), c.result.q_ref, TwoLinkArm(), c.result.q)
        rho_fixed = delay_loop_radius(TwoLinkArm(), np.zeros(2), TwoLinkArm(), c.result.q)
        w(f"   Along our complex-reference run, re-linearizing at q_r(k) keeps it at most {rho.max():.2g}; "
          f"a fixed M(0, 0) along the same trajectory would reach {rho_fixed.max():.3g}.")
    w("")
    w("**What the design checker predicts before any run** (`ditsmc check`, §4.2's reference, "
      f"{CHECK_POINTS} points, torque noise {s.noise:g} N·m): the sampled closed loop linearized along "
      "the reference, the zero dynamics of the sliding variable, the delay estimate's margin and the "
      "terminal 2-cycle.")
    w("")
    rows = []
    for (name, form), chk in checks.items():
        d = chk.as_dict()
        rows.append([name, form, f"**{chk.verdict}**", _g(d["closed_loop"]["max_radius"], 4),
                     _g(chk.closed_loop.max_critical, 4),
                     _g(d["delay_margin"]["max_discrete"], 3), _g(d["two_cycle"]["amplitude"], 3)])
    w(_table(["Controller", "Formulation", "Verdict", "max |λ| of the loop",
              "max |λ| without the sliding-variable modes", "delay margin ρ", "2-cycle amplitude"],
             rows, "lllrrrr"))
    w("")
    on_circle = [(name, form, chk) for (name, form), chk in checks.items()
                 if chk.verdict == "stable" and chk.closed_loop.max_radius >= 1 - chk.settings["tol"]]
    if on_circle:
        n = len(on_circle[0][2].closed_loop.sliding_modes_worst)
        by_gain: dict[float, list[str]] = {}
        for name, form, chk in on_circle:
            by_gain.setdefault(chk.closed_loop.gain, []).append(f"{form} {name}")
        gains = "; ".join(f"{g:.6g} for {_and(names)}" for g, names in sorted(by_gain.items(), reverse=True))
        others = max(chk.closed_loop.max_critical for *_, chk in on_circle)
        w(f"**\"Stable\" beside max |λ| = {max(c.closed_loop.max_radius for *_, c in on_circle):.3f}**: "
          f"that |λ| is the {n} sliding-variable modes, which sit at z = G by construction ({gains}). "
          "The equivalent control holds s (Δs = 0, eq. 13), and for G = 1 these modes stay at "
          "exactly 1 under any model mismatch because the delay estimate (eq. 16) absorbs any constant offset; s "
          "converges through the reaching law (the terminal term and the switching, parts (c)-(d) of the check), "
          "not through them. So the checker excepts them from the \"on the unit circle\" test (not from the "
          f"\"outside\" test) and tests the other modes, whose max |λ| is {others:.4g} (the next column).")
        w("")
    w("Its output for the literal ADITSMC (`ditsmc check --controller ADITSMC --formulation literal "
      f"--n-points {CHECK_POINTS}`):")
    w("")
    w("```text")
    w(checks[("ADITSMC", "literal")].format().rstrip())
    w("```")
    w("")

    # ------------------------------------------------------------------ beta
    w("## 7. The scaling of β decides DSMC's and DITSMC's numbers")
    w("")
    if beta_none:
        rows = []
        for name in ("DITSMC", "DSMC"):
            for label, r in (("β·Ts² (default)", study.table2[name]), ("β as printed", beta_none[name])):
                mm = r.metrics
                rows.append([name, label, _g(mm.mse), _g(mm.iafv),
                             ", ".join(_s(v) for v in mm.max_abs_error) if r.ok else "-",
                             _g(PAPER_TABLE2[name][0]), _g(PAPER_TABLE2[name][1]),
                             "ok" if r.ok else r.divergence])
        w(_table(["Controller", "β applied", "MSE (rad²)", "IAFV (N·m)",
                  f"max |e| after {s.transient:g} s (rad)", "paper MSE", "paper IAFV", "status"],
                 rows, "llrrrrrl"))
        w("")
        w(f"ADITSMC has no constant β (eq. 20 holds only J(k)), so it is the same in both. "
          f"Corrected formulation, noise {s.noise:g} N·m, {s.horizon:g} s.")
        w("")
        gap = PAPER_TABLE2["DITSMC"][1] - PAPER_TABLE2["ADITSMC"][1]
        w(f"**A rough argument for β·Ts².** The paper's DITSMC exceeds its ADITSMC in IAFV by {gap:.4g} N·m. "
          f"If all of that came from DITSMC's switch flipping sign at every sample on both joints for "
          f"{PAPER_DURATION:g} s, each flip would move s by about {_s(facts.implied_switch_amplitude, 2)} "
          f"(through (S B(q_r))⁻¹ of the corrected model, averaged along §4.2's reference): within a factor "
          f"{facts.implied_switch_amplitude / facts.beta_ts2:.2g} of β·Ts² = {_s(facts.beta_ts2, 2)}, whereas β "
          f"as printed ({facts.beta:g}) is {facts.beta / facts.implied_switch_amplitude:.2g} times larger and "
          "gives the 10⁷-level IAFV of the table above. A switch that flips less often would need a larger "
          "amplitude, so this is an order-of-magnitude estimate, not a fit.")
    else:
        w("Not run in this study (it compares corrected-formulation runs; run the default variant).")
    w("")

    # ------------------------------------------------------------------ noise
    w("## 8. How Table 2 changes with the (unstated) noise level")
    w("")
    if study.noise_sweep:
        rows = []
        for level, row in study.noise_sweep.items():
            cl = {cc.key: cc for cc in check_claims(row, None)}

            def yn(*keys: str) -> str:
                vals = [cl[k].holds for k in keys]
                return "-" if None in vals else ("yes" if all(vals) else ("partly" if any(vals) else "no"))

            ok = all(r.ok for r in row.values())
            rows.append([
                f"{level:g}" + (" (default)" if level == PAPER_TORQUE_NOISE_STD else ""),
                *[_g(row[n].metrics.mse) for n in TABLE2_ORDER],
                *[_g(row[n].metrics.iafv) for n in TABLE2_ORDER],
                ", ".join(_s(v) for v in row["ADITSMC"].metrics.max_abs_error) if row["ADITSMC"].ok else "-",
                yn("mse_aditsmc_best", "mse_dsmc_worst") if ok else "-",
                yn("iafv_aditsmc_best", "iafv_dsmc_worst") if ok else "-",
                yn("headline_paper") if row["ADITSMC"].ok else "no",
            ])
        rows.append(["paper", *[_g(PAPER_TABLE2[n][0]) for n in TABLE2_ORDER],
                     *[_g(PAPER_TABLE2[n][1]) for n in TABLE2_ORDER], "≤ 0.004", "yes", "yes", "yes"])
        w(_table(["σ_d (N·m)", "MSE ADITSMC", "MSE DITSMC", "MSE DSMC", "IAFV ADITSMC", "IAFV DITSMC",
                  "IAFV DSMC", "ADITSMC max |e| (rad)", "MSE order", "IAFV order", "headline §4.2"], rows))
        w("")
        w(f"Corrected formulation, §4.2's reference, {s.horizon:g} s, seed {s.seed}. \"MSE/IAFV order\": "
          "whether ADITSMC is lowest and DSMC highest; \"headline\": ADITSMC's max |e| per joint after "
          f"{s.transient:g} s ≤ 0.004 rad. Also in `noise_sweep.csv`.")
    else:
        w("No noise sweep in this study (`--noise-levels ''`).")
    w("")

    # ------------------------------------------------------------------ beyond
    w("## 9. Beyond the paper: encoder noise, disturbance estimators, baselines")
    w("")
    if study.beyond is None:
        w("Not run (`ditsmc reproduce --no-beyond`); the full comparison is `ditsmc compare`.")
    else:
        out.extend(_beyond_section(study.beyond))
    w("")

    # ------------------------------------------------------------------ claims map
    title = "## 10. Where the paper's claims hold: a claims map"
    if study.claims_map is None:
        w(title)
        w("")
        w("Not run (`ditsmc reproduce --no-claims-map`).")
        w("")
    else:
        from .claims_map import report_section

        out.extend(report_section(study.claims_map, {k[len("claims_map_"):]: v for k, v in figures.items()
                                                     if k.startswith("claims_map_")}, title=title))

    # ------------------------------------------------------------------ files
    w("## 11. Files")
    w("")
    w("- `table2.csv`: Table 2, ours beside the paper's, one row per controller.")
    if study.seeds is not None:
        w("- `table2_seeds.csv`: section 2's runs over the seeds, one row per seed and controller.")
    if study.noise_sweep:
        w("- `noise_sweep.csv`: section 8's numbers.")
    w("- `runs/*.npz`: the runs of Table 2, the complex reference and the literal formulation "
      "(`ditsmc.SimulationResult.load`; diverged runs hold the samples before the divergence).")
    w("- `figures/*.png`: section 3 and 6" + (", and `figures/claims_map_*.png` of section 10." if study.claims_map
                                              is not None else "."))
    if study.claims_map is not None:
        w("- `claims_map/<axis>-<law>.toml` and `claims_map/<axis>-<law>/`: section 10's experiments and their "
          "results stores (`ditsmc summarize OUT/claims_map/zeta-ADITSMC`; `ditsmc sweep "
          "OUT/claims_map/zeta-ADITSMC.toml --out DIR` runs one again, bit for bit).")
    w("")
    return "\n".join(out)


def _seeds_section(study: "Study") -> list[str]:
    """Section 2's table over the seeds and how its orderings were judged."""
    from .seed_stats import ALPHA, CONFIDENCE, PAIRED_TEST, format_seed_table, paired_claims

    t = study.seeds
    out = [f"### Table 2 over {len(t.seeds)} seeds", "",
           f"{t.describe()}; the settings above, only the noise seed changes (seed {t.seeds[0]} is the "
           f"table above). Each cell: mean ± half-width of the {100 * CONFIDENCE:g} % confidence interval "
           "of the mean (Student t, n - 1 degrees of freedom).", "",
           format_seed_table(t, markdown=True), ""]
    out += [f"Each ordering claim is judged over the seeds by paired comparisons: the same seed gives every "
            f"controller the same noise, so each pair of controllers is compared by the {PAIRED_TEST} on "
            f"the per-seed differences. A claim holds when each of its two pairs is significant in the "
            f"claimed direction (p < {ALPHA:g}; both must hold, so no multiplicity correction is owed), "
            "does not hold when one is significant in the opposite direction, and is otherwise not "
            "established. The fraction of seeds in the claimed order (sign consistency) is given beside.",
            ""]
    for c in paired_claims(t):
        out.append(f"- {c.paper}: **{c.verdict}** -- {c.evidence}.")
    out.append("")
    if t.n_finished >= 2:
        keep = t.finished
        a, d = t.mse["ADITSMC"][keep], t.mse["DITSMC"][keep]
        gap = 100 * (d - a) / d
        out += [f"How far apart ADITSMC and DITSMC are: (DITSMC's MSE - ADITSMC's) / DITSMC's ranges from "
                f"{np.min(gap):.3g} % to {np.max(gap):.3g} % over the seeds (mean {np.mean(gap):.3g} %); "
                f"ADITSMC's IAFV is below DITSMC's in {100 * np.mean(t.iafv['ADITSMC'][keep] < t.iafv['DITSMC'][keep]):.0f} % "
                "of them.", ""]
    return out


def _beyond_section(b: Any) -> list[str]:
    """Section 9: :class:`ditsmc.comparison.Beyond` as Markdown."""
    from .comparison import ANGLE_NOISE, BANDWIDTH, HIGH_BETA, PID_BANDWIDTH, format_estimators, format_tracking

    rows = {r.label: r for r in b.noisy}
    tde, best = rows.get("ADITSMC + tde (paper)"), rows.get("ADITSMC + momentum")
    out = [
        "Not in the paper. A real arm measures its angles with encoders; 1e-4 rad of angle noise is "
        "ordinary. The same arm, reference, torque noise and seed for every design; the same sensor; "
        f"every estimator at {BANDWIDTH:g} rad/s; the sliding-mode designs keep Table 1's gains and "
        "change only the estimator (`estimator=`, `ditsmc.controllers.estimators`). Baselines: DSMC "
        f"with no estimator (the model's gravity and Coriolis terms only) and β = {HIGH_BETA:g} (on the "
        "Ts² scale: 5 to 20 N·m per switch on this arm); computed torque (kp = 400 s⁻², kd = 40 s⁻¹); a PID with "
        f"gravity compensation tuned to {PID_BANDWIDTH:g} rad/s (`ditsmc.PID.from_bandwidth`). Every run "
        f"here is {b.duration:g} s long (max |e| and RMS after {b.transient:g} s), a short version of "
        "`ditsmc compare` (100 s runs, MuJoCo, step load, noise sweep: README, \"Beyond the paper\"); "
        f"{b.elapsed:.1f} s of wall time. µs/step is the controller's own `step` (the paper's laws "
        "with the one-step delay estimate run compiled, the others in NumPy), timed beside whatever "
        "else runs on the machine (`ditsmc reproduce` runs its seed batch and draws its figures meanwhile): "
        "compare the rows with each other.",
        "",
        f"**Extended Table 2.** Table 2's conditions (torque noise, exact measurements), over "
        f"{b.duration:g} s, the paper's three laws beside the baselines:",
        "",
        format_tracking(b.extended, reference="ADITSMC (paper, Table 1)", transient=b.transient),
        "",
        f"**With {ANGLE_NOISE:g} rad of angle noise** (velocity measured):",
        "",
        format_tracking(b.noisy, transient=b.transient),
        "",
    ]
    if tde is not None and best is not None and math.isfinite(best.iafv) and math.isfinite(tde.iafv):
        out += [f"The generalized-momentum observer cuts ADITSMC's IAFV {tde.iafv / best.iafv:.3g}× below the "
                f"one-step delay estimate's, with max |e| = {best.max_abs:.2g} rad after {b.transient:g} s "
                f"({'within' if best.max_abs <= 0.004 else 'outside'} 0.004 rad). The delay estimate differences "
                "the measured angle: its D̂ carries the noise at a derivative's gain, and through (S B)⁻¹ ≈ M/Ts "
                "into the torque; the momentum observer sees the angle only through M(q), C and G.", ""]
    out += ["**The estimators alone**, on the same measurements of the arm driven along q_c + 0.3 sin(1.5 t) "
            "by an ideal computed torque, against the lumped torque the law subtracts, (S B)⁻¹ S D: a "
            "20 N·m step, 10 sin(πt) N·m, Coulomb friction of 5 N·m; std at rest from the angle noise:",
            "", format_estimators(b.estimators), ""]
    return out


def _all_runs(study: "Study") -> list["Run"]:
    seen: dict[Any, Any] = {}
    for r in [*study.table2.values(), study.complex, *study.beta_none.values(), *study.literal.values(),
              *study.corrected.values()]:
        seen[r.spec] = r
    for row in study.noise_sweep.values():
        for r in row.values():
            seen[r.spec] = r
    return list(seen.values())
