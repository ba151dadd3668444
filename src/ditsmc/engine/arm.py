"""The compiled engine for any loaded arm (:class:`~ditsmc.arms.RigidBodyArm`): packing a built
controller and plant into the arrays of :mod:`._arm_kernel`, and running a block of runs.

The engine reads the controllers (their gains, limits and options); the controllers never
import the engine.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._compile_notice import announce_compile, will_compile
from ..arms import _compiled as rb
from ..arms import _compiled_soa as soa
from ..arms._compiled import is_stock_rigid_body
from ..controllers import _compiled_arm as law
from ..controllers._compiled import kernel_array
from ..disturbances import DisturbanceStream
from ..sensors import SensorStream
from . import _arm_kernel as AK
from . import _sensed_advance, drive_chunks
from .pack import MAX_STATE_BOUND

__all__ = ["ArmBlockOutput", "arm_unsupported_reason", "is_stock_rigid_body", "pack_arm", "run_arm_block"]


def arm_unsupported_reason(controller: object, plant: object, *, state_bound: float = 0.0) -> str | None:
    """Why the compiled arm engine cannot run this pair (``None`` if it can): the law's reasons
    (:func:`ditsmc.controllers._compiled_arm.unsupported_reason`), then the plant's.
    ``state_bound`` above ``MAX_STATE_BOUND`` (1e5 rad) is refused as by the two-link engine: the
    kinematics use fdlibm's sin and cos (:func:`ditsmc._fastmath.sincos`, the lane kernel's and
    the scalar kernel's, so that both give the same bits), accurate below 1 ulp up to there."""
    reason = law.unsupported_reason(controller)
    if reason:
        return reason
    if not is_stock_rigid_body(plant):
        return (f"the compiled arm engine integrates a RigidBodyArm plant (ditsmc.load_arm) with its "
                f"own dynamics, not {type(plant).__name__}")
    if state_bound > MAX_STATE_BOUND:
        return f"state_bound above {MAX_STATE_BOUND:g}: the engine's sin/cos lose accuracy out there"
    if plant.n_joints != controller.model.arm.n_joints:
        return f"the plant has {plant.n_joints} joints, the controller's model {controller.model.arm.n_joints}"
    return None


def pack_law(controller, *, state_bound: float, late_step: int) -> np.ndarray:
    """The parameter row (n_params(n),) of :func:`._arm_kernel.advance` for a built controller:
    the law's (:func:`ditsmc.controllers._compiled_arm.law_params`) with the run's state bound
    and late-metrics sample."""
    p = law.law_params(controller)
    p[AK.H_BOUND] = state_bound
    p[AK.H_LATE] = late_step
    return p


def pack_arm(controller, plant, *, state_bound: float, late_step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(parameter row, packed model tree, packed plant tree) of one run."""
    reason = arm_unsupported_reason(controller, plant, state_bound=state_bound)
    if reason:
        raise ValueError(reason)
    return (pack_law(controller, state_bound=state_bound, late_step=late_step),
            rb.packed_tree(controller.model.arm), rb.packed_tree(plant))


@dataclass(frozen=True)
class ArmBlockOutput:
    """What :func:`run_arm_block` returns for R runs of an n-joint arm.

    Attributes
    ----------
    status, stop : ndarray (R,) int64
    aux : ndarray (R, 2)
        For a state-bound stop: the state component and its magnitude.
    acc : ndarray (R, n_acc(n))
        Metric accumulators (see ``_arm_kernel``).
    last_u : ndarray (R, n)
    rec : ndarray (R, N, 11 n) or None
        ``13 n`` wide with sensors (the measured state last).
    d : ndarray (R, N, n) or None
    last_d : ndarray (R, n)
        The disturbance held over the sample after which a run's state stopped (zeros otherwise).
    """

    status: np.ndarray
    stop: np.ndarray
    aux: np.ndarray
    acc: np.ndarray
    last_u: np.ndarray
    rec: np.ndarray | None = None
    d: np.ndarray | None = None
    last_d: np.ndarray | None = None


def run_arm_block(P: np.ndarray, TM: np.ndarray, TP: np.ndarray, x0: np.ndarray,
                  streams: Sequence[DisturbanceStream], xr: np.ndarray, *, n_steps: int, Ts: float,
                  substeps: int, record: bool, chunk: int = 2048,
                  sensors: Sequence[SensorStream | None] | None = None) -> ArmBlockOutput:
    """Run R packed scenarios of an n-joint arm for ``n_steps`` samples.

    Parameters
    ----------
    P : ndarray (R, n_params(n))
    TM, TP : ndarray (R, n + 1, NT)
        Packed model and plant trees.
    x0 : ndarray (R, 2n)
    streams : sequence of R DisturbanceStream
    xr : ndarray (n_steps + 1, 2n)
    sensors : sequence of R (SensorStream or None), optional
        Each run's sensor (``None``: the state measured exactly).  With any, both kernels run
        their sensor specialization (:mod:`._sensor`, compiled on a first sensor run) and the
        record is ``13 n`` wide, the measured state last (:func:`split_arm_record`).
    """
    R = P.shape[0]
    n = TM.shape[1] - 1
    if xr.shape != (n_steps + 1, 2 * n):
        raise ValueError(f"xr must have shape ({n_steps + 1}, {2 * n}), got {xr.shape}")
    S = np.zeros((R, AK.n_state(n)))
    S[:, :2 * n] = x0
    status = np.zeros(R, dtype=np.int64)
    stop = np.full(R, n_steps, dtype=np.int64)
    aux = np.zeros((R, 2))
    acc = np.zeros((R, AK.n_acc(n)))
    TM, TP, xr = (kernel_array(a) for a in (TM, TP, xr))
    P = np.array(P, dtype=np.float64, order="C")  # a copy: the caller's rows keep their H_MGROUP
    P[:, AK.H_MGROUP] = model_groups(TM)
    groups = lane_groups(TP)
    sensed = sensors is not None and any(s is not None for s in sensors)
    if groups is None:
        announce_compile(AK.advance, "the arm engine", "about 10 s")
        if will_compile(AK.advance):
            AK.compile_in_two_processes(n)  # a cold cache: the plant and the law on two cores

        def advance(k0: int, k1: int, D: np.ndarray, NZ: np.ndarray, rec: np.ndarray, *sensor) -> None:
            AK.advance(k0, k1, P, TM, TP, S, status, stop, aux, acc, xr, D, NZ, Ts, substeps, rec, *sensor)
    else:
        announce_compile(AK.advance_lanes, "the arm engine's batch kernel", "about 20 s")
        tables = [soa.lane_trees(TP[a:b]) for a, b in groups]

        def advance(k0: int, k1: int, D: np.ndarray, NZ: np.ndarray, rec: np.ndarray, *sensor) -> None:
            for (a, b), TL in zip(groups, tables):
                if not (status[a:b] == AK.OK).any():
                    continue
                rows = (tuple(x[a:b] for x in sensor[0]),) if sensor else ()  # this group's SP, SS, SN
                AK.advance_lanes(k0, k1, P[a:b], TM[a:b], TL, S[a:b], status[a:b], stop[a:b], aux[a:b],
                                 acc[a:b], xr, D[a:b], NZ[a:b], Ts, substeps, rec[a:b], *rows)

    if sensed:  # the same step with the block's (SP, SS, SN) appended
        advance = _sensed_advance(sensors, R, n, advance)
    rec_all, d_all, last_d = drive_chunks(streams, advance, status, stop, n_steps=n_steps, chunk=chunk,
                                          n_torque=n, width=13 * n if sensed else 11 * n, record=record)
    return ArmBlockOutput(status=status, stop=stop, aux=aux, acc=acc, last_u=S[:, 5 * n:6 * n].copy(),
                          rec=rec_all, d=d_all, last_d=last_d)


def model_groups(TM: np.ndarray) -> np.ndarray:
    """Model group of each of R runs (R,) float64, 0, 1, ... in order of first appearance: runs
    whose packed model trees ``TM[r]`` are byte-equal share a group, so that the law reuses one
    M_model(q_r) for them where their faded references are equal bit for bit
    (:func:`ditsmc.controllers._compiled_arm.control`, ``H_MGROUP``).  Bytes, not values: a -0.0
    for a 0.0 only splits a group (a missed reuse, never a wrong one)."""
    seen: dict[bytes, int] = {}
    return np.array([seen.setdefault(TM[r].tobytes(), len(seen)) for r in range(TM.shape[0])], dtype=float)


MIN_LANES = 4  # below, the lanes' loop overheads cost more than the scalar kernel (RESULTS.md)


def lane_groups(TP: np.ndarray) -> list[tuple[int, int]] | None:
    """How :func:`run_arm_block` splits R runs into lane blocks of the batch kernel
    (:func:`._arm_kernel.advance_lanes`): runs ``a:b`` per block, at most ``soa.LANES``, sizes as
    even as possible; ``None`` for the scalar kernel (fewer than MIN_LANES runs, or plants of
    different tree structures).  Either kernel gives a run the same bits."""
    R = TP.shape[0]
    if R < MIN_LANES:
        return None
    key = soa.structure_key(TP[0])
    if any(soa.structure_key(TP[r]) != key for r in range(1, R)):
        return None
    count = -(-R // soa.LANES)
    edges = [round(g * R / count) for g in range(count + 1)]
    return [(edges[g], edges[g + 1]) for g in range(count)]


def split_arm_record(rec: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Views of one run's record (N, 11 n): x (N, 2n), u (N, n), the internals and the clip flags;
    a sensor run's record (N, 13 n) adds ``measured`` (N, 2n), what the law saw."""
    cols = {name: rec[:, a:b] for name, (a, b) in AK.rec_fields(n).items()}
    if rec.shape[1] == 13 * n:
        name, (a, b) = AK.sensed_field(n)
        cols[name] = rec[:, a:b]
    return cols.pop("x"), cols.pop("u"), cols


def arm_cause_text(code: int, aux: np.ndarray, last_u: np.ndarray, state_bound: float, n: int,
                   last_d: np.ndarray) -> str | None:
    """The words for a kernel status code (the Python engine's wording)."""
    from . import state_bound_cause, state_nonfinite_cause

    if code == AK.OK:
        return None
    if code == AK.TORQUE_NONFINITE:
        return "torque u(k) is not finite"
    if code == AK.STATE_NONFINITE:
        return state_nonfinite_cause(last_u, last_d)
    j = int(aux[0])
    label = f"q{j + 1}" if j < n else f"qd{j - n + 1}"
    return state_bound_cause(label, float(aux[1]), state_bound, last_u, last_d)
