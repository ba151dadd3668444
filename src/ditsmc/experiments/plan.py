"""The runs of an experiment: one per grid point and replica, each with a key and a seed that
depend on what the run is, never on where it sits in a queue.

* ``run_key``: the first 16 hex digits of SHA-256 over the canonical JSON of the run's swept
  values and replica -- the same on every machine, executor and worker count.
* seed: from :class:`numpy.random.SeedSequence` with the root seed (``run.seed``) as entropy and
  the replica (``seed_scope = "replica"``, the default: replica r meets the same noise at every
  grid point, so two controllers are compared on equal draws) or the run key
  (``seed_scope = "run"``) as spawn key; 128 bits, handed to the run's
  :class:`~ditsmc.Disturbance` stream.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from .build import grid_points
from .config import Experiment, canonical_json

__all__ = ["RunSpec", "make_plan", "run_key", "run_seed"]


@dataclass(frozen=True)
class RunSpec:
    """One run of a plan.

    Attributes
    ----------
    run_key : str
    point : dict
        Swept dotted key -> value.
    replica : int
        0 .. seeds - 1.
    seed : int
        The run's noise seed (128-bit entropy for ``numpy.random.SeedSequence``).
    """

    run_key: str
    point: dict[str, Any]
    replica: int
    seed: int


def run_key(point: dict[str, Any], replica: int) -> str:
    text = canonical_json({"point": point, "replica": replica})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_seed(root: int, replica: int, key: str, scope: str) -> int:
    """The noise seed of a run (see the module docstring)."""
    spawn = (replica,) if scope == "replica" else tuple(int(key[i:i + 8], 16) for i in range(0, 16, 8))
    words = np.random.SeedSequence(root, spawn_key=spawn).generate_state(4, dtype=np.uint32)
    return sum(int(w) << (32 * i) for i, w in enumerate(words))


def make_plan(exp: Experiment) -> list[RunSpec]:
    """Every run, grid points in the file's order (first key slowest), replicas innermost."""
    root = exp.base["run"]["seed"]
    out = []
    for point in grid_points(exp):
        for r in range(exp.seeds):
            key = run_key(point, r)
            out.append(RunSpec(run_key=key, point=point, replica=r, seed=run_seed(root, r, key, exp.seed_scope)))
    return out
