"""Translate a built controller and a plant into one parameter column of the compiled kernel."""

from __future__ import annotations

import numpy as np

from .. import controllers as ctl
from ..model import TwoLinkArm, is_stock_two_link
from . import _kernel as K

__all__ = ["MAX_STATE_BOUND", "pack_params", "unsupported_reason"]


MAX_STATE_BOUND = 1e5  # rad, rad/s: the engine's sin/cos keeps 1e-16 accuracy below about this


def unsupported_reason(controller: object, plant: object, *, state_bound: float = 0.0) -> str | None:
    """Why the compiled engine cannot run this pair (``None`` if it can)."""
    if type(controller) not in (ctl.DSMC, ctl.DITSMC, ctl.ADITSMC):
        return f"the compiled engine runs DSMC, DITSMC and ADITSMC, not {type(controller).__name__}"
    if not is_stock_two_link(plant):
        return (f"the compiled engine integrates eq. 57-60 of a TwoLinkArm as it stands, not "
                f"{type(plant).__name__} (another class, or one that overrides its dynamics)")
    model = controller.model
    if not is_stock_two_link(model.arm):
        return f"the compiled engine needs a TwoLinkArm model with its own dynamics, not {type(model.arm).__name__}"
    if controller.linearization == "reference" and not model._closed_form:
        return ("linearization='reference' with gravity, qd_op or u_op re-linearizes by a matrix "
                "exponential each step; the compiled engine supports the closed form only")
    gains = [getattr(controller, name, None) for name in ("c", "lambda1", "lambda2", "beta", "zeta")]
    if any(isinstance(g, np.ndarray) for g in gains):
        return "the compiled engine takes scalar gains; per-joint gains run in the Python engine"
    if getattr(controller, "torque_limits", None) is not None:
        return "the compiled engine has no torque limits; a model arm with torque_limits runs in the Python engine"
    if getattr(controller, "d_hat0", "zero") != "zero":
        return f"the compiled engine starts from D_hat(0) = 0, not d_hat0={controller.d_hat0!r}"
    if getattr(controller, "startup_time", 0.0) > 0:
        return "the compiled engine has no start-up fade (startup_time > 0)"
    if state_bound > MAX_STATE_BOUND:
        return f"state_bound above {MAX_STATE_BOUND:g}: the engine's sin/cos lose accuracy out there"
    return None


def pack_params(controller: ctl.SlidingModeController, plant: TwoLinkArm, *, state_bound: float,
                late_step: int) -> np.ndarray:
    """Column of shape (N_PARAMS,) for :func:`ditsmc.engine._kernel.advance`."""
    reason = unsupported_reason(controller, plant, state_bound=state_bound)
    if reason:
        raise ValueError(reason)
    p = np.zeros(K.N_PARAMS)
    literal = controller.formulation == "literal"
    p[K.P_CS] = 1.0 if literal else controller.c
    p[K.P_VS] = 0.0 if literal else 1.0
    if isinstance(controller, ctl.DSMC):
        p[K.P_L1], p[K.P_L2], p[K.P_ALPHA], p[K.P_W] = 1.0, 0.0, 1.0, 0.0
    else:
        p[K.P_L1] = controller.lambda1
        p[K.P_L2] = controller.lambda2
        p[K.P_ALPHA] = controller.alpha
        p[K.P_W] = controller.integral_weight
    if isinstance(controller, ctl.ADITSMC):
        p[K.P_KZ] = controller.Ts / controller.zeta
        p[K.P_BETA] = 0.0
    else:
        p[K.P_KZ] = 0.0
        p[K.P_BETA] = controller.beta_eff
    model = controller.model
    p[K.P_LINREF] = 1.0 if controller.linearization == "reference" else 0.0
    arm = model.arm
    p[K.P_MV], p[K.P_MQ01], p[K.P_MQ02], p[K.P_MK11] = arm.v, arm.q01, arm.q02, arm.k11
    if controller.linearization == "reference":
        n = model.n_joints
        A = np.block([[np.eye(n), model.Ts * np.eye(n)], [np.zeros((n, n)), np.eye(n)]])
    else:
        A = model.A
    p[K.P_A:K.P_A + 16] = A.ravel()
    p[K.P_B:K.P_B + 8] = model.B.ravel()
    p[K.P_PV], p[K.P_PQ01], p[K.P_PQ02] = plant.v, plant.q01, plant.q02
    p[K.P_PG], p[K.P_PG1], p[K.P_PG2], p[K.P_PK11] = plant.g, plant.g1, plant.g2, plant.k11
    p[K.P_BOUND] = state_bound
    p[K.P_LATE] = late_step
    return p
