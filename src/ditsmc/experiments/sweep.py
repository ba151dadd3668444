"""A sweep: plan the runs, skip those the store holds, execute the rest in blocks, record each
finished block, and rewrite ``metrics.csv`` at the end.

Only this process writes the store.  A block's records are appended once, whatever the executor
delivers: a run key already recorded is dropped (Dask delivers at least once), so after any
interruption -- ``kill -9`` included -- rerunning the same command runs only what is missing and
ends with the same ``metrics.csv``, byte for byte.
"""

from __future__ import annotations

import socket
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from .._validation import sample_count
from ..batch import Scenario
from ..engine import default_workers
from .build import Builder
from .config import Experiment
from .execute import Block, BlockDone, run_local
from .plan import RunSpec, make_plan
from .store import Store

__all__ = ["SweepSummary", "block_specs", "build_block", "make_blocks", "run_sweep", "scheduler_address"]

#: Run-steps per local block (about 1.5 s of the compiled batch on two cores): large enough to
#: keep both cores busy, small enough that an interruption loses little and progress moves.
LOCAL_BLOCK_RUN_STEPS = 20_000_000
MAX_BLOCK = 4096


@dataclass(frozen=True)
class SweepSummary:
    """What a sweep did.

    Attributes
    ----------
    store : Path
    total : int
        Runs in the plan.
    already : int
        Runs the store held before.
    ran : int
        Runs recorded now.
    duplicates : int
        Results delivered again for a run already recorded (dropped).
    diverged : int
        Runs of the whole store that diverged.
    seconds : float
    """

    store: Path
    total: int
    already: int
    ran: int
    duplicates: int
    diverged: int
    seconds: float

    def line(self) -> str:
        dup = f", {self.duplicates} duplicate results dropped" if self.duplicates else ""
        return (f"{self.store}: {self.total} runs -- {self.ran} ran now, {self.already} already stored{dup}; "
                f"{self.total - self.diverged} ok, {self.diverged} diverged; {self.seconds:.1f} s")


#: The address schemes a Dask client connects to from a plain address (``inproc`` is in-process
#: only, ``ucx`` needs an extra package).
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")


def scheduler_address(name: str, value: object) -> str:
    """``value`` if it is a Dask scheduler address ``[SCHEME://]HOST:PORT`` (SCHEME one of
    :data:`SCHEDULER_SCHEMES`, ``tcp`` if left out; HOST a name, an IPv4 address or a bracketed
    IPv6 one; PORT 1-65535), else a ValueError naming ``name``.

    Only the form is checked, before a store is made or a run starts; whether a scheduler
    listens there is found when the sweep connects to it (30 s at most).
    """
    if not isinstance(value, str):
        raise ValueError(f"{name} must be a scheduler address SCHEME://HOST:PORT, got {value!r}")
    example = "e.g. tcp://127.0.0.1:8786"
    scheme, sep, rest = value.partition("://")
    if not sep:
        scheme, rest = "tcp", value
    if scheme not in SCHEDULER_SCHEMES:
        raise ValueError(f"{name} {value!r}: unknown scheme {scheme!r}, expected one of "
                         f"{', '.join(SCHEDULER_SCHEMES)} ({example})")
    host, colon, port = rest.rpartition(":")
    if not colon or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"{name} {value!r} is not a scheduler address SCHEME://HOST:PORT with a port "
                         f"1-65535 ({example})")
    bracketed = host.startswith("[") and host.endswith("]") and len(host) > 2
    if not host or any(c.isspace() or c in "/?#@" for c in host) or (":" in host and not bracketed):
        raise ValueError(f"{name} {value!r} has no usable host before :{port} (a name, an IPv4 address "
                         f"or a bracketed IPv6 one; {example})")
    return value


def unreachable(address: str, *, timeout: float = 10.0) -> str | None:
    """Why nothing accepts a connection at scheduler ``address`` (checked by
    :func:`scheduler_address`), or None: a TCP connection is opened and closed at once, so a
    scheduler that is down or a wrong port is found before a store is made (Dask's client would
    find it after 30 s, with the store made)."""
    rest = address.partition("://")[2] or address
    host, _, port = rest.rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            return None
    except OSError as exc:
        return f"nothing accepts a connection at {address} ({exc.strerror or type(exc).__name__})"


def default_block_size(n_steps: int, n_runs: int, *, executor: str, workers: int) -> int:
    local = max(2 * workers, min(MAX_BLOCK, LOCAL_BLOCK_RUN_STEPS // max(1, n_steps)))
    if executor == "local":
        return local
    return max(1, min(local, -(-n_runs // (4 * workers))))  # a few tasks per worker at least


def block_specs(builder: Builder, specs: list[RunSpec], *, block_size: int | None, executor: str,
                workers: int) -> Iterator[tuple[str, tuple[RunSpec, ...]]]:
    """``(block key, runs)`` of the blocks: runs that share a reference and run settings, in plan
    order within a group."""
    groups: dict[str, list[RunSpec]] = {}
    for spec in specs:
        groups.setdefault(builder.point(spec.point).group, []).append(spec)
    for items in groups.values():
        run = builder.point(items[0].point).run
        n_steps = sample_count("run.duration", run["duration"], run["Ts"])
        size = block_size or default_block_size(n_steps, len(items), executor=executor, workers=workers)
        for a in range(0, len(items), size):
            chunk = tuple(items[a:a + size])
            yield f"{chunk[0].run_key}-{len(chunk)}", chunk


def build_block(builder: Builder, key: str, specs: tuple[RunSpec, ...]) -> Block:
    """The block of ``specs`` (one group's runs) with its built objects."""
    points = [builder.point(spec.point) for spec in specs]
    scenarios = tuple(
        Scenario(controller=pt.controller, plant=pt.plant, disturbance=pt.disturbance, seed=spec.seed,
                 x0=tuple(pt.run["x0"]) if "x0" in pt.run else None, label=spec.run_key, sensor=pt.sensor)
        for spec, pt in zip(specs, points)
    )
    return Block(key=key, reference=points[0].reference, run=points[0].run, specs=specs, scenarios=scenarios)


def make_blocks(builder: Builder, specs: list[RunSpec], *, block_size: int | None, executor: str,
                workers: int) -> Iterator[Block]:
    """Blocks of runs that share a reference and run settings, in plan order within a group."""
    for key, chunk in block_specs(builder, specs, block_size=block_size, executor=executor, workers=workers):
        yield build_block(builder, key, chunk)


def run_sweep(
    exp: Experiment,
    builder: Builder,
    store_dir: str | Path,
    *,
    executor: Literal["local", "dask"] = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    block_size: int | None = None,
    progress: bool = False,
    on_block: Callable[[BlockDone, int], None] | None = None,
) -> SweepSummary:
    """Run every missing run of ``exp`` into the store at ``store_dir``.

    Parameters
    ----------
    exp, builder : from :func:`ditsmc.experiments.load`
    store_dir : path
        Created if needed; reopened if it was made from the same experiment.
    executor : {"local", "dask"}
    scheduler : str, optional
        Dask scheduler address; default a LocalCluster on 127.0.0.1.
    workers : int, optional
        Threads (local) or LocalCluster worker processes (dask); default one per core.
    block_size : int, optional
        Runs per block (per Dask task); default from the run length.
    progress : bool
        A live progress bar on stderr.
    on_block : callable, optional
        ``on_block(done, recorded)`` after each block is recorded (``recorded`` = runs in the
        store so far).

    Raises
    ------
    StoreError
        The store was made from another experiment, or is not a store.
    ValueError
        An unknown ``executor``, or a ``scheduler`` that is not an address, where nothing accepts
        a connection, or given without ``executor="dask"``; before the store is opened.
    """
    t0 = time.perf_counter()
    if executor not in ("local", "dask"):
        raise ValueError(f"executor must be 'local' or 'dask', got {executor!r}")
    if scheduler is not None:
        if executor != "dask":
            raise ValueError(f"scheduler applies only to executor='dask', got executor={executor!r}")
        scheduler_address("scheduler", scheduler)
        why = unreachable(scheduler)
        if why:
            raise ValueError(f"scheduler {scheduler!r}: {why}; is a `dask scheduler` running there?")
    plan = make_plan(exp)
    first = builder.point(plan[0].point)
    store = Store.open(store_dir, exp, n_runs=len(plan), swept=list(exp.grid), n_joints=first.n_joints)
    records = store.records()
    planned = {s.run_key for s in plan}
    already = sum(1 for k in records if k in planned)
    todo = [s for s in plan if s.run_key not in records]
    diverged = sum(1 for k, r in records.items() if k in planned and r["status"] != "ok")
    n_workers = workers or default_workers()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(plan), initial=already, unit="run", file=sys.stderr, dynamic_ncols=True,
                   smoothing=0.05, desc="sweep")
        bar.set_postfix(failures=diverged, refresh=False)
    state = {"ran": 0, "dup": 0, "diverged": diverged}

    def record(done: BlockDone) -> None:
        fresh = []
        for rec in done.records:
            key = rec["run_key"]
            if key in records or key not in planned:
                state["dup"] += 1
                continue
            if rec["trajectory"]:
                done.trajectories[key].save(store.trajectory_path(key))  # before its line
            fresh.append(rec)
        store.append(fresh)
        for rec in fresh:
            records[rec["run_key"]] = rec
            state["diverged"] += rec["status"] != "ok"
        state["ran"] += len(fresh)
        if bar is not None:
            bar.update(len(fresh))
            bar.set_postfix(failures=state["diverged"], refresh=False)
        if on_block is not None:
            on_block(done, len(records))

    try:
        if not todo:
            pass
        elif executor == "local":
            blocks = make_blocks(builder, todo, block_size=block_size, executor=executor, workers=n_workers)
            run_local(blocks, workers=n_workers, on_done=record)
        else:  # "dask", checked above
            from .dask_executor import Task, run_dask

            # a task is the experiment (plain data) and its runs: workers build arms, MuJoCo models
            # and controllers from the files themselves; no built object is pickled
            tasks = (Task(key=key, exp=exp, specs=chunk) for key, chunk in
                     block_specs(builder, todo, block_size=block_size, executor=executor, workers=n_workers))
            run_dask(tasks, scheduler=scheduler, workers=workers, on_done=record, builder=builder)
    finally:
        if bar is not None:
            bar.close()
    store.write_csv(order=[s.run_key for s in plan])
    return SweepSummary(store=store.root, total=len(plan), already=already, ran=state["ran"],
                        duplicates=state["dup"], diverged=state["diverged"], seconds=time.perf_counter() - t0)
