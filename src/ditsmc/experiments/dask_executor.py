"""The Dask executor: each task a block of runs, on a LocalCluster bound to 127.0.0.1 or on the
scheduler given by ``--scheduler`` (one started with ``dask scheduler`` / ``dask worker``).

Delivery is at least once: a worker killed mid-task has its block rerun elsewhere, and a block
may come back twice.  The sweep deduplicates by run key (:mod:`ditsmc.experiments.sweep`).

numba's on-disk cache can be corrupted by concurrent first compilations (numba #4807): the
kernel is compiled once here before any worker starts, and every worker -- a restarted one too
-- warms it up in :class:`NumbaWarmup` under an exclusive file lock, so at most one process per
machine compiles at a time and the others load the cache it wrote.
"""

from __future__ import annotations

import logging
import os
import tempfile
from collections.abc import Callable, Iterable

from distributed import Client, LocalCluster, as_completed
from distributed.diagnostics.plugin import WorkerPlugin

from .execute import Block, BlockDone, execute_block

__all__ = ["NumbaWarmup", "run_dask", "warm_numba"]

LOCK_NAME = "ditsmc-numba-warmup.lock"


def warm_numba() -> None:
    """Compile (or load from the cache) the batch kernel with one three-step run, under an
    exclusive lock on ``$TMPDIR/ditsmc-numba-warmup.lock``."""
    import fcntl

    from ..batch import Scenario, simulate_batch
    from ..paper import make_controller
    from ..references import PaperReference

    with open(os.path.join(tempfile.gettempdir(), LOCK_NAME), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            simulate_batch([Scenario(make_controller("ADITSMC"))], PaperReference(), duration=0.03,
                           transient=0.0, workers=1)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


class NumbaWarmup(WorkerPlugin):
    """Runs :func:`warm_numba` when a worker starts (before it takes a task)."""

    name = "ditsmc-numba-warmup"

    def setup(self, worker: object) -> None:
        warm_numba()


def run_dask(blocks: Iterable[Block], *, scheduler: str | None, workers: int | None,
             on_done: Callable[[BlockDone], None], in_flight: int | None = None) -> None:
    """Run every block as a Dask task; call ``on_done`` in this process as each one finishes.

    Parameters
    ----------
    scheduler : str or None
        Address of a running scheduler; ``None`` starts a LocalCluster of ``workers`` processes
        (default: one per core), one thread each, listening on 127.0.0.1 only (the scheduler's
        HTTP endpoint on a free port of 127.0.0.1, without the dashboard).
    in_flight : int, optional
        Tasks submitted ahead of the results (default 2 per worker): bounds memory for long
        sweeps.
    """
    cluster = None
    if scheduler is None:
        warm_numba()  # the cache is written before any worker looks for it
        cluster = LocalCluster(n_workers=workers or (os.cpu_count() or 1), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address="127.0.0.1:0",
                               scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout="30s")
    try:
        client.register_plugin(NumbaWarmup())
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        window = in_flight or 2 * n_workers
        todo = iter(blocks)
        ac = as_completed()

        def submit_next() -> bool:
            block = next(todo, None)
            if block is None:
                return False
            fut = client.submit(execute_block, block, 1, key=f"ditsmc-{block.key}", pure=False)
            ac.add(fut)
            return True

        for _ in range(window):
            if not submit_next():
                break
        for fut in ac:
            done = fut.result()  # re-raises a task's error here
            fut.release()
            on_done(done)
            submit_next()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
