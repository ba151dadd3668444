"""Table 2 over many seeds: mean ± 95 % confidence interval per cell, and the paper's orderings
judged by paired comparisons over the seeds.

A seed fixes the torque noise d(k), and the same seed gives every controller the same noise, so
the three controllers' metrics at one seed form a matched set.  Each ordering claim of Table 2
("ADITSMC has the lowest MSE", ...) is a set of pairwise comparisons (ADITSMC against DITSMC,
ADITSMC against DSMC); each pair is judged by the Wilcoxon signed-rank test on the per-seed
differences (:func:`scipy.stats.wilcoxon`, one-sided), beside the fraction of seeds in which the
stated order holds (sign consistency).

The claim holds when every pair's one-sided test of the claimed direction has p < :data:`ALPHA`
(an intersection-union test: the claim needs all its pairs, so no multiplicity correction is
owed); it does not hold when some pair is significant in the opposite direction; otherwise it is
not established.  Seeds where any controller diverged are left out of every cell and test (the
count is reported).

This module computes from arrays and imports nothing of the simulation; :mod:`ditsmc.reproduce`
runs the seeds (:func:`ditsmc.reproduce.run_seeds`) and :mod:`ditsmc.report` writes them up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .study import TABLE2_ORDER, _g, md_cell

__all__ = [
    "ALPHA", "CONFIDENCE", "PAIRED_TEST", "PairedClaim", "PairedTest", "SEED_COLUMNS", "SeedTable", "format_seed_table",
    "mean_ci", "paired_claims", "paired_test",
]

#: Columns of ``table2_seeds.csv``.
SEED_COLUMNS = ("seed", "controller", "status", "mse", "iafv", "max_abs_e1", "max_abs_e2")
#: Confidence level of the intervals.
CONFIDENCE = 0.95
#: Significance level of the paired tests (one-sided).
ALPHA = 0.05
#: The paired test, as the report names it.
PAIRED_TEST = "Wilcoxon signed-rank test (scipy.stats.wilcoxon), one-sided, paired by seed"


def mean_ci(values: Sequence[float] | np.ndarray, *, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """Mean and two-sided Student-t confidence interval of the mean.

    ``mean ± t_{(1+confidence)/2, n-1} · s / sqrt(n)``, s the sample standard deviation (ddof 1);
    the same as ``scipy.stats.t.interval(confidence, n - 1, loc=mean, scale=s / sqrt(n))``.

    Parameters
    ----------
    values : array_like (n,)
        At least two finite numbers.
    confidence : float
        In (0, 1).

    Returns
    -------
    (mean, low, high) : tuple of float

    Raises
    ------
    ValueError
        Naming ``values`` or ``confidence`` and what is wrong.
    """
    from scipy import stats

    if not (isinstance(confidence, float | int) and 0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be a number in (0, 1), got {confidence!r}")
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"values must be a 1-D sequence of at least two numbers, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite (a diverged run has no score: leave it out)")
    mean = float(np.mean(x))
    half = float(stats.t.ppf(0.5 + confidence / 2.0, x.size - 1) * np.std(x, ddof=1) / math.sqrt(x.size))
    return mean, mean - half, mean + half


@dataclass(frozen=True)
class PairedTest:
    """One paired comparison "a < b" over seeds.

    Attributes
    ----------
    n : int
        Seeds compared.
    p_less : float
        One-sided p-value of the Wilcoxon signed-rank test of a - b, alternative "a < b".
    p_greater : float
        The same, alternative "a > b".
    fraction : float
        Fraction of the seeds with a < b strictly (sign consistency).
    """

    n: int
    p_less: float
    p_greater: float
    fraction: float


def paired_test(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> PairedTest:
    """Wilcoxon signed-rank test of the paired differences ``a - b`` (both directions).

    Zero differences are dropped (``zero_method="wilcox"``); when every difference is zero the
    p-values are 1 (no evidence either way).  scipy chooses the exact null distribution for
    n <= 50 without ties, the normal approximation otherwise (``method="auto"``).

    Raises
    ------
    ValueError
        When ``a`` and ``b`` are not 1-D of one length >= 1, or not finite.
    """
    from scipy import stats

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.ndim != 1 or x.shape != y.shape or x.size < 1:
        raise ValueError(f"a and b must be 1-D of the same length >= 1, got shapes {x.shape} and {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("a and b must be finite (a diverged run has no score: leave it out)")
    d = x - y
    fraction = float(np.mean(d < 0))
    if not np.any(d != 0):
        return PairedTest(n=int(x.size), p_less=1.0, p_greater=1.0, fraction=fraction)
    p_less = float(stats.wilcoxon(d, zero_method="wilcox", alternative="less").pvalue)
    p_greater = float(stats.wilcoxon(d, zero_method="wilcox", alternative="greater").pvalue)
    return PairedTest(n=int(x.size), p_less=p_less, p_greater=p_greater, fraction=fraction)


@dataclass(frozen=True)
class SeedTable:
    """Table 2's metrics at every seed (what :func:`ditsmc.reproduce.run_seeds` computed).

    Attributes
    ----------
    seeds : tuple of int (S,)
    mse, iafv : dict of str to ndarray (S,)
        Controller -> eq. 65 (rad²) / eq. 66 (N·m) per seed.
    max_abs_error : dict of str to ndarray (S, n)
        Controller -> max |e| per joint after ``transient``, rad.
    ok : dict of str to ndarray (S,) bool
        Controller -> whether the run finished.
    transient : float
        s.
    horizon : float
        s.
    elapsed : float
        Wall time of the batch, s.
    """

    seeds: tuple[int, ...]
    mse: dict[str, np.ndarray]
    iafv: dict[str, np.ndarray]
    max_abs_error: dict[str, np.ndarray]
    ok: dict[str, np.ndarray]
    transient: float
    horizon: float
    elapsed: float = 0.0

    @property
    def finished(self) -> np.ndarray:
        """(S,) bool: seeds where every controller finished (the ones the statistics use)."""
        return np.logical_and.reduce([self.ok[name] for name in TABLE2_ORDER])

    @property
    def n_finished(self) -> int:
        return int(np.count_nonzero(self.finished))

    def describe(self) -> str:
        first, last = self.seeds[0], self.seeds[-1]
        left = len(self.seeds) - self.n_finished
        out = (f"{len(self.seeds)} seeds ({first}-{last}), {self.horizon:g} s per run, "
               f"{3 * len(self.seeds)} runs in {self.elapsed:.1f} s")
        if left:
            out += f"; {left} seed{'s' if left > 1 else ''} left out (a run diverged)"
        return out

    def rows(self) -> list[dict[str, object]]:
        """One dict per (seed, controller) with :data:`SEED_COLUMNS` (``table2_seeds.csv``)."""
        out: list[dict[str, object]] = []
        for i, seed in enumerate(self.seeds):
            for name in TABLE2_ORDER:
                ok = bool(self.ok[name][i])
                e = self.max_abs_error[name][i]
                out.append({"seed": seed, "controller": name, "status": "ok" if ok else "diverged",
                            "mse": float(self.mse[name][i]), "iafv": float(self.iafv[name][i]),
                            "max_abs_e1": float(e[0]) if ok else None, "max_abs_e2": float(e[1]) if ok else None})
        return out

    def cells(self, name: str) -> dict[str, tuple[float, float, float] | None]:
        """Controller ``name``'s mean and CI per column (``mse``, ``iafv``, ``max_abs_e1``, ...);
        None where fewer than two seeds finished."""
        keep = self.finished
        cols = {"mse": self.mse[name][keep], "iafv": self.iafv[name][keep]}
        for j in range(self.max_abs_error[name].shape[1]):
            cols[f"max_abs_e{j + 1}"] = self.max_abs_error[name][keep, j]
        return {k: (mean_ci(v) if v.size >= 2 else None) for k, v in cols.items()}


def _pm(cell: tuple[float, float, float] | None) -> str:
    if cell is None:
        return "-"
    mean, low, high = cell
    return f"{_g(mean)} ± {_g((high - low) / 2, 2)}"


def format_seed_table(table: SeedTable, *, markdown: bool = False) -> str:
    """Table 2 over the seeds: mean ± half-width of the 95 % CI per cell."""
    n_joints = next(iter(table.max_abs_error.values())).shape[1]
    head = ["Controller", "MSE (rad²)", "IAFV (N·m)",
            *(f"max|e{j + 1}| >{table.transient:g} s (rad)" for j in range(n_joints)), "seeds"]
    body = []
    for name in TABLE2_ORDER:
        c = table.cells(name)
        body.append([name, _pm(c["mse"]), _pm(c["iafv"]), *(_pm(c[f"max_abs_e{j + 1}"]) for j in range(n_joints)),
                     str(table.n_finished)])
    if markdown:
        lines = ["| " + " | ".join(md_cell(h) for h in head) + " |",
                 "|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|"]
        lines += ["| " + " | ".join(md_cell(x) for x in b) + " |" for b in body]
        return "\n".join(lines)
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    fmt = lambda cells: "  ".join(x.ljust(w) if i == 0 else x.rjust(w)  # noqa: E731
                                  for i, (x, w) in enumerate(zip(cells, widths))).rstrip()
    return "\n".join([fmt(head), fmt(["-" * w for w in widths]), *(fmt(b) for b in body)])


@dataclass(frozen=True)
class PairedClaim:
    """One of Table 2's ordering claims judged over the seeds.

    Attributes
    ----------
    key : str
        As :class:`ditsmc.study.Claim`'s: ``"mse_aditsmc_best"``, ...
    paper : str
    holds : bool or None
        True: every pair significant in the claimed direction; False: some pair significant in
        the opposite one; None: not established (or fewer than two seeds finished).
    evidence : str
        Per pair: the fraction of seeds in the claimed order and both one-sided p-values.
    tests : dict of str to PairedTest
        The other controller -> the test of "claimed-better < claimed-worse".
    """

    key: str
    paper: str
    holds: bool | None
    evidence: str
    tests: Mapping[str, PairedTest]

    @property
    def verdict(self) -> str:
        return {True: "holds", False: "does not hold", None: "not established"}[self.holds]


def _p(p: float) -> str:
    return f"{p:.2g}" if p >= 1e-3 else f"{p:.1e}"


def paired_claims(table: SeedTable, *, alpha: float = ALPHA) -> tuple[PairedClaim, ...]:
    """The four ordering claims of Table 2 judged by :func:`paired_test` over the seeds.

    Returns
    -------
    tuple of PairedClaim
        ``mse_aditsmc_best``, ``iafv_aditsmc_best``, ``mse_dsmc_worst``, ``iafv_dsmc_worst``.
    """
    keep = table.finished
    claims = []
    for who, role in (("ADITSMC", "best"), ("DSMC", "worst")):
        for metric, label in (("mse", "MSE"), ("iafv", "IAFV")):
            key = f"{metric}_{who.lower()}_{role}"
            paper = f"{who} has the {'lowest' if role == 'best' else 'highest'} {label}"
            if np.count_nonzero(keep) < 2:
                claims.append(PairedClaim(key, paper, None, "fewer than two seeds finished", {}))
                continue
            values = getattr(table, metric)
            tests: dict[str, PairedTest] = {}
            parts = []
            for other in (n for n in TABLE2_ORDER if n != who):
                lo, hi = (who, other) if role == "best" else (other, who)
                t = paired_test(values[lo][keep], values[hi][keep])
                tests[other] = t
                parts.append(f"{lo} < {hi} in {100 * t.fraction:.0f} % of {t.n} seeds "
                             f"(p = {_p(t.p_less)}; reverse p = {_p(t.p_greater)})")
            if all(t.p_less < alpha for t in tests.values()):
                holds: bool | None = True
            elif any(t.p_greater < alpha for t in tests.values()):
                holds = False
            else:
                holds = None
            claims.append(PairedClaim(key, paper, holds, "; ".join(parts), tests))
    order = ("mse_aditsmc_best", "iafv_aditsmc_best", "mse_dsmc_worst", "iafv_dsmc_worst")
    by = {c.key: c for c in claims}
    return tuple(by[k] for k in order)
