"""``ditsmc reproduce``: the paper's Section 4 -- Table 2 side by side, Figures 3-12, a report.

The computation and the file writing are separate:

* :func:`plan_study` lists every run of the reproduction (a :class:`StudyPlan`, checked,
  nothing simulated); :func:`run_study` plans and simulates them through the one helper
  :func:`simulate_runs` (the seam where the compiled engine plugs in) and returns a
  :class:`Study` (frozen) holding the results and their metrics;
* :func:`check_claims` and :func:`claims_statement` say, from a study's numbers, whether the
  paper's orderings and headline hold;
* :func:`write_outputs` writes ``table2.csv``, ``noise_sweep.csv``, ``runs/*.npz``, the figures
  (:mod:`ditsmc.figures`) and ``report.md`` (:mod:`ditsmc.report`) into a temporary sibling of
  the output directory and swaps it in whole (:func:`check_output_dir` says beforehand whether
  it can);
* :func:`add_arguments` and :func:`run` are the command line (``ditsmc reproduce --help``).

>>> from ditsmc.reproduce import run_study, check_claims
>>> study = run_study(horizon=2.0, noise_levels=(), compare_beta=False)
>>> sorted(study.table2)
['ADITSMC', 'DITSMC', 'DSMC']
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _outdir
from ._memory import available_bytes, check_memory, format_bytes, format_count
from ._validation import flag, one_of, positive_float, positive_int, sample_count, seed_value
from .batch import _RESULT_STEP, Scenario, batch_memory, simulate_batch
from .metrics import Metrics, evaluate
from .paper import (
    PAPER_DURATION,
    PAPER_TORQUE_NOISE_STD,
    PAPER_TS,
    make_controller,
    setup,
)
from .results import SimulationResult, atomic_write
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

if TYPE_CHECKING:
    from . import figures
    from .comparison import BeyondRun
    from .seed_stats import SeedTable

__all__ = [
    "Claim",
    "DEFAULT_NOISE_LEVELS",
    "DEFAULT_SEEDS",
    "HEADLINE_BOUND",
    "Machine",
    "OUTPUT_LAYOUT",
    "Run",
    "RunSpec",
    "Settings",
    "Study",
    "StudyPlan",
    "TABLE2_COLUMNS",
    "add_arguments",
    "check_claims",
    "check_output_dir",
    "claims_statement",
    "claims_text",
    "format_table2",
    "memory_needed",
    "plan_study",
    "run",
    "run_seeds",
    "run_study",
    "simulate_plan",
    "simulate_runs",
    "summary_text",
    "table2_rows",
    "with_seeds",
    "write_outputs",
]


ProgressCallback = Callable[[int, int, Run], None]
#: Seeds of ``ditsmc reproduce``'s Table 2 statistics (``--seeds``).
DEFAULT_SEEDS = 100


# ====================================================================== memory
def _n_steps(horizon: float) -> int:
    """Samples of a run of ``horizon`` s, exact even where ``horizon / Ts`` overflows a float."""
    steps = horizon / PAPER_TS
    return int(round(steps)) if math.isfinite(steps) else int(horizon) * round(1 / PAPER_TS)


def memory_needed(specs: Sequence[RunSpec], *, workers: int = 1) -> int:
    """Bytes that :func:`simulate_runs` holds at its peak for ``specs``: every run's kept
    trajectory (216 B per sample, until the study is written), plus what the engine holds
    besides while building the results of the ``workers`` longest runs in flight
    (:func:`ditsmc.batch.batch_memory` of a batch of one)."""
    steps = sorted((_n_steps(spec.horizon) for spec in dict.fromkeys(specs)), reverse=True)
    kept = sum(_RESULT_STEP * n for n in steps)
    building = sum(batch_memory(1, n, keep_trajectories=True) - _RESULT_STEP * n for n in steps[:max(1, workers)])
    return kept + building


def _memory_problem(specs: Sequence[RunSpec], workers: int) -> str | None:
    """Why ``specs`` would not fit in memory, or None (also when the free memory is unknown)."""
    avail = available_bytes()
    need = memory_needed(specs, workers=workers)
    if avail is None or need <= avail[0]:
        return None
    unique = list(dict.fromkeys(specs))
    longest = max(spec.horizon for spec in unique)
    return (f"needs about {format_bytes(need)} of memory for its {len(unique)} runs ({_RESULT_STEP} B per "
            f"sample kept, {format_count(_n_steps(longest))} samples in the longest); {format_bytes(avail[0])} "
            f"is available ({avail[1]}), enough for runs of about {longest * (avail[0] / need):.2g} s")


# ====================================================================== simulation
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
    workers: int | None = None,
) -> list[Run]:
    """Simulate every spec: the one place where the reproduction runs a simulation.

    Everything else in the reproduction sees only specs in and :class:`Run` objects out.  Each
    spec runs on the compiled engine (:func:`ditsmc.simulate_batch`, trajectories kept) as a
    batch of one, ``workers`` at a time in threads (the engine releases the GIL), so that each
    run reports when it finishes, with its own wall time; a scenario gives the same bits alone
    or in any batch, so each result equals :func:`ditsmc.simulate` of the same spec bit for bit.
    A diverged run comes back with its partial result.

    Parameters
    ----------
    specs : sequence of RunSpec
        Duplicates are simulated once.
    transient : float
        Start-up excluded from max |e| and RMS, s (>= 0).
    progress : callable, optional
        ``progress(done, total, run)`` as each run finishes (in this thread, in the order they
        finish).
    workers : int, optional
        Runs simulated at once (>= 1; default: the CPUs available).

    Returns
    -------
    list of Run
        In the order of ``specs``.

    Raises
    ------
    ValueError
        For a bad argument, or when the runs' trajectories would not fit in the memory available
        (:func:`memory_needed`), before anything is simulated.
    """
    transient = positive_float("transient", transient, allow_zero=True)
    unique = list(dict.fromkeys(specs))
    for spec in unique:
        if not isinstance(spec, RunSpec):
            raise ValueError(f"specs must hold RunSpec objects, got {type(spec).__name__}")
    workers = _cpu_count() if workers is None else positive_int("workers", workers)
    problem = _memory_problem(unique, workers) if unique else None
    if problem:
        raise ValueError(f"horizon {max(s.horizon for s in unique):g} s {problem}")

    def simulate(spec: RunSpec) -> Run:
        start = time.perf_counter()
        # the batch's own metrics are not used (_metrics scores the kept trajectory, its transient
        # capped at the run's end): any transient that leaves a sample will do
        batch = simulate_batch([_scenario(spec)], setup(spec.reference).reference, duration=spec.horizon,
                               transient=0.0, keep_trajectories=True, workers=1)
        result = batch.results[0]
        return Run(spec=spec, result=result, metrics=_metrics(result, transient),
                   elapsed=time.perf_counter() - start)

    done: dict[RunSpec, Run] = {}

    def finished(r: Run) -> None:
        done[r.spec] = r
        if progress is not None:
            progress(len(done), len(unique), r)

    # The first run alone, in this thread: where numba has no cache it compiles the engine,
    # and only the main thread sees Ctrl-C during a compilation.
    rest = unique[1:]
    if unique:
        finished(simulate(unique[0]))
    if workers == 1 or len(rest) <= 1:
        for spec in rest:
            finished(simulate(spec))
    else:
        order = {spec: i for i, spec in enumerate(unique)}
        pool = ThreadPoolExecutor(max_workers=min(workers, len(rest)), thread_name_prefix="ditsmc-run")
        try:
            pending = {pool.submit(simulate, spec) for spec in rest}
            while pending:
                ready, pending = wait(pending, return_when=FIRST_COMPLETED)
                for r in sorted((f.result() for f in ready), key=lambda r: order[r.spec]):
                    finished(r)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)  # the runs in flight end within one run
            raise
        pool.shutdown(wait=True)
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


@dataclass(frozen=True)
class StudyPlan:
    """Every run of a study, checked, before anything is simulated (:func:`plan_study`).

    Attributes
    ----------
    settings : Settings
    roles : tuple of (str, key, RunSpec)
        Where each run goes in the :class:`Study`: ``("table2", name)``, ``("complex", None)``,
        ``("sweep", (level, name))``, ``("beta", name)``, ``("literal", name)``,
        ``("corrected", name)``.  A spec may serve several roles.
    """

    settings: Settings
    roles: tuple[tuple[str, Any, RunSpec], ...]

    @property
    def specs(self) -> tuple[RunSpec, ...]:
        """The distinct runs, in plan order: what :func:`simulate_runs` simulates."""
        return tuple(dict.fromkeys(spec for _, _, spec in self.roles))


def plan_study(
    *,
    variant: Variant = "corrected",
    horizon: float = PAPER_DURATION,
    seed: int = 0,
    noise: float = PAPER_TORQUE_NOISE_STD,
    noise_levels: Sequence[float] = DEFAULT_NOISE_LEVELS,
    compare_beta: bool = True,
    compare_formulations: bool = True,
) -> StudyPlan:
    """The runs of the paper's simulation study (§4) and of everything the report compares it
    with; the arguments are those of :func:`run_study`.

    Raises
    ------
    ValueError
        Naming the argument that is wrong.
    """
    variant = one_of("variant", variant, ("corrected", "literal"))
    horizon = positive_float("horizon", horizon)
    if horizon < 2 * PAPER_TS:
        raise ValueError(f"horizon must be at least two samples ({2 * PAPER_TS} s), got {horizon}")
    sample_count("horizon", horizon, PAPER_TS)  # a whole number of samples, else the two nearest
    seed = seed_value("seed", seed)
    compare_beta = flag("compare_beta", compare_beta)
    compare_formulations = flag("compare_formulations", compare_formulations)
    noise = positive_float("noise", noise, allow_zero=True)
    levels = tuple(sorted({positive_float("noise_levels", v, allow_zero=True) for v in noise_levels}))
    if levels:
        levels = tuple(sorted({*levels, noise}))
    transient = min(TRANSIENT, horizon / 2)
    settings = Settings(variant=variant, horizon=horizon, seed=seed, noise=noise, noise_levels=levels,
                        transient=transient, compare_beta=compare_beta and variant == "corrected")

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

    roles: list[tuple[str, Any, RunSpec]] = [("table2", k, s) for k, s in table2.items()]
    roles.append(("complex", None, complex_spec))
    roles += [("sweep", (lv, k), s) for lv, row in sweep.items() for k, s in row.items()]
    roles += [("beta", k, s) for k, s in beta.items()]
    roles += [("literal", k, s) for k, s in literal.items()]
    roles += [("corrected", k, s) for k, s in corrected.items()]
    return StudyPlan(settings=settings, roles=tuple(roles))


def simulate_plan(plan: StudyPlan, *, progress: ProgressCallback | None = None,
                  workers: int | None = None) -> Study:
    """Simulate a :class:`StudyPlan` (through :func:`simulate_runs`) into a :class:`Study`."""
    start = time.perf_counter()
    runs = dict(zip(plan.specs, simulate_runs(plan.specs, transient=plan.settings.transient,
                                              progress=progress, workers=workers)))
    elapsed = time.perf_counter() - start
    out: dict[str, Any] = {"table2": {}, "sweep": {}, "beta": {}, "literal": {}, "corrected": {}}
    complex_run: Run | None = None
    for group, key, spec in plan.roles:
        r = runs[spec]
        if group == "complex":
            complex_run = r
        elif group == "sweep":
            out["sweep"].setdefault(key[0], {})[key[1]] = r
        else:
            out[group][key] = r
    assert complex_run is not None
    return Study(settings=plan.settings, machine=Machine.here(), table2=out["table2"], complex=complex_run,
                 noise_sweep=out["sweep"], beta_none=out["beta"], literal=out["literal"],
                 corrected=out["corrected"], elapsed=elapsed)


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
    seeds: int = 0,
    progress: ProgressCallback | None = None,
    workers: int | None = None,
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
        "Beyond the paper" (:func:`with_beyond`; the full one is ``ditsmc compare``).
    seeds : int
        Also run Table 2 at this many seeds from ``seed`` (:func:`with_seeds`; 0, the default
        here, for none, else >= 2; ``ditsmc reproduce`` runs 100).
    progress : callable, optional
        Passed to :func:`simulate_runs`.
    workers : int, optional
        Passed to :func:`simulate_runs`.

    Returns
    -------
    Study

    Raises
    ------
    ValueError
        Naming the argument that is wrong (a horizon too long for the memory among them), before
        anything is simulated.
    """
    plan = plan_study(variant=variant, horizon=horizon, seed=seed, noise=noise, noise_levels=noise_levels,
                      compare_beta=compare_beta, compare_formulations=compare_formulations)
    n_seeds = _n_seeds("seeds", seeds)
    beyond = flag("beyond", beyond)
    study = simulate_plan(plan, progress=progress, workers=workers)
    if n_seeds:
        study = with_seeds(study, n_seeds, workers=workers)
    return with_beyond(study) if beyond else study


def _n_seeds(name: str, n: Any) -> int:
    """``n`` checked as a number of seeds: 0 (none) or >= 2 (a confidence interval needs two)."""
    n = seed_value(name, n)
    if n == 1:
        raise ValueError(f"{name} must be 0 (no statistics) or at least 2 (a confidence interval needs two "
                         f"seeds), got 1")
    return n


#: Bytes of one seed run's RunSpec and Scenario (controller, disturbance) before the batch starts:
#: 3.1 kB measured with tracemalloc (600 Table 2 scenarios), rounded up.
_SCENARIO_BYTES = 4_096


def _check_seed_memory(name: str, n_seeds: int, horizon: float, workers: int) -> None:
    """Refuse ``n_seeds`` seeds of Table 2 (3 runs each, one metrics-only batch) that cannot fit
    in memory, naming ``name`` and the estimate, before any scenario is built (10**8 seeds
    would build 3e8 scenarios first)."""
    runs = len(TABLE2_ORDER) * n_seeds
    need = runs * _SCENARIO_BYTES + batch_memory(runs, _n_steps(horizon), keep_trajectories=False, workers=workers)
    check_memory(need, f"{name} {n_seeds:,} ({format_count(runs)} runs of {horizon:g} s, metrics only)",
                 "pass fewer seeds or a shorter horizon")


def run_seeds(settings: Settings, n_seeds: int, *, workers: int | None = None) -> "SeedTable":
    """Table 2's three runs at seeds ``settings.seed`` .. ``settings.seed + n_seeds - 1``.

    Every run is Table 2's run (``settings``' variant, horizon, noise and transient, §4.2's
    reference) at another seed; the same seed gives the three controllers the same noise, so the
    seeds pair them.  All 3 x ``n_seeds`` runs go through one :func:`ditsmc.simulate_batch`
    (metrics only: ``keep_trajectories=False``); a scenario scores the same bits alone or in any
    batch, and its trajectory is a lone :func:`ditsmc.simulate`'s, so seed ``settings.seed``'s
    row is Table 2's: max |e| bit for bit, MSE and IAFV to about 1e-14 relative (the engine sums
    eq. 65-66 as it runs, :func:`ditsmc.evaluate` pairwise over the kept trajectory).

    Raises
    ------
    ValueError
        For ``n_seeds`` below 2.
    """
    from .seed_stats import SeedTable

    n_seeds = _n_seeds("n_seeds", n_seeds)
    if not n_seeds:
        raise ValueError("n_seeds must be at least 2 (0 means no seed statistics: do not call run_seeds)")
    _check_seed_memory("n_seeds", n_seeds, settings.horizon, 1 if workers is None else workers)
    seeds = tuple(range(settings.seed, settings.seed + n_seeds))
    specs = [RunSpec(controller=name, formulation=settings.variant, noise=settings.noise, horizon=settings.horizon,
                     seed=seed) for seed in seeds for name in TABLE2_ORDER]
    start = time.perf_counter()
    batch = simulate_batch([_scenario(spec) for spec in specs], setup("paper").reference, duration=settings.horizon,
                           # capped at the runs' end, as _metrics caps Table 2's
                           transient=min(settings.transient, _n_steps(settings.horizon) * PAPER_TS),
                           keep_trajectories=False, workers=workers)
    elapsed = time.perf_counter() - start
    k = len(TABLE2_ORDER)
    ok = np.array([st == "ok" for st in batch.status])
    return SeedTable(
        seeds=seeds,
        mse={name: batch.mse[i::k].copy() for i, name in enumerate(TABLE2_ORDER)},
        iafv={name: batch.iafv[i::k].copy() for i, name in enumerate(TABLE2_ORDER)},
        max_abs_error={name: batch.max_abs_error[i::k].copy() for i, name in enumerate(TABLE2_ORDER)},
        ok={name: ok[i::k].copy() for i, name in enumerate(TABLE2_ORDER)},
        transient=settings.transient, horizon=settings.horizon, elapsed=elapsed)


def with_seeds(study: Study, n_seeds: int, *, workers: int | None = None) -> Study:
    """``study`` with Table 2 over ``n_seeds`` seeds from the study's own (:func:`run_seeds`)."""
    from dataclasses import replace

    return replace(study, seeds=run_seeds(study.settings, n_seeds, workers=workers))


def with_beyond(study: Study) -> Study:
    """``study`` with its section "Beyond the paper": :func:`ditsmc.comparison.run_beyond` at the
    study's seed, runs of min(horizon, 30 s)."""
    from dataclasses import replace

    from .comparison import run_beyond

    return replace(study, beyond=run_beyond(horizon=study.settings.horizon, seed=study.settings.seed))


def _ahead_of_the_report(settings: Settings) -> None:
    """What the report computes from the settings alone, computed now (it is cached: the report's
    design checks and formulation facts) with SciPy's statistics imported (the claims map's and
    the seed table's tests): work this thread would do at the end, done while it waits."""
    import scipy.stats  # noqa: F401

    from . import report

    report.formulation_facts()
    report.design_checks(settings.noise)


class _MapFailed(Exception):
    """The claims map could not write or read its stores, an OSError (``ditsmc reproduce``: a
    write failure)."""


def _side_by_side(study: Study, n_seeds: int, *, beyond: BeyondRun | None, map_root: Path | None,
                  log: Callable[[str], None]) -> Study:
    """``study`` with Table 2 over ``n_seeds`` seeds (if any), "Beyond the paper" (if ``beyond``,
    started by :func:`ditsmc.comparison.start_beyond`, maybe with a share in a forked process)
    and the claims map (swept into ``map_root``, if given), side by side: the seed batch and then
    the map's sweeps (compiled batches, which release the GIL) in a thread, one after another,
    while this thread finishes the comparison (Python, one core), then reads the map.  None of
    them reads what another computes, and every run has its own seed, so the numbers are those of
    :func:`with_seeds`, :func:`with_beyond` and :func:`ditsmc.claims_map.with_claims_map` one
    after another; only the wall times overlap.  The map's OSError (writing or reading its
    stores) comes out as :class:`_MapFailed`."""
    from dataclasses import replace

    from . import claims_map

    settings = claims_map.settings_for(study.settings) if map_root is not None else None
    if n_seeds:
        log(f"Table 2 at {n_seeds} seeds: {3 * n_seeds} runs, metrics only")
    if settings is not None:
        log(f"claims map: {settings.describe()}, beside")
    clock: dict[str, float] = {}

    def timed(step: Callable[[], None], first: bool) -> Callable[[], None]:
        def run() -> None:
            if first:
                clock["start"] = time.perf_counter()
            step()
            clock["end"] = time.perf_counter()
        return run

    steps = [] if settings is None else claims_map.sweep_steps(map_root, settings)
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="ditsmc-beside")
    try:  # one task at a time in the thread: Ctrl-C waits for the one in flight only
        seeds = pool.submit(run_seeds, study.settings, n_seeds) if n_seeds else None
        sweeps = [pool.submit(timed(step, i == 0)) for i, step in enumerate(steps)]
        if beyond is not None:
            study = replace(study, beyond=beyond.finish(meanwhile=lambda: _ahead_of_the_report(study.settings)))
            log(f"beyond the paper (estimators and baselines): {study.beyond.elapsed:.1f} s")
        if seeds is not None:
            study = replace(study, seeds=seeds.result())
            log(f"Table 2 over {study.seeds.describe()}")
        if settings is not None:
            try:
                for f in sweeps:
                    f.result()
                cmap = claims_map.read_map(map_root, settings)
            except OSError as exc:  # a ValueError is a bug, not a failed write: it goes on
                raise _MapFailed(str(exc)) from exc
            study = replace(study, claims_map=replace(cmap, elapsed=clock["end"] - clock["start"]))
            log(study.claims_map.summary_line())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)  # Ctrl-C: the batch in flight ends first
    return study


# ====================================================================== files
#: What :func:`write_outputs` writes at the top of its directory: file -> None, subdirectory ->
#: the suffix of its files.  A directory holding anything else is not replaced.
OUTPUT_LAYOUT: dict[str, str | None] = {
    "table2.csv": None, "table2_seeds.csv": None, "noise_sweep.csv": None, "report.md": None, "runs": ".npz", "figures": ".png",
    "claims_map": _outdir.STORES,
}


def check_output_dir(out_dir: str | os.PathLike[str], *, name: str = "out_dir") -> Path:
    """Check, writing nothing, that :func:`write_outputs` can (re)place ``out_dir``.

    It can when ``out_dir`` is a new path under a writable directory, or an existing directory
    (empty, or holding only what a previous run wrote: :data:`OUTPUT_LAYOUT`) in one.

    Returns
    -------
    Path
        The absolute path.

    Raises
    ------
    ditsmc._outdir.OutputDirError
        A ValueError naming ``name`` and what is wrong: empty, an existing file (``/dev/null`` too), under a
        file, the current directory, a directory holding other files, a parent that cannot be
        written.
    """
    return _outdir.check(out_dir, name=name, ours=OUTPUT_LAYOUT)


def write_outputs(
    study: Study, out_dir: str | os.PathLike[str], *, jobs: int = 1, log: Callable[[str], None] | None = None,
    ahead: figures.Ahead | None = None,
) -> dict[str, Any]:
    """Write everything the reproduction produces into ``out_dir``, which holds one run, whole.

    Files: ``table2.csv``, ``table2_seeds.csv`` (if Table 2 ran over seeds), ``noise_sweep.csv``
    (if a sweep ran), ``runs/<label>.npz`` (Table 2's
    runs, the complex-reference run and the literal runs, diverged ones partial),
    ``figures/*.png`` (:func:`ditsmc.figures.write_figures`, drawn in ``jobs`` processes) and
    ``report.md``; ``ahead``: figures already being drawn (:func:`ditsmc.figures.draw_ahead`),
    waited for and moved in instead (the ``figures`` time is then the wait), and the claims
    map's figures drawn there too while the report is rendered here.  They are written into a temporary sibling of ``out_dir`` that then takes its
    place in one step: an existing ``out_dir`` (checked by :func:`check_output_dir`) is replaced
    whole, and an interrupted write leaves it as it was.

    Returns
    -------
    dict
        ``{"files": [Path, ...], "figures": {key: Path}, "times": {"figures": s, "report": s,
        "data": s}}``, the paths under ``out_dir`` (absolute).

    Raises
    ------
    ditsmc._outdir.OutputDirError
        A ValueError from :func:`check_output_dir`, before anything is written.
    OSError
        When writing fails; ``out_dir`` is then as it was.
    """
    from . import figures, report

    say = log or (lambda _msg: None)
    out = check_output_dir(out_dir)
    times: dict[str, float] = {}
    with _outdir.staged(out) as stage:
        files: list[Path] = []
        t0 = time.perf_counter()
        files.append(atomic_write(stage / "table2.csv",
                                  lambda fh: fh.write(csv_text(TABLE2_COLUMNS, table2_rows(study))), mode="w"))
        if study.seeds is not None:
            from .seed_stats import SEED_COLUMNS

            files.append(atomic_write(stage / "table2_seeds.csv",
                                      lambda fh: fh.write(csv_text(SEED_COLUMNS, study.seeds.rows())), mode="w"))
        if study.noise_sweep:
            files.append(atomic_write(stage / "noise_sweep.csv",
                                      lambda fh: fh.write(csv_text(NOISE_SWEEP_COLUMNS, noise_sweep_rows(study))),
                                      mode="w"))
        saved = {id(r): r for r in [*study.main_runs(), *study.literal.values()]}
        for r in saved.values():
            files.append(r.result.save(stage / "runs" / f"{r.spec.label}.npz"))
        times["data"] = time.perf_counter() - t0
        say(f"data: {len(files)} files in {times['data']:.2f} s")

        t0 = time.perf_counter()
        drawn = ahead is not None and ahead.matches(study)
        if not drawn:
            say(f"drawing {len(figures.FIGURES) if study.literal else len(figures.FIGURES) - 1} figures "
                f"in {jobs} process{'es' if jobs > 1 else ''}")
        map_ahead = None
        if study.claims_map is not None and drawn:  # its figures too, there, while the report is rendered here
            from .claims_map import FIGURE_KEYS, draw

            map_ahead = ahead.draw_more(draw, [((study.claims_map,), {"keys": FIGURE_KEYS[i::ahead.jobs]})
                                               for i in range(ahead.jobs)])
        figs = figures.write_figures(study, stage / "figures", jobs=jobs, ahead=ahead)
        map_figs: dict[str, Path] = {}
        if study.claims_map is not None:  # its stores and experiment files, and a figure per claim
            from .claims_map import FIGURE_KEYS
            from .claims_map import write as write_map

            map_files, map_figs = write_map(study.claims_map, stage, None if map_ahead else stage / "figures")
            files += [p for p in map_files if p.suffix != ".png"]
            if map_ahead:  # where they will be
                map_figs = {k: stage / "figures" / f"claims_map_{k}.png" for k in FIGURE_KEYS}
            figs = {**figs, **{f"claims_map_{k}": p for k, p in map_figs.items()}}
        times["figures"] = time.perf_counter() - t0
        files += list(figs.values())

        t0 = time.perf_counter()
        text = report.render(study, {k: p.relative_to(stage) for k, p in figs.items()})
        files.append(atomic_write(stage / "report.md", lambda fh: fh.write(text), mode="w"))
        times["report"] = time.perf_counter() - t0
        if map_ahead:
            t0 = time.perf_counter()
            got = map_ahead(stage / "figures")
            if got != map_figs:
                raise RuntimeError(f"the claims map's figures came back as {sorted(got.values())}, "
                                   f"not {sorted(map_figs.values())}")
            times["figures"] += time.perf_counter() - t0
        say(f"figures: {len(figs)} PNG " + (f"(drawn ahead), waited {times['figures']:.2f} s" if drawn
                                           else f"in {times['figures']:.2f} s"))
        say(f"report: {out / 'report.md'} in {times['report']:.2f} s")
    return {"files": [out / p.relative_to(stage) for p in files],
            "figures": {k: out / p.relative_to(stage) for k, p in figs.items()}, "times": times}


# ====================================================================== command line
EXIT_OK, EXIT_DIVERGED, EXIT_USAGE, EXIT_WRITE_FAILED = 0, 1, 2, 4

_EPILOG = """\
exit status:
  0    every run of Table 2 and of the complex reference finished
  1    a run diverged (always so with --variant literal); its partial result, the table,
       the figures and the report are written all the same
  2    bad arguments, or an --out that cannot be written (both checked before anything runs)
  4    writing the output failed (a full disk, say); the previous output is kept
  70   an internal error (a bug), printed as one line (DITSMC_TRACEBACK=1 shows where)
  130  interrupted (Ctrl-C); the previous output is kept

--out names a directory of its own: each run writes into a temporary sibling that takes the
directory's place only when complete, so it holds either the previous run's output or the new
one, never a mix.  A directory holding files that ditsmc reproduce did not write is refused,
not replaced.  Progress (a bar on a terminal, one line per run) goes to stderr; --quiet
silences it.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ditsmc reproduce``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("--out", default="results/paper", metavar="DIR",
                        help="output directory, replaced whole (default: results/paper)")
    parser.add_argument("--variant", choices=("corrected", "literal"), default="corrected",
                        help="formulation of Table 2's runs (default: corrected; literal diverges "
                             "and exits 1)")
    parser.add_argument("--horizon", type=float, default=PAPER_DURATION, metavar="SECONDS",
                        help=f"length of every run in s, a multiple of Ts = {PAPER_TS:g} s "
                             f"(default: {PAPER_DURATION:g})")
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
    parser.add_argument("--seeds", type=int, default=DEFAULT_SEEDS, metavar="N",
                        help=f"also run Table 2 at N seeds from --seed, for the report's mean ± 95 %% CI "
                             f"per cell and paired tests of the paper's orderings (default: {DEFAULT_SEEDS}; "
                             "0 for none, else at least 2)")
    parser.add_argument("--no-claims-map", action="store_true",
                        help="skip the report's claims map (where the paper's claims hold over beta's scaling, "
                             "zeta, the noise and c: about 1,300 runs in a few seconds, stored in OUT/claims_map; "
                             "the map always runs the corrected formulation with its own noise axes, whatever "
                             "--variant and --noise say; its runs last 120 s, or --horizon if shorter)")
    parser.add_argument("--jobs", type=int, default=min(_cpu_count(), 4), metavar="N",
                        help="processes drawing the figures (default: the CPUs available, at most 4)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr (errors still show)")


def _levels(text: str) -> tuple[float, ...]:
    if not text.strip():
        return ()
    items = text.split(",")
    if not all(v.strip() for v in items):
        raise argparse.ArgumentTypeError(f"noise levels must be comma-separated numbers with none empty, "
                                         f"got {text!r}")
    try:
        return tuple(float(v) for v in items)
    except ValueError:
        raise argparse.ArgumentTypeError(f"noise levels must be comma-separated numbers, got {text!r}") from None


def _checked(args: argparse.Namespace) -> tuple[StudyPlan, Path]:
    """The study's plan and the output path, every option checked before anything runs.

    Raises ValueError naming the option (``--horizon``, ...) and what is wrong with it.
    """
    horizon = positive_float("--horizon", args.horizon)
    if horizon < 2 * PAPER_TS:
        raise ValueError(f"--horizon must be at least two samples ({2 * PAPER_TS:g} s), got {horizon:g}")
    sample_count("--horizon", horizon, PAPER_TS)
    positive_float("--noise", args.noise, allow_zero=True)
    for level in args.noise_levels:
        positive_float("--noise-levels", level, allow_zero=True)
    seed_value("--seed", args.seed)
    n_seeds = _n_seeds("--seeds", getattr(args, "seeds", 0))
    positive_int("--jobs", args.jobs)
    plan = plan_study(variant=args.variant, horizon=horizon, seed=args.seed, noise=args.noise,
                      noise_levels=args.noise_levels)
    problem = _memory_problem(plan.specs, _cpu_count())
    if problem:
        raise ValueError(f"--horizon {horizon:g} s {problem}")
    if n_seeds:  # after the horizon's own check: a horizon too long for one run is its fault
        _check_seed_memory("--seeds", n_seeds, horizon, _cpu_count())
    out = check_output_dir(args.out, name="--out")
    return plan, out


def _engine_will_compile() -> bool:
    """Whether the first simulation compiles the engine (:func:`ditsmc._compile_notice.will_compile`
    of the two-link kernel)."""
    from ._compile_notice import will_compile
    from .engine import _kernel

    return will_compile(_kernel.advance)


def summary_text(study: Study, *, n_files: int, out: str, total: float, times: dict[str, float]) -> str:
    """What ``ditsmc reproduce`` prints on stdout (the README quotes it): settings, machine,
    Table 2, the complex reference, the paper's claims, what was written and how long it took.

    Parameters
    ----------
    study : Study
    n_files : int
        Files written.
    out : str
        The output directory as the user gave it.
    total : float
        Wall time of the whole command, s.
    times : dict
        ``write_outputs(...)["times"]``.
    """
    beyond = f", beyond the paper {study.beyond.elapsed:.1f} s" if study.beyond is not None else ""
    if study.seeds is not None:
        beyond = f", Table 2 over seeds {study.seeds.elapsed:.1f} s" + beyond
    if getattr(study, "claims_map", None) is not None:  # its sweeps, before the figures
        beyond += f", claims map {study.claims_map.elapsed:.1f} s"
    lines = ["", f"Table 2 -- ours beside the paper's: {study.settings.describe()}",
             f"Machine: {study.machine.describe()}", format_table2(study)]
    c = study.complex
    if c.ok:
        e = ", ".join(f"{v:.3g}" for v in c.metrics.max_abs_error)
        lines.append(f"Complex reference (Figs 11-12), ADITSMC: MSE {_g(c.metrics.mse)}, "
                     f"IAFV {_g(c.metrics.iafv)}, max |e| after {c.metrics.transient:g} s ({e}) rad")
    if study.seeds is not None:
        from .seed_stats import format_seed_table

        lines += ["", f"Table 2 over {study.seeds.describe()}: mean ± half-width of the 95 % CI (Student t)",
                  format_seed_table(study.seeds)]
    lines += ["", claims_text(study), "",
              f"Wrote {n_files} files to {out} (report: {Path(out) / 'report.md'})",
              f"Total time {total:.1f} s (simulations {study.elapsed:.1f} s{beyond}, figures {times['figures']:.2f} s, "
              f"report {times['report']:.2f} s, data files {times['data']:.2f} s)"]
    return "\n".join(lines)


def claims_text(study: Study) -> str:
    """The statement of the paper's claims that ``ditsmc reproduce`` prints: the verdicts at
    ``study.settings.seed`` and, when the study ran Table 2 over seeds, the paired tests beside
    them."""
    claims = check_claims(study.table2, study.complex)
    if study.seeds is None:
        return claims_statement(claims)
    from .seed_stats import paired_claims

    return claims_statement(claims, paired=paired_claims(study.seeds), n_seeds=len(study.seeds.seeds),
                            seed=study.settings.seed)


def run(args: argparse.Namespace) -> int:
    """Run ``ditsmc reproduce``.

    Returns
    -------
    int
        The exit status (``ditsmc reproduce --help``): 0 when every run of Table 2 and the
        complex reference finished; 1 when one diverged (always so with ``--variant literal``;
        the partial results are kept); 2 for bad options or an unusable ``--out``; 4 when
        writing failed.  Ctrl-C raises KeyboardInterrupt once nothing is left half-written
        (:func:`ditsmc.cli.main` turns it into status 130).
    """
    err = sys.stderr
    start = time.perf_counter()
    quiet = bool(getattr(args, "quiet", False))

    def fail(message: str, status: int = EXIT_USAGE) -> int:
        print(f"ditsmc reproduce: error: {message}", file=err, flush=True)
        return status

    try:
        plan, out = _checked(args)
    except ValueError as exc:
        return fail(str(exc))

    from tqdm import tqdm

    tqdm.monitor_interval = 0  # no monitor thread: the figures fork only a single-threaded process

    def log(msg: str) -> None:
        if not quiet:
            tqdm.write(f"[{time.perf_counter() - start:6.1f} s] {msg}", file=err)

    s = plan.settings
    log(f"ditsmc reproduce: {s.variant} formulation, {s.horizon:g} s per run, torque noise {s.noise:g} N*m, "
        f"seed {s.seed}, {len(plan.specs)} runs -> {args.out}")
    compiling = _engine_will_compile()
    if compiling:
        log("compiling the simulation engine (first run only: numba caches it for the next runs; "
            "several seconds)")
        from .engine import _kernel

        _kernel.compile_in_two_processes()
    bar = tqdm(total=len(plan.specs), desc="compiling the engine" if compiling else "simulating", unit="run",
               file=err, disable=True if quiet else None, leave=False, dynamic_ncols=True)

    def progress(done: int, total: int, r: Run) -> None:
        if done == 1:
            bar.set_description("simulating", refresh=False)
        bar.update(1)
        status = "ok" if r.ok else f"DIVERGED at step {r.result.diverged_at}"
        log(f"run {done:>2}/{total}: {r.spec.describe():<60} {status:<20} {r.elapsed:6.3f} s")

    with bar:
        study = simulate_plan(plan, progress=progress)
    log(f"simulations done in {study.elapsed:.1f} s")
    from . import figures
    from .claims_map import sibling
    from .comparison import start_beyond

    # Forked now, while no other thread runs: a share of "Beyond the paper" (Python-engine runs)
    # in a process of its own, and the figures (they show the runs above only) in others.
    beyond = (None if getattr(args, "no_beyond", False)
              else start_beyond(horizon=s.horizon, seed=s.seed, fork=True))
    ahead = None
    try:
        if beyond is not None and beyond.forked:
            log("beyond the paper: a share of its runs in a forked process, beside what follows")
        ahead = figures.draw_ahead(study, jobs=args.jobs)
        if ahead is not None:
            log(f"drawing {len(ahead.keys)} figures in {ahead.jobs} processes, beside what follows")
        skip_map = bool(getattr(args, "no_claims_map", False))

        def write_failed(exc: BaseException) -> int:
            return fail(f"could not write --out {args.out}: {exc}; the previous output, if any, is kept",
                        EXIT_WRITE_FAILED)

        # The claims map writes its stores (beside --out) too: a full disk there is a write failure.
        # Only the output directory's own refusal (checked again before writing) joins OSError
        # here: any other ValueError is a bug in what is being computed, not a failed write, and
        # goes on to cli.main (exit 70); the previous output is kept all the same.
        with contextlib.ExitStack() as stack:
            try:
                map_root = None if skip_map else stack.enter_context(sibling(out))
            except OSError as exc:
                return write_failed(exc)
            try:
                study = _side_by_side(study, getattr(args, "seeds", 0), beyond=beyond, map_root=map_root, log=log)
            except _MapFailed as exc:
                return write_failed(exc)
            try:
                written = write_outputs(study, out, jobs=args.jobs, log=log, ahead=ahead)
            except (OSError, _outdir.OutputDirError) as exc:
                return write_failed(exc)
    finally:
        if ahead is not None:
            ahead.close()
        if beyond is not None:
            beyond.close()

    for r in study.main_runs():
        if not r.ok:
            print(f"DIVERGED: {r.spec.controller} ({r.spec.formulation}, {r.spec.reference} reference) "
                  f"{r.divergence}", file=err)
    t = written["times"]
    print(summary_text(study, n_files=len(written["files"]), out=args.out, total=time.perf_counter() - start,
                       times=t))
    if not study.ok:
        print("ditsmc reproduce: some runs diverged (see above); exit code 1", file=err)
        return EXIT_DIVERGED
    return EXIT_OK
