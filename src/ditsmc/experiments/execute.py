"""Running blocks of runs: :func:`execute_block` (the same code on every executor) and the
local executor.

A block is runs that share a reference, a duration and the engine settings.  Runs the compiled
engine supports go to one :func:`ditsmc.simulate_batch` call (all cores, threads); any other
(an n-joint arm, a MuJoCo plant) runs through :func:`ditsmc.simulate` one by one.  Either way a
run's numbers depend only on the run, so a block gives the same bits on any executor.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..batch import Scenario, simulate_batch
from ..engine import default_workers, unsupported_reason
from ..metrics import evaluate
from ..results import SimulationResult
from ..simulation import simulate
from .plan import RunSpec

__all__ = ["Block", "BlockDone", "execute_block", "run_local"]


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
        ``scenarios[i]`` is ``specs[i]``'s run.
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


def execute_block(block: Block, workers: int | None = None) -> BlockDone:
    """Run a block (see the module docstring); ``workers`` threads (default all cores)."""
    workers = default_workers() if workers is None else workers
    run = block.run
    keep = bool(run["keep_trajectories"])
    batchable = all(
        unsupported_reason(sc.controller, sc.plant or sc.controller.model.arm, state_bound=run["state_bound"]) is None
        for sc in block.scenarios
    )
    if batchable:
        return _batch(block, workers, keep)
    return _one_by_one(block, keep)


def _batch(block: Block, workers: int, keep: bool) -> BlockDone:
    run = block.run
    R = len(block.scenarios)
    res = simulate_batch(
        block.scenarios, block.reference, duration=run["duration"], transient=run["transient"],
        substeps=run["substeps"], state_bound=run["state_bound"], keep_trajectories=keep,
        workers=workers, block_size=max(1, min(256, -(-R // workers))),
    )
    records = []
    n = res.max_abs_error.shape[1]
    for i, spec in enumerate(block.specs):
        metrics = {"mse": _f(res.mse[i]), "iafv": _f(res.iafv[i])}
        for j in range(n):
            metrics[f"max_abs_e{j + 1}"] = _f(res.max_abs_error[i, j])
            metrics[f"rms_e{j + 1}"] = _f(res.rms_error[i, j])
        at = int(res.diverged_at[i])
        records.append(_record(spec, res.status[i], res.cause[i], None if at < 0 else at, metrics, keep))
    trajectories = {s.run_key: r for s, r in zip(block.specs, res.results)} if keep else {}
    return BlockDone(key=block.key, records=records, trajectories=trajectories)


def score(result: SimulationResult, transient: float) -> dict[str, float | None]:
    """:func:`ditsmc.evaluate`'s scores of a run as plain values (None for NaN: a run that
    stopped before the transient, or kept fewer than two samples)."""
    m = evaluate(result, transient=transient)
    out: dict[str, float | None] = {"mse": _f(m.mse), "iafv": _f(m.iafv)}
    for j, (e_max, e_rms) in enumerate(zip(m.max_abs_error, m.rms_error)):
        out[f"max_abs_e{j + 1}"] = _f(e_max)
        out[f"rms_e{j + 1}"] = _f(e_rms)
    return out


def _one_by_one(block: Block, keep: bool) -> BlockDone:
    run = block.run
    records, trajectories = [], {}
    for spec, sc in zip(block.specs, block.scenarios):
        res = simulate(sc.controller, block.reference, duration=run["duration"], plant=sc.plant,
                       x0=None if sc.x0 is None else np.asarray(sc.x0), disturbance=sc.disturbance,
                       seed=sc.seed, substeps=run["substeps"], state_bound=run["state_bound"],
                       on_divergence="return")
        records.append(_record(spec, res.status, res.cause, res.diverged_at, score(res, run["transient"]), keep))
        if keep:
            trajectories[spec.run_key] = res
    return BlockDone(key=block.key, records=records, trajectories=trajectories)


def run_local(blocks: Iterable[Block], *, workers: int | None, on_done: Callable[[BlockDone], None]) -> None:
    """The local executor: in this process, opening no port; each block on ``workers`` threads."""
    for block in blocks:
        on_done(execute_block(block, workers))
