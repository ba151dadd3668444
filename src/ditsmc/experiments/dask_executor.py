"""The Dask executor: each task a block of runs, on a LocalCluster bound to 127.0.0.1 or on the
scheduler given by ``--scheduler`` (one started with ``dask scheduler`` / ``dask worker``).

What travels to a worker is a :class:`Task`: the checked experiment (its text and sections,
plain data) and the run specs of one block -- never a built arm, MuJoCo model or controller.
Each worker builds them from the files itself (:func:`worker_builder`, once per experiment and
process) and refuses to run if what it built differs from what the client resolved (another
file at the same path, another ditsmc): the files must be at the same paths on every machine.

Delivery is at least once: a worker killed mid-task has its block rerun elsewhere, and a block
may come back twice.  The sweep deduplicates by run key (:mod:`ditsmc.experiments.sweep`).

numba's on-disk cache can be corrupted by concurrent first compilations (numba #4807).  Every
compilation the package makes happens under an exclusive file lock
(``$TMPDIR/ditsmc-numba-warmup.lock``), so at most one process per machine compiles at a time and
the others load the cache it wrote: each worker -- a restarted one too -- warms the paper's
kernel when it starts (:class:`NumbaWarmup`), and before a task's runs, a three-sample run of
each kind of run it has not run yet (kernel, law, estimator, arm, plant, sensor:
:func:`warm_points`).  With a LocalCluster the client warms every kind of the sweep before the
workers start.
"""

from __future__ import annotations

import contextlib
import logging
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from distributed import Client, LocalCluster, as_completed
from distributed.diagnostics.plugin import WorkerPlugin

from .build import Builder, Point, resolve
from .config import Experiment, canonical_json
from .execute import Block, BlockDone, batch_route, execute_block
from .plan import RunSpec

__all__ = ["NumbaWarmup", "Task", "run_dask", "run_task", "warm_numba", "warm_points", "worker_builder"]

LOCK_NAME = "ditsmc-numba-warmup.lock"


@contextlib.contextmanager
def compile_lock() -> Iterator[None]:
    """The machine-wide exclusive lock under which numba compiles (or loads) its cache."""
    import fcntl

    with open(os.path.join(tempfile.gettempdir(), LOCK_NAME), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def warm_numba() -> None:
    """Compile (or load from the cache) the batch kernel with one three-step run, under
    :func:`compile_lock`."""
    from ..batch import Scenario, simulate_batch
    from ..paper import make_controller
    from ..references import PaperReference

    with compile_lock():
        simulate_batch([Scenario(make_controller("ADITSMC"))], PaperReference(), duration=0.03,
                       transient=0.0, workers=1)


_WARMED: set[str] = set()  # kinds of run this process has compiled or loaded


def _kind(pt: Point, run: dict[str, Any]) -> str:
    """What decides which numba functions, with which signatures, a run calls."""
    from ..batch import Scenario

    route = batch_route(Scenario(controller=pt.controller, plant=pt.plant), state_bound=run["state_bound"])
    sensor = pt.sensor is not None  # the kernels' sensor specialization (an ideal sensor is None here)
    return repr((route, type(pt.controller).__name__, getattr(pt.controller, "estimator", None),
                 type(pt.controller.model.arm).__name__, type(pt.plant).__name__, pt.n_joints, sensor,
                 bool(run["keep_trajectories"])))


def warm_points(points: Iterable[Point]) -> int:
    """Run three samples of each kind of point not yet run in this process (see the module
    docstring), under :func:`compile_lock`; return how many kinds were warmed."""
    from ..batch import Scenario

    todo: dict[str, Point] = {}
    for pt in points:
        kind = _kind(pt, pt.run)
        if kind not in _WARMED:
            todo.setdefault(kind, pt)
    if not todo:
        return 0
    with compile_lock():
        for kind, pt in todo.items():
            run = {**pt.run, "duration": 3 * pt.run["Ts"], "transient": 0.0}
            spec = RunSpec(run_key="warm-up", point={}, replica=0, seed=0)
            x0 = tuple(pt.run["x0"]) if "x0" in pt.run else None
            block = Block(key="warm-up", reference=pt.reference, run=run, specs=(spec,),
                          scenarios=(Scenario(controller=pt.controller, plant=pt.plant, disturbance=pt.disturbance,
                                              x0=x0, sensor=pt.sensor),))
            execute_block(block, 1)
            _WARMED.add(kind)
    return len(todo)


@dataclass(frozen=True)
class Task:
    """What a Dask task carries (plain data): the experiment and one block's runs."""

    key: str
    exp: Experiment
    specs: tuple[RunSpec, ...]


_BUILDERS: dict[str, Builder] = {}  # this worker's builders, by experiment


def _fingerprint(exp: Experiment) -> str:
    return canonical_json({"text": exp.text, "base_dir": str(exp.base_dir), "base": exp.base,
                           "resolved": exp.resolved})


def worker_builder(exp: Experiment) -> Builder:
    """The :class:`Builder` of ``exp`` in this process, made once: it builds arms, MuJoCo models
    and controllers from the experiment's files here.

    Raises
    ------
    RuntimeError
        If what it builds here resolves otherwise than on the client (``exp.resolved``): another
        file at the same path, another ditsmc; the differing dotted keys are named.
    """
    from .store import differing_keys

    key = _fingerprint(exp)
    builder = _BUILDERS.get(key)
    if builder is None:
        builder = Builder(exp)
        here = resolve(exp, builder.point({}), builder)
        if canonical_json(here) != canonical_json(exp.resolved):
            import platform

            diff = ", ".join(differing_keys(exp.resolved, here)[:8])
            raise RuntimeError(f"worker {platform.node()} (pid {os.getpid()}) builds {exp.name} otherwise than "
                               f"the client: {diff} differ; every worker needs the same files at the same paths "
                               f"and the same ditsmc")
        if len(_BUILDERS) >= 4:
            _BUILDERS.pop(next(iter(_BUILDERS)))
        _BUILDERS[key] = builder
    return builder


def run_task(task: Task, workers: int = 1) -> BlockDone:
    """A task's block, built and run in this process (on a worker)."""
    from .sweep import build_block

    builder = worker_builder(task.exp)
    block = build_block(builder, task.key, task.specs)
    warm_points(builder.point(spec.point) for spec in task.specs)
    return execute_block(block, workers)


class NumbaWarmup(WorkerPlugin):
    """Runs :func:`warm_numba` when a worker starts (before it takes a task)."""

    name = "ditsmc-numba-warmup"

    def setup(self, worker: object) -> None:
        warm_numba()


def run_dask(tasks: Iterable[Task], *, scheduler: str | None, workers: int | None,
             on_done: Callable[[BlockDone], None], in_flight: int | None = None,
             builder: Builder | None = None) -> None:
    """Run every task as a Dask task; call ``on_done`` in this process as each one finishes.

    Parameters
    ----------
    tasks : iterable of Task
    scheduler : str or None
        Address of a running scheduler; ``None`` starts a LocalCluster of ``workers`` processes
        (default: one per core), one thread each, listening on 127.0.0.1 only (the scheduler's
        HTTP endpoint on a free port of 127.0.0.1, without the dashboard).
    in_flight : int, optional
        Tasks submitted ahead of the results (default 2 per worker): bounds memory for long
        sweeps.
    builder : Builder, optional
        The client's; with a LocalCluster, every kind of its points is compiled here first, so
        that the workers load numba's cache instead of compiling.
    """
    cluster = None
    if scheduler is None:
        warm_numba()  # the cache is written before any worker looks for it
        if builder is not None:
            warm_points(list(builder._points.values()))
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
        todo = iter(tasks)
        ac = as_completed()

        def submit_next() -> bool:
            task = next(todo, None)
            if task is None:
                return False
            fut = client.submit(run_task, task, 1, key=f"ditsmc-{task.key}", pure=False)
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
