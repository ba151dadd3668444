"""Baselines beside the sliding-mode laws, under the same contract: computed torque and PID.

Neither is from the paper; they are what users of robot arms already run, so that the
comparison of :mod:`ditsmc.comparison` can say where the sliding-mode laws stand.  Both use
the model arm of the :class:`~ditsmc.DiscreteModel` (its M, C, G, torque limits) and nothing
of the plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import NonFiniteResult, gain, plain_gain
from ..discretize import DiscreteModel
from .base import Controller, _measurement, _torque_limits

__all__ = ["PID", "BaselineInternals", "ComputedTorque"]


@dataclass(frozen=True)
class BaselineInternals:
    """What a baseline computed at one step.

    Attributes
    ----------
    saturated : ndarray of bool, shape (n,), or None
        Which joints' torque was clipped to the model arm's limits; ``None`` without limits.
    """

    saturated: np.ndarray | None = None


class _Baseline(Controller):
    """Shared: the model arm, torque limits with clipping, measurement checks."""

    name = "baseline"

    def __init__(self, model: DiscreteModel, *, saturate: bool = True) -> None:
        if not isinstance(model, DiscreteModel):
            raise ValueError(f"model must be a DiscreteModel from ditsmc.discretize, got {type(model).__name__}")
        if not isinstance(saturate, (bool, np.bool_)):
            raise ValueError(f"saturate must be True or False, got {saturate!r}")
        self.model = model
        self.arm = model.arm
        self.n_joints = model.n_joints
        self.Ts = model.Ts
        self.saturate = bool(saturate)
        self.torque_limits = _torque_limits(model.arm, self.n_joints) if self.saturate else None
        self.reset()

    def reset(self) -> None:
        self._last: BaselineInternals | None = None

    @property
    def last(self) -> BaselineInternals | None:
        """Internals of the latest :meth:`step` (``None`` before the first)."""
        return self._last

    def _checked(self, x: Any, xr: Any, xr_next: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n2 = 2 * self.n_joints
        return _measurement("x", x, n2), _measurement("xr", xr, n2), _measurement("xr_next", xr_next, n2)

    def _clip(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        if self.torque_limits is None:
            return u, None
        applied = np.clip(u, -self.torque_limits, self.torque_limits)
        return applied, applied != u

    def _finish(self, u: np.ndarray, saturated: np.ndarray | None) -> np.ndarray:
        if not np.all(np.isfinite(u)):
            raise NonFiniteResult(f"{self.name}: a non-finite torque {u}; step refused, the controller's state is unchanged")
        self._last = BaselineInternals(saturated=saturated)
        return u

    def describe(self) -> dict[str, Any]:
        return {"controller": self.name, "saturate": self.saturate,
                "torque_limits": None if self.torque_limits is None else self.torque_limits.tolist(),
                "Ts": self.Ts, **self._gains()}

    def _gains(self) -> dict[str, Any]:
        return {}

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.describe().items() if k != "controller")
        return f"{self.name}({opts})"


def _nonneg_gain(name: str, value: Any, n: int) -> float | np.ndarray:
    """A gain that may be 0: a float >= 0, or an array (n,) of finite entries >= 0."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number, list, tuple, np.ndarray)):
        raise ValueError(f"{name} must be a real number >= 0 or one per joint, got {value!r}")
    arr = np.asarray(value, dtype=float)
    if arr.ndim not in (0, 1) or (arr.ndim == 1 and arr.shape != (n,)):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return float(arr) if arr.ndim == 0 else arr


class ComputedTorque(_Baseline):
    """Computed torque (inverse dynamics of the model arm) plus PD:

        u(k) = M(q) [a_r(k) + Kp (q_r - q) + Kd (qd_r - qd)] + C(q, qd) qd + G(q),
        a_r(k) = (qd_r(k+1) - qd_r(k)) / Ts,

    at the measured q, qd.  a_r is the reference's mean acceleration over the sample: on an arm
    that is exactly the model, the velocity error then obeys the zero-order hold of the PD
    error dynamics (tested against its closed form on a linear arm).

    Parameters
    ----------
    model : DiscreteModel
    kp : float or array_like (n,)
        1/s^2, > 0 (default 400: omega_n = 20 rad/s).
    kd : float or array_like (n,)
        1/s, > 0 (default 40: critically damped with kp = 400).
    saturate : bool
        Clip u to the model arm's ``torque_limits`` (default ``True``); nothing to wind up.
    """

    name = "ComputedTorque"

    def __init__(self, model: DiscreteModel, *, kp: float | np.ndarray = 400.0, kd: float | np.ndarray = 40.0,
                 saturate: bool = True) -> None:
        super().__init__(model, saturate=saturate)
        self.kp = gain("kp", kp, self.n_joints)
        self.kd = gain("kd", kd, self.n_joints)

    def step(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        x, xr, xr_next = self._checked(x, xr, xr_next)
        n = self.n_joints
        q, qd = x[:n], x[n:]
        a_r = (xr_next[n:] - xr[n:]) / self.Ts
        arm = self.arm
        with np.errstate(over="ignore", invalid="ignore"):
            a = a_r + self.kp * (xr[:n] - q) + self.kd * (xr[n:] - qd)
            u = arm.mass_matrix(q) @ a + arm.coriolis_matrix(q, qd) @ qd + arm.gravity(q)
        return self._finish(*self._clip(u))

    def _gains(self) -> dict[str, Any]:
        return {"kp": plain_gain(self.kp), "kd": plain_gain(self.kd)}


class PID(_Baseline):
    """Joint PID with gravity compensation:

        u(k) = G(q) + Kp e(k) + Ki E(k) + Kd (qd_r(k) - qd(k)),   e = q_r - q,
        E(k) = E(k-1) + Ts e(k),   E(-1) = 0,

    at the measured q, qd (G of the model arm; ``gravity_compensation=False`` drops it).
    Anti-windup as in the sliding-mode laws: where u_i(k) was clipped to the torque limit,
    E_i(k) = E_i(k-1) (conditional integration).

    Parameters
    ----------
    model : DiscreteModel
    kp : float or array_like (n,)
        N*m/rad, > 0.
    kd : float or array_like (n,)
        N*m*s/rad, > 0.
    ki : float or array_like (n,)
        N*m/(rad*s), >= 0 (default 0: PD).
    gravity_compensation : bool
        Add the model arm's G(q) (default ``True``).
    saturate : bool
        Clip u to the model arm's ``torque_limits`` (default ``True``).
    """

    name = "PID"

    def __init__(self, model: DiscreteModel, *, kp: float | np.ndarray, kd: float | np.ndarray,
                 ki: float | np.ndarray = 0.0, gravity_compensation: bool = True, saturate: bool = True) -> None:
        super().__init__(model, saturate=saturate)
        n = self.n_joints
        self.kp = gain("kp", kp, n)
        self.kd = gain("kd", kd, n)
        self.ki = _nonneg_gain("ki", ki, n)
        if not isinstance(gravity_compensation, (bool, np.bool_)):
            raise ValueError(f"gravity_compensation must be True or False, got {gravity_compensation!r}")
        self.gravity_compensation = bool(gravity_compensation)

    @classmethod
    def from_bandwidth(cls, model: DiscreteModel, bandwidth: float, *, q: np.ndarray | None = None,
                       **options: Any) -> PID:
        """PID gains for a closed-loop bandwidth ``bandwidth`` (rad/s) on each joint:

            kp = 3 m omega^2,  kd = 3 m omega,  ki = m omega^3,

        a triple pole at -omega for a joint of inertia m, m_i = 1 / (M(q)^-1)_ii the inertia
        joint i sees with the others free, at ``q`` (default: the model's operating point).
        """
        from .._validation import positive_float, vector

        w = positive_float("bandwidth", bandwidth)
        n = model.n_joints
        q = model.x_op[:n] if q is None else vector("q", q, n)
        m = 1.0 / np.diag(np.linalg.inv(model.arm.mass_matrix(q)))
        with np.errstate(over="ignore", under="ignore"):
            w = np.float64(w)  # a NumPy scalar overflows to inf (checked below); a Python float raises
            kp, kd, ki = 3 * m * w**2, 3 * m * w, m * w**3
        gains = np.concatenate([kp, kd, ki])
        # w**3 overflows above about 5e102 rad/s and underflows to 0 below about 1e-108 rad/s:
        # name the argument the user gave, not the kp/ki it was turned into.
        if not np.all(np.isfinite(gains)) or np.any(gains == 0):
            raise ValueError(f"bandwidth = {float(w)!r} rad/s gives PID gains that are not finite positive numbers "
                             f"(kp = {kp}, kd = {kd}, ki = {ki}); use a bandwidth between about 1e-100 and 1e100")
        return cls(model, kp=kp, kd=kd, ki=ki, **options)

    def reset(self) -> None:
        super().reset()
        self._E = np.zeros(self.n_joints)

    def step(self, x: np.ndarray, xr: np.ndarray, xr_next: np.ndarray) -> np.ndarray:
        x, xr, xr_next = self._checked(x, xr, xr_next)
        n = self.n_joints
        q, qd = x[:n], x[n:]
        e = xr[:n] - q
        with np.errstate(over="ignore", invalid="ignore"):
            E = self._E + self.Ts * e
            u = self.kp * e + self.ki * E + self.kd * (xr[n:] - qd)
            if self.gravity_compensation:
                u = u + self.arm.gravity(q)
        u, saturated = self._clip(u)
        if saturated is not None and saturated.any():
            E = np.where(saturated, self._E, E)  # anti-windup: no integration where clipped
        u = self._finish(u, saturated)
        self._E = E
        return u

    def _gains(self) -> dict[str, Any]:
        return {"kp": plain_gain(self.kp), "ki": plain_gain(self.ki), "kd": plain_gain(self.kd),
                "gravity_compensation": self.gravity_compensation}
