"""Translate a built controller and a plant into one parameter column of the compiled kernel."""

from __future__ import annotations

import numpy as np

from ..controllers import _compiled as law
from ..model import TwoLinkArm, is_stock_two_link
from . import _kernel as K

__all__ = ["MAX_STATE_BOUND", "pack_params", "unsupported_reason"]


MAX_STATE_BOUND = 1e5  # rad, rad/s: the engine's sin/cos keeps 1e-16 accuracy below about this


def unsupported_reason(controller: object, plant: object, *, state_bound: float = 0.0) -> str | None:
    """Why the compiled engine cannot run this pair (``None`` if it can)."""
    reason = law.unsupported_reason(controller)
    if reason:
        return reason
    if not is_stock_two_link(plant):
        return (f"the compiled engine integrates eq. 57-60 of a TwoLinkArm as it stands, not "
                f"{type(plant).__name__} (another class, or one that overrides its dynamics)")
    if state_bound > MAX_STATE_BOUND:
        return f"state_bound above {MAX_STATE_BOUND:g}: the engine's sin/cos lose accuracy out there"
    return None


def pack_params(controller: object, plant: TwoLinkArm, *, state_bound: float, late_step: int) -> np.ndarray:
    """Column of shape (N_PARAMS,) for :func:`ditsmc.engine._kernel.advance`: the law's rows
    (read from the controller by :func:`ditsmc.controllers._compiled.law_params`), then the
    plant's and the run's."""
    reason = unsupported_reason(controller, plant, state_bound=state_bound)
    if reason:
        raise ValueError(reason)
    p = np.zeros(K.N_PARAMS)
    p[:law.N_LAW_PARAMS] = law.law_params(controller)
    p[K.P_PV], p[K.P_PQ01], p[K.P_PQ02] = plant.v, plant.q01, plant.q02
    p[K.P_PG], p[K.P_PG1], p[K.P_PG2], p[K.P_PK11] = plant.g, plant.g1, plant.g2, plant.k11
    p[K.P_BOUND] = state_bound
    p[K.P_LATE] = late_step
    return p
