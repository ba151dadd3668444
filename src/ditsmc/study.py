"""The paper's study as data: what a run of ``ditsmc reproduce`` planned, computed and claims.

The types (:class:`RunSpec`, :class:`Run`, :class:`Settings`, :class:`Machine`, :class:`Study`,
:class:`Claim`), Table 2 as rows and text, and the check of the paper's claims.  The modules
that compute a study (:mod:`ditsmc.reproduce`), draw it (:mod:`ditsmc.figures`) and write it up
(:mod:`ditsmc.report`) all import this one, and it imports none of them.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import os
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ._validation import one_of, positive_float, seed_value
from .metrics import Metrics
from .paper import CONTROLLERS, PAPER_DURATION, PAPER_TABLE2, PAPER_TORQUE_NOISE_STD, PAPER_TS
from .results import SimulationResult

__all__ = [
    "COMPARISON_WINDOW", "Claim", "DEFAULT_NOISE_LEVELS", "HEADLINE_BOUND", "Machine",
    "NOISE_SWEEP_COLUMNS", "Run", "RunSpec", "Settings", "Study", "TABLE2_COLUMNS", "TABLE2_ORDER",
    "TRANSIENT", "Variant", "check_claims", "claims_statement", "csv_text", "format_table2",
    "git_revision", "md_cell", "noise_sweep_rows", "table2_rows",
]

Variant = Literal["corrected", "literal"]
#: The three controllers of Table 2, in the paper's row order.
TABLE2_ORDER = ("ADITSMC", "DITSMC", "DSMC")
#: Torque-noise levels (N*m) of the report's noise-sensitivity table; the run's own level is
#: always added.
DEFAULT_NOISE_LEVELS = (0.0, 0.02, PAPER_TORQUE_NOISE_STD, 0.08)
#: The paper's headline claim: |e| <= 0.004 rad per joint after the start-up (§4.3, §5).
HEADLINE_BOUND = 0.004
#: The start-up excluded from max |e| (s), as in ``ditsmc.evaluate``.
TRANSIENT = 20.0
#: Length (s) of the corrected runs shown beside the literal ones when the corrected runs are
#: not otherwise part of the study (``--variant literal``).
COMPARISON_WINDOW = 2.0
TABLE2_COLUMNS = (
    "controller", "reference", "formulation", "status", "diverged_at_step", "samples",
    "mse", "iafv", "max_abs_e1", "max_abs_e2", "paper_mse", "paper_iafv", "mse_ratio", "iafv_ratio",
)
NOISE_SWEEP_COLUMNS = ("noise_std", "controller", "status", "mse", "iafv", "max_abs_e1", "max_abs_e2")


# ====================================================================== runs
@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run of the reproduction, as plain values (hashable, picklable).

    Parameters
    ----------
    controller : {"ADITSMC", "DITSMC", "DSMC"}
    reference : {"paper", "complex"}
        §4.2's reference (Figures 3-10, Table 2) or §4.3's (Figures 11-12).
    formulation : {"corrected", "literal"}
        See :mod:`ditsmc.controllers.base`.
    noise : float
        Standard deviation of the white torque noise d(k), N*m (>= 0).
    horizon : float
        Run length in s (> 0).
    seed : int
        Seed of the noise (>= 0).
    beta_scaling : {"ts2", "none"} or None
        DSMC and DITSMC only; None keeps the controller's default for the formulation.
    """

    controller: str
    reference: str = "paper"
    formulation: str = "corrected"
    noise: float = PAPER_TORQUE_NOISE_STD
    horizon: float = PAPER_DURATION
    seed: int = 0
    beta_scaling: str | None = None

    def __post_init__(self) -> None:
        one_of("controller", self.controller, tuple(CONTROLLERS))
        one_of("reference", self.reference, ("paper", "complex"))
        one_of("formulation", self.formulation, ("corrected", "literal"))
        object.__setattr__(self, "noise", positive_float("noise", self.noise, allow_zero=True))
        object.__setattr__(self, "horizon", positive_float("horizon", self.horizon))
        seed_value("seed", self.seed)
        if self.beta_scaling is not None:
            one_of("beta_scaling", self.beta_scaling, ("ts2", "none"))
            if self.controller == "ADITSMC":
                raise ValueError("beta_scaling applies to DSMC and DITSMC only (ADITSMC has no constant beta)")

    @property
    def label(self) -> str:
        """A short unique name, also the file stem of its saved result."""
        parts = [self.reference, self.controller, self.formulation, f"noise{self.noise:g}",
                 f"{self.horizon:g}s", f"seed{self.seed}"]
        if self.beta_scaling is not None:
            parts.append(f"beta-{self.beta_scaling}")
        return "_".join(parts)

    def describe(self) -> str:
        """Human-readable one-liner for progress lines."""
        beta = f", beta {self.beta_scaling}" if self.beta_scaling else ""
        return (f"{self.controller:<7} {self.formulation:<9} {self.reference:<7} "
                f"noise {self.noise:<6g} {self.horizon:g} s{beta}")


@dataclass(frozen=True)
class Run:
    """A finished run: its spec, result, metrics and wall time.

    Attributes
    ----------
    spec : RunSpec
    result : SimulationResult
        ``status="diverged"`` with the samples before the divergence when the run diverged.
    metrics : Metrics
        Over the whole run (MSE, IAFV) and after ``metrics.transient`` (max |e|, RMS); for a
        diverged run, over the samples before the divergence with no transient excluded.
    elapsed : float
        Wall time of the simulation, s.
    """

    spec: RunSpec
    result: SimulationResult
    metrics: Metrics
    elapsed: float

    @property
    def ok(self) -> bool:
        return self.result.ok

    @property
    def divergence(self) -> str:
        """'' for a finished run, else 'diverged at step k (t = ... s): cause'."""
        if self.ok:
            return ""
        r = self.result
        return f"diverged at step {r.diverged_at} (t = {r.diverged_at * PAPER_TS:.2f} s): {r.cause}"


# ====================================================================== the study
@dataclass(frozen=True)
class Machine:
    """Where a study ran."""

    platform: str
    processor: str
    cpu_count: int
    python: str
    numpy: str
    scipy: str
    ditsmc: str
    git: str

    @classmethod
    def here(cls) -> "Machine":
        import scipy

        from . import __version__

        return cls(
            platform=platform.platform(),
            processor=_cpu_model(),
            cpu_count=_cpu_count(),
            python=platform.python_version(),
            numpy=np.__version__,
            scipy=scipy.__version__,
            ditsmc=__version__,
            git=git_revision(),
        )

    def describe(self) -> str:
        return (f"{self.platform}, {self.processor}, {self.cpu_count} CPUs; Python {self.python}, "
                f"NumPy {self.numpy}, SciPy {self.scipy}; ditsmc {self.ditsmc} ({self.git})")


@dataclass(frozen=True)
class Settings:
    """The settings a study ran with.

    Attributes
    ----------
    variant : {"corrected", "literal"}
        Formulation of Table 2's runs and of the complex-reference run.
    horizon : float
        Length of every run, s.
    seed : int
    noise : float
        Torque-noise standard deviation of Table 2's runs, N*m.
    noise_levels : tuple of float
        Levels of the noise-sensitivity table, N*m (empty: no sweep).
    transient : float
        Start-up excluded from max |e|, s: 20 s, or half the horizon if that is shorter.
    compare_beta : bool
        Whether DSMC and DITSMC were also run with beta as printed (``beta_scaling="none"``).
    """

    variant: str
    horizon: float
    seed: int
    noise: float
    noise_levels: tuple[float, ...]
    transient: float
    compare_beta: bool

    @property
    def is_default(self) -> bool:
        """True for the paper's settings: corrected, 500 s, seed 0, the calibrated noise."""
        return (self.variant == "corrected" and self.horizon == PAPER_DURATION and self.seed == 0
                and self.noise == PAPER_TORQUE_NOISE_STD)

    def describe(self) -> str:
        return (f"variant {self.variant}, horizon {self.horizon:g} s, seed {self.seed}, "
                f"torque noise {self.noise:g} N·m, transient {self.transient:g} s, Ts {PAPER_TS:g} s")


@dataclass(frozen=True)
class Study:
    """Everything the reproduction computed.

    Attributes
    ----------
    settings : Settings
    machine : Machine
    table2 : dict of str to Run
        §4.2's reference, one run per controller (``TABLE2_ORDER``), in ``settings.variant``.
    complex : Run
        ADITSMC on §4.3's complex reference (Figures 11-12), in ``settings.variant``.
    noise_sweep : dict of float to dict of str to Run
        Noise level (N*m) -> controller -> run, corrected formulation, §4.2's reference.
    beta_none : dict of str to Run
        DSMC and DITSMC with beta applied as printed (corrected formulation, run's noise).
    literal : dict of str to Run
        Each controller in the literal formulation on §4.2's reference (the runs diverge).
    corrected : dict of str to Run
        The same in the corrected formulation (for the side-by-side figure).
    elapsed : float
        Wall time of all simulations, s.
    beyond : ditsmc.comparison.Beyond or None
        The report's section "Beyond the paper" (estimators and baselines), when it ran.
    seeds : ditsmc.seed_stats.SeedTable or None
        Table 2 over many seeds (:func:`ditsmc.reproduce.with_seeds`), when it ran.
    claims_map : ditsmc.claims_map.ClaimsMap or None
        Where the paper's claims hold over beta's scaling, zeta, the noise and c
        (:func:`ditsmc.claims_map.with_claims_map`), when it ran.
    """

    settings: Settings
    machine: Machine
    table2: dict[str, Run]
    complex: Run
    noise_sweep: dict[float, dict[str, Run]] = field(default_factory=dict)
    beta_none: dict[str, Run] = field(default_factory=dict)
    literal: dict[str, Run] = field(default_factory=dict)
    corrected: dict[str, Run] = field(default_factory=dict)
    elapsed: float = 0.0
    beyond: Any = None
    seeds: Any = None
    claims_map: Any = None

    @property
    def ok(self) -> bool:
        """True when none of Table 2's runs nor the complex-reference run diverged."""
        return all(r.ok for r in self.table2.values()) and self.complex.ok

    def main_runs(self) -> list[Run]:
        return [*self.table2.values(), self.complex]

# ====================================================================== Table 2
def table2_rows(study: Study) -> list[dict[str, Any]]:
    """Table 2, ours beside the paper's: one dict per controller with :data:`TABLE2_COLUMNS`.

    For a diverged run, MSE and IAFV cover the samples before the divergence, and max |e| and
    the ratios are None (there is no sample after the transient to compare).
    """
    rows = []
    for name in TABLE2_ORDER:
        r = study.table2[name]
        paper_mse, paper_iafv = PAPER_TABLE2[name]
        m = r.metrics
        rows.append({
            "controller": name,
            "reference": r.spec.reference,
            "formulation": r.spec.formulation,
            "status": r.result.status,
            "diverged_at_step": r.result.diverged_at,
            "samples": len(r.result.t),
            "mse": m.mse,
            "iafv": m.iafv,
            "max_abs_e1": float(m.max_abs_error[0]) if r.ok else None,
            "max_abs_e2": float(m.max_abs_error[1]) if r.ok else None,
            "paper_mse": paper_mse,
            "paper_iafv": paper_iafv,
            "mse_ratio": m.mse / paper_mse if r.ok else None,
            "iafv_ratio": m.iafv / paper_iafv if r.ok else None,
        })
    return rows


def _g(x: Any, digits: int = 3) -> str:
    """A number for tables: 3 significant digits, '-' for None or NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return str(x)
    return f"{x:.{digits - 1}e}"


def md_cell(text: str) -> str:
    """``text`` safe inside a Markdown table cell (a literal | would end the cell)."""
    return str(text).replace("|", "\\|")


def format_table2(study: Study, *, markdown: bool = False) -> str:
    """Table 2 as text (terminal) or a Markdown table (report).

    Columns: controller, our MSE and IAFV, the paper's, the ratios ours/paper, max |e| per joint
    after the transient, and the status.
    """
    rows = table2_rows(study)
    head = ["Controller", "MSE (rad²)", "paper MSE", "ratio", "IAFV (N·m)", "paper IAFV", "ratio",
            f"max|e1| >{study.settings.transient:g} s (rad)", f"max|e2| >{study.settings.transient:g} s (rad)",
            "status"]
    body = []
    for row in rows:
        status = "ok" if row["status"] == "ok" else f"diverged at step {row['diverged_at_step']}"
        body.append([row["controller"], _g(row["mse"]), _g(row["paper_mse"]), _ratio(row["mse_ratio"]),
                     _g(row["iafv"]), _g(row["paper_iafv"]), _ratio(row["iafv_ratio"]),
                     _g(row["max_abs_e1"]), _g(row["max_abs_e2"]), status])
    if markdown:
        lines = ["| " + " | ".join(md_cell(h) for h in head) + " |",
                 "|" + "|".join(["---"] + ["---:"] * 8 + ["---"]) + "|"]
        lines += ["| " + " | ".join(md_cell(c) for c in b) + " |" for b in body]
        return "\n".join(lines)
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    fmt = lambda cells: "  ".join(c.ljust(w) if i in (0, 9) else c.rjust(w)  # noqa: E731
                                  for i, (c, w) in enumerate(zip(cells, widths))).rstrip()
    lines = [fmt(head), fmt(["-" * w for w in widths])] + [fmt(b) for b in body]
    return "\n".join(lines)


def _ratio(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.3g}"


def csv_text(columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: ("" if row[k] is None else (repr(float(row[k])) if isinstance(row[k], float) else row[k]))
                    for k in columns})
    return buf.getvalue()


def noise_sweep_rows(study: Study) -> list[dict[str, Any]]:
    """The noise-sensitivity table: one dict per (level, controller) with NOISE_SWEEP_COLUMNS."""
    rows = []
    for level, row in study.noise_sweep.items():
        for name in TABLE2_ORDER:
            r = row[name]
            rows.append({
                "noise_std": level, "controller": name, "status": r.result.status,
                "mse": r.metrics.mse, "iafv": r.metrics.iafv,
                "max_abs_e1": float(r.metrics.max_abs_error[0]) if r.ok else None,
                "max_abs_e2": float(r.metrics.max_abs_error[1]) if r.ok else None,
            })
    return rows


# ====================================================================== the paper's claims
@dataclass(frozen=True)
class Claim:
    """One of the paper's claims, checked against our numbers.

    Attributes
    ----------
    key : str
        ``"mse_aditsmc_best"``, ``"iafv_aditsmc_best"``, ``"mse_dsmc_worst"``,
        ``"iafv_dsmc_worst"``, ``"headline_paper"``, ``"headline_complex"``.
    paper : str
        What the paper claims.
    holds : bool or None
        None when it cannot be decided (a run diverged, or was not part of the study).
    evidence : str
        Our numbers.
    """

    key: str
    paper: str
    holds: bool | None
    evidence: str

    @property
    def verdict(self) -> str:
        return {True: "holds", False: "does not hold", None: "cannot be checked"}[self.holds]


def _distinct(values: Sequence[float]) -> list[str]:
    """Format values with the fewest significant digits (3 to 8) that keep unequal values
    distinct, so that a printed ranking shows the order it states."""
    for digits in range(3, 9):
        out = [f"{v:.{digits - 1}e}" for v in values]
        if len(set(out)) == len(set(values)):
            return out
    return out


def _ranking(runs: Mapping[str, Run], attr: str, unit: str) -> str:
    items = sorted(((getattr(r.metrics, attr), name) for name, r in runs.items()))
    texts = _distinct([v for v, _ in items])
    parts = [f"{name} {t}" for (_, name), t in zip(items, texts)]
    seps = [" = " if items[i][0] == items[i + 1][0] else " < " for i in range(len(items) - 1)]
    return "".join(p + s for p, s in zip(parts, seps + [""])) + f" {unit}"


def check_claims(
    table2: Mapping[str, Run], complex_run: Run | None = None, *, bound: float = HEADLINE_BOUND,
) -> tuple[Claim, ...]:
    """Check the paper's orderings and headline against our runs.

    Parameters
    ----------
    table2 : mapping of str to Run
        The three controllers on §4.2's reference.
    complex_run : Run, optional
        ADITSMC on the complex reference; without it the second headline claim is None.
    bound : float
        The headline bound on |e| per joint after the transient, rad.

    Returns
    -------
    tuple of Claim
        MSE: ADITSMC lowest; IAFV: ADITSMC lowest; MSE: DSMC highest; IAFV: DSMC highest
        (Table 2, §4.3); |e| <= bound on §4.2's and on the complex reference (§4.3, §5).
    """
    missing = set(TABLE2_ORDER) - set(table2)
    if missing:
        raise ValueError(f"table2 must hold runs of {', '.join(TABLE2_ORDER)}; missing {sorted(missing)}")
    runs = {name: table2[name] for name in TABLE2_ORDER}
    diverged = [f"{name} diverged at step {r.result.diverged_at}" for name, r in runs.items() if not r.ok]
    claims = []
    for metric, unit, label in (("mse", "rad²", "MSE"), ("iafv", "N·m", "IAFV")):
        values = {name: getattr(r.metrics, metric) for name, r in runs.items()}
        rank = _ranking(runs, metric, unit) if not diverged else "; ".join(diverged)
        best = None if diverged else all(values["ADITSMC"] < v for k, v in values.items() if k != "ADITSMC")
        claims.append(Claim(f"{metric}_aditsmc_best", f"ADITSMC has the lowest {label}", best, rank))
    for metric, unit, label in (("mse", "rad²", "MSE"), ("iafv", "N·m", "IAFV")):
        values = {name: getattr(r.metrics, metric) for name, r in runs.items()}
        rank = _ranking(runs, metric, unit) if not diverged else "; ".join(diverged)
        worst = None if diverged else all(values["DSMC"] > v for k, v in values.items() if k != "DSMC")
        claims.append(Claim(f"{metric}_dsmc_worst", f"DSMC has the highest {label}", worst, rank))
    for key, ref, run in (("headline_paper", "§4.2's reference", runs["ADITSMC"]),
                          ("headline_complex", "the complex reference", complex_run)):
        paper = f"ADITSMC keeps |e| <= {bound:g} rad per joint after the start-up on {ref}"
        if run is None:
            claims.append(Claim(key, paper, None, "not run"))
        elif not run.ok:
            claims.append(Claim(key, paper, False, f"ADITSMC {run.divergence}"))
        else:
            m = run.metrics
            e = ", ".join(f"{v:.3g}" for v in m.max_abs_error)
            claims.append(Claim(key, paper, bool(np.all(m.max_abs_error <= bound)),
                                f"max |e| after {m.transient:g} s = ({e}) rad"))
    return tuple(claims)


def claims_statement(claims: Sequence[Claim], settings: Settings | None = None, *,
                     paired: Sequence[Any] | None = None, n_seeds: int | None = None,
                     seed: int | None = None) -> str:
    """The report's statement of which of the paper's claims hold, generated from ``claims``.

    One summary sentence, then one line per claim: verdict, the paper's claim, our numbers.

    Parameters
    ----------
    claims : sequence of Claim
        At the study's seed (:func:`check_claims`).
    settings : Settings, optional
    paired : sequence of ditsmc.seed_stats.PairedClaim, optional
        The ordering claims judged over many seeds (:func:`ditsmc.seed_stats.paired_claims`):
        a second summary sentence, and each ordering claim's line gains the paired verdict.
    n_seeds : int, optional
        Seeds behind ``paired`` (for the text).
    seed : int, optional
        The seed of ``claims`` (for the text; default ``settings.seed``).
    """
    by = {c.key: c for c in claims}
    ctx = f" ({settings.describe()})" if settings is not None else ""

    def pair(a: str, b: str) -> str:
        va, vb = by[a].holds, by[b].holds
        if va is None or vb is None:
            return "cannot be checked (a run diverged)"
        if va and vb:
            return "holds"
        if not va and not vb:
            return "does not hold"
        return "holds only in part"

    mse_order = pair("mse_aditsmc_best", "mse_dsmc_worst")
    iafv_order = pair("iafv_aditsmc_best", "iafv_dsmc_worst")
    head = pair("headline_paper", "headline_complex")
    lines = [
        f"For our implementation{ctx}: the paper's MSE ordering (ADITSMC best, DSMC worst) {mse_order}; "
        f"its IAFV ordering (ADITSMC best, DSMC worst) {iafv_order}; its headline "
        f"(|e| <= {HEADLINE_BOUND:g} rad per joint after the start-up, on both references) {head}.",
        "",
    ]
    over = {c.key: c for c in paired or ()}
    if over:
        from .seed_stats import PAIRED_TEST

        def pv(a: str, b: str) -> str:
            va, vb = over[a].holds, over[b].holds
            if va and vb:
                return "holds"
            if va is False and vb is False:
                return "does not hold"
            if va is None and vb is None:
                return "is not established"
            return "holds only in part"

        seeds = f"{n_seeds} seeds" if n_seeds is not None else "the seeds"
        seed = seed if seed is not None else (settings.seed if settings is not None else None)
        at = f"at seed {seed}" if seed is not None else "at Table 2's seed"
        lines.insert(1, f"Over {seeds} ({PAIRED_TEST}, α = 0.05 per pair): the MSE ordering "
                        f"{pv('mse_aditsmc_best', 'mse_dsmc_worst')}; the IAFV ordering "
                        f"{pv('iafv_aditsmc_best', 'iafv_dsmc_worst')}.")
    for c in claims:
        line = f"- {c.paper}: **{c.verdict}** -- {c.evidence}"
        if c.key in over:
            p = over[c.key]
            line = f"- {c.paper}: {at} **{c.verdict}** -- {c.evidence}; "
            line += f"over the seeds **{p.verdict}** -- {p.evidence}"
        lines.append(line + ".")
    return "\n".join(lines)


# ====================================================================== machine facts
def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@functools.cache
def git_revision() -> str:
    """The commit this copy of ditsmc came from: ``"git <sha>"``, with ``" with local changes"``
    when tracked files differed from it, or ``"not a git checkout"``.

    A built install (``pip install .``) reads it from ``ditsmc/_build_info.py``, written at build
    time by ``setup.py``; a source checkout (editable install, ``PYTHONPATH``) asks git, once per
    process: ``ditsmc reproduce`` records it in its report and in each of the claims map's 16
    stores, and three git commands each time cost 0.3-0.9 s of its wall time.
    """
    try:
        from . import _build_info  # type: ignore[attr-defined]
    except ImportError:
        pass
    else:
        return str(_build_info.GIT_REVISION)
    from . import _revision

    return _revision.from_git() or _revision.NOT_A_CHECKOUT


#: The former private name, still imported by :mod:`ditsmc.experiments.store`.
_git_revision = git_revision
