"""Batched runs: many scenarios (seeds, gains, noise levels, parameter mismatch) in one call.

Runs are split into blocks that the compiled kernel advances together, on all cores.  A
scenario's result depends only on the scenario: the same bits alone, in any batch, in any block.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Iterable
from typing import Sequence

import numpy as np

from ._memory import check_memory, format_count
from ._validation import flag, initial_state, positive_float, positive_int, sample_count, seed_value, substeps_count
from .controllers.base import SlidingModeController
from .disturbances import Disturbance, DisturbanceStream
from .engine import (
    CHUNK,
    BlockOutput,
    cause_text,
    compiled_route,
    default_workers,
    map_blocks,
    pack_params,
    run_block,
    split_record,
)
from .engine import _kernel as K
from .metrics import MIN_SCORED_SAMPLES, Metrics
from .model import Arm
from .plant import DEFAULT_SUBSTEPS
from .references import Reference, sample
from .results import SimulationResult, run_config
from .sensors import Sensor, SensorStream, check_run_sensor
from .simulation import DEFAULT_STATE_BOUND

__all__ = ["BatchResult", "Scenario", "batch_memory", "simulate_batch"]


@dataclass(frozen=True)
class Scenario:
    """One run of a batch.

    Parameters
    ----------
    controller : SlidingModeController
        A built DSMC, DITSMC or ADITSMC (its settings are read; it is not stepped).
    plant : TwoLinkArm or RigidBodyArm, optional
        Default: the controller's model arm (no mismatch).  A TwoLinkArm runs on the paper's
        specialised kernel, a loaded arm (:func:`ditsmc.load_arm`) on the n-joint one.
    disturbance : Disturbance, optional
    seed : int
    x0 : tuple of 2n floats, optional
        ``[q, qd]``, rad and rad/s, within the batch's ``state_bound``.  Default ``[q_r(0), 0]``.
    label : str
        Free text carried into the results.
    sensor : Sensor, optional
        What the controller measures (:mod:`ditsmc.sensors`), applied after the disturbance's
        measurement noise on the compiled kernels' sensor specialization: the run's bits are
        :func:`ditsmc.simulate`'s with ``sensor=`` (in any block, beside any runs).  Default:
        none (an ideal sensor counts as none).
    """

    controller: SlidingModeController
    plant: Arm | None = None
    disturbance: Disturbance | None = None
    seed: int = 0
    x0: tuple[float, ...] | None = None
    label: str = ""
    sensor: Sensor | None = None


@dataclass(frozen=True)
class BatchResult:
    """Per-run metrics of a batch (index i is ``scenarios[i]``).

    Attributes
    ----------
    mse, iafv : ndarray (R,)
        Eq. 65 and 66 over the samples each run kept, rad^2 and N*m; NaN for a run that kept
        fewer than two (see :class:`~ditsmc.metrics.Metrics`).
    max_abs_error, rms_error : ndarray (R, n)
        After ``transient``, rad; NaN only for a run that stopped before the transient ended.
    status : tuple of str
        ``"ok"`` or ``"diverged"``.
    diverged_at : ndarray (R,) int
        Step at which a run stopped, -1 if it did not.
    cause : tuple of (str or None)
    n_kept : ndarray (R,) int
        Samples each run kept.
    transient : float
    scenarios : tuple of Scenario
    results : tuple of SimulationResult, or None
        Full trajectories when ``keep_trajectories=True``.
    """

    mse: np.ndarray
    iafv: np.ndarray
    max_abs_error: np.ndarray
    rms_error: np.ndarray
    status: tuple[str, ...]
    diverged_at: np.ndarray
    cause: tuple[str | None, ...]
    n_kept: np.ndarray
    transient: float
    scenarios: tuple[Scenario, ...]
    results: tuple[SimulationResult, ...] | None = None

    def __len__(self) -> int:
        return len(self.scenarios)

    def metrics(self, i: int) -> Metrics:
        """Run i's scores as a :class:`~ditsmc.metrics.Metrics`."""
        return Metrics(mse=float(self.mse[i]), iafv=float(self.iafv[i]),
                       max_abs_error=self.max_abs_error[i], rms_error=self.rms_error[i],
                       transient=self.transient, status=self.status[i], n_samples=int(self.n_kept[i]))

    def rows(self) -> list[dict[str, object]]:
        """One plain dict per run (label, seed, status, metrics) for tables and CSV."""
        out = []
        for i, sc in enumerate(self.scenarios):
            out.append({
                "label": sc.label, "controller": sc.controller.name, "seed": sc.seed,
                "status": self.status[i], "diverged_at": int(self.diverged_at[i]),
                "cause": self.cause[i] or "", **self.metrics(i).as_dict(),
            })
        return out


def simulate_batch(
    scenarios: Sequence[Scenario],
    reference: Reference,
    *,
    duration: float = 500.0,
    transient: float = 20.0,
    substeps: int = DEFAULT_SUBSTEPS,
    state_bound: float = DEFAULT_STATE_BOUND,
    keep_trajectories: bool = False,
    workers: int | None = None,
    block_size: int = 256,
) -> BatchResult:
    """Run every scenario on the compiled engine and return per-run metrics.

    Parameters
    ----------
    scenarios : sequence of Scenario
        All with the same sampling period.
    reference : Reference
        Shared by every run.
    duration : float
        s, a whole number of sampling periods (to 1e-9 relative; see :func:`ditsmc.simulate`).
    transient : float
        s excluded from max |e| and RMS (eq. 65-66 use the whole run); must leave a sample, as
        for :func:`~ditsmc.metrics.evaluate` (the default 20 s is refused for a shorter run
        rather than scoring none).
    substeps : int
        RK4 steps per sample.
    state_bound : float
        rad and rad/s; a run past it is stopped as diverged, the others go on.
    keep_trajectories : bool
        Also return every run as a :class:`SimulationResult`: 2.16 MB kept per run per 10,000
        steps, 3.9 MB per run per 10,000 steps at the peak, while the engine's record and the
        results coexist (measured with tracemalloc, 100 runs x 10,000 steps; see
        :func:`batch_memory`).  Without it, memory does not grow with the runs, only the shared
        reference samples grow with the horizon (about 80 B per step).
    workers : int, optional
        Threads; default all cores.
    block_size : int
        The most runs in one block (one kernel call on one thread).  The runs are split evenly
        over the workers, so 200 runs on 2 workers are two blocks of 100 (:func:`block_split`).
        Runs are independent: no split changes a bit.

    Returns
    -------
    BatchResult

    Raises
    ------
    ValueError
        Naming the scenario (by index) or argument that cannot be run, or, before anything
        runs, if the batch would need more memory than is available (runs x steps, bytes
        needed and available).
    """
    if isinstance(scenarios, Scenario) or not isinstance(scenarios, Iterable) or isinstance(scenarios, (str, bytes)):
        raise ValueError(f"scenarios must be a sequence of Scenario (e.g. [Scenario(controller)]), "
                         f"got {type(scenarios).__name__}")
    scenarios = tuple(scenarios)
    if not scenarios:
        raise ValueError("scenarios must hold at least one Scenario")
    duration = positive_float("duration", duration, strings=False)
    transient = positive_float("transient", transient, allow_zero=True, strings=False)
    state_bound = positive_float("state_bound", state_bound, strings=False)
    substeps = substeps_count("substeps", substeps)
    block_size = positive_int("block_size", block_size)
    keep_trajectories = flag("keep_trajectories", keep_trajectories)
    if workers is None:
        workers = default_workers()
    elif isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    Ts = None
    route = None
    # scenarios share controllers, plants and disturbances: each distinct pair is routed (and
    # its Ts and joints checked) once, each distinct Disturbance validated once
    routes: dict[tuple[int, int], tuple[str | None, str | None]] = {}
    seeds = [0] * len(scenarios)
    for i, sc in enumerate(scenarios):
        if type(sc) is not Scenario and not isinstance(sc, Scenario):
            raise ValueError(f"scenarios[{i}] must be a Scenario, got {type(sc).__name__}")
        plant = sc.plant or sc.controller.model.arm if isinstance(sc.controller, SlidingModeController) else None
        key = (id(sc.controller), id(plant))
        if key not in routes:
            if not isinstance(sc.controller, SlidingModeController):
                raise ValueError(f"scenarios[{i}].controller must be DSMC, DITSMC or ADITSMC")
            routes[key] = this, why = compiled_route(sc.controller, plant, state_bound=state_bound)
            if why:
                raise ValueError(f"scenarios[{i}]: {why}")
            if route is None:
                route, n = this, sc.controller.n_joints
            elif this != route or sc.controller.n_joints != n:
                raise ValueError(f"scenarios[{i}] runs a {sc.controller.n_joints}-joint {type(plant).__name__}, "
                                 f"scenarios[0] a {n}-joint arm of another kind: one batch, one kind of arm")
            if Ts is None:
                Ts = sc.controller.Ts
            elif sc.controller.Ts != Ts:
                raise ValueError(f"scenarios[{i}] has Ts={sc.controller.Ts}, scenarios[0] has Ts={Ts}")
        seed = sc.seed
        seeds[i] = seed if type(seed) is int and seed >= 0 else seed_value(f"scenarios[{i}].seed", seed)
        if sc.disturbance is not None and not isinstance(sc.disturbance, Disturbance):
            raise ValueError(f"scenarios[{i}].disturbance must be a Disturbance, got {type(sc.disturbance).__name__}")
        if sc.sensor is not None:
            check_run_sensor(sc.sensor, sc.disturbance, n, scenario=i)
    ref_n = getattr(reference, "n_joints", n)
    if ref_n != n:
        raise ValueError(f"reference has {ref_n} joints; the scenarios' arms have {n}")
    n_steps = sample_count("duration", duration, Ts)
    R = len(scenarios)
    need = batch_memory(R, n_steps, keep_trajectories=bool(keep_trajectories), workers=workers,
                        block_size=block_size, n_joints=n,
                        sensor=any(sc.sensor is not None and not sc.sensor.ideal for sc in scenarios))
    if keep_trajectories:
        check_memory(need, f"keep_trajectories=True for {R:,} runs × {format_count(n_steps)} steps",
                     "shorten duration, pass fewer scenarios per call, or keep_trajectories=False")
    else:
        check_memory(need, f"duration={duration:g} s ({R:,} runs × {format_count(n_steps)} steps of Ts={Ts:g} s)",
                     "shorten duration")
    t_all, xr_all = sample(reference, Ts, n_steps, n_joints=n)

    x0 = np.empty((R, 2 * n))
    x0[:] = np.r_[xr_all[0, :n], np.zeros(n)]  # the default [q_r(0), 0]
    for i, sc in enumerate(scenarios):
        if sc.x0 is not None:
            x0[i] = initial_state(f"scenarios[{i}].x0", sc.x0, n, state_bound)
    streams = _streams(scenarios, seeds, n, Ts)
    sensors = _sensor_streams(scenarios, seeds, n, Ts)
    late = np.flatnonzero(t_all >= transient - 1e-9)  # the samples evaluate() counts as late
    if not late.size:
        # evaluate's rule: else a finished run's max |e| and RMS would be NaN
        raise ValueError(f"transient = {transient:g} s leaves no sample: the run ends at t = {t_all[-1]:g} s "
                         f"(duration = {duration:g} s), and max |e| and RMS are scored from transient on "
                         f"(default 20 s, as for evaluate); pass a smaller transient, e.g. transient=0")
    late_step = int(late[0])
    run = dict(reference=reference, duration=duration, transient=transient, substeps=substeps,
               state_bound=state_bound, keep_trajectories=keep_trajectories, workers=workers,
               block_size=block_size, t_all=t_all, xr_all=xr_all, late_step=late_step, n_steps=n_steps,
               Ts=Ts, x0=x0, streams=streams, sensors=sensors)
    if route == "arm":
        return _batch_arm(scenarios, n, **run)
    return _batch_two_link(scenarios, **run)


_NO_DISTURBANCE = Disturbance()


def block_split(n_runs: int, workers: int, block_size: int) -> int:
    """Runs per block: ``n_runs`` split evenly over ``workers`` (every run costs about the same),
    at most ``block_size``.  The last block may be shorter."""
    return max(1, min(block_size, -(-n_runs // workers)))


def _streams(scenarios: tuple[Scenario, ...], seeds: list[int], n: int, Ts: float) -> list[DisturbanceStream]:
    """Every scenario's ``disturbance.stream(n_joints=n, Ts=Ts, seed=seed)``, the same draws:
    each distinct Disturbance is validated once (a bad one is named by the first scenario that
    holds it), and the generators of the scenarios sharing it are seeded together
    (:meth:`DisturbanceStream.siblings`)."""
    groups: dict[int, list[int]] = {}
    for i, sc in enumerate(scenarios):
        groups.setdefault(id(sc.disturbance or _NO_DISTURBANCE), []).append(i)
    streams: list[DisturbanceStream | None] = [None] * len(scenarios)
    for members in groups.values():
        first = members[0]
        dist = scenarios[first].disturbance or _NO_DISTURBANCE
        try:  # built here, so that a bad disturbance is named by its scenario
            template = dist.stream(n_joints=n, Ts=Ts, seed=seeds[first])
        except ValueError as exc:
            raise ValueError(f"scenarios[{first}].disturbance: {exc}") from None
        for i, stream in zip(members, template.siblings([seeds[i] for i in members])):
            streams[i] = stream
    return streams


def _sensor_streams(scenarios: tuple[Scenario, ...], seeds: list[int], n: int, Ts: float
                    ) -> list[SensorStream | None] | None:
    """Every scenario's ``sensor.stream(n_joints=n, Ts=Ts, seed=seed)`` (``None`` for no sensor or
    an ideal one), as :func:`_streams` builds the disturbances' (each distinct Sensor validated
    once, its scenarios' generators seeded together); ``None`` when no scenario has a sensor."""
    groups: dict[int, list[int]] = {}
    for i, sc in enumerate(scenarios):
        if sc.sensor is not None and not sc.sensor.ideal:
            groups.setdefault(id(sc.sensor), []).append(i)
    if not groups:
        return None
    streams: list[SensorStream | None] = [None] * len(scenarios)
    for members in groups.values():
        first = members[0]
        template = scenarios[first].sensor.stream(n_joints=n, Ts=Ts, seed=seeds[first])  # checked above
        for i, stream in zip(members, template.siblings([seeds[i] for i in members])):
            streams[i] = stream
    return streams


def _batch_two_link(scenarios, *, reference, duration, transient, substeps, state_bound, keep_trajectories,
                    workers, block_size, t_all, xr_all, late_step, n_steps, Ts, x0, streams, sensors):
    """The paper's arm on the specialised kernel (eq. 57-60 unrolled, vectorized across runs)."""
    params = np.empty((K.N_PARAMS, len(scenarios)))
    packed: dict[tuple[int, int], np.ndarray] = {}
    for i, sc in enumerate(scenarios):
        plant = sc.plant or sc.controller.model.arm
        key = (id(sc.controller), id(plant))
        if key not in packed:  # one packing per distinct controller and plant
            packed[key] = pack_params(sc.controller, plant, state_bound=state_bound, late_step=late_step)
        params[:, i] = packed[key]

    # every run costs about the same: split evenly over the workers (at most block_size per
    # block), so that 200 runs use both cores rather than one block of 256
    R = len(scenarios)
    size = block_split(R, workers, block_size)
    starts = list(range(0, R, size))

    def work(a: int) -> BlockOutput:
        b = min(a + size, R)
        return run_block(params[:, a:b], x0[a:b], streams[a:b], xr_all, n_steps=n_steps, Ts=Ts,
                         substeps=substeps, record=keep_trajectories,
                         sensors=None if sensors is None else sensors[a:b])

    outs = map_blocks(work, starts, workers)
    status = np.concatenate([o.status for o in outs])
    stop = np.concatenate([o.stop for o in outs])
    aux = np.concatenate([o.aux for o in outs], axis=1)
    acc = np.concatenate([o.acc for o in outs], axis=1)
    last_u = np.concatenate([o.last_u for o in outs])
    last_d = np.concatenate([o.last_d for o in outs])
    n_kept = np.where(status == K.OK, n_steps, stop)
    causes = tuple(cause_text(int(c), aux[:, i], last_u[i], state_bound, last_d[i]) for i, c in enumerate(status))
    scored = n_kept >= MIN_SCORED_SAMPLES  # else NaN, as evaluate() gives: see Metrics
    with np.errstate(invalid="ignore", divide="ignore"):
        mse = np.where(scored, acc[K.M_SE2] / (2.0 * n_kept), np.nan)
        nlate = acc[K.M_NLATE]
        late_ok = nlate > 0
        max_e = np.where(late_ok[:, None], acc[[K.M_MAX1, K.M_MAX2]].T, np.nan)
        rms = np.where(late_ok[:, None], np.sqrt(acc[[K.M_LSE1, K.M_LSE2]].T / nlate[:, None]), np.nan)
    results = None
    if keep_trajectories:
        recs = [r for o in outs for r in o.rec]
        ds = [d for o in outs for d in o.d]
        results = tuple(
            _as_result(scenarios[i], recs[i], ds[i], t_all, xr_all, x0[i], int(n_kept[i]), status[i],
                       causes[i], duration, n_steps, substeps, state_bound, reference)
            for i in range(len(scenarios))
        )
    return BatchResult(
        mse=mse, iafv=np.where(scored, acc[K.M_IAFV], np.nan), max_abs_error=max_e, rms_error=rms,
        status=tuple("ok" if c == K.OK else "diverged" for c in status),
        diverged_at=np.where(status == K.OK, -1, stop), cause=causes, n_kept=n_kept,
        transient=transient, scenarios=scenarios, results=results,
    )


def _batch_arm(scenarios, n, *, reference, duration, transient, substeps, state_bound, keep_trajectories,
               workers, block_size, t_all, xr_all, late_step, n_steps, Ts, x0, streams, sensors):
    """Any loaded arm on the n-joint kernels (:mod:`ditsmc.engine.arm`): within a block, the plant of
    up to 32 runs at once (the lane kernel, for 4 or more runs of one tree structure) or one run after
    another; the blocks on the threads.  A run's bits do not depend on which."""
    from .engine import _arm_kernel as AK
    from .engine import arm as EA

    R = len(scenarios)
    P = np.empty((R, AK.n_params(n)))
    TM = np.empty((R, n + 1, EA.rb.NT))
    TP = np.empty((R, n + 1, EA.rb.NT))
    packed: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for i, sc in enumerate(scenarios):
        plant = sc.plant or sc.controller.model.arm
        key = (id(sc.controller), id(plant))
        if key not in packed:  # one packing per distinct controller and plant
            packed[key] = EA.pack_arm(sc.controller, plant, state_bound=state_bound, late_step=late_step)
        P[i], TM[i], TP[i] = packed[key]
    size = block_split(R, workers, block_size)  # evenly over the workers, as the paper's arm
    starts = list(range(0, R, size))

    def work(a: int) -> EA.ArmBlockOutput:
        b = min(a + size, R)
        return EA.run_arm_block(P[a:b], TM[a:b], TP[a:b], x0[a:b], streams[a:b], xr_all, n_steps=n_steps,
                                Ts=Ts, substeps=substeps, record=keep_trajectories,
                                sensors=None if sensors is None else sensors[a:b])

    outs = map_blocks(work, starts, workers)
    status = np.concatenate([o.status for o in outs])
    stop = np.concatenate([o.stop for o in outs])
    aux = np.concatenate([o.aux for o in outs])
    acc = np.concatenate([o.acc for o in outs])
    last_u = np.concatenate([o.last_u for o in outs])
    last_d = np.concatenate([o.last_d for o in outs])
    n_kept = np.where(status == AK.OK, n_steps, stop)
    causes = tuple(EA.arm_cause_text(int(c), aux[i], last_u[i], state_bound, n, last_d[i])
                   for i, c in enumerate(status))
    scored = n_kept >= MIN_SCORED_SAMPLES  # else NaN, as evaluate() gives: see Metrics
    a_max, a_lse = AK.A_END, AK.A_END + n
    with np.errstate(invalid="ignore", divide="ignore"):
        mse = np.where(scored, acc[:, AK.A_SE2] / (n * n_kept), np.nan)
        nlate = acc[:, AK.A_NLATE]
        late_ok = nlate > 0
        max_e = np.where(late_ok[:, None], acc[:, a_max:a_max + n], np.nan)
        rms = np.where(late_ok[:, None], np.sqrt(acc[:, a_lse:a_lse + n] / nlate[:, None]), np.nan)
    results = None
    if keep_trajectories:
        recs = [r for o in outs for r in o.rec]
        ds = [d for o in outs for d in o.d]
        out = []
        for i in range(R):
            keep = int(n_kept[i])
            x, u, cols = EA.split_arm_record(recs[i][:keep], n)
            clipped = cols.pop("saturated")
            sat = clipped.mean(axis=0) if scenarios[i].controller.torque_limits is not None and keep else None
            out.append(_result(scenarios[i], x, u, cols, ds[i], t_all, xr_all, x0[i], keep, status[i] == AK.OK,
                               causes[i], duration, n_steps, substeps, state_bound, reference, saturation=sat))
        results = tuple(out)
    return BatchResult(
        mse=mse, iafv=np.where(scored, acc[:, AK.A_IAFV], np.nan), max_abs_error=max_e, rms_error=rms,
        status=tuple("ok" if c == AK.OK else "diverged" for c in status),
        diverged_at=np.where(status == AK.OK, -1, stop), cause=causes, n_kept=n_kept,
        transient=transient, scenarios=scenarios, results=results,
    )


# Bytes per run-step, from the arrays the batch holds (REC_WIDTH = 20 floats): while the kernel
# runs, every run's record and disturbance (22 floats); then each SimulationResult copies t, x,
# x_r, u, d and the internals out of them (27 floats: 2.16 MB per 10,000 steps) while the record
# is still held.  Shared by the runs: t, x_r, cos(q_r2), the late-sample index and masks (10).
_RUN_STEP = 8 * (K.REC_WIDTH + 2)
_RESULT_STEP = 8 * (K.REC_WIDTH + 2 + 5)
_SHARED_STEP = 8 * 10
# Bytes per run that do not grow with the horizon (tracemalloc, 20 to 600 runs): its noise
# stream with its NumPy generators (about 2 kB with torque and measurement noise, and 1.6 kB
# more per generator once it has been passed into compiled code, which caches its ctypes
# interface), its parameter columns and accumulators; with keep_trajectories its
# SimulationResult's config and small fields besides.  And per call: threads, block outputs.
_RUN_FIXED = 8_192
_RESULT_FIXED = 4_096
_CALL_FIXED = 65_536


def batch_memory(n_runs: int, n_steps: int, *, keep_trajectories: bool, workers: int = 1,
                 block_size: int = 256, n_joints: int = 2, sensor: bool = False) -> int:
    """Peak bytes :func:`simulate_batch` holds for ``n_runs`` runs of ``n_steps`` samples.

    With ``keep_trajectories`` the peak comes as the results are built: 392 B per run-step
    (3.92 MB per run per 10,000 steps), of which 216 B (2.16 MB) stay in the results.  Without
    it, only the per-chunk buffers of the blocks in flight and the shared reference samples
    (80 B per step).  Besides, up to 8 kB per run that does not grow with the horizon (its
    noise generators, parameters; 12 kB with the kept result's small fields).  Measured with tracemalloc (ADITSMC, PaperReference, torque noise, 100 runs
    x 10,000 steps): 3.93 MB peak and 2.165 MB kept per run per 10,000 steps; the peak RSS of
    20 runs x 100,000 steps grew by 3.95 MB per run per 10,000 steps.  ``tests/test_results.py``
    holds the estimate to a tracemalloc measurement.  An arm of ``n_joints`` > 2 (the n-joint
    engine) holds about n/2 times as much per run-step.  With a ``sensor`` (any run's), the
    chunk's sensor noise and the recorded measured state add 2n floats per run-step each (the
    measured state also in each kept result): an estimate from the arrays, not measured.
    """
    # the runs in flight: every worker's block (blocks are split evenly over the workers)
    in_flight = min(n_runs, workers * block_split(n_runs, workers, block_size))
    # d, noise and (kept) record of one chunk per run in flight (a block reuses its buffers;
    # the last, shorter chunk's replace them, never held beside them)
    steps = min(CHUNK, n_steps)
    per_joint = max(n_joints, 2) / 2  # an n-joint arm's channels are n/2 times the paper's arm's
    sensed = 16 * n_joints if sensor else 0  # 2n floats: the sensor noise, the measured state
    chunk = int(8 * steps * (6 + (K.REC_WIDTH if keep_trajectories else 0)) * per_joint) + steps * sensed * (
        2 if keep_trajectories else 1)
    shared = _SHARED_STEP * (n_steps + 1)
    run_step = int(_RUN_STEP * per_joint) + sensed
    result_step = int(_RESULT_STEP * per_joint) + sensed
    fixed = _CALL_FIXED + n_runs * _RUN_FIXED
    running = in_flight * chunk + shared + (n_runs * run_step * n_steps if keep_trajectories else 0)
    building = n_runs * (run_step + result_step) * n_steps + shared + n_runs * _RESULT_FIXED if keep_trajectories else 0
    return fixed + max(running, building)


def _as_result(sc, rec, d, t_all, xr_all, x0, keep, code, cause, duration, n_steps, substeps, state_bound, reference):
    """A :class:`SimulationResult` from one run's kernel record (the two-link engine's)."""
    x, u, internals = split_record(rec[:keep])
    return _result(sc, x, u, internals, d, t_all, xr_all, x0, keep, code == K.OK, cause, duration, n_steps,
                   substeps, state_bound, reference)


def _result(sc, x, u, internals, d, t_all, xr_all, x0, keep, ok, cause, duration, n_steps, substeps,
            state_bound, reference, saturation=None):
    """A :class:`SimulationResult` from one run's recorded channels (both engines); a run without
    a sensor in a block with sensor runs drops the measured state the block recorded (its
    state plus noise), as ``simulate`` records none for it."""
    sensed = sc.sensor is not None and not sc.sensor.ideal
    internals = {k: v for k, v in internals.items() if sensed or k != "measured"}
    return SimulationResult(
        t=t_all[:keep].copy(), x=x.copy(), xr=xr_all[:keep].copy(), u=u.copy(), d=d[:keep].copy(),
        internals={k: v.copy() for k, v in internals.items()},
        config=run_config(
            controller=sc.controller, plant=sc.plant or sc.controller.model.arm, reference=reference,
            disturbance=sc.disturbance or Disturbance(), duration=duration, n_steps=n_steps,
            substeps=substeps, integrator="rk4", engine="compiled", state_bound=state_bound, x0=x0,
            label=sc.label,
            **({"sensor": sc.sensor.describe()} if sensed else {}),
        ),
        seed=int(sc.seed), saturation=saturation, status="ok" if ok else "diverged",
        diverged_at=None if ok else keep, cause=cause,
    )
