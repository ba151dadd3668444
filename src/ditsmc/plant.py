"""The continuous plant between samples: eq. 1 integrated with the torque held (zero-order hold).

Fixed-step classical Runge-Kutta (RK4) with ``substeps`` steps per sample.  Fixed steps keep
every run's cost and result independent of what the controller does, which the batch engine
relies on for bit-for-bit equality.  With the default of 2 substeps (h = 5 ms at Ts = 10 ms) a
closed-loop run stays within about 3e-12 rad (1e-10 rad/s) of a DOP853 integration at 1e-12
on both paper references; one substep gives 5e-11 rad (``tests/test_simulation.py``).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ._validation import NonFiniteResult, substeps_count
from .model import Arm, TwoLinkArm, is_stock_two_link

__all__ = ["DEFAULT_SUBSTEPS", "make_sample_map"]

DEFAULT_SUBSTEPS = 2

SampleMap = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _two_link_rhs(arm: TwoLinkArm) -> Callable[..., tuple[float, float, float, float]]:
    """Eq. 57-60 in scalar floats: the same arithmetic as :meth:`TwoLinkArm.forward_dynamics`
    (tested to 1e-12) at a tenth of the cost of small NumPy arrays."""
    v, q01, q02, g, g1, g2 = arm.v, arm.q01, arm.q02, arm.g, arm.g1, arm.g2
    k11 = 2.0 if arm.m11 == "consistent" else 1.0
    cos, sin = math.cos, math.sin

    def rhs(q1: float, q2: float, w1: float, w2: float, t1: float, t2: float):
        c2, s2 = cos(q2), sin(q2)
        c12 = cos(q1 + q2)
        m11 = v + q01 + k11 * q02 * c2
        m12 = q01 + q02 * c2
        m22 = q01
        h = q02 * s2
        r1 = t1 + h * (2.0 * w1 * w2 + w2 * w2) - g * (g1 * cos(q1) + g2 * c12)
        r2 = t2 - h * w1 * w1 - g * g2 * c12
        det = m11 * m22 - m12 * m12
        a1 = (m22 * r1 - m12 * r2) / det
        a2 = (m11 * r2 - m12 * r1) / det
        return w1, w2, a1, a2

    return rhs


def make_sample_map(
    plant: Arm, Ts: float, substeps: int = DEFAULT_SUBSTEPS, *, integrator: str = "rk4"
) -> SampleMap:
    """Return ``step(x, tau) -> x_next``: the plant over one sample with ``tau`` held.

    Parameters
    ----------
    plant : Arm
    Ts : float
        Sampling period in s.
    substeps : int
        RK4 steps per sample (>= 1).  Not accepted with ``integrator="dop853"``.
    integrator : {"rk4", "dop853"}
        ``"rk4"``: fixed-step RK4 (default).  ``"dop853"``: ``scipy.integrate.solve_ivp``
        with DOP853 at rtol = atol = 1e-12 over each sample -- the tight reference the
        RK4 accuracy is measured against (hundreds of times slower).

    Returns
    -------
    callable
        ``(x (2n,), tau (n,)) -> x_next (2n,)``.
    """
    if integrator == "dop853":
        return _dop853_map(plant, Ts)
    if integrator != "rk4":
        raise ValueError(f"integrator must be 'rk4' or 'dop853', got {integrator!r}")
    substeps = substeps_count("substeps", substeps)
    h = Ts / substeps
    if is_stock_two_link(plant):
        f = _two_link_rhs(plant)

        def step(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
            try:
                return _rk4_floats(x, tau)
            except (OverflowError, ValueError):  # math.cos(inf): the state left the floats
                return np.full(4, np.nan)

        def _rk4_floats(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
            q1, q2, w1, w2 = (float(v) for v in x)
            t1, t2 = float(tau[0]), float(tau[1])
            for _ in range(substeps):
                k1 = f(q1, q2, w1, w2, t1, t2)
                k2 = f(q1 + 0.5 * h * k1[0], q2 + 0.5 * h * k1[1], w1 + 0.5 * h * k1[2], w2 + 0.5 * h * k1[3], t1, t2)
                k3 = f(q1 + 0.5 * h * k2[0], q2 + 0.5 * h * k2[1], w1 + 0.5 * h * k2[2], w2 + 0.5 * h * k2[3], t1, t2)
                k4 = f(q1 + h * k3[0], q2 + h * k3[1], w1 + h * k3[2], w2 + h * k3[3], t1, t2)
                q1 += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
                q2 += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
                w1 += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
                w2 += h / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
            return np.array([q1, q2, w1, w2])

        return step

    fd = _finite_or_refused(plant.forward_dynamics)

    def generic_step(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                for _ in range(substeps):
                    k1 = fd(x, tau)
                    k2 = fd(x + 0.5 * h * k1, tau)
                    k3 = fd(x + 0.5 * h * k2, tau)
                    k4 = fd(x + h * k3, tau)
                    x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        except NonFiniteResult:  # the state (or torque) left the floats: a diverged run, which
            return np.full(np.shape(x), np.nan)  # the simulator reports with its step and cause
        return x

    return generic_step


def _finite_or_refused(fd: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> SampleMap:
    """``fd`` that raises NonFiniteResult for a non-finite state or torque (which an Arm's own
    checks would refuse as bad input) and for a derivative that overflows: between samples
    these mean the run diverged, not that the caller erred."""
    def checked(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if not (np.isfinite(x).all() and np.isfinite(tau).all()):
            raise NonFiniteResult("the state or torque is not finite")
        out = np.asarray(fd(x, tau), dtype=float)
        if not np.isfinite(out).all():
            raise NonFiniteResult("the state derivative is not finite")
        return out

    return checked


def _dop853_map(plant: Arm, Ts: float) -> SampleMap:
    from scipy.integrate import solve_ivp

    def step(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        try:
            return _integrate(x, tau)
        except NonFiniteResult:  # as generic_step: the state left the floats
            return np.full(np.shape(x), np.nan)

    fd = _finite_or_refused(plant.forward_dynamics)

    def _integrate(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        sol = solve_ivp(
            lambda _t, y: fd(y, tau), (0.0, Ts), np.asarray(x, float),
            method="DOP853", rtol=1e-12, atol=1e-12,
        )
        if not sol.success:
            raise ValueError(f"solve_ivp failed: {sol.message}")
        return sol.y[:, -1]

    return step
