"""The reference sampled as the simulator samples it, and the plant's and the controller's models
along it: the inputs every part of the check linearizes."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..controllers import ADITSMC, DITSMC, DSMC
from ..controllers.base import SlidingModeController
from ..discretize import zoh
from ..model import Arm
from ..references import Reference


def _law(controller: Any) -> str:
    for cls in (ADITSMC, DITSMC, DSMC):
        if isinstance(controller, cls):
            return cls.__name__
    raise ValueError(
        "controller must be a DSMC, DITSMC or ADITSMC instance (the laws whose linear part the "
        f"checker knows), got {type(controller).__name__}"
    )


def _step_weights(ks: np.ndarray) -> np.ndarray:
    """Samples each checked point stands for (half the gap to each neighbour)."""
    if len(ks) == 1:
        return np.ones(1)
    edges = np.concatenate([[ks[0]], 0.5 * (ks[1:] + ks[:-1]), [ks[-1]]])
    w = np.diff(edges)
    return np.maximum(w, 1.0)


def _reference_derivatives(reference: Reference, Ts: float, ks: np.ndarray, N: int):
    """q_r, qd_r at k Ts and qdd_r by central differences of qd_r over k +- 1 (one-sided at the
    ends), all at sample times within [0, N Ts] as the simulator samples them."""
    lo = np.maximum(ks - 1, 0)
    hi = np.minimum(ks + 1, N)
    q, qd = (np.asarray(a, float) for a in reference(ks * Ts))
    _, qd_hi = reference(hi * Ts)
    _, qd_lo = reference(lo * Ts)
    qdd = (np.asarray(qd_hi, float) - np.asarray(qd_lo, float)) / ((hi - lo)[:, None] * Ts)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
        raise ValueError("reference is not finite on the horizon")
    return q, qd, qdd


def _feedforward(plant: Arm, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """u_ff = M(q) qdd + C(q, qd) qd + G(q) + b qd + f sign(qd): the torque that moves the plant
    along the reference (eq. 1 with d = 0, and the plant's viscous damping b and dry friction f
    that its forward dynamics integrate: :func:`_resisting`), N*m, shape (n,)."""
    return plant.mass_matrix(q) @ qdd + plant.coriolis_matrix(q, qd) @ qd + plant.gravity(q) + _resisting(plant, qd)


def _resisting(plant: Arm, qd: np.ndarray) -> np.ndarray:
    """b qd + f sign(qd), N*m, shape (n,): the torque the plant's damping and dry friction take
    at the joint velocities qd (rad/s), which the feed-forward must add to stay on the reference.

    The law is the plant's own: ``-plant.passive_torque(qd)`` where the plant has one
    (:class:`~ditsmc.arms.RigidBodyArm`: the ideal Coulomb law, sign(0) = 0, as its
    ``forward_dynamics`` and the compiled engine integrate it), else the :class:`~ditsmc.model.Arm`
    protocol's ``damping`` and ``friction`` in that law (zeros for :class:`~ditsmc.model.TwoLinkArm`:
    eq. 57 has neither, and the sum is then exactly 0)."""
    passive = getattr(plant, "passive_torque", None)
    if passive is not None:
        return -np.asarray(passive(qd), dtype=float)
    b = np.asarray(getattr(plant, "damping", 0.0), dtype=float)
    f = np.asarray(getattr(plant, "friction", 0.0), dtype=float)
    return b * qd + f * np.sign(qd)


def _plant_jacobians(plant: Arm, q: np.ndarray, qd: np.ndarray, u: np.ndarray):
    """The plant's continuous Jacobians (eq. 3-4, with gravity) at each (q, qd, u): stacks A_l
    (N, 2n, 2n) and B_l (N, 2n, n)."""
    jac = [plant.dynamics_jacobian(np.concatenate([qj, qdj]), uj, include_gravity=True)
           for qj, qdj, uj in zip(q, qd, u)]
    return np.stack([a for a, _ in jac]), np.stack([b for _, b in jac])


def _plant_zoh(plant: Arm, q: np.ndarray, qd: np.ndarray, u: np.ndarray, Ts: float):
    """The plant's Jacobian (eq. 3-4, with gravity) at each (x_r, u_ff), sampled by an exact
    ZOH (eq. 7) -- batched augmented matrix exponentials."""
    return zoh(*_plant_jacobians(plant, q, qd, u), Ts)


def _controller_models(controller: SlidingModeController, q: np.ndarray):
    """The A, B the controller uses at each reference point (its ``_model_at`` rule)."""
    if controller.linearization == "fixed":
        A, B = controller.model.A, controller.model.B
        return np.broadcast_to(A, (len(q),) + A.shape), np.broadcast_to(B, (len(q),) + B.shape)
    models = [controller.model.at(qj) for qj in q]
    return np.stack([m.A for m in models]), np.stack([m.B for m in models])




def _one_or_per_joint(value, n: int) -> float | np.ndarray:
    """A per-joint quantity as the checker reports it: a float when every joint has the same
    value (scalar gains: the reports read as before per-joint gains), else an array (n,)."""
    v = np.broadcast_to(np.asarray(value, dtype=float), (n,))
    return float(v[0]) if np.all(v == v[0]) else v.copy()


def _joint_of_mode(vec: np.ndarray, n: int) -> int:
    """The joint whose channel carries a loop mode: its eigenvector's energy over each joint's
    angle and velocity entries of z = [dx(k), dx(k-1), du(k-1)] (q_i, qd_i at k and k-1), 0-based.
    The torque entries are left out: (S B)^-1 ~ M / Ts spreads any mode over every joint's
    torque through the inertia coupling, while the equivalent control keeps sigma_i, and with it
    e_i, on its own joint (sigma(k+1) = diag(G) sigma with the model exact)."""
    w = np.abs(np.asarray(vec)) ** 2
    per = np.zeros(n)
    for block in range(4):
        per += w[block * n : (block + 1) * n]
    return int(np.argmax(per))


def _sort_eigs(ev: np.ndarray) -> np.ndarray:
    """Eigenvalues by decreasing modulus, then imaginary part."""
    ev = np.asarray(ev)
    return ev[np.lexsort((ev.imag, -np.abs(ev)))]
