"""Classical discrete sliding-mode control, DSMC (paper eq. 61-62)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import plain_gain
from ..discretize import DiscreteModel
from .base import SlidingModeController, SwitchingGain

__all__ = ["DSMC"]


class DSMC(SwitchingGain, SlidingModeController):
    """u = (SB)^-1 [s(k) + S x_r(k+1) - S A x(k) - S D(k-1) - Q(k)]  (eq. 61),
    Q(k) = beta sgn(s(k))  (eq. 62), with s(k) = sigma(k): the reaching law s(k+1) = s(k) - Q(k).

    The paper does not state DSMC's sliding variable; eq. 61 is consistent only with s = the
    sliding error itself (no integral), which is what this class uses.  ``S`` is ``C = [I 0]``
    (literal) or ``[c I, I]`` (corrected); see :mod:`ditsmc.controllers.base`.

    Parameters
    ----------
    model : DiscreteModel
    beta : float or array_like (n,)
        Switching gain (Table 1: 0.05), > 0, scalar or per joint.
    beta_scaling : {"ts2", "none"}, optional
        See :class:`~ditsmc.controllers.base.SwitchingGain`.
    **options
        ``formulation``, ``c``, ``linearization``: see
        :class:`~ditsmc.controllers.base.SlidingModeController`.
    """

    name = "DSMC"

    def __init__(
        self,
        model: DiscreteModel,
        *,
        beta: float = 0.05,
        beta_scaling: str | None = None,
        **options: Any,
    ) -> None:
        super().__init__(model, **options)
        self._init_beta(beta, beta_scaling)

    def _target(self, sigma: np.ndarray) -> tuple[np.ndarray, ...]:
        s = sigma
        Q = self.beta_eff * np.sign(s)  # eq. 62
        gain = np.full_like(s, self.beta_eff)
        return s - Q, s, np.zeros_like(s), gain, Q

    def _compiled_form(self) -> dict[str, float]:
        """Coefficients of the compiled form (:mod:`._compiled`): no integral, s = sigma."""
        return {"l1": 1.0, "l2": 0.0, "alpha": 1.0, "w": 0.0, "kz": 0.0, "beta": self.beta_eff}

    def _gains(self) -> dict[str, Any]:
        return {"beta": plain_gain(self.beta), "beta_scaling": self.beta_scaling}
