"""Adaptive discrete integral terminal sliding-mode control, ADITSMC (paper eq. 19-21)."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from .._validation import gain, plain_gain
from ..discretize import DiscreteModel
from ..model import TwoLinkArm
from .base import IntegralTerminal, SlidingModeController

__all__ = ["ADITSMC", "DEFAULT_ZETA"]

#: zeta for arms other than the paper's (start-up and recovery measured in tests/test_recovery.py).
DEFAULT_ZETA = 0.1


class ADITSMC(IntegralTerminal, SlidingModeController):
    """u = (SB)^-1 [lambda1^-1 s(k) - lambda1^-1 lambda2 E(k) + S x_r(k+1) - S A x(k)
    - S D(k-1) - J(k)]  (eq. 20), J_i(k) = beta_hat_i(k) sgn(s_i(k))  (eq. 21),
    beta_hat_i(k) = (Ts / zeta) |s_i(k)|  (eq. 19).

    Eq. 19 is implemented as printed.  Note what it is: beta_hat sgn(s) = (Ts/zeta) s, a
    linear term of gain 1e-4 with Table 1's zeta = 100, not a switch (the text's "zeta of
    O(Ts^2)" and Table 1's 100 disagree; Table 1 is used).  ADITSMC has no constant beta:
    eq. 20 contains only J(k).

    Parameters
    ----------
    model : DiscreteModel
    lambda1, lambda2 : float
        Table 1: 0.975, 1.135; > 0.
    alpha : Fraction, (p, q) tuple, "p/q" str or float
        Ratio of odd integers in (0, 1); Table 1: 17/19.  A float must equal such a ratio
        (denominator <= 999) to 1e-12.
    zeta : float or array_like (n,), optional
        > 0.  Default: Table 1's 100 for a :class:`~ditsmc.model.TwoLinkArm` model (the
        paper's study), :data:`DEFAULT_ZETA` for any other arm.  With zeta = 100 the reaching
        term (Ts/zeta) s moves s by 1e-4 of itself per sample, so s barely leaves a start-up
        offset; zeta = 0.1 removes 10 % per sample (chosen by measurement: see the README's
        "Your own arm").
    lambda1, lambda2 : float or array_like (n,)
        May be per joint, like ``c``.
    **options
        ``formulation``, ``c``, ``linearization``, ``saturate``, ``d_hat0`` (see
        :class:`~ditsmc.controllers.base.SlidingModeController`).
    """

    name = "ADITSMC"

    def __init__(
        self,
        model: DiscreteModel,
        *,
        lambda1: float = 0.975,
        lambda2: float = 1.135,
        alpha: Any = Fraction(17, 19),
        zeta: float | np.ndarray | None = None,
        **options: Any,
    ) -> None:
        super().__init__(model, **options)
        self._init_surface(lambda1, lambda2, alpha)
        if zeta is None:
            zeta = 100.0 if isinstance(model.arm, TwoLinkArm) else DEFAULT_ZETA
        self.zeta = gain("zeta", zeta, self.n_joints)

    def _target(self, sigma: np.ndarray) -> tuple[np.ndarray, ...]:
        s, E, equivalent = self._surface(sigma)
        beta_hat = (self.Ts / self.zeta) * np.abs(s)  # eq. 19
        J = beta_hat * np.sign(s)  # eq. 21
        return equivalent - J, s, E, beta_hat, J

    def _compiled_form(self) -> dict[str, float]:
        """Coefficients of the compiled form (:mod:`._compiled`): J = (Ts / zeta) s (eq. 19, 21), no beta."""
        return {"l1": self.lambda1, "l2": self.lambda2, "alpha": self.alpha, "w": self.integral_weight,
                "kz": self.Ts / self.zeta, "beta": 0.0}

    def _gains(self) -> dict[str, Any]:
        return {
            "lambda1": plain_gain(self.lambda1), "lambda2": plain_gain(self.lambda2),
            "alpha": str(self.alpha_ratio), "zeta": plain_gain(self.zeta),
        }
