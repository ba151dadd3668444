"""``ditsmc reproduce``: the paper's Section 4 -- Table 2 side by side, Figures 3-12, a report.

The computation and the file writing are separate:

* :func:`run_study` plans every run of the reproduction, simulates them through the one
  helper :func:`simulate_runs` (the seam where a batched or compiled engine plugs in) and
  returns a :class:`Study` (frozen) holding the results and their metrics;
* :func:`check_claims` and :func:`claims_statement` say, from a study's numbers, whether the
  paper's orderings and headline hold;
* :func:`write_outputs` writes ``table2.csv``, ``noise_sweep.csv``, ``runs/*.npz``, the figures
  (:mod:`ditsmc.figures`) and ``report.md`` (:mod:`ditsmc.report`);
* :func:`add_arguments` and :func:`run` are the command line (``ditsmc reproduce --help``).

>>> from ditsmc.reproduce import run_study, check_claims
>>> study = run_study(horizon=2.0, noise_levels=(), compare_beta=False)
>>> sorted(study.table2)
['ADITSMC', 'DITSMC', 'DSMC']
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ._validation import one_of, positive_float, seed_value
from .metrics import Metrics, evaluate
from .paper import (
    CONTROLLERS,
    PAPER_DURATION,
    PAPER_TABLE2,
    PAPER_TORQUE_NOISE_STD,
    PAPER_TS,
    make_controller,
    setup,
)
from .results import SimulationResult, atomic_write
from .batch import Scenario, simulate_batch

__all__ = [
    "Claim",
    "DEFAULT_NOISE_LEVELS",
    "HEADLINE_BOUND",
    "Machine",
    "Run",
    "RunSpec",
    "Settings",
    "Study",
    "TABLE2_COLUMNS",
    "add_arguments",
    "check_claims",
    "claims_statement",
    "format_table2",
    "run",
    "run_study",
    "simulate_runs",
    "table2_rows",
    "write_outputs",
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


ProgressCallback = Callable[[int, int, Run], None]


def _scenario(spec: RunSpec) -> Scenario:
    """The spec's controller and disturbance as a batch :class:`~ditsmc.batch.Scenario`."""
    kwargs: dict[str, Any] = {"formulation": spec.formulation}
    if spec.beta_scaling is not None:
        kwargs["beta_scaling"] = spec.beta_scaling
    controller = make_controller(spec.controller, **kwargs)
    su = setup(spec.reference, noise=spec.noise)
    return Scenario(controller, disturbance=su.disturbance, seed=spec.seed, label=spec.label)


def simulate_runs(
    specs: Sequence[RunSpec],
    *,
    transient: float = TRANSIENT,
    progress: ProgressCallback | None = None,
) -> list[Run]:
    """Simulate every spec: the one place where the reproduction runs a simulation.

    Everything else in the reproduction sees only specs in and :class:`Run` objects out.  Specs
    that share a reference and horizon run as one :func:`ditsmc.simulate_batch` on all cores,
    trajectories kept; each result equals :func:`ditsmc.simulate` of the same spec bit for bit,
    and a diverged run comes back with its partial result.

    Parameters
    ----------
    specs : sequence of RunSpec
        Duplicates are simulated once.
    transient : float
        Start-up excluded from max |e| and RMS, s (>= 0).
    progress : callable, optional
        ``progress(done, total, run)`` after each run finishes.

    Returns
    -------
    list of Run
        In the order of ``specs``.
    """
    transient = positive_float("transient", transient, allow_zero=True)
    unique = list(dict.fromkeys(specs))
    for spec in unique:
        if not isinstance(spec, RunSpec):
            raise ValueError(f"specs must hold RunSpec objects, got {type(spec).__name__}")
    groups: dict[tuple[str, float], list[RunSpec]] = {}
    for spec in unique:
        groups.setdefault((spec.reference, spec.horizon), []).append(spec)
    done: dict[RunSpec, Run] = {}
    for (ref, horizon), group in groups.items():
        start = time.perf_counter()
        batch = simulate_batch([_scenario(spec) for spec in group], setup(ref).reference,
                               duration=horizon, transient=transient, keep_trajectories=True)
        elapsed = (time.perf_counter() - start) / len(group)
        for spec, result in zip(group, batch.results):
            done[spec] = Run(spec=spec, result=result, metrics=_metrics(result, transient), elapsed=elapsed)
            if progress is not None:
                progress(len(done), len(unique), done[spec])
    return [done[spec] for spec in specs]


def _metrics(result: SimulationResult, transient: float) -> Metrics:
    if result.ok:
        return evaluate(result, transient=min(transient, float(result.t[-1])))
    if len(result.t) == 0:  # diverged at the very first step: nothing to score
        n = result.u.shape[1]
        nan = np.full(n, np.nan)
        return Metrics(mse=math.nan, iafv=math.nan, max_abs_error=nan, rms_error=nan, transient=0.0,
                       status=result.status, n_samples=0)
    return evaluate(result, transient=0.0)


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
            git=_git_revision(),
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

    @property
    def ok(self) -> bool:
        """True when none of Table 2's runs nor the complex-reference run diverged."""
        return all(r.ok for r in self.table2.values()) and self.complex.ok

    def main_runs(self) -> list[Run]:
        return [*self.table2.values(), self.complex]


def run_study(
    *,
    variant: Variant = "corrected",
    horizon: float = PAPER_DURATION,
    seed: int = 0,
    noise: float = PAPER_TORQUE_NOISE_STD,
    noise_levels: Sequence[float] = DEFAULT_NOISE_LEVELS,
    compare_beta: bool = True,
    compare_formulations: bool = True,
    progress: ProgressCallback | None = None,
) -> Study:
    """Run the paper's simulation study (§4) and everything the report compares it with.

    Parameters
    ----------
    variant : {"corrected", "literal"}
        Formulation of Table 2's runs and the complex-reference run.
    horizon : float
        Length of every run in s (> 0; default 500).  max |e| excludes the first 20 s, or the
        first half of the run if that is shorter.
    seed : int
        Noise seed (>= 0).
    noise : float
        Torque-noise standard deviation for Table 2, N*m (>= 0; default: the calibrated level).
    noise_levels : sequence of float
        Levels for the noise-sensitivity table (N*m, >= 0); ``noise`` is added.  Empty: none.
        Run in the corrected formulation (the literal one diverges at every level).
    compare_beta : bool
        Also run DSMC and DITSMC with beta as printed (corrected formulation only).
    compare_formulations : bool
        Also run the other formulation for the literal-beside-corrected comparison.
    progress : callable, optional
        Passed to :func:`simulate_runs`.

    Returns
    -------
    Study
    """
    variant = one_of("variant", variant, ("corrected", "literal"))
    horizon = positive_float("horizon", horizon)
    if horizon < 2 * PAPER_TS:
        raise ValueError(f"horizon must be at least two samples ({2 * PAPER_TS} s), got {horizon}")
    noise = positive_float("noise", noise, allow_zero=True)
    levels = tuple(sorted({positive_float("noise_levels", v, allow_zero=True) for v in noise_levels}))
    if levels:
        levels = tuple(sorted({*levels, noise}))
    transient = min(TRANSIENT, horizon / 2)
    settings = Settings(variant=variant, horizon=horizon, seed=seed, noise=noise, noise_levels=levels,
                        transient=transient, compare_beta=bool(compare_beta) and variant == "corrected")

    def spec(name: str, **kw: Any) -> RunSpec:
        base = dict(controller=name, formulation=variant, noise=noise, horizon=horizon, seed=seed)
        return RunSpec(**{**base, **kw})

    table2 = {name: spec(name) for name in TABLE2_ORDER}
    complex_spec = spec("ADITSMC", reference="complex")
    sweep = {lv: {name: spec(name, formulation="corrected", noise=lv) for name in TABLE2_ORDER}
             for lv in levels}
    beta = ({name: spec(name, beta_scaling="none") for name in ("DITSMC", "DSMC")}
            if settings.compare_beta else {})
    literal: dict[str, RunSpec] = {}
    corrected: dict[str, RunSpec] = {}
    if compare_formulations or variant == "literal":
        if variant == "literal":
            literal = dict(table2)
            corrected = {name: spec(name, formulation="corrected", horizon=min(horizon, COMPARISON_WINDOW))
                         for name in TABLE2_ORDER}
        else:
            literal = {name: spec(name, formulation="literal") for name in TABLE2_ORDER}
            corrected = dict(table2)

    groups: list[tuple[str, Any, RunSpec]] = [("table2", k, s) for k, s in table2.items()]
    groups.append(("complex", None, complex_spec))
    groups += [("sweep", (lv, k), s) for lv, row in sweep.items() for k, s in row.items()]
    groups += [("beta", k, s) for k, s in beta.items()]
    groups += [("literal", k, s) for k, s in literal.items()]
    groups += [("corrected", k, s) for k, s in corrected.items()]
    start = time.perf_counter()
    runs = simulate_runs([g[2] for g in groups], transient=transient, progress=progress)
    elapsed = time.perf_counter() - start
    out: dict[str, Any] = {"table2": {}, "sweep": {}, "beta": {}, "literal": {}, "corrected": {}}
    complex_run: Run | None = None
    for (group, key, _), r in zip(groups, runs):
        if group == "complex":
            complex_run = r
        elif group == "sweep":
            out["sweep"].setdefault(key[0], {})[key[1]] = r
        else:
            out[group][key] = r
    assert complex_run is not None
    return Study(settings=settings, machine=Machine.here(), table2=out["table2"], complex=complex_run,
                 noise_sweep=out["sweep"], beta_none=out["beta"], literal=out["literal"],
                 corrected=out["corrected"], elapsed=elapsed)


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
        from .report import md_cell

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


def _csv_text(columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> str:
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


def claims_statement(claims: Sequence[Claim], settings: Settings | None = None) -> str:
    """The report's statement of which of the paper's claims hold, generated from ``claims``.

    One summary sentence, then one line per claim: verdict, the paper's claim, our numbers.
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
    for c in claims:
        lines.append(f"- {c.paper}: **{c.verdict}** -- {c.evidence}.")
    return "\n".join(lines)


# ====================================================================== files
def write_outputs(
    study: Study, out_dir: str | os.PathLike[str], *, jobs: int = 1, log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Write everything the reproduction produces into ``out_dir`` (created if needed).

    Files: ``table2.csv``, ``noise_sweep.csv`` (if a sweep ran), ``runs/<label>.npz`` (Table 2's
    runs, the complex-reference run and the literal runs, diverged ones partial),
    ``figures/*.png`` (:func:`ditsmc.figures.write_figures`, drawn in ``jobs`` processes) and
    ``report.md``.  Every file is written atomically.

    Returns
    -------
    dict
        ``{"files": [Path, ...], "figures": {key: Path}, "times": {"figures": s, "report": s,
        "data": s}}``.
    """
    from . import figures, report

    say = log or (lambda _msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    times: dict[str, float] = {}

    t0 = time.perf_counter()
    files.append(atomic_write(out / "table2.csv", lambda fh: fh.write(_csv_text(TABLE2_COLUMNS, table2_rows(study))),
                              mode="w"))
    if study.noise_sweep:
        files.append(atomic_write(out / "noise_sweep.csv",
                                  lambda fh: fh.write(_csv_text(NOISE_SWEEP_COLUMNS, noise_sweep_rows(study))),
                                  mode="w"))
    else:
        (out / "noise_sweep.csv").unlink(missing_ok=True)  # a previous run's sweep would mislead
    saved = {id(r): r for r in [*study.main_runs(), *study.literal.values()]}
    for r in saved.values():
        files.append(r.result.save(out / "runs" / f"{r.spec.label}.npz"))
    times["data"] = time.perf_counter() - t0
    say(f"data: {len(files)} files in {times['data']:.2f} s")

    t0 = time.perf_counter()
    figs = figures.write_figures(study, out / "figures", jobs=jobs)
    times["figures"] = time.perf_counter() - t0
    files += list(figs.values())
    say(f"figures: {len(figs)} PNG in {times['figures']:.2f} s")

    t0 = time.perf_counter()
    text = report.render(study, {k: p.relative_to(out) for k, p in figs.items()})
    files.append(atomic_write(out / "report.md", lambda fh: fh.write(text), mode="w"))
    times["report"] = time.perf_counter() - t0
    say(f"report: {out / 'report.md'} in {times['report']:.2f} s")
    return {"files": files, "figures": figs, "times": times}


# ====================================================================== command line
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ditsmc reproduce``."""
    parser.add_argument("--out", default="results/paper", metavar="DIR",
                        help="output directory (default: results/paper)")
    parser.add_argument("--variant", choices=("corrected", "literal"), default="corrected",
                        help="formulation of Table 2's runs (default: corrected; literal diverges "
                             "and exits non-zero)")
    parser.add_argument("--horizon", type=float, default=PAPER_DURATION, metavar="SECONDS",
                        help=f"length of every run in s (default: {PAPER_DURATION:g})")
    parser.add_argument("--seed", type=int, default=0, help="noise seed (default: 0)")
    parser.add_argument("--noise", type=float, default=PAPER_TORQUE_NOISE_STD, metavar="STD",
                        help=f"torque-noise standard deviation in N*m (default: {PAPER_TORQUE_NOISE_STD:g}, "
                             "calibrated so that ADITSMC's IAFV over 500 s equals the paper's)")
    parser.add_argument("--noise-levels", type=_levels, default=DEFAULT_NOISE_LEVELS, metavar="L1,L2,...",
                        help="torque-noise levels of the report's sensitivity table, N*m "
                             f"(default: {','.join(f'{v:g}' for v in DEFAULT_NOISE_LEVELS)}; '' for none)")
    parser.add_argument("--jobs", type=int, default=min(_cpu_count(), 4), metavar="N",
                        help="processes drawing the figures (default: the CPUs available, at most 4)")


def _levels(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"noise levels must be comma-separated numbers, got {text!r}") from None


def run(args: argparse.Namespace) -> int:
    """Run ``ditsmc reproduce``.

    Returns
    -------
    int
        0 when every run of Table 2 and the complex reference finished; 1 when one diverged
        (always so with ``--variant literal``; the partial results are kept); 2 for bad options.
    """
    err = sys.stderr
    start = time.perf_counter()

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - start:6.1f} s] {msg}", file=err, flush=True)

    def progress(done: int, total: int, r: Run) -> None:
        status = "ok" if r.ok else f"DIVERGED at step {r.result.diverged_at}"
        log(f"run {done:>2}/{total}: {r.spec.describe():<60} {status:<20} {r.elapsed:6.3f} s")

    try:
        if args.jobs < 1:
            raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
        log(f"ditsmc reproduce: {args.variant} formulation, {args.horizon:g} s per run, "
            f"torque noise {args.noise:g} N*m, seed {args.seed} -> {args.out}")
        study = run_study(variant=args.variant, horizon=args.horizon, seed=args.seed, noise=args.noise,
                          noise_levels=args.noise_levels, progress=progress)
    except ValueError as exc:
        print(f"ditsmc reproduce: error: {exc}", file=err)
        return 2
    log(f"simulations done in {study.elapsed:.1f} s")
    written = write_outputs(study, args.out, jobs=args.jobs, log=log)

    print()
    print(f"Table 2 -- ours beside the paper's: {study.settings.describe()}")
    print(f"Machine: {study.machine.describe()}")
    print(format_table2(study))
    c = study.complex
    if c.ok:
        e = ", ".join(f"{v:.3g}" for v in c.metrics.max_abs_error)
        print(f"Complex reference (Figs 11-12), ADITSMC: MSE {_g(c.metrics.mse)}, IAFV {_g(c.metrics.iafv)}, "
              f"max |e| after {c.metrics.transient:g} s ({e}) rad")
    print()
    print(claims_statement(check_claims(study.table2, study.complex)))
    print()
    for r in study.main_runs():
        if not r.ok:
            print(f"DIVERGED: {r.spec.controller} ({r.spec.formulation}, {r.spec.reference} reference) "
                  f"{r.divergence}", file=err)
    print(f"Wrote {len(written['files'])} files to {args.out} (report: {Path(args.out) / 'report.md'})")
    total = time.perf_counter() - start
    t = written["times"]
    print(f"Total time {total:.1f} s (simulations {study.elapsed:.1f} s, figures {t['figures']:.2f} s, "
          f"report {t['report']:.2f} s, data files {t['data']:.2f} s)")
    if not study.ok:
        print("ditsmc reproduce: some runs diverged (see above); exit code 1", file=err)
        return 1
    return 0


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


def _git_revision() -> str:
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"
    return f"git {rev}{' with local changes' if dirty else ''}"
