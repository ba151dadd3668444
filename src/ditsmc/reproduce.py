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
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import one_of, positive_float
from .metrics import Metrics, evaluate
from .paper import (
    PAPER_DURATION,
    PAPER_TORQUE_NOISE_STD,
    PAPER_TS,
    make_controller,
    setup,
)
from .results import SimulationResult, atomic_write
from .batch import Scenario, simulate_batch

from .study import (
    COMPARISON_WINDOW,
    DEFAULT_NOISE_LEVELS,
    HEADLINE_BOUND,
    NOISE_SWEEP_COLUMNS,
    TABLE2_COLUMNS,
    TABLE2_ORDER,
    TRANSIENT,
    Claim,
    Machine,
    Run,
    RunSpec,
    Settings,
    Study,
    Variant,
    _cpu_count,
    _g,
    check_claims,
    claims_statement,
    csv_text,
    format_table2,
    noise_sweep_rows,
    table2_rows,
)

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



def run_study(
    *,
    variant: Variant = "corrected",
    horizon: float = PAPER_DURATION,
    seed: int = 0,
    noise: float = PAPER_TORQUE_NOISE_STD,
    noise_levels: Sequence[float] = DEFAULT_NOISE_LEVELS,
    compare_beta: bool = True,
    compare_formulations: bool = True,
    beyond: bool = True,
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
    beyond : bool
        Also run the short comparison of estimators and baselines for the report's section
        "Beyond the paper" (:func:`ditsmc.comparison.run_beyond`, runs of min(horizon, 30 s);
        the full one is ``ditsmc compare``).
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
    extra = None
    if beyond:
        from .comparison import run_beyond

        extra = run_beyond(horizon=horizon, seed=seed)
    return Study(settings=settings, machine=Machine.here(), table2=out["table2"], complex=complex_run,
                 noise_sweep=out["sweep"], beta_none=out["beta"], literal=out["literal"],
                 corrected=out["corrected"], elapsed=elapsed, beyond=extra)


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
    files.append(atomic_write(out / "table2.csv", lambda fh: fh.write(csv_text(TABLE2_COLUMNS, table2_rows(study))),
                              mode="w"))
    if study.noise_sweep:
        files.append(atomic_write(out / "noise_sweep.csv",
                                  lambda fh: fh.write(csv_text(NOISE_SWEEP_COLUMNS, noise_sweep_rows(study))),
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
    parser.add_argument("--no-beyond", action="store_true",
                        help="skip the report's section 'Beyond the paper' (estimators and baselines, "
                             "a few seconds; the full comparison is 'ditsmc compare')")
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
                          noise_levels=args.noise_levels, beyond=not args.no_beyond, progress=progress)
    except ValueError as exc:
        print(f"ditsmc reproduce: error: {exc}", file=err)
        return 2
    log(f"simulations done in {study.elapsed:.1f} s")
    if study.beyond is not None:
        log(f"beyond the paper (estimators and baselines): {study.beyond.elapsed:.1f} s")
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
