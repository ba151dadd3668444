"""Part (b): the one-step delay estimate's own loop, rho(I - (S B_model)^-1 S B_plant) and its
inertia form rho(I - Mbar M_plant(q)^-1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Arm, is_stock_two_link
from .closed_loop import _growth


@dataclass(frozen=True)
class DelayMarginReport:
    """The one-step delay estimate's own loop (part (b)).

    With the model's input gain B_c and the plant's B_p, D_hat feeds back (S B_p - S B_c) u(k-1):
    the torque obeys v(k) = -(P - I) v(k-1) + ..., P = (S B_c)^-1 S B_p, stable only if
    rho(I - P) < 1.  For the ZOH double integrator P = M_plant(q)^-1 Mbar, similar to
    Mbar M_plant(q)^-1.

    Attributes
    ----------
    t : ndarray, shape (N,)
        s.
    discrete : ndarray, shape (N,)
        rho(I - (S B_c)^-1 S B_p) at each time.
    inertia : ndarray, shape (N,)
        rho(I - Mbar M_plant(q_r)^-1), Mbar = the model's M at its linearization point
        (``fixed``) or at q_r (``reference``).
    max_discrete, max_inertia : float
    t_worst : float
        s, where ``discrete`` is largest.
    q_worst : ndarray, shape (n,)
        rad.
    growth : float
        Natural log of the largest amplification exp(sum log rho) over a stretch of the run.
    """

    t: np.ndarray
    discrete: np.ndarray
    inertia: np.ndarray
    max_discrete: float
    max_inertia: float
    t_worst: float
    q_worst: np.ndarray
    growth: float



def delay_loop_radius(model_arm: Arm, q_model: np.ndarray, plant: Arm, q_plant: np.ndarray) -> np.ndarray:
    """rho(I - M_model(q_model) M_plant(q_plant)^-1) per sample: the one-step delay estimate's
    loop (eq. 16) is stable only while this stays below 1.

    Parameters
    ----------
    model_arm, plant : Arm
        The controller's model and the simulated arm (the same arm for no mismatch).
    q_model : ndarray, shape (N, n) or (n,)
        Where the model is linearized, rad.
    q_plant : ndarray, shape (N, n)
        The plant's joint angles, rad.

    Returns
    -------
    ndarray, shape (N,)
    """
    q_plant = np.atleast_2d(np.asarray(q_plant, dtype=float))
    q_model = np.broadcast_to(np.asarray(q_model, dtype=float), q_plant.shape)
    n = q_plant.shape[1]
    loop = np.eye(n) - _mass_stack(model_arm, q_model) @ np.linalg.inv(_mass_stack(plant, q_plant))
    return np.max(np.abs(np.linalg.eigvals(loop)), axis=1)


def _mass_stack(arm: Arm, q: np.ndarray) -> np.ndarray:
    """M(q) for each row of q: in one call for TwoLinkArm's own mass_matrix (it takes stacks),
    one configuration at a time for any other arm (the Arm protocol takes one)."""
    if is_stock_two_link(arm):
        return arm.mass_matrix(q)
    return np.stack([arm.mass_matrix(qj) for qj in q])


def _margin_report(controller, plant, S, B_p, B_c, qr, t, weights) -> DelayMarginReport:
    n = S.shape[0]
    P = np.linalg.solve(S @ B_c, S @ B_p)
    disc = np.abs(np.linalg.eigvals(np.eye(n) - P)).max(axis=1)
    model_arm = controller.model.arm
    if controller.linearization == "fixed":
        q_bar = np.broadcast_to(controller.model.x_op[:n], qr.shape)
    else:
        q_bar = qr
    inertia = delay_loop_radius(model_arm, q_bar, plant, qr)
    j = int(np.argmax(disc))
    growth, _ = _growth(disc, weights, t)
    return DelayMarginReport(
        t=t, discrete=disc, inertia=inertia, max_discrete=float(disc.max()),
        max_inertia=float(inertia.max()), t_worst=float(t[j]), q_worst=qr[j].copy(), growth=growth,
    )
