"""The compiled engine for any loaded arm (:class:`~ditsmc.arms.RigidBodyArm`): packing a built
controller and plant into the arrays of :mod:`._arm_kernel`, and running a block of runs.

The engine reads the controllers (their gains, limits and options); the controllers never
import the engine.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..arms.rigid_body import RigidBodyArm
from ..disturbances import DisturbanceStream
from . import _arm_kernel as AK
from . import rigid_body as rb

__all__ = ["ArmBlockOutput", "arm_unsupported_reason", "is_stock_rigid_body", "pack_arm", "run_arm_block"]

_DYNAMICS = ("mass_matrix", "coriolis_matrix", "gravity", "forward_dynamics", "tree", "passive_torque")


def is_stock_rigid_body(arm: object) -> bool:
    """A RigidBodyArm (or subclass) whose dynamics are RigidBodyArm's own, so that the exported
    tree is exactly what it computes with."""
    if not isinstance(arm, RigidBodyArm):
        return False
    return all(getattr(type(arm), name) is getattr(RigidBodyArm, name) for name in _DYNAMICS)


def arm_unsupported_reason(controller: object, plant: object, *, state_bound: float = 0.0) -> str | None:
    """Why the compiled arm engine cannot run this pair (``None`` if it can).  ``state_bound``
    sets no limit here (the arm engine uses libm's sin and cos, accurate at any angle); it is
    accepted for symmetry with the two-link engine's check."""
    if "_compiled_form" not in type(controller).__dict__:
        return f"the compiled engine runs DSMC, DITSMC and ADITSMC, not {type(controller).__name__}"
    if getattr(controller, "estimator", "tde") != "tde":
        return (f"the compiled engine runs the one-step delay estimate (eq. 16) only, not "
                f"estimator={controller.estimator!r}")
    model = controller.model
    if not is_stock_rigid_body(model.arm):
        return (f"the compiled arm engine needs a RigidBodyArm model (ditsmc.load_arm) with its own "
                f"dynamics, not {type(model.arm).__name__}")
    if not is_stock_rigid_body(plant):
        return (f"the compiled arm engine integrates a RigidBodyArm plant (ditsmc.load_arm) with its "
                f"own dynamics, not {type(plant).__name__}")
    if plant.n_joints != model.arm.n_joints:
        return f"the plant has {plant.n_joints} joints, the controller's model {model.arm.n_joints}"
    if controller.linearization == "reference" and not model._closed_form:
        return ("linearization='reference' with gravity, qd_op or u_op re-linearizes by a matrix "
                "exponential each step; the compiled engine supports the closed form only")
    return None


def _per_joint(value, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (n,))


def pack_law(controller, *, state_bound: float, late_step: int) -> np.ndarray:
    """The parameter row (n_params(n),) of :func:`._arm_kernel.advance` for a built controller."""
    model = controller.model
    n = model.n_joints
    p = np.zeros(AK.n_params(n))
    o_cs, o_l1, o_l2, o_kz, o_beta, o_lim, o_A, o_B, o_SBi = AK.offsets(n)
    literal = controller.formulation == "literal"
    form = controller._compiled_form()
    p[AK.H_VS] = 0.0 if literal else 1.0
    p[AK.H_ALPHA] = form["alpha"]
    p[AK.H_W] = form["w"]
    ref = controller.linearization == "reference"
    p[AK.H_LINREF] = 1.0 if ref else 0.0
    limits = controller.torque_limits
    p[AK.H_SAT] = 0.0 if limits is None else 1.0
    p[AK.H_DGRAV] = 1.0 if controller.d_hat0 == "gravity" else 0.0
    p[AK.H_FADE] = controller.startup_time
    p[AK.H_BOUND] = state_bound
    p[AK.H_LATE] = late_step
    p[o_cs:o_cs + n] = 1.0 if literal else _per_joint(controller.c, n)
    p[o_l1:o_l1 + n] = _per_joint(form["l1"], n)
    p[o_l2:o_l2 + n] = _per_joint(form["l2"], n)
    p[o_kz:o_kz + n] = _per_joint(form["kz"], n)
    p[o_beta:o_beta + n] = _per_joint(form["beta"], n)
    p[o_lim:o_lim + n] = np.inf if limits is None else limits
    if not ref:
        p[o_A:o_B] = model.A.ravel()
        p[o_B:o_SBi] = model.B.ravel()
        p[o_SBi:] = np.linalg.inv(controller.S @ model.B).ravel()
    return p


def pack_arm(controller, plant, *, state_bound: float, late_step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(parameter row, packed model tree, packed plant tree) of one run."""
    reason = arm_unsupported_reason(controller, plant, state_bound=state_bound)
    if reason:
        raise ValueError(reason)
    return (pack_law(controller, state_bound=state_bound, late_step=late_step),
            _packed_tree(controller.model.arm), _packed_tree(plant))


def _packed_tree(arm: RigidBodyArm) -> np.ndarray:
    """The packed tree of ``arm``, kept on the arm (its joints are immutable once built)."""
    T = getattr(arm, "_ditsmc_packed_tree", None)
    if T is None:
        T = rb.pack_tree(arm.tree())
        T.setflags(write=False)
        arm._ditsmc_packed_tree = T
    return T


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
                  substeps: int, record: bool, chunk: int = 2048) -> ArmBlockOutput:
    """Run R packed scenarios of an n-joint arm for ``n_steps`` samples.

    Parameters
    ----------
    P : ndarray (R, n_params(n))
    TM, TP : ndarray (R, n + 1, NT)
        Packed model and plant trees.
    x0 : ndarray (R, 2n)
    streams : sequence of R DisturbanceStream
    xr : ndarray (n_steps + 1, 2n)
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
    noisy = any(s.has_measurement_noise for s in streams)
    width = 11 * n
    rec_all = np.empty((R, n_steps, width)) if record else None
    d_all = np.zeros((R, n_steps, n)) if record else None
    empty = np.zeros((0, 0, 0))
    last_d = np.zeros((R, n))
    P = np.ascontiguousarray(P)
    TM = np.ascontiguousarray(TM)
    TP = np.ascontiguousarray(TP)
    xr = np.ascontiguousarray(xr)
    for k0 in range(0, n_steps, chunk):
        count = min(chunk, n_steps - k0)
        D = np.empty((R, count, n))
        NZ = np.empty((R, count, 2 * n)) if noisy else empty
        for r, stream in enumerate(streams):
            stream.draw_into(k0, D[r], NZ[r] if noisy else None)
        if not record:
            rec = empty
        elif R == 1:
            rec = rec_all[:, k0:k0 + count]  # contiguous already: the kernel writes in place
        else:
            rec = np.zeros((R, count, width))
        live = status == AK.OK
        AK.advance(k0, k0 + count, P, TM, TP, S, status, stop, aux, acc, xr, D, NZ, Ts, substeps, rec)
        for r in np.flatnonzero(live & ((status == AK.STATE_NONFINITE) | (status == AK.STATE_BOUND))):
            last_d[r] = D[r, stop[r] - 1 - k0]  # the state stops at k + 1 after sample k's torque
        if record:
            if R > 1:
                rec_all[:, k0:k0 + count] = rec
            d_all[:, k0:k0 + count] = D
        if not (status == AK.OK).any():
            break
    return ArmBlockOutput(status=status, stop=stop, aux=aux, acc=acc, last_u=S[:, 5 * n:6 * n].copy(),
                          rec=rec_all, d=d_all, last_d=last_d)


def split_arm_record(rec: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Views of one run's record (N, 11 n): x (N, 2n), u (N, n), the internals and the clip flags."""
    cols = {name: rec[:, a:b] for name, (a, b) in AK.rec_fields(n).items()}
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
