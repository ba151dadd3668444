"""The contract every controller keeps, and the machinery the paper's three laws share.

All three laws of the paper (eq. 17-21 and 61) have one shape: pick the torque u(k) so that the
sliding variable at the next sample lands on a target,

    sigma(k+1) = S A x(k) + S B u(k) + S D(k) - S x_r(k+1)  =  target(k)             (eq. 15)
    u(k) = (S B)^-1 [ target(k) + S x_r(k+1) - S A x(k) - S D_hat(k) ],  D_hat(k) = D(k-1)

where D(k-1) = x(k) - A x(k-1) - B u(k-1) is the one-step delay estimate (eq. 16).  A new law
is one subclass that says what ``target`` is (see ``dsmc.py`` for the smallest example).

Two formulations (keyword ``formulation``):

``"literal"``
    The printed scheme: e = y - y_r with y = q (eq. 10, S = C = [I 0]), E(k) = E(k-1) +
    sig(e(k))^alpha (eq. 12), beta applied to s as printed, one linearization at ``q_op``.
    A one-step-ahead *position* law cancels the zero-order-hold sampling zero at z = -1:
    the velocity obeys v(k+1) = -v(k) + ..., an undamped (-1)^k mode (see
    ``docs``/the report).  Kept so that its failure can be shown.
``"corrected"`` (default)
    Three departures, each tested:

    1. sigma = S (x - x_r) with S = [c I, I] (position and velocity error) in place of e
       (eq. 10, 15): the sliding variable's zero is at (1 - c Ts/2)/(1 + c Ts/2), inside the
       unit circle, instead of the sampling zero at -1.
    2. The discrete integral is scaled by the sampling period, E(k) = E(k-1) +
       Ts sig(sigma(k))^alpha (eq. 12): the terminal term's 2-cycle amplitude drops from
       (lambda2 / 2 lambda1)^(1/(1-alpha)) = 5.8e-3 to about 1e-21.
    3. The model is re-linearized at the reference state x_r(k) at every step (reading §2.2's
       "linearized at the desired point" with x_r the desired state), so that the delay
       estimate's loop matrix I - M(q_r) M(q)^-1 stays near zero even where M(q) varies widely
       (the complex reference of Fig. 11-12); a fixed M(q*) makes it reach 8 at q2 = pi.

    and one reading of Table 1: beta is scaled by Ts^2 (``beta_scaling="ts2"``), so that the
    quasi-sliding band kappa + beta is O(Ts^2) as eq. 22 and 51 state.  As printed (0.05 on s),
    each switch moves the torque by hundreds of N*m.
"""

from __future__ import annotations

import sys
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Literal, NoReturn

import numpy as np

from .._compile_notice import announce_compile
from .._interrupt import is_interrupt
from .._validation import (
    NonFiniteResult,
    gain,
    odd_ratio,
    one_of,
    plain_gain,
    positive_float,
    real_array,
    vector,
)
from ..discretize import DiscreteModel
from ..model import TwoLinkArm
from . import _compiled
from ._compiled import MEASUREMENT_LIMIT, kernel_array
from .estimators import Estimator, make_estimator

__all__ = ["Controller", "IntegralTerminal", "SlidingModeController", "StepInternals", "SwitchingGain", "sig"]

Formulation = Literal["corrected", "literal"]

#: Start-up fade, s, for arms other than the paper's (measured: README "Your own arm").
DEFAULT_STARTUP_TIME = 3.0


def sig(x: np.ndarray, alpha: float) -> np.ndarray:
    """sig(x)^alpha = sign(x) |x|^alpha: the real odd root the paper's (e)^alpha means (eq. 12).

    Never NaN for a negative argument, unlike ``x ** alpha``.
    """
    return np.sign(x) * np.abs(x) ** alpha


@dataclass(frozen=True)
class StepInternals:
    """What a sliding-mode controller computed at one step (for plots and tests).

    Attributes
    ----------
    sigma : ndarray, shape (n,)
        Sliding error: e = q - q_r (literal) or S (x - x_r) (corrected), rad or rad/s.
    s : ndarray, shape (n,)
        Sliding variable s(k) (eq. 11; for DSMC s = sigma).
    E : ndarray, shape (n,)
        Discrete integral E(k) after this step's update (eq. 12); zeros for DSMC.
    beta_hat : ndarray, shape (n,)
        Switching gain used this step: beta_hat(k) of eq. 19 for ADITSMC, the (scaled) beta
        for DSMC and DITSMC.
    switching : ndarray, shape (n,)
        The switching term subtracted from the target: J(k) (eq. 21) or beta sgn(s) (eq. 18, 62).
    D_hat : ndarray, shape (2n,)
        Delay estimate D_hat(k) = D(k-1) (eq. 16).
    saturated : ndarray of bool, shape (n,), or None
        Which joints' torque was clipped to the model arm's torque limits this step; ``None``
        when the controller applies no limits.
    """

    sigma: np.ndarray
    s: np.ndarray
    E: np.ndarray
    beta_hat: np.ndarray
    switching: np.ndarray
    D_hat: np.ndarray
    saturated: np.ndarray | None = None


class Controller(ABC):
    """The contract: ``reset()``, then ``u = step(x, xr, xr_next)`` once per sample.

    Any loop can drive a controller: this package's simulator, a physics engine, a real arm.
    The controller never sees the plant, only measurements; one it cannot use is refused with a
    ValueError and leaves the controller as it was.
    """

    n_joints: int
    Ts: float

    @abstractmethod
    def reset(self) -> None:
        """Forget all history (E, the delay estimate, the previous torque)."""

    @abstractmethod
    def step(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        """Torque for this sample.

        Parameters
        ----------
        x : array_like, shape (2n,)
            Measured state ``[q, qd]`` at sample k, rad and rad/s.
        xr : array_like, shape (2n,)
            Reference state ``[q_r, qd_r]`` at sample k.
        xr_next : array_like, shape (2n,)
            Reference state at sample k + 1.

        Returns
        -------
        ndarray, shape (n,)
            Torque u(k) in N*m, to be held over [k Ts, (k+1) Ts).

        Raises
        ------
        ValueError
            Naming the argument, when one is not a finite real array of shape (2n,) (NaN, inf,
            bools, complex numbers and strings are refused) or has an entry beyond
            ``MEASUREMENT_LIMIT`` = 1e150 in magnitude, or when finite measurements make the
            law's arithmetic overflow (a non-finite torque).  A refused call changes nothing:
            the next call returns, bit for bit, what it would have returned without it.
        """


class SlidingModeController(Controller):
    """Shared machinery of DSMC, DITSMC and ADITSMC (see the module docstring).

    Subclasses take the gains their law uses (keyword-only) and implement :meth:`_target`.
    The laws work on any :class:`~ditsmc.model.Arm` with n joints: every gain is a scalar or
    one value per joint (shape ``(n,)``), S = [diag(c), I], and the re-linearization uses the
    model arm's M(q_r(k)).

    Parameters
    ----------
    model : DiscreteModel
        From :func:`ditsmc.discretize`; its arm is the controller's model of the plant.
    formulation : {"corrected", "literal"}
        See the module docstring.  Default ``"corrected"``.
    c : float or array_like (n,), optional
        Position weight of the corrected sliding error sigma = c e + e_dot, in 1/s (default 20).
        Not accepted with ``formulation="literal"``, which has no such weight.
    linearization : {"reference", "fixed"}, optional
        ``"reference"`` re-linearizes at q_r(k) every step; ``"fixed"`` uses ``model`` as given.
        Default: ``"reference"`` for corrected, ``"fixed"`` for literal.
    saturate : bool
        When the model arm has ``torque_limits`` (shape (n,), N*m), clip u(k) to them with
        anti-windup (below).  Default ``True``; ``False`` returns the law's torque unclipped.
        Without limits on the model arm this option changes nothing.
    d_hat0 : {"zero", "gravity"}, optional
        The delay estimate at the first sample, before any measurement of D exists.
        ``"zero"``: D_hat(0) = 0, as the paper implies (eq. 16 needs x(-1)).  ``"gravity"``:
        D_hat(0) = -B(q_r(0)) G(q(0)), the model arm's gravity over one sample at the first
        measured angles -- the part of D that dominates at rest, so the first torque holds the
        arm up instead of letting it drop.  Default: ``"zero"`` for a :class:`TwoLinkArm`
        model (the paper's study), ``"gravity"`` for any other arm (see README, "Your own arm").
        Needs a model linearized without gravity (``include_gravity=False``, the default).
    startup_time : float, optional
        Start-up from an offset, in s (>= 0; 0 switches it off).  Started away from the
        reference, the sliding error sigma = c e + e_dot asks for a velocity of c |e| at once
        (47 rad/s for 2.4 rad at c = 20): far beyond any torque limit.  With ``startup_time``
        T > 0 the controller tracks x_r(k) + [p(t), p'(t)] instead, p(t) = h(t/T) (q(0) -
        q_r(0)) with the first measurement's q(0) and the quintic smoothstep h(tau) = 1 -
        10 tau^3 + 15 tau^4 - 6 tau^5 (h(0) = 1, h(1) = 0, h' and h'' zero at both ends); from
        T on, x_r itself.  A velocity mismatch is left to the law, as when starting on the
        reference (started at rest at q_r(0), p = 0 and nothing changes).  Default: 0 for a
        :class:`TwoLinkArm` model (the paper starts on the reference), :data:`DEFAULT_STARTUP_TIME`
        for any other arm.
    estimator : {"tde", "filtered-tde", "momentum", "eso", "none"} or Estimator, optional
        How D_hat(k) is estimated (:mod:`ditsmc.controllers.estimators`).  Default ``"tde"``, the
        paper's one-step delay estimate (eq. 16), bit for bit as before estimators were
        pluggable.  Any other runs in NumPy (:meth:`step_reference`), not the compiled law, and
        :func:`ditsmc.simulate` picks its Python engine for it.  ``d_hat0`` sets every
        estimator's D_hat(0).
    estimator_bandwidth : float, optional
        rad/s, > 0, for an estimator named by string that has one (all but ``"tde"``); default
        :data:`~ditsmc.controllers.estimators.DEFAULT_BANDWIDTH`.

    Notes
    -----
    Torque limits and anti-windup.  With limits L, the torque applied is
    u(k) = clip(u_law(k), -L, L) with u_law the torque of eq. 17-18, 20 or 61, and two
    quantities use it instead of u_law:

    * the delay estimate: D(k) = x(k+1) - A x(k) - B u(k) (eq. 16) uses the applied u(k), so
      the clipped part is not mistaken for a disturbance;
    * the discrete integral (eq. 12) integrates only on joints whose torque was applied as the
      law computed it: where u_i(k) was clipped, E_i(k) = E_i(k-1) (conditional integration),
      so E does not integrate an error the arm cannot remove (wind-up).  DSMC (eq. 61) has
      no integral; only D uses u(k).

    On the Panda started at rest at q = 0 with the fade off (``startup_time=0``), zeta = 0.1,
    this rule recovers to 1.5e-3 rad within 10 s (``tests/test_arm_control.py``); winding E
    back through S B instead (back-calculation, tried during development) did not recover:
    clipping one joint of a coupled arm moves the others, and back-calculation feeds that
    into every joint's integral.

    A step that does not clip computes exactly what it computes without limits.

    Raises
    ------
    ValueError
        Naming the argument, for a value out of range, a per-joint gain of the wrong length,
        an unknown option, torque limits of the wrong shape, or a singular S B.
    """

    name: str = "SMC"

    def __init__(
        self,
        model: DiscreteModel,
        *,
        formulation: Formulation = "corrected",
        c: float | np.ndarray | None = None,
        linearization: Literal["reference", "fixed"] | None = None,
        saturate: bool = True,
        d_hat0: Literal["zero", "gravity"] | None = None,
        startup_time: float | None = None,
        estimator: str | Estimator = "tde",
        estimator_bandwidth: float | None = None,
    ) -> None:
        if not isinstance(model, DiscreteModel):
            raise ValueError(
                f"model must be a DiscreteModel from ditsmc.discretize, got {type(model).__name__}"
            )
        self.model = model
        self.formulation = one_of("formulation", formulation, ("corrected", "literal"))
        literal = self.formulation == "literal"
        self.n_joints = n = model.n_joints
        if c is not None and literal:
            raise ValueError(
                "c applies only to formulation='corrected' (the literal sliding error is e = q - q_r)"
            )
        self.c = None if literal else gain("c", 20.0 if c is None else c, n)
        self.linearization = one_of(
            "linearization", linearization or ("fixed" if literal else "reference"), ("reference", "fixed")
        )
        if not isinstance(saturate, (bool, np.bool_)):
            raise ValueError(f"saturate must be True or False, got {saturate!r}")
        self.saturate = bool(saturate)
        self.torque_limits = _torque_limits(model.arm, n) if self.saturate else None
        paper_arm = isinstance(model.arm, TwoLinkArm)
        self.d_hat0 = one_of("d_hat0", d_hat0 or ("zero" if paper_arm else "gravity"), ("zero", "gravity"))
        if self.d_hat0 == "gravity" and model.include_gravity:
            raise ValueError("d_hat0='gravity' needs a model linearized without gravity "
                             "(include_gravity=False): with it, G is not part of D")
        self.startup_time = positive_float(
            "startup_time", (0.0 if paper_arm else DEFAULT_STARTUP_TIME) if startup_time is None else startup_time,
            allow_zero=True)
        self.Ts = model.Ts
        self._estimator = make_estimator(estimator, estimator_bandwidth).bind(model=model, d_hat0=self.d_hat0)
        self.estimator = self._estimator.name
        self.estimator_bandwidth = self._estimator.bandwidth
        eye = np.eye(n)
        # Literal: S = C = [I 0] (eq. 10, y = q); corrected: S = [diag(c), I].
        self.S = np.hstack([eye, np.zeros((n, n))]) if literal else np.hstack([self.c * eye, eye])
        if not np.array_equal(model.C, np.hstack([eye, np.zeros((n, n))])):
            raise ValueError("model.C must be [I 0]: the laws are written for the output y = q (§2.2)")
        self._check_invertible(model)
        self.reset()

    # ------------------------------------------------------------------ contract
    def reset(self) -> None:
        n = self.n_joints
        self._E = np.zeros(n)  # E(k-1); E(-1) = 0
        self._prev: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._estimator.reset()
        self._last: StepInternals | None = None
        self._fast: _FastStep | _ArmFastStep | None = None  # built at the first step(), after the subclass's gains
        self._k = 0  # samples stepped since reset (for the start-up fade)
        self._offset: np.ndarray | None = None  # x(0) - x_r(0) when startup_time > 0

    @property
    def last(self) -> StepInternals | None:
        """Internals of the latest :meth:`step` (``None`` before the first)."""
        if self._fast is not None:
            return self._fast.internals()
        return self._last

    def step(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        """See :meth:`Controller.step`.  For the built-in laws with the delay estimate
        (``estimator="tde"``) this runs a compiled law (a few microseconds per call): on a
        TwoLinkArm model with scalar gains, no torque limits, D_hat(0) = 0 and no start-up fade,
        :mod:`ditsmc.controllers._compiled`; on a stock RigidBodyArm model (``ditsmc.load_arm``,
        ``ditsmc.robots``) linearized in closed form, with any gains and options,
        :mod:`ditsmc.controllers._compiled_arm`.  Otherwise it runs :meth:`step_reference`, the
        same law in NumPy, term by term."""
        if self._fast is None and self._prev is None:
            self._fast = _FastStep.build(self) or _ArmFastStep.build(self)
        if self._fast is not None:
            return self._fast.step(x, xr, xr_next)
        return self.step_reference(x, xr, xr_next)

    def step_reference(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        """The law in plain NumPy (eq. 11-21, 61-62): the reference the compiled paths are
        tested against.  Do not mix it with :meth:`step` between two ``reset()`` calls.
        Refuses what :meth:`step` refuses, with the controller untouched."""
        n = self.n_joints
        n2 = 2 * n
        x = _measurement("x", x, n2)
        xr = _measurement("xr", xr, n2)
        xr_next = _measurement("xr_next", xr_next, n2)
        return self._reference_law(x, xr, xr_next)

    def _reference_law(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        """:meth:`step_reference` on finite float arrays of shape (2n,), without the measurement
        limit (the simulator's Python engine, which must compute what the compiled engine does
        for any finite measurement).  Raises NonFiniteResult, the state untouched, on overflow."""
        n = self.n_joints
        # Everything is computed into locals and kept only once all of it is finite, so that
        # a refused call leaves no trace (the next call's D_hat reads the kept prediction).
        offset = self._offset
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if self.startup_time > 0:
                if offset is None:
                    offset = x - xr  # the start-up fade's offset, from the first measurement
                xr_f, xn_f = self._faded(offset, xr, xr_next)
            else:
                xr_f, xn_f = xr, xr_next  # (refusals below name the caller's xr, xr_next)
            try:
                A, B = self._model_at(xr_f)
            except ValueError as exc:  # xr passed its checks: the model cannot be formed there
                raise _law_overflow(x, xr, xr_next, f"the model cannot be linearized at xr ({exc})") from None
            # D_hat(k): eq. 16 with the model used at k-1 ("tde"), or another estimator.  It
            # keeps nothing until applied() below.
            try:
                D_hat = self._estimator.update(x, A, B)
            except ValueError as exc:  # the model arm refuses this q (e.g. overflow)
                raise _law_overflow(x, xr, xr_next, str(exc)) from None
            S = self.S
            sigma = S @ (x - xr_f)
            target, s, E, beta_hat, switching = self._target(sigma)
            try:
                u = np.linalg.solve(S @ B, target + S @ xn_f - S @ (A @ x) - S @ D_hat)
            except np.linalg.LinAlgError:  # S B singular in floating point at this xr
                raise _law_overflow(x, xr, xr_next, "a singular S B (the law needs its inverse)") from None
            saturated = None
            if self.torque_limits is not None:
                lim = self.torque_limits
                applied = np.clip(u, -lim, lim)
                saturated = applied != u
                if saturated.any():
                    E = np.where(saturated, self._E, E)  # anti-windup: no integration where clipped
                    u = applied
            prediction = A @ x + B @ u  # what the next call's D_hat subtracts
        if not np.isfinite(np.concatenate((u, prediction, sigma, s, E, beta_hat, switching, D_hat))).all():
            raise _law_overflow(x, xr, xr_next)
        self._offset = offset
        self._E = E
        self._prev = (x, u, A, B)  # the applied torque: D(k) of eq. 16 is measured against it
        self._estimator.applied(u)
        self._last = StepInternals(
            sigma=sigma, s=s, E=E, beta_hat=beta_hat, switching=switching, D_hat=D_hat,
            saturated=saturated,
        )
        self._fast = None  # this episode is now on the reference path
        self._k += 1
        return u

    def _faded(self, offset: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The start-up reference x_r + [p, p'] at samples k and k+1 (see ``startup_time``),
        for the offset x(0) - x_r(0) (only its position part is faded)."""
        n = self.n_joints
        T = self.startup_time
        dq = offset[:n]

        def shifted(k: int, ref: np.ndarray) -> np.ndarray:
            tau = k * self.Ts / T
            if tau >= 1.0:
                return ref
            # p = h(tau) dq with the quintic smoothstep h = 1 - 10 tau^3 + 15 tau^4 - 6 tau^5:
            # h(0) = 1, h(1) = 0, h', h'' zero at both ends.
            h = 1 - tau**3 * (10 - 15 * tau + 6 * tau**2)
            hd = -30 * tau**2 * (1 - tau) ** 2
            return ref + np.concatenate([h * dq, (hd / T) * dq])

        return shifted(self._k, xr), shifted(self._k + 1, xr_next)

    @abstractmethod
    def _target(self, sigma: np.ndarray) -> tuple[np.ndarray, ...]:
        """Return (target sigma(k+1), s(k), E(k), beta_hat(k), switching term) for this law."""

    # ------------------------------------------------------------------ helpers
    def _model_at(self, xr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.linearization == "fixed":
            return self.model.A, self.model.B
        model = self.model
        if model._closed_form:
            # DiscreteModel.at's closed form, the same arithmetic without building a model
            # (half the Python path's time per step went there).
            minv = np.linalg.inv(model.arm.mass_matrix(xr[: self.n_joints]))
            Ts = self.Ts
            return model.A, np.vstack([0.5 * Ts**2 * minv, Ts * minv])
        m = model.at(xr[: self.n_joints])
        return m.A, m.B

    def _check_invertible(self, model: DiscreteModel) -> None:
        SB = self.S @ model.B
        cond = np.linalg.cond(SB)
        if not np.isfinite(cond) or cond > 1e12:
            raise ValueError(
                f"model: S B (the sliding variable's input matrix, CB in eq. 17) is singular "
                f"(condition number {cond:.3g}); the control law needs its inverse"
            )

    def describe(self) -> dict[str, Any]:
        """The controller's settings as plain values (for results and reports)."""
        return {
            "controller": self.name,
            "formulation": self.formulation,
            "c": None if self.c is None else plain_gain(self.c),
            "linearization": self.linearization,
            "saturate": self.saturate,
            "torque_limits": None if self.torque_limits is None else self.torque_limits.tolist(),
            "d_hat0": self.d_hat0,
            "startup_time": self.startup_time,
            **({} if self.estimator == "tde" else self._estimator.describe()),
            "Ts": self.Ts,
            **({"q_op": self.model.x_op[: self.n_joints].tolist()} if self.linearization == "fixed" else {}),
            **self._gains(),
        }

    def _gains(self) -> dict[str, Any]:
        return {}

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.describe().items() if k != "controller")
        return f"{self.name}({opts})"


class SwitchingGain:
    """Mixin: the constant switching gain beta of eq. 18 and 62, and its scaling.

    ``beta_scaling="ts2"`` (the corrected default) applies beta Ts^2 to s, so that the
    quasi-sliding band kappa + beta is O(Ts^2) as eq. 22 and 51 state (with Table 1's 0.05:
    5e-6 per switch).  ``"none"`` (the literal default) applies beta to s as printed, which
    moves the torque by hundreds of N*m (corrected) to 1e5 N*m (literal) per switch.
    """

    def _init_beta(self, beta: float | np.ndarray, beta_scaling: str | None) -> None:
        self.beta = gain("beta", beta, self.n_joints)
        default = "none" if self.formulation == "literal" else "ts2"
        self.beta_scaling = one_of("beta_scaling", beta_scaling or default, ("ts2", "none"))
        # ts2: the switch moves s by beta Ts^2, so that the band kappa + beta is O(Ts^2) (eq. 22, 51).
        self.beta_eff = self.beta * (self.Ts**2 if self.beta_scaling == "ts2" else 1.0)


class IntegralTerminal:
    """Mixin: the discrete integral terminal surface s(k) = lambda1 sigma(k) + lambda2 E(k-1)
    (eq. 11) with E(k) = E(k-1) + w sig(sigma(k))^alpha (eq. 12)."""

    def _init_surface(self, lambda1: float | np.ndarray, lambda2: float | np.ndarray, alpha: Any) -> None:
        self.lambda1 = gain("lambda1", lambda1, self.n_joints)
        self.lambda2 = gain("lambda2", lambda2, self.n_joints)
        self.alpha_ratio = odd_ratio("alpha", alpha)
        self.alpha = float(self.alpha_ratio)
        # Literal: w = 1 as printed (eq. 12); corrected: w = Ts (departure 2).
        self.integral_weight = 1.0 if self.formulation == "literal" else self.Ts

    def _surface(self, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return s(k) (eq. 11), E(k) (eq. 12) and the equivalent-control target of eq. 17,
        lambda1^-1 s(k) - lambda1^-1 lambda2 E(k), which makes s(k+1) = s(k) (eq. 13)."""
        s = self.lambda1 * sigma + self.lambda2 * self._E
        E = self._E + self.integral_weight * sig(sigma, self.alpha)
        return s, E, (s - self.lambda2 * E) / self.lambda1


def _torque_limits(arm: object, n: int) -> np.ndarray | None:
    """The model arm's ``torque_limits`` as a read-only array (n,) of values > 0 (``inf`` for a
    joint without a limit), or ``None`` when it has none."""
    limits = getattr(arm, "torque_limits", None)
    if limits is None:
        return None
    try:
        arr = np.array(limits, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"model.arm.torque_limits must be {n} real numbers (N*m), got {limits!r}") from None
    if arr.shape != (n,) or np.any(np.isnan(arr)) or np.any(arr <= 0):
        raise ValueError(f"model.arm.torque_limits must have shape ({n},) with entries > 0 "
                         f"(N*m; inf for no limit), got {arr!r}")
    if np.all(np.isinf(arr)):
        return None
    arr.setflags(write=False)
    return arr


def _measurement(name: str, value: Any, size: int) -> np.ndarray:
    """A measurement for :meth:`Controller.step`: a finite real array of shape (size,) with no
    entry beyond ``MEASUREMENT_LIMIT`` in magnitude; else ValueError naming ``name``."""
    arr = vector(name, value, size)
    if max(map(abs, arr.tolist())) > MEASUREMENT_LIMIT:
        raise ValueError(
            f"{name} must have entries of magnitude <= {MEASUREMENT_LIMIT:g} (the law's products "
            f"would overflow), got {arr}"
        )
    return arr


def _law_overflow(x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray, why: str = "") -> NonFiniteResult:
    """The refusal of finite measurements that make the law's arithmetic overflow, naming the
    argument that holds the largest entry when that entry is big enough to be the cause."""
    args = {"x": x, "xr": xr, "xr_next": xr_next}
    name, arr = max(args.items(), key=lambda kv: float(np.max(np.abs(kv[1]))))
    why = why or "a non-finite torque or internal state"
    tail = "step refused, the controller's state is unchanged"
    if np.max(np.abs(arr)) > 1e100:
        return NonFiniteResult(f"{name} = {arr} makes the control law overflow ({why}): {tail}")
    return NonFiniteResult(f"x, xr, xr_next give {why} (x = {x}, xr = {xr}, xr_next = {xr_next}): {tail}")


def _step_arguments(x: Any, xr: Any, xr_next: Any, size: int) -> list[np.ndarray]:
    """The three measurements as float64 C arrays of shape (size,), for a compiled step.

    Float64 arrays go to the kernel, which checks the entries and refuses (state untouched) in
    compiled code; anything else is checked here first.  Each is passed as the kernels take their
    arrays (:func:`ditsmc.controllers._compiled.kernel_array`: a read-only or strided one is copied, or
    numba would compile the whole step a second time for it)."""
    args = []
    for name, v in (("x", x), ("xr", xr), ("xr_next", xr_next)):
        if not (type(v) is np.ndarray and v.dtype == np.float64):
            v = real_array(name, v)
        v = kernel_array(v)
        if v.shape != (size,):
            raise ValueError(f"{name} must have shape ({size},), got shape {v.shape}")
        args.append(v)
    return args


def _compiled_torque(kernel: Any, args: list[np.ndarray], *state: Any) -> np.ndarray:
    """u(k) from a compiled step ``kernel(x, xr, xr_next, *state) -> (code, u)``; a refusal
    (code != 0, the state untouched) raises the error naming the argument."""
    try:
        code, u = kernel(args[0], args[1], args[2], *state)
    except SystemError as exc:
        _reraise_interrupt(exc)
    if code:
        raise _refusal(code, args)
    return u


def _reraise_interrupt(exc: SystemError) -> NoReturn:
    """A Ctrl-C that lands while the compiled step runs comes back from numba's dispatcher as
    ``SystemError: ... returned a result with an exception set``, caused by the
    KeyboardInterrupt: raise it as the KeyboardInterrupt it is (anything else as it came)."""
    if is_interrupt(exc):
        raise KeyboardInterrupt from None
    raise exc


def _refusal(code: int, args: list[np.ndarray]) -> ValueError:
    """The error for a compiled step's refusal ``code`` (a ``_compiled.STEP_*``)."""
    if code == _compiled.STEP_OVERFLOW:
        return _law_overflow(*args)
    name = ("x", "xr", "xr_next")[code - 1]
    _measurement(name, args[code - 1], args[code - 1].size)  # raises the message for the refused entry
    return AssertionError(f"the compiled step refused {name} = {args[code - 1]}")  # pragma: no cover


class _FastStep:
    """The compiled ``step`` of a built-in law on the paper's arm (:mod:`._compiled`): its
    parameter column and memory as arrays."""

    __slots__ = ("P", "S", "W", "O", "work", "Ts")

    @classmethod
    def build(cls, ctrl: "SlidingModeController") -> "_FastStep | None":
        if _compiled.unsupported_reason(ctrl):
            return None
        self = cls()
        self.P = np.ascontiguousarray(_compiled.law_params(ctrl)[:, None])
        self.S = np.zeros((_compiled.N_STATE, 1))
        self.W = np.zeros((_compiled.N_WORK, 1))
        self.O = np.zeros((_compiled.N_OUT, 1))
        self.work = np.zeros(1)
        self.Ts = ctrl.Ts
        return self

    def step(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        args = _step_arguments(x, xr, xr_next, 4)
        return _compiled_torque(_compiled.contract_step, args, self.P, self.S, self.W, self.O, self.work, self.Ts)

    def internals(self) -> StepInternals | None:
        C = _compiled
        if self.S[C.S_HASPREV, 0] == 0.0:
            return None
        O, W = self.O[:, 0], self.W[:, 0]
        return StepInternals(
            sigma=W[C.W_SG:C.W_SG + 2].copy(), s=O[C.O_S:C.O_S + 2].copy(), E=O[C.O_E:C.O_E + 2].copy(),
            beta_hat=O[C.O_BH:C.O_BH + 2].copy(), switching=O[C.O_J:C.O_J + 2].copy(),
            D_hat=O[C.O_D:C.O_D + 4].copy(),
        )


def _rigid_body_model(ctrl: SlidingModeController) -> bool:
    """Whether the model arm is a RigidBodyArm, without importing pinocchio when it cannot be
    one (the module defining RigidBodyArm is then not loaded)."""
    module = sys.modules.get("ditsmc.arms.rigid_body")
    return module is not None and isinstance(ctrl.model.arm, module.RigidBodyArm)


class _ArmFastStep:
    """The compiled ``step`` of a built-in law on a RigidBodyArm model (:mod:`._compiled_arm`):
    its parameters, the model's packed tree, memory and scratch in one array."""

    __slots__ = ("B", "kernel", "layout", "n", "saturates")

    @classmethod
    def build(cls, ctrl: SlidingModeController) -> _ArmFastStep | None:
        if not _rigid_body_model(ctrl):
            return None
        from . import _compiled_arm as law

        if law.unsupported_reason(ctrl):
            return None
        self = cls()
        self.n = ctrl.n_joints
        self.B = law.step_array(ctrl)
        self.layout = law.blob_layout(self.n)
        self.saturates = ctrl.torque_limits is not None
        self.kernel = law.contract_step
        announce_compile(law.contract_step, "the n-joint control law for step()", "about 5 s")
        return self

    def step(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        return _compiled_torque(self.kernel, _step_arguments(x, xr, xr_next, 2 * self.n), self.B)

    def internals(self) -> StepInternals | None:
        from ._compiled_arm import B_K

        if self.B[B_K] == 0.0:
            return None
        n, o_I = self.n, self.layout[3]
        rec = self.B[o_I:o_I + 8 * n]
        return StepInternals(
            sigma=rec[:n].copy(), s=rec[n:2 * n].copy(), E=rec[2 * n:3 * n].copy(),
            beta_hat=rec[3 * n:4 * n].copy(), switching=rec[4 * n:5 * n].copy(),
            D_hat=rec[5 * n:7 * n].copy(), saturated=(rec[7 * n:] != 0.0) if self.saturates else None,
        )
