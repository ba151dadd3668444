"""Running blocks of runs: :func:`execute_block` (the same code on every executor) and the
local executor.

A block is runs that share a reference, a duration and the engine settings.  Each run goes the
way its own settings allow, whatever else is in its block: the runs the compiled engine
supports -- the paper's arm on its two-link kernel, a loaded :class:`~ditsmc.RigidBodyArm`
(a shipped robot, a URDF or MJCF file) on the n-joint kernel, with or without a sensor model
(``Scenario.sensor``) -- go to one :func:`ditsmc.simulate_batch` call per kernel (all cores,
threads); the others (a MuJoCo plant, an estimator other than "tde", a baseline law) run
through :func:`ditsmc.simulate` one by one.  So a run's numbers depend only on the run: the
same bits in any block, on any executor.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..batch import Scenario, simulate_batch
from ..controllers.base import SlidingModeController
from ..engine import compiled_route, default_workers
from ..metrics import evaluate
from ..results import SimulationResult
from ..simulation import simulate
from .plan import RunSpec

__all__ = ["Block", "BlockDone", "batch_route", "execute_block", "run_local"]


@dataclass(frozen=True)
class Block:
    """Runs to execute together.

    Attributes
    ----------
    key : str
        Unique in a sweep (the first run's key and the count).
    reference : Reference
    run : dict
        The group's ``[run]`` settings (duration, transient, Ts, substeps, state_bound,
        keep_trajectories).
    specs : tuple of RunSpec
    scenarios : tuple of Scenario
        ``scenarios[i]`` is ``specs[i]``'s run, its sensor included (``Scenario.sensor``).
    """

    key: str
    reference: Any
    run: dict[str, Any]
    specs: tuple[RunSpec, ...]
    scenarios: tuple[Scenario, ...]

    def __len__(self) -> int:
        return len(self.specs)


@dataclass(frozen=True)
class BlockDone:
    """What a block returns: one record per run (plain values, ready for ``runs.jsonl``) and the
    trajectories by run key when they are kept."""

    key: str
    records: list[dict[str, Any]]
    trajectories: dict[str, SimulationResult] = field(default_factory=dict)


def _f(x: Any) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def _record(spec: RunSpec, status: str, cause: str | None, diverged_at: int | None,
            metrics: dict[str, Any], keep: bool) -> dict[str, Any]:
    return {
        "run_key": spec.run_key, "point": spec.point, "replica": spec.replica, "seed": spec.seed,
        "status": status, "cause": cause, "diverged_at": diverged_at, "metrics": metrics,
        "trajectory": f"runs/{spec.run_key}.npz" if keep else None,
    }


def batch_route(scenario: Scenario, *, state_bound: float) -> str | None:
    """The compiled kernel that runs this run in :func:`ditsmc.simulate_batch` (``"two_link"``
    or ``"arm"``), or ``None``: it runs through :func:`ditsmc.simulate`.  A sensor does not
    change the route: both kernels model it (``Scenario.sensor``)."""
    if not isinstance(scenario.controller, SlidingModeController):
        return None  # simulate_batch runs the sliding-mode laws only
    route, _ = compiled_route(scenario.controller, scenario.plant or scenario.controller.model.arm,
                              state_bound=state_bound)
    return route


def execute_block(block: Block, workers: int | None = None) -> BlockDone:
    """Run a block (see the module docstring); ``workers`` threads (default all cores).
    Records come in the order of ``block.specs``."""
    workers = default_workers() if workers is None else workers
    run = block.run
    keep = bool(run["keep_trajectories"])
    seen: dict[tuple[int, int], str | None] = {}  # runs share controllers and plants
    by_route: dict[str | None, list[int]] = {}
    for i, sc in enumerate(block.scenarios):
        key = (id(sc.controller), id(sc.plant))
        if key not in seen:
            seen[key] = batch_route(sc, state_bound=run["state_bound"])
        by_route.setdefault(seen[key], []).append(i)
    records: list[dict[str, Any] | None] = [None] * len(block)
    trajectories: dict[str, SimulationResult] = {}
    for route, idx in by_route.items():
        if route is None:
            _one_by_one(block, idx, keep, records, trajectories)
        else:
            _batch(block, idx, workers, keep, records, trajectories)
    return BlockDone(key=block.key, records=records, trajectories=trajectories)  # type: ignore[arg-type]


def _batch(block: Block, idx: list[int], workers: int, keep: bool, records: list, trajectories: dict) -> None:
    run = block.run
    R = len(idx)
    res = simulate_batch(
        [block.scenarios[i] for i in idx], block.reference, duration=run["duration"], transient=run["transient"],
        substeps=run["substeps"], state_bound=run["state_bound"], keep_trajectories=keep,
        workers=workers, block_size=max(1, min(256, -(-R // workers))),
    )
    n = res.max_abs_error.shape[1]
    for r, i in enumerate(idx):
        spec = block.specs[i]
        metrics = {"mse": _f(res.mse[r]), "iafv": _f(res.iafv[r])}
        for j in range(n):
            metrics[f"max_abs_e{j + 1}"] = _f(res.max_abs_error[r, j])
            metrics[f"rms_e{j + 1}"] = _f(res.rms_error[r, j])
        at = int(res.diverged_at[r])
        records[i] = _record(spec, res.status[r], res.cause[r], None if at < 0 else at, metrics, keep)
        if keep:
            trajectories[spec.run_key] = res.results[r]


def score(result: SimulationResult, transient: float) -> dict[str, float | None]:
    """:func:`ditsmc.evaluate`'s scores of a run as plain values (None for NaN: a run that
    stopped before the transient, or kept fewer than two samples)."""
    m = evaluate(result, transient=transient)
    out: dict[str, float | None] = {"mse": _f(m.mse), "iafv": _f(m.iafv)}
    for j, (e_max, e_rms) in enumerate(zip(m.max_abs_error, m.rms_error)):
        out[f"max_abs_e{j + 1}"] = _f(e_max)
        out[f"rms_e{j + 1}"] = _f(e_rms)
    return out


def _one_by_one(block: Block, idx: list[int], keep: bool, records: list, trajectories: dict) -> None:
    run = block.run
    for i in idx:
        spec, sc = block.specs[i], block.scenarios[i]
        res = simulate(sc.controller, block.reference, duration=run["duration"], plant=sc.plant,
                       x0=None if sc.x0 is None else np.asarray(sc.x0), disturbance=sc.disturbance,
                       seed=sc.seed, substeps=run["substeps"], state_bound=run["state_bound"],
                       on_divergence="return", sensor=sc.sensor)
        records[i] = _record(spec, res.status, res.cause, res.diverged_at, score(res, run["transient"]), keep)
        if keep:
            trajectories[spec.run_key] = res


def run_local(blocks: Iterable[Block], *, workers: int | None, on_done: Callable[[BlockDone], None]) -> None:
    """The local executor: in this process, opening no port; each block on ``workers`` threads."""
    for block in blocks:
        on_done(execute_block(block, workers))
