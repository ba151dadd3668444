"""The claims map's statistics: one point's runs (:class:`PointData`), the verdict on each claim
there (:func:`judge`, :class:`Verdict`) and ADITSMC against DITSMC (:func:`difference`,
:class:`Difference`), by the Wilcoxon signed-rank test of :mod:`ditsmc.seed_stats` (the rules:
:mod:`ditsmc.claims_map`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..seed_stats import ALPHA, PairedTest, SeedTable, paired_test
from ..study import HEADLINE_BOUND, TABLE2_ORDER
from .definition import CLAIMS, MapSettings

__all__ = ["Difference", "PointData", "Verdict", "difference", "judge"]


@dataclass(frozen=True)
class PointData:
    """Every law's metrics at one point of one axis, by replica.

    Attributes
    ----------
    mse, iafv : dict of str to ndarray (R,)
    max_abs_error : dict of str to ndarray (R, 2)
    ok : dict of str to ndarray (R,) bool
    replicas : int
    """

    mse: dict[str, np.ndarray]
    iafv: dict[str, np.ndarray]
    max_abs_error: dict[str, np.ndarray]
    ok: dict[str, np.ndarray]
    replicas: int

    def table(self, settings: MapSettings) -> SeedTable:
        """As a :class:`~ditsmc.seed_stats.SeedTable` (replica r as seed r)."""
        return SeedTable(seeds=tuple(range(self.replicas)), mse=self.mse, iafv=self.iafv,
                         max_abs_error=self.max_abs_error, ok=self.ok, transient=settings.transient,
                         horizon=settings.duration)

    @property
    def deterministic(self) -> bool:
        """True when every replica of every law gave the same metrics (no noise at the point)."""
        return all(np.ptp(a) == 0 for d in (self.mse, self.iafv) for a in d.values()) and all(
            np.all(self.ok[name]) for name in self.ok)


@dataclass(frozen=True)
class Verdict:
    """One claim at one point.

    Attributes
    ----------
    holds : bool or None
        True "holds", False "fails", None "not established" (or no run finished).
    evidence : str
    deterministic : bool
        Judged from one noise-free run (every replica identical), not by the test.
    tests : dict of str to PairedTest
        The tests behind it (pair or ``"bound"`` -> test).
    diverged : int
        Replicas with a diverged run (of any law for an ordering claim, of ADITSMC for the
        headline); an ordering claim counts them, as worse than any finished run.
    label : str or None
        The headline's "mixed (k of R above)" (``holds`` None).
    """

    holds: bool | None
    evidence: str
    deterministic: bool = False
    tests: Mapping[str, PairedTest] = field(default_factory=dict)
    diverged: int = 0
    label: str | None = None

    @property
    def word(self) -> str:
        """"holds", "fails", "not established", or "mixed" (the headline: some replicas above
        the bound, see :func:`judge`)."""
        if self.holds is None and self.label is not None:
            return "mixed"
        return {True: "holds", False: "fails", None: "not established"}[self.holds]

    @property
    def cell(self) -> str:
        """The word with its detail, for a table cell."""
        text = self.label if self.word == "mixed" and self.label else self.word
        if self.deterministic:
            text += " (noise-free)"
        if self.diverged:
            text += f" ({self.diverged} replicas with a diverged run)"
        return text


@dataclass(frozen=True)
class Difference:
    """ADITSMC against DITSMC at one point, for one metric.

    Attributes
    ----------
    p_two_sided : float
        Wilcoxon signed-rank, two-sided (twice the smaller one-sided p, at most 1).
    relative : float
        Median over replicas of (ADITSMC - DITSMC) / DITSMC.
    effect : float
        |median of ADITSMC - DITSMC| / standard deviation over replicas of DITSMC's metric
        (inf when that is 0 and the difference is not).
    differs : bool
        Significant (p < ALPHA; for a noise-free point: unequal) and effect > 1: the two runs
        differ by more than the noise moves one of them.
    """

    p_two_sided: float
    relative: float
    effect: float
    differs: bool


def _deterministic_ordering(d: PointData, key: str) -> Verdict:
    metric, who = key.split("_")[0], key.split("_")[1].upper()
    values = {n: float(getattr(d, metric)[n][0]) for n in TABLE2_ORDER}
    others = [v for n, v in values.items() if n != who]
    holds = all(values[who] < v for v in others) if key.endswith("best") else all(values[who] > v for v in others)
    shown = ", ".join(f"{n} {values[n]:.6g}" for n in TABLE2_ORDER)
    return Verdict(holds, f"one noise-free run: {shown}", deterministic=True)


def _diverged_note(d: PointData) -> str:
    """"k of R replicas diverged (LAW k, ...)", or "" when every run finished."""
    bad = {n: int(np.count_nonzero(~d.ok[n])) for n in TABLE2_ORDER}
    if not any(bad.values()):
        return ""
    rows = int(np.count_nonzero(~np.logical_and.reduce([d.ok[n] for n in TABLE2_ORDER])))
    return (f"{rows} of {d.replicas} replicas have a diverged run ("
            + ", ".join(f"{n} {k}" for n, k in bad.items() if k) + "), each counted as worse than any finished run")


def _ordering(d: PointData, *, alpha: float, known: Mapping[str, Verdict] | None = None) -> dict[str, Verdict]:
    """The four ordering claims over every replica, diverged runs included.

    Unlike :func:`ditsmc.seed_stats.paired_claims` (Table 2, which leaves diverged seeds out) a
    diverged run is not dropped: it scores worse than any finished run (a value above every
    finished one at the point, so that a pair where only one law diverged is a difference larger
    than any between finished runs, and a pair where both diverged a tie), and a claim that a law
    has the lowest metric cannot hold where that law diverged in any replica ("not established"
    at best).  The evidence says how many replicas had a diverged run.  ``known``: this point's
    verdicts at another alpha (:func:`judge`'s), whose tests are taken instead of computed again.
    """
    note = _diverged_note(d)
    out: dict[str, Verdict] = {}
    for metric in ("mse", "iafv"):
        raw = getattr(d, metric)
        finite = np.concatenate([raw[n][d.ok[n]] for n in TABLE2_ORDER])
        finite = finite[np.isfinite(finite)]
        worst = 2.0 * float(np.max(np.abs(finite))) + 1.0 if finite.size else 1.0
        vals = {n: np.where(d.ok[n] & np.isfinite(raw[n]), raw[n], worst) for n in TABLE2_ORDER}
        for who, role in (("ADITSMC", "best"), ("DSMC", "worst")):
            key = f"{metric}_{who.lower()}_{role}"
            tests: dict[str, PairedTest] = {}
            parts = []
            for other in (n for n in TABLE2_ORDER if n != who):
                lo, hi = (who, other) if role == "best" else (other, who)
                t = known[key].tests[other] if known is not None else paired_test(vals[lo], vals[hi])
                tests[other] = t
                parts.append(f"{lo} < {hi} in {100 * t.fraction:.0f} % of {t.n} replicas "
                             f"(p = {t.p_less:.2g}; reverse p = {t.p_greater:.2g})")
            holds: bool | None
            if all(t.p_less < alpha for t in tests.values()):
                holds = True
            elif any(t.p_greater < alpha for t in tests.values()):
                holds = False
            else:
                holds = None
            if holds is True and role == "best" and not np.all(d.ok[who]):
                holds = None  # the lowest metric is not claimed for a law that diverged
            out[key] = Verdict(holds, "; ".join(parts + ([note] if note else [])), tests=tests,
                               diverged=int(np.count_nonzero(~np.logical_and.reduce([d.ok[n] for n in TABLE2_ORDER]))))
    return {k: out[k] for k in ("mse_aditsmc_best", "iafv_aditsmc_best", "mse_dsmc_worst", "iafv_dsmc_worst")}


def _headline(d: PointData, *, det: bool, alpha: float, bound: float, known: Verdict | None = None) -> Verdict:
    """The headline, a bound on every run: see :func:`judge`."""
    e = np.max(d.max_abs_error["ADITSMC"], axis=1)
    ok = d.ok["ADITSMC"]
    R = d.replicas
    if not np.all(ok):
        k = int(np.count_nonzero(~ok))
        return Verdict(False, f"ADITSMC diverged in {k} of {R} replicas", diverged=k)
    if det:
        return Verdict(bool(e[0] <= bound), f"one noise-free run: max |e| = {e[0]:.3g} rad", deterministic=True)
    above = int(np.count_nonzero(e > bound))
    t = known.tests["bound"] if known is not None else paired_test(e, np.full_like(e, bound))
    evidence = (f"max |e| median {np.median(e):.3g} rad, worst {np.max(e):.3g} rad; above {bound:g} in {above} of "
                f"{R} replicas (median above: p = {t.p_greater:.2g})")
    if above == 0:
        return Verdict(True, evidence, tests={"bound": t})
    if t.p_greater < alpha:
        return Verdict(False, evidence, tests={"bound": t})
    return Verdict(None, evidence, tests={"bound": t}, label=f"mixed ({above} of {R} above)")


def judge(d: PointData, settings: MapSettings, *, alpha: float = ALPHA,
          bound: float = HEADLINE_BOUND, known: Mapping[str, Verdict] | None = None) -> dict[str, Verdict]:
    """Every claim of :data:`CLAIMS` at one point.

    * The ordering claims: :func:`_ordering` (every replica, a diverged run worse than any
      finished one), or at a noise-free point the one run's order.
    * The headline, a bound on every run (per run, per joint): "holds" when ADITSMC finished in
      every replica and stayed within ``bound`` in every one; "fails" when it diverged in any
      replica, or the median of max_j |e_j| - bound over the replicas is significantly above 0
      (one-sample signed-rank, p < ``alpha``); otherwise "mixed (k of R above)": some replicas
      exceed the bound but not a significant majority.  At a noise-free point: the one run.

    ``known``: this point's verdicts judged before (at another ``alpha``, the same ``bound``):
    their signed-rank tests do not depend on alpha and are reused, not computed again
    (:func:`bonferroni_changes` judges every point a second time).
    """
    det = d.deterministic
    if det:
        out = {key: _deterministic_ordering(d, key) for key in CLAIMS if key != "headline_paper"}
    else:
        out = _ordering(d, alpha=alpha, known=known)
    out["headline_paper"] = _headline(d, det=det, alpha=alpha, bound=bound,
                                      known=None if known is None else known["headline_paper"])
    return out


def difference(d: PointData, metric: str, *, alpha: float = ALPHA, test: PairedTest | None = None) -> Difference:
    """ADITSMC against DITSMC on ``metric`` (``"mse"`` or ``"iafv"``) at one point.

    ``test``: ``paired_test(ADITSMC, DITSMC)`` of ``metric`` if already computed (by
    :func:`judge`, for the claim "ADITSMC has the lowest ..."), to not compute it twice."""
    keep = d.ok["ADITSMC"] & d.ok["DITSMC"]
    a, b = getattr(d, metric)["ADITSMC"][keep], getattr(d, metric)["DITSMC"][keep]
    if a.size < 2:
        return Difference(math.nan, math.nan, math.nan, False)
    diff = a - b
    rel = float(np.median(diff / b))
    spread = 0.0 if d.deterministic else float(np.std(b, ddof=1))  # identical copies: no spread
    med = abs(float(np.median(diff)))
    effect = med / spread if spread > 0 else (math.inf if med > 0 else 0.0)
    if d.deterministic:
        p = 0.0 if med > 0 else 1.0
    else:
        t = test if test is not None and test.n == a.size else paired_test(a, b)
        p = min(1.0, 2.0 * min(t.p_less, t.p_greater))
    return Difference(p, rel, effect, bool(p < alpha and effect > 1.0))
