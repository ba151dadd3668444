"""Experiments as files: a TOML experiment, a results store, sweeps run locally or on Dask,
resumable after any interruption, and their statistics and plots.

The stages, as the data flows: :mod:`.config` (the file and its checks) -> :mod:`.build` (the
objects of each grid point) -> :mod:`.plan` (run keys and seeds) -> :mod:`.execute` /
:mod:`.dask_executor` (blocks of runs) -> :mod:`.store` (manifest, ``runs.jsonl``,
``metrics.csv``) -> :mod:`.sweep` (the loop) -> :mod:`.summary` and :mod:`.plot`.

>>> from ditsmc.experiments import load, run_sweep        # doctest: +SKIP
>>> exp, builder = load("examples/monte_carlo.toml")      # doctest: +SKIP
>>> run_sweep(exp, builder, "results/mc").line()          # doctest: +SKIP
"""

from .build import Builder, load, resolve_arm, resolve_plant
from .config import ConfigError, Experiment, parse, parse_text
from .plan import RunSpec, make_plan
from .store import Store, StoreError
from .sweep import SweepSummary, run_sweep

__all__ = ["Builder", "ConfigError", "Experiment", "RunSpec", "Store", "StoreError", "SweepSummary",
           "load", "make_plan", "parse", "parse_text", "resolve_arm", "resolve_plant", "run_sweep"]
