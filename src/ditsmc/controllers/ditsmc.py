"""Discrete integral terminal sliding-mode control, DITSMC (paper eq. 10-18)."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from .._validation import plain_gain
from ..discretize import DiscreteModel
from .base import IntegralTerminal, SlidingModeController, SwitchingGain

__all__ = ["DITSMC"]


class DITSMC(IntegralTerminal, SwitchingGain, SlidingModeController):
    """u = u_eq + u_sw with (eq. 17-18)

        u_eq = (SB)^-1 [lambda1^-1 s(k) - lambda1^-1 lambda2 E(k) + S x_r(k+1) - S A x(k) - S D(k-1)]
        u_sw = -(SB)^-1 beta sgn(s(k)),

    on the surface s(k) = lambda1 sigma(k) + lambda2 E(k-1) (eq. 11).  The closed loop is then
    s(k+1) = s(k) - lambda1 beta sgn(s(k)) + lambda1 F(k): the printed eq. 25 drops both
    factors lambda1.

    Parameters
    ----------
    model : DiscreteModel
    lambda1, lambda2 : float
        Table 1: 0.975, 1.135; > 0.
    alpha : Fraction, (p, q) tuple, "p/q" str or float
        Ratio of odd integers in (0, 1); Table 1: 17/19.  A float must equal such a ratio
        (denominator <= 999) to 1e-12.
    beta : float or array_like (n,)
        Switching gain (Table 1: 0.05), > 0; like every gain, scalar or per joint.
    beta_scaling : {"ts2", "none"}, optional
    **options
        ``formulation``, ``c``, ``linearization``, ``saturate``, ``d_hat0``.
    """

    name = "DITSMC"

    def __init__(
        self,
        model: DiscreteModel,
        *,
        lambda1: float = 0.975,
        lambda2: float = 1.135,
        alpha: Any = Fraction(17, 19),
        beta: float = 0.05,
        beta_scaling: str | None = None,
        **options: Any,
    ) -> None:
        super().__init__(model, **options)
        self._init_surface(lambda1, lambda2, alpha)
        self._init_beta(beta, beta_scaling)

    def _target(self, sigma: np.ndarray) -> tuple[np.ndarray, ...]:
        s, E, equivalent = self._surface(sigma)
        sw = self.beta_eff * np.sign(s)  # eq. 18, in sliding-variable units
        return equivalent - sw, s, E, np.full_like(s, self.beta_eff), sw

    def _compiled_form(self) -> dict[str, float]:
        """Coefficients of the compiled form (:mod:`._compiled`): eq. 11-12 and the switch of eq. 18."""
        return {"l1": self.lambda1, "l2": self.lambda2, "alpha": self.alpha, "w": self.integral_weight,
                "kz": 0.0, "beta": self.beta_eff}

    def _gains(self) -> dict[str, Any]:
        return {
            "lambda1": plain_gain(self.lambda1), "lambda2": plain_gain(self.lambda2),
            "alpha": str(self.alpha_ratio), "beta": plain_gain(self.beta), "beta_scaling": self.beta_scaling,
        }
