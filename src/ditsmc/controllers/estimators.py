"""Disturbance estimators: what the sliding-mode laws subtract as D_hat(k) (eq. 15-17).

Every law of the package writes the arm as the controller's linear model plus a lumped
disturbance,

    x(k+1) = A x(k) + B(k) u(k) + D(k)                                                (eq. 7, 15)

with A the double integrator's zero-order hold and B(k) the hold of [0; M(q_r(k))^-1], so that
D(k) holds everything the model leaves out: gravity, Coriolis terms, the difference between
M(q) and M(q_r), friction, payload, the torque disturbance d of eq. 1.  An estimator supplies
D_hat(k), shape (2n,), once per sample.

The estimators (``estimator=`` of :class:`~ditsmc.DSMC`, :class:`~ditsmc.DITSMC`,
:class:`~ditsmc.ADITSMC`):

``"tde"`` -- :class:`DelayEstimate`
    The paper's one-step delay estimate (eq. 16), the default.  No bandwidth: it differences
    the measurement, so its gain from angle noise to D_hat is that of a derivative.
``"filtered-tde"`` -- :class:`FilteredDelayEstimate`
    The same, through a first-order low-pass filter of bandwidth omega (rad/s).
``"momentum"`` -- :class:`MomentumObserver`
    De Luca & Mattone's generalized-momentum observer (ICRA 2003): first order, bandwidth
    omega, uses the model arm's M, C and G and the measured velocity, needs no acceleration.
``"eso"`` -- :class:`ExtendedStateObserver`
    The current discrete extended state observer of Miklosovic, Radke & Gao (ACC 2006) on each
    joint's double integrator, from the measured angle only; bandwidth = the -3 dB bandwidth of
    its disturbance estimate.
``"none"`` -- :class:`ModelTerms`
    No estimate: the model arm's gravity and Coriolis terms only (the baseline "no estimator",
    with a switching gain left to do the rest).

"Bandwidth" means the same for all of them, so that a comparison at equal bandwidth is fair:
the -3 dB bandwidth (rad/s) of the estimate's response to the disturbance it estimates, with
the estimate of a constant disturbance within 1 % after 5 / bandwidth (tested for each).

Adding an estimator: subclass :class:`Estimator`, implement :meth:`Estimator._start`,
:meth:`Estimator._estimate` and :meth:`Estimator._commit` (see :class:`FilteredDelayEstimate`,
about 20 lines), and register it in :data:`ESTIMATORS`.  The controller calls
``update(x, A, B)`` for D_hat(k) and, once the step's torque is known and every number is
finite, ``applied(u)``; an update without ``applied`` (a refused step) leaves no trace.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from .._validation import positive_float

__all__ = [
    "DEFAULT_BANDWIDTH",
    "ESTIMATORS",
    "DelayEstimate",
    "Estimator",
    "ExtendedStateObserver",
    "FilteredDelayEstimate",
    "ModelTerms",
    "MomentumObserver",
    "make_estimator",
]

#: Default bandwidth of the estimators that have one, rad/s (README, "Beyond the paper").
DEFAULT_BANDWIDTH = 30.0


class Estimator(ABC):
    """One disturbance estimator: ``reset()``, then per sample ``D_hat = update(x, A, B)`` and
    ``applied(u)``.

    Parameters
    ----------
    bandwidth : float, optional
        rad/s, > 0.  Only for estimators that have one (``has_bandwidth``); default
        :data:`DEFAULT_BANDWIDTH`.

    Attributes
    ----------
    name : str
        The ``estimator=`` string.
    """

    name: str = ""
    has_bandwidth: bool = True

    def __init__(self, *, bandwidth: float | None = None) -> None:
        if not self.has_bandwidth:
            if bandwidth is not None:
                raise ValueError(f"estimator {self.name!r} has no bandwidth; "
                                 f"got estimator_bandwidth={bandwidth!r}")
            self.bandwidth = None
        else:
            self.bandwidth = positive_float("estimator_bandwidth", DEFAULT_BANDWIDTH if bandwidth is None else bandwidth)
        self._bound = False

    # ------------------------------------------------------------------ for the controller
    def bind(self, *, model: Any, d_hat0: str) -> Estimator:
        """A copy of this estimator for one controller: model arm, n, Ts and D_hat(0) rule.

        Parameters
        ----------
        model : DiscreteModel
            The controller's model.
        d_hat0 : {"zero", "gravity"}
            D_hat(0) = 0, or -B(q_r(0)) G(q(0)) (see the controllers' ``d_hat0``).
        """
        est = copy.copy(self)
        est.model = model
        est.arm = model.arm
        est.n = model.n_joints
        est.Ts = model.Ts
        est.d_hat0 = d_hat0
        est._bound = True
        est._check_model(model)
        est.reset()
        return est

    def reset(self) -> None:
        """Forget all history."""
        self._started = False
        self._pending: Any = None

    def update(self, x: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """D_hat(k), shape (2n,), from the measurement x(k) and the model (A, B(k)) the law uses
        at this step.  Changes nothing until :meth:`applied`."""
        if not self._started:
            D_hat, self._pending = self._start(x, A, B, self.initial(x, B))
        else:
            D_hat, self._pending = self._estimate(x, A, B)
        return D_hat

    def applied(self, u: np.ndarray) -> None:
        """The torque applied at this step (after any clipping): commit the step."""
        self._commit(self._pending, u)
        self._started = True
        self._pending = None

    def initial(self, x: np.ndarray, B: np.ndarray) -> np.ndarray:
        """D_hat(0) by the controller's ``d_hat0`` rule, shape (2n,)."""
        if self.d_hat0 == "gravity":
            try:
                return -B @ self.arm.gravity(x[: self.n])  # G over one sample, held (ZOH)
            except ValueError as exc:  # the model arm refuses this q (e.g. overflow)
                raise _Refused(f"the model's gravity at q(0) ({exc})") from None
        return np.zeros(2 * self.n)  # no measurement before k = 0: D_hat(0) = 0

    def describe(self) -> dict[str, Any]:
        return {"estimator": self.name, "estimator_bandwidth": self.bandwidth}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(bandwidth={self.bandwidth!r})"

    # ------------------------------------------------------------------ for subclasses
    def _check_model(self, model: Any) -> None:
        """Refuse a model the estimator cannot work with (ValueError naming why)."""

    @abstractmethod
    def _start(self, x: np.ndarray, A: np.ndarray, B: np.ndarray, D0: np.ndarray) -> tuple[np.ndarray, Any]:
        """(D_hat(0), pending state) at the first sample; ``D0`` is the ``d_hat0`` value."""

    @abstractmethod
    def _estimate(self, x: np.ndarray, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, Any]:
        """(D_hat(k), pending state) at a later sample, from the committed state."""

    @abstractmethod
    def _commit(self, pending: Any, u: np.ndarray) -> None:
        """Keep the pending state and the applied torque u(k)."""

    def _needs_double_integrator(self, model: Any) -> None:
        if not model._closed_form:
            raise ValueError(
                f"estimator {self.name!r} writes D(k) = B(k) w(k) on the double-integrator model: it needs "
                "a model discretized without gravity, qd_op or u_op (ditsmc.discretize defaults)")


class _Refused(ValueError):
    """An estimator cannot form its estimate at this measurement (the step is refused)."""


class DelayEstimate(Estimator):
    """The paper's one-step delay estimate (eq. 16):

        D_hat(k) = D(k-1) = x(k) - A(k-1) x(k-1) - B(k-1) u(k-1),

    with the model used at k-1 and the torque applied at k-1.  D_hat(0) by ``d_hat0``.
    Bit for bit the estimate of the controllers before estimators were pluggable.
    """

    name = "tde"
    has_bandwidth = False

    def _start(self, x, A, B, D0):
        return D0, (x, A, B)

    def _estimate(self, x, A, B):
        x_prev, u_prev, A_prev, B_prev = self._prev
        return x - A_prev @ x_prev - B_prev @ u_prev, (x, A, B)  # eq. 16

    def _commit(self, pending, u):
        x, A, B = pending
        self._prev = (x, u, A, B)


class FilteredDelayEstimate(DelayEstimate):
    """The delay estimate (eq. 16) through a first-order low-pass filter of bandwidth omega:

        D_hat(k) = a D_hat(k-1) + (1 - a) D(k-1),   a = exp(-omega Ts),

    the exact zero-order-hold discretization of omega / (s + omega); D_hat(0) by ``d_hat0``.
    A constant D is estimated to within a^(k-1) of its size (1 % by 5 / omega + Ts).  With 1e-4
    rad of angle noise on the paper's arm it cuts ADITSMC's IAFV 15x below eq. 16's at 10 rad/s
    and 5.6x at 30 rad/s (README, "Beyond the paper").
    """

    name = "filtered-tde"
    has_bandwidth = True

    def _start(self, x, A, B, D0):
        self._a = math.exp(-self.bandwidth * self.Ts)
        return D0, (x, A, B, D0)

    def _estimate(self, x, A, B):
        raw, _ = super()._estimate(x, A, B)
        D_hat = self._a * self._D + (1.0 - self._a) * raw
        return D_hat, (x, A, B, D_hat)

    def _commit(self, pending, u):
        x, A, B, self._D = pending
        self._prev = (x, u, A, B)


class MomentumObserver(Estimator):
    """Generalized-momentum observer (De Luca & Mattone, "Actuator failure detection and
    isolation using generalized momenta", ICRA 2003; Haddadin, De Luca & Albu-Schaeffer,
    "Robot collisions: a survey on detection, isolation, and identification", IEEE T-RO 2017),
    discretized here.

    With p = M(q) qd, the arm obeys dp/dt = u + tau_d + C(q, qd)^T qd - G(q) for any torque
    tau_d the model leaves out.  The residual

        r(t) = K_O [ p(t) - p(0) - integral_0^t (u + C^T qd - G + r) ds ]

    obeys dr/dt = K_O (tau_d - r): a first-order estimate of tau_d from q and qd, no qd_dot.
    Discretely (u held over the sample, C^T qd - G by the trapezoid rule):

        I(k)   = I(k-1) + Ts (u(k-1) + r(k-1)) + (Ts/2) (beta(k-1) + beta(k)),  beta = C^T qd - G,
        r(k)   = K (p(k) - I(k)),     K = (1 - exp(-omega Ts)) / Ts,

    so that a constant tau_d gives r(k) - tau_d = exp(-omega Ts) (r(k-1) - tau_d) exactly on an
    arm with constant M (tested).  The law's model leaves gravity and Coriolis out (eq. 2), so
    the lumped torque it needs is w = tau_d - C qd - G, and

        D_hat(k) = B(k) w_hat(k),   w_hat(k) = r(k) - C(q, qd) qd - G(q)

    with the model arm's C and G at the measured state.  D_hat(0) by ``d_hat0``: r(0) is set so
    that w_hat(0) is 0 or -G(q(0)).  Measured angle noise reaches D_hat only through M(q), C and
    G (smooth), not through a difference of angles -- the reason it suits encoders.
    """

    name = "momentum"

    def _check_model(self, model):
        self._needs_double_integrator(model)
        self._K = (1.0 - math.exp(-self.bandwidth * self.Ts)) / self.Ts
        if self._K == 0.0:  # omega Ts below the rounding of 1 - exp(-omega Ts): I = p - r / K divides by 0
            raise ValueError(f"estimator_bandwidth = {self.bandwidth!r} rad/s is too small for Ts = {self.Ts!r} s: "
                             f"the momentum observer's gain (1 - exp(-omega Ts)) / Ts rounds to 0")

    def _terms(self, x):
        n = self.n
        q, qd = x[:n], x[n:]
        C = self.arm.coriolis_matrix(q, qd)
        G = self.arm.gravity(q)
        p = self.arm.mass_matrix(q) @ qd
        return p, C.T @ qd - G, C @ qd + G

    def _start(self, x, A, B, D0):
        p, beta, bias = self._terms(x)
        w0 = np.zeros(self.n) if self.d_hat0 == "zero" else -self.arm.gravity(x[: self.n])
        r = w0 + bias
        I = p - r / self._K
        return B @ w0, (I, r, beta)

    def _estimate(self, x, A, B):
        p, beta, bias = self._terms(x)
        I = self._I + self.Ts * (self._u + self._r) + 0.5 * self.Ts * (self._beta + beta)
        r = self._K * (p - I)
        return B @ (r - bias), (I, r, beta)

    def _commit(self, pending, u):
        self._I, self._r, self._beta = pending
        self._u = u


class ExtendedStateObserver(Estimator):
    """Discrete extended state observer, current-estimator form (Miklosovic, Radke & Gao,
    "Discrete implementation and generalization of the extended state observer", ACC 2006;
    the gains L below put the three poles together, checked against the characteristic
    polynomial in the tests), on each joint's double integrator q_dd = M(q_r)^-1 u + f, with the total
    disturbance f (acceleration, rad/s^2) as a third state z3 and the measured angle y = q:

        z_bar(k) = Phi z_hat(k-1) + Gamma(k-1) u(k-1),    Phi = [[I, Ts I, Ts^2/2 I],
                                                                 [0, I,    Ts I    ],
                                                                 [0, 0,    I       ]],
        z_hat(k) = z_bar(k) + L (q(k) - z_bar1(k)),       Gamma = [B(k-1); 0],
        L = [1 - b^3,  3 (1 - b)^2 (1 + b) / (2 Ts),  (1 - b)^3 / Ts^2],  b = exp(-omega_p Ts),

    which puts all three eigenvalues of the error dynamics (I - L H) Phi at b (tested).  Then

        D_hat(k) = [Ts^2/2 I; Ts I] f_hat(k).

    Bandwidth.  With three poles at omega_p, f_hat / f = omega_p^3 / (s + omega_p)^3, whose
    -3 dB bandwidth is omega_p sqrt(2^(1/3) - 1) = 0.51 omega_p; ``bandwidth`` is that -3 dB
    bandwidth (as for the first-order estimators), so omega_p = bandwidth / 0.5098.  A constant
    f is then within 1 % after 4.3 / bandwidth.  The velocity sensor is not used: the ESO works
    the same with a velocity from differenced angles.  z_hat(0) = [q(0), qd(0), f_hat(0)] with
    f_hat(0) from ``d_hat0``.
    """

    name = "eso"

    #: omega_p / bandwidth for three coincident poles.
    POLE_RATIO = 1.0 / math.sqrt(2.0 ** (1.0 / 3.0) - 1.0)

    def _check_model(self, model):
        self._needs_double_integrator(model)
        Ts = self.Ts
        b = math.exp(-self.bandwidth * self.POLE_RATIO * Ts)
        self.gains = (1.0 - b**3, 1.5 * (1.0 - b) ** 2 * (1.0 + b) / Ts, (1.0 - b) ** 3 / Ts**2)

    def _D(self, f):
        Ts = self.Ts
        return np.concatenate([0.5 * Ts * Ts * f, Ts * f])

    def _start(self, x, A, B, D0):
        n = self.n
        f = D0[n:] / self.Ts  # D0 = [Ts^2/2; Ts] f for the zero or gravity start
        return D0, ((x[:n].copy(), x[n:].copy(), f), B)

    def _estimate(self, x, A, B):
        n, Ts = self.n, self.Ts
        z1, z2, z3 = self._z
        Bu = self._B @ self._u  # Gamma(k-1) u(k-1): the model and torque of the previous step
        b1 = z1 + Ts * z2 + 0.5 * Ts * Ts * z3 + Bu[:n]  # z_bar = Phi z_hat + Gamma u
        b2 = z2 + Ts * z3 + Bu[n:]
        innov = x[:n] - b1
        l1, l2, l3 = self.gains
        z = (b1 + l1 * innov, b2 + l2 * innov, z3 + l3 * innov)
        return self._D(z[2]), (z, B)

    def _commit(self, pending, u):
        self._z, self._B = pending
        self._u = u


class ModelTerms(Estimator):
    """No estimate of what the model does not know: D_hat(k) = B(k) (-C(q, qd) qd - G(q)), the
    model arm's Coriolis and gravity terms at the measured state, held over the sample (the
    part of D that the linear model leaves out by construction, eq. 2).  D_hat(0) by
    ``d_hat0``.  The baseline "no estimator": whatever else disturbs the arm is left to the
    switching gain.
    """

    name = "none"
    has_bandwidth = False

    def _check_model(self, model):
        self._needs_double_integrator(model)

    def _start(self, x, A, B, D0):
        return D0, None

    def _estimate(self, x, A, B):
        n = self.n
        q, qd = x[:n], x[n:]
        return B @ -(self.arm.coriolis_matrix(q, qd) @ qd + self.arm.gravity(q)), None

    def _commit(self, pending, u):
        pass


#: The ``estimator=`` names.
ESTIMATORS: dict[str, type[Estimator]] = {
    "tde": DelayEstimate,
    "filtered-tde": FilteredDelayEstimate,
    "momentum": MomentumObserver,
    "eso": ExtendedStateObserver,
    "none": ModelTerms,
}


def make_estimator(estimator: str | Estimator, bandwidth: float | None) -> Estimator:
    """The (unbound) estimator for a controller's ``estimator=`` and ``estimator_bandwidth=``."""
    if isinstance(estimator, Estimator):
        if bandwidth is not None:
            raise ValueError("estimator_bandwidth applies to an estimator given by name; "
                             f"{estimator!r} has its own bandwidth")
        return estimator
    if not isinstance(estimator, str) or estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {sorted(ESTIMATORS)} or an Estimator, got {estimator!r}")
    return ESTIMATORS[estimator](bandwidth=bandwidth)
