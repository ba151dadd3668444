"""The compiled engine: one numba kernel for single runs and batches.

A single run of the paper's arm through :func:`ditsmc.simulate` (``engine="compiled"``, the
default where it applies) runs on the single-run kernel (:func:`run_single`, every step
recorded; see :func:`single_kernel_pays` for the one exception); :func:`simulate_batch` runs many scenarios in blocks on all cores (:func:`run_block`).
Each run's arithmetic and random draws depend only on its own scenario, and the two kernels do
the same arithmetic in the same order, so a scenario gives the same bits alone, in any batch,
in any block or on any worker.

A run with a :class:`~ditsmc.Sensor` runs the batch kernels' sensor specialization
(:mod:`._sensor`: ``sensors=`` of :func:`run_block` and :func:`.arm.run_arm_block`), compiled on
a first sensor run only; ``simulate`` runs it as a block of one, so again the same bits alone
or in any batch.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .._validation import positive_int
from ..disturbances import Disturbance, DisturbanceStream
from ..sensors import SensorStream
from . import _kernel as K
from . import _sensor as SK
from . import _single
from .pack import pack_params, unsupported_reason

__all__ = ["CHUNK", "BlockOutput", "cause_text", "compiled_route", "drive_chunks", "pack_params", "run_block", "run_single", "single_kernel_pays", "split_record", "state_bound_cause",
           "state_nonfinite_cause", "unsupported_reason"]

CHUNK = 2048  # samples per kernel call: bounds the noise and record buffers of a block


@dataclass(frozen=True)
class BlockOutput:
    """What :func:`run_block` returns for R runs.

    Attributes
    ----------
    status, stop : ndarray (R,) int64
        Kernel status code and the step at which a run stopped (n_steps if it did not).
    aux : ndarray (2, R)
        For a state-bound stop: the state component and its magnitude.
    acc : ndarray (N_ACC, R)
        Metric accumulators.
    last_u : ndarray (R, 2)
        The last torque computed for each run.
    rec : ndarray (R, N, REC_WIDTH) or None
        Per-step record (see ``_kernel.REC_WIDTH``; ``SENSED_WIDTH`` wide with sensors, the
        measured state last).
    d : ndarray (R, N, 2) or None
        The torque disturbance applied, when recorded.
    last_d : ndarray (R, 2) or None
        For a run stopped by its state: the disturbance d(k) of the sample that took it there.
    """

    status: np.ndarray
    stop: np.ndarray
    aux: np.ndarray
    acc: np.ndarray
    last_u: np.ndarray
    rec: np.ndarray | None = None
    d: np.ndarray | None = field(default=None)
    last_d: np.ndarray | None = field(default=None)


def run_block(
    params: np.ndarray,
    x0: np.ndarray,
    streams: Sequence[DisturbanceStream],
    xr: np.ndarray,
    *,
    n_steps: int,
    Ts: float,
    substeps: int,
    record: bool,
    chunk: int = CHUNK,
    sensors: Sequence[SensorStream | None] | None = None,
) -> BlockOutput:
    """Run R packed scenarios for ``n_steps`` samples.

    Parameters
    ----------
    params : ndarray (N_PARAMS, R)
        Columns from :func:`pack_params`.
    x0 : ndarray (R, 4)
        Initial states, rad and rad/s.
    streams : sequence of R DisturbanceStream
        Each run's disturbance, drawn chunk by chunk.
    xr : ndarray (n_steps + 1, 4)
        Reference states, shared by the runs.
    n_steps : int
    Ts : float
        Sampling period, s.
    substeps : int
        RK4 steps per sample.
    record : bool
        Keep every step (``BlockOutput.rec`` and ``.d``); otherwise metrics only.
    chunk : int
        Samples per kernel call (bounds the noise and record buffers).
    sensors : sequence of R (SensorStream or None), optional
        Each run's sensor (:mod:`ditsmc.sensors`; ``None``: the state measured exactly).  With
        any, the block runs the kernel's sensor specialization (:mod:`._sensor`; a run
        without one keeps its bits there) and the record holds the measured state too
        (``SENSED_WIDTH`` columns, ``split_record``'s ``"measured"``).  Default: none.
    """
    return _run_two_link(K.advance, params, x0, streams, xr, n_steps=n_steps, Ts=Ts, substeps=substeps,
                         record=record, chunk=chunk, sensors=sensors)


def run_single(
    params: np.ndarray,
    x0: np.ndarray,
    stream: DisturbanceStream,
    xr: np.ndarray,
    *,
    n_steps: int,
    Ts: float,
    substeps: int,
    record: bool,
    chunk: int | None = None,
    paper_omega: float | None = None,
) -> BlockOutput:
    """One packed scenario on the single-run kernel (:mod:`._single`): what :func:`run_block`
    returns for it as a block of one (or as any column of any block), bit for bit; that block of one
    costs about 1.6-1.9x as much per step (``benchmarks/hand_loop.py``).  The kernel draws the
    disturbance itself, sample by sample, on the stream's generators
    (:meth:`~ditsmc.disturbances.DisturbanceStream.hand_over`), and writes the record in place:
    one call for the whole run (each call with its arrays costs numba tens of microseconds).

    Parameters
    ----------
    params : ndarray (N_PARAMS,)
        A column from :func:`pack_params`.
    x0 : ndarray (4,)
    stream : DisturbanceStream
    xr, n_steps, Ts, substeps, record
        As for :func:`run_block`.
    chunk : int, optional
        Samples per kernel call; default the whole run.
    paper_omega : float, optional
        The reference is ``PaperReference(omega=paper_omega)``: ``xr`` holds x_r(0) in row 0, and
        the kernel writes rows 1 .. n_steps as it goes, with :func:`ditsmc.references.sample`'s
        arithmetic (the same bits), as far as the run gets.
    """
    if params.shape != (K.N_PARAMS,) or np.shape(x0) != (4,):
        raise ValueError(f"params must have shape ({K.N_PARAMS},) and x0 (4,), got {params.shape} and {np.shape(x0)}")
    if xr.shape != (n_steps + 1, 4):
        raise ValueError(f"xr must have shape ({n_steps + 1}, 4), got {xr.shape}")
    chunk = max(n_steps, 1) if chunk is None else positive_int("chunk", chunk)
    P = np.ascontiguousarray(params[:, None], dtype=float)
    S = np.zeros((K.N_STATE, 1))
    S[K.S_X:K.S_X + 4, 0] = x0
    status = np.zeros(1, dtype=np.int64)
    stop = np.full(1, n_steps, dtype=np.int64)
    aux = np.zeros((2, 1))
    acc = np.zeros((K.N_ACC, 1))
    # every kept row is written; d past a stop stays 0, as drive_chunks leaves it
    rec = np.empty((n_steps if record else 0, K.REC_WIDTH))
    d = np.zeros((n_steps if record else 0, 2))
    last_d = np.zeros(2)
    sd_d = stream.torque_sd if stream.torque_sd.any() else _NONE
    sd_nz = stream.meas_sd if stream.has_measurement_noise else _NONE
    load = stream.load if stream.load.any() else _NONE
    for k0 in range(0, n_steps, chunk):
        count = min(chunk, n_steps - k0)
        gen_d, gen_nz = stream.hand_over(k0, count)
        _single.advance(k0, k0 + count, P, S, status, stop, aux, acc, xr, paper_omega is not None,
                        0.0 if paper_omega is None else float(paper_omega),
                        _UNUSED_GEN if gen_d is None else gen_d, sd_d, load, stream.load_start,
                        _UNUSED_GEN if gen_nz is None else gen_nz, sd_nz, Ts, substeps, rec, d, last_d)
        if status[0] != K.OK:
            break
    return BlockOutput(status=status, stop=stop, aux=aux, acc=acc, last_u=S[K.S_UP:K.S_UP + 2].T.copy(),
                       rec=rec[None] if record else None, d=d[None] if record else None, last_d=last_d[None])


_NONE = np.zeros(0)  # an empty parameter array: that part of the disturbance is off
_UNUSED_GEN = np.random.default_rng(0)  # stands for a generator that is off (never drawn from)


def single_kernel_pays() -> bool:
    """Whether a single run should go to the single-run kernel (:func:`run_single`): yes, unless
    it would have to be compiled (about 5 s, numba's cache holding nothing for it) in a process
    that has the batch kernel loaded already -- e.g. ``ditsmc reproduce``, whose comparison
    runs a few short runs through ``simulate`` after its batches.  Both give the same bits; this
    only keeps a second compilation off a cold start that gains microseconds per step."""
    from .._compile_notice import will_compile

    return not (K.advance.signatures and will_compile(_single.advance))


def _run_two_link(kernel, params, x0, streams, xr, *, n_steps, Ts, substeps, record, chunk,
                  sensors=None) -> BlockOutput:
    """Set up a block's arrays and drive ``kernel`` (either two-link kernel: the same arguments)."""
    if xr.shape != (n_steps + 1, 4):
        raise ValueError(f"xr must have shape ({n_steps + 1}, 4), got {xr.shape}")
    R = params.shape[1]
    P = np.ascontiguousarray(params)
    S = np.zeros((K.N_STATE, R))
    S[K.S_X:K.S_X + 4] = x0.T
    status = np.zeros(R, dtype=np.int64)
    stop = np.full(R, n_steps, dtype=np.int64)
    aux = np.zeros((2, R))
    acc = np.zeros((K.N_ACC, R))
    cqr = np.cos(xr[:, 1])
    sensed = sensors is not None and any(s is not None for s in sensors)

    def advance(k0: int, k1: int, D: np.ndarray, NZ: np.ndarray, rec: np.ndarray, *sensor) -> None:
        kernel(k0, k1, P, S, status, stop, aux, acc, xr, cqr, D, NZ, Ts, substeps, rec, *sensor)

    if sensed:  # the same step with the block's (SP, SS, SN) appended
        advance = _sensed_advance(sensors, R, 2, advance)

    rec_all, d_all, last_d = drive_chunks(streams, advance, status, stop, n_steps=n_steps, chunk=chunk,
                                          n_torque=2, width=K.SENSED_WIDTH if sensed else K.REC_WIDTH,
                                          record=record)
    return BlockOutput(status=status, stop=stop, aux=aux, acc=acc, last_u=S[K.S_UP:K.S_UP + 2].T.copy(),
                       rec=rec_all, d=d_all, last_d=last_d)


def _sensed_advance(sensors: Sequence[SensorStream | None], R: int, n: int, kernel):
    """A chunk step ``advance(k0, k1, D, NZ, rec)`` for :func:`drive_chunks` that draws the
    block's sensor noise for the chunk (:func:`._sensor.sensor_chunk`) and calls
    ``kernel(k0, k1, D, NZ, rec, (SP, SS, SN))``, the block's sensor memory kept across chunks."""
    SP, SS, noisy = SK.sensor_arrays(sensors, R, n)
    buf = {"SN": None}

    def advance(k0: int, k1: int, D: np.ndarray, NZ: np.ndarray, rec: np.ndarray) -> None:
        if noisy:
            buf["SN"] = SK.sensor_chunk(sensors, k0, k1 - k0, n, buf["SN"])
        kernel(k0, k1, D, NZ, rec, (SP, SS, buf["SN"] if noisy else K.empty3()))

    return advance


def drive_chunks(streams: Sequence[DisturbanceStream], advance, status: np.ndarray, stop: np.ndarray, *,
                 n_steps: int, chunk: int, n_torque: int, width: int, record: bool
                 ) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray]:
    """Run a block's kernel chunk by chunk: draw each run's disturbance for the chunk, call
    ``advance(k0, k1, D, NZ, rec)``, keep the record and the disturbance, stop when no run is live.

    Shared by both kernels (:mod:`._kernel`, :mod:`._arm_kernel`: the same status codes).
    ``status`` and ``stop`` (R,) are the kernel's, updated in place by ``advance``.

    Returns
    -------
    rec_all : ndarray (R, n_steps, width) or None
        Every step's record, if ``record``.
    d_all : ndarray (R, n_steps, n_torque) or None
        The torque disturbance applied, if ``record``.
    last_d : ndarray (R, n_torque)
        For a run stopped by its state: the disturbance of the sample that took it there.
    """
    R = len(streams)
    noisy = any(s.has_measurement_noise for s in streams)
    rec_all = np.empty((R, n_steps, width)) if record else None  # every kept row is written
    d_all = np.zeros((R, n_steps, n_torque)) if record else None
    empty = K.empty3()
    last_d = np.zeros((R, n_torque))

    def buffers(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        return (np.empty((R, count, n_torque)), np.empty((R, count, 2 * n_torque)) if noisy else empty,
                np.empty((R, count, width)) if record and R > 1 else None)

    # one set of chunk buffers, reused chunk after chunk; the last, shorter chunk gets fresh
    # C-contiguous ones (so the kernel keeps one compiled signature: no second compile), made
    # after the full-size ones are released, so that a block never holds both
    D, NZ, REC = buffers(min(chunk, n_steps))
    for k0 in range(0, n_steps, chunk):
        count = min(chunk, n_steps - k0)
        if count < D.shape[1]:
            D = NZ = REC = rec = None  # drop the full-size buffers first
            D, NZ, REC = buffers(count)
        for r, stream in enumerate(streams):
            stream.draw_into(k0, D[r], NZ[r] if noisy else None)
        if not record:
            rec = empty
        elif R == 1:
            rec = rec_all[:, k0:k0 + count]  # contiguous already: the kernel writes in place
        else:
            rec = REC  # the kernel takes contiguous arrays; copied into rec_all below
        live = status == K.OK
        advance(k0, k0 + count, D, NZ, rec)
        for r in np.flatnonzero(live & ((status == K.STATE_NONFINITE) | (status == K.STATE_BOUND))):
            last_d[r] = D[r, stop[r] - 1 - k0]  # the state stops at k + 1 after sample k's torque
        if record:
            if R > 1:
                rec_all[:, k0:k0 + count] = rec
            d_all[:, k0:k0 + count] = D
        if not (status == K.OK).any():
            break
    return rec_all, d_all, last_d


def split_record(rec: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Views of one run's record (N, REC_WIDTH): state x (N, 4), torque u (N, 2) and the
    controller internals (``sigma``, ``s``, ``E``, ``beta_hat``, ``switching``, ``D_hat``);
    a sensor run's record (N, SENSED_WIDTH) adds ``measured`` (N, 4), what the law saw."""
    cols = {name: rec[:, a:b] for name, (a, b) in K.REC_FIELDS.items()}
    if rec.shape[1] == K.SENSED_WIDTH:
        name, (a, b) = K.SENSED_FIELD
        cols[name] = rec[:, a:b]
    return cols.pop("x"), cols.pop("u"), cols


def cause_text(code: int, aux: np.ndarray, last_u: np.ndarray, state_bound: float,
               last_d: np.ndarray | None = None) -> str | None:
    """The words for a kernel status code (the Python engine uses the same wording).

    ``last_u`` and ``last_d`` are the controller torque u(k) and the disturbance d(k) held
    over the sample after which the state stopped the run (N*m)."""
    if code == K.OK:
        return None
    if code == K.TORQUE_NONFINITE:
        return "torque u(k) is not finite"
    d = np.zeros_like(last_u) if last_d is None else last_d
    if code == K.STATE_NONFINITE:
        return state_nonfinite_cause(last_u, d)
    j = int(aux[0])
    label = f"q{j + 1}" if j < 2 else f"qd{j - 1}"
    return state_bound_cause(label, float(aux[1]), state_bound, last_u, d)


def _disturbance_to_blame(u: np.ndarray, d: np.ndarray) -> bool:
    """Whether the disturbance rather than the controller dominated the torque u + d."""
    u, d = np.asarray(u, dtype=float), np.asarray(d, dtype=float)
    return bool(not np.all(np.isfinite(d)) or np.max(np.abs(d)) > np.max(np.abs(u)))


def state_nonfinite_cause(u: np.ndarray, d: np.ndarray) -> str:
    """Why the state left the floats over one sample: the larger of the controller torque
    u(k) and the torque disturbance d(k) (both N*m) is named first."""
    if _disturbance_to_blame(u, d):
        return f"state is not finite after the torque disturbance d(k) = {d} N*m (controller torque u(k) = {u} N*m)"
    if not np.any(d):
        return f"state is not finite after torque {u} N*m"
    return f"state is not finite after torque {u} N*m (disturbance d(k) = {d} N*m)"


def state_bound_cause(label: str, value: float, state_bound: float, u: np.ndarray, d: np.ndarray) -> str:
    """Why the state passed ``state_bound``; the disturbance is named when it outweighed u(k)."""
    text = f"|{label}| = {value:.3g} passed the state bound {state_bound:g}"
    if _disturbance_to_blame(u, d):
        text += f" after the torque disturbance d(k) = {d} N*m (controller torque u(k) = {u} N*m)"
    return text


def compiled_route(controller: object, plant: object, *, state_bound: float) -> tuple[str | None, str | None]:
    """Which compiled path runs this pair: ``("two_link", None)`` (the paper's arm, eq. 57-60
    unrolled), ``("arm", None)`` (any loaded arm, :mod:`.arm`), or ``(None, why not)``."""
    from ..model import is_stock_two_link
    from .arm import arm_unsupported_reason

    why_two = unsupported_reason(controller, plant, state_bound=state_bound)
    if why_two is None:
        return "two_link", None
    why_arm = arm_unsupported_reason(controller, plant, state_bound=state_bound)
    if why_arm is None:
        return "arm", None
    model_arm = getattr(getattr(controller, "model", None), "arm", None)
    return None, (why_two if is_stock_two_link(model_arm) or is_stock_two_link(plant) else why_arm)


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def map_blocks(fn, blocks: Sequence[object], workers: int) -> list[object]:
    """Run ``fn`` over blocks on ``workers`` threads (the kernel releases the GIL; so does
    NumPy's random generation)."""
    if workers <= 1 or len(blocks) <= 1:
        return [fn(b) for b in blocks]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(fn, blocks))
