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

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .._validation import (
    NonFiniteResult,
    odd_ratio,
    one_of,
    positive_float,
    real_array,
    vector,
)
from ..discretize import DiscreteModel
from . import _compiled
from ._compiled import MEASUREMENT_LIMIT

__all__ = ["Controller", "IntegralTerminal", "SlidingModeController", "StepInternals", "SwitchingGain", "sig"]

Formulation = Literal["corrected", "literal"]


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
    """

    sigma: np.ndarray
    s: np.ndarray
    E: np.ndarray
    beta_hat: np.ndarray
    switching: np.ndarray
    D_hat: np.ndarray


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

    Parameters
    ----------
    model : DiscreteModel
        From :func:`ditsmc.discretize`; its arm is the controller's model of the plant.
    formulation : {"corrected", "literal"}
        See the module docstring.  Default ``"corrected"``.
    c : float, optional
        Position weight of the corrected sliding error sigma = c e + e_dot, in 1/s (default 20).
        Not accepted with ``formulation="literal"``, which has no such weight.
    linearization : {"reference", "fixed"}, optional
        ``"reference"`` re-linearizes at q_r(k) every step; ``"fixed"`` uses ``model`` as given.
        Default: ``"reference"`` for corrected, ``"fixed"`` for literal.

    Raises
    ------
    ValueError
        Naming the argument, for a value out of range, an unknown option, or a singular S B.
    """

    name: str = "SMC"

    def __init__(
        self,
        model: DiscreteModel,
        *,
        formulation: Formulation = "corrected",
        c: float | None = None,
        linearization: Literal["reference", "fixed"] | None = None,
    ) -> None:
        if not isinstance(model, DiscreteModel):
            raise ValueError(
                f"model must be a DiscreteModel from ditsmc.discretize, got {type(model).__name__}"
            )
        self.model = model
        self.formulation = one_of("formulation", formulation, ("corrected", "literal"))
        literal = self.formulation == "literal"
        if c is not None and literal:
            raise ValueError(
                "c applies only to formulation='corrected' (the literal sliding error is e = q - q_r)"
            )
        self.c = None if literal else positive_float("c", 20.0 if c is None else c)
        self.linearization = one_of(
            "linearization", linearization or ("fixed" if literal else "reference"), ("reference", "fixed")
        )
        self.n_joints = n = model.n_joints
        self.Ts = model.Ts
        eye = np.eye(n)
        # Literal: S = C = [I 0] (eq. 10, y = q); corrected: S = [c I, I].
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
        self._last: StepInternals | None = None
        self._fast: _FastStep | None = None  # built at the first step(), after the subclass's gains

    @property
    def last(self) -> StepInternals | None:
        """Internals of the latest :meth:`step` (``None`` before the first)."""
        if self._fast is not None:
            return self._fast.internals()
        return self._last

    def step(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        """See :meth:`Controller.step`.  For the built-in laws on a TwoLinkArm model this runs
        the compiled law of :mod:`ditsmc.controllers._compiled` (a few microseconds per call);
        :meth:`step_reference` is the same law in NumPy, term by term."""
        if self._fast is None and self._prev is None:
            self._fast = _FastStep.build(self)
        if self._fast is not None:
            return self._fast.step(x, xr, xr_next)
        return self.step_reference(x, xr, xr_next)

    def step_reference(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        """The law in plain NumPy (eq. 11-21, 61-62): the reference the compiled paths are
        tested against.  Do not mix it with :meth:`step` between two ``reset()`` calls.
        Refuses what :meth:`step` refuses, with the controller untouched."""
        n2 = 2 * self.n_joints
        x = _measurement("x", x, n2)
        xr = _measurement("xr", xr, n2)
        xr_next = _measurement("xr_next", xr_next, n2)
        return self._reference_law(x, xr, xr_next)

    def _reference_law(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        """:meth:`step_reference` on finite float arrays of shape (2n,), without the measurement
        limit (the simulator's Python engine, which must compute what the compiled engine does
        for any finite measurement).  Raises NonFiniteResult, the state untouched, on overflow."""
        n2 = 2 * self.n_joints
        # Everything is computed into locals and kept only once all of it is finite, so that
        # a refused call leaves no trace (the next call's D_hat reads the kept prediction).
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            try:
                A, B = self._model_at(xr)
            except ValueError as exc:  # xr passed its checks: the model cannot be formed there
                raise _law_overflow(x, xr, xr_next, f"the model cannot be linearized at xr ({exc})") from None
            if self._prev is None:
                D_hat = np.zeros(n2)  # no measurement before k = 0: D_hat(0) = 0
            else:
                x_prev, u_prev, A_prev, B_prev = self._prev
                D_hat = x - A_prev @ x_prev - B_prev @ u_prev  # eq. 16, with the model used at k-1
            S = self.S
            sigma = S @ (x - xr)
            target, s, E, beta_hat, switching = self._target(sigma)
            try:
                u = np.linalg.solve(S @ B, target + S @ xr_next - S @ (A @ x) - S @ D_hat)
            except np.linalg.LinAlgError:  # S B singular in floating point at this xr
                raise _law_overflow(x, xr, xr_next, "a singular S B (the law needs its inverse)") from None
            prediction = A @ x + B @ u  # what the next call's D_hat subtracts
        if not np.isfinite(np.concatenate((u, prediction, sigma, s, E, beta_hat, switching, D_hat))).all():
            raise _law_overflow(x, xr, xr_next)
        self._E = E
        self._prev = (x, u, A, B)
        self._last = StepInternals(
            sigma=sigma, s=s, E=E, beta_hat=beta_hat, switching=switching, D_hat=D_hat
        )
        self._fast = None  # this episode is now on the reference path
        return u

    @abstractmethod
    def _target(self, sigma: np.ndarray) -> tuple[np.ndarray, ...]:
        """Return (target sigma(k+1), s(k), E(k), beta_hat(k), switching term) for this law."""

    # ------------------------------------------------------------------ helpers
    def _model_at(self, xr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.linearization == "fixed":
            return self.model.A, self.model.B
        m = self.model.at(xr[: self.n_joints])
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
            "c": self.c,
            "linearization": self.linearization,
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

    def _init_beta(self, beta: float, beta_scaling: str | None) -> None:
        self.beta = positive_float("beta", beta)
        default = "none" if self.formulation == "literal" else "ts2"
        self.beta_scaling = one_of("beta_scaling", beta_scaling or default, ("ts2", "none"))
        # ts2: the switch moves s by beta Ts^2, so that the band kappa + beta is O(Ts^2) (eq. 22, 51).
        self.beta_eff = self.beta * (self.Ts**2 if self.beta_scaling == "ts2" else 1.0)


class IntegralTerminal:
    """Mixin: the discrete integral terminal surface s(k) = lambda1 sigma(k) + lambda2 E(k-1)
    (eq. 11) with E(k) = E(k-1) + w sig(sigma(k))^alpha (eq. 12)."""

    def _init_surface(self, lambda1: float, lambda2: float, alpha: Any) -> None:
        self.lambda1 = positive_float("lambda1", lambda1)
        self.lambda2 = positive_float("lambda2", lambda2)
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


class _FastStep:
    """The compiled ``step`` of a built-in law (:mod:`._compiled`): its parameter column and
    memory as arrays."""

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
        # Fast path: float64 (4,) arrays go straight to the kernel, which checks the entries
        # and refuses (state untouched) in compiled code; anything else is checked here first.
        args = []
        for name, v in (("x", x), ("xr", xr), ("xr_next", xr_next)):
            if not (type(v) is np.ndarray and v.dtype == np.float64 and v.flags.c_contiguous):
                v = np.ascontiguousarray(real_array(name, v))
            if v.shape != (4,):
                raise ValueError(f"{name} must have shape (4,), got shape {v.shape}")
            args.append(v)
        code, u = _compiled.contract_step(args[0], args[1], args[2], self.P, self.S, self.W, self.O,
                                          self.work, self.Ts)
        if code:
            if code == _compiled.STEP_OVERFLOW:
                raise _law_overflow(*args)
            name = ("x", "xr", "xr_next")[code - 1]
            _measurement(name, args[code - 1], 4)  # raises the message for the refused entry
            raise AssertionError(f"contract_step refused {name} = {args[code - 1]}")  # pragma: no cover
        return u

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
