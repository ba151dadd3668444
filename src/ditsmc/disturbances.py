"""Disturbances: the torque d of eq. 1 and noise on what the controller measures.

Every random draw comes from ``numpy.random.SeedSequence(seed)``: the torque noise and the
measurement noise each get their own child stream, so switching one on does not change the
other's samples, and a run is the same bit for bit wherever it runs.

Parameter mismatch (a payload, a wrong inertia) is not a disturbance object: give
:func:`ditsmc.simulate` a ``plant`` that differs from the controller's model, e.g.
``TwoLinkArm().with_payload(2.0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import positive_float

__all__ = ["Disturbance", "DisturbanceSamples", "DisturbanceStream"]


def _nonneg(name: str, value: object, n: int) -> np.ndarray:
    """``value`` as a finite, non-negative array of shape (n,) (a scalar applies to every joint)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and >= 0, got {arr}")
    return arr


@dataclass(frozen=True)
class DisturbanceSamples:
    """Disturbance drawn for one run.

    Attributes
    ----------
    d : ndarray, shape (N, n)
        Torque disturbance in N*m, held over each sample [k Ts, (k+1) Ts).
    noise : ndarray, shape (N, 2n)
        Added to the state the controller sees, rad and rad/s.
    """

    d: np.ndarray
    noise: np.ndarray


@dataclass(frozen=True)
class Disturbance:
    """What disturbs a run.

    Parameters
    ----------
    torque_noise_std : float or array_like (n,)
        Standard deviation of the white Gaussian torque d(k) of eq. 1, N*m, one draw per sample,
        held over the sample (the paper's "white noise disturbance"; its level is not stated).
    position_noise_std : float or array_like (n,)
        White measurement noise on q, rad.
    velocity_noise_std : float or array_like (n,)
        White measurement noise on qd, rad/s.
    load : float or array_like (n,)
        Constant torque added to d from ``load_time`` on, N*m (a step load; 0 s = constant).
    load_time : float
        When the load starts, s.
    """

    torque_noise_std: float | tuple[float, ...] = 0.0
    position_noise_std: float | tuple[float, ...] = 0.0
    velocity_noise_std: float | tuple[float, ...] = 0.0
    load: float | tuple[float, ...] = 0.0
    load_time: float = 0.0

    def __post_init__(self) -> None:
        positive_float("load_time", self.load_time, allow_zero=True)
        for name in ("torque_noise_std", "position_noise_std", "velocity_noise_std"):
            value = getattr(self, name)
            _nonneg(name, value, max(np.size(value), 1))  # shape vs n_joints is checked in sample()
        if not np.all(np.isfinite(np.asarray(self.load, dtype=float))):
            raise ValueError(f"load must be finite, got {self.load}")

    def sample(self, *, n_steps: int, n_joints: int, Ts: float, seed: int) -> DisturbanceSamples:
        """Draw the disturbance of one run of ``n_steps`` samples.

        Parameters
        ----------
        n_steps : int
        n_joints : int
        Ts : float
            Sampling period in s (for the load's start).
        seed : int
            Entropy for ``numpy.random.SeedSequence``.
        """
        return self.stream(n_joints=n_joints, Ts=Ts, seed=seed).draw(0, n_steps)

    def stream(self, *, n_joints: int, Ts: float, seed: int) -> "DisturbanceStream":
        """The same draws as :meth:`sample`, in consecutive chunks (for long batched runs)."""
        return DisturbanceStream(self, n_joints=n_joints, Ts=Ts, seed=seed)

    def describe(self) -> dict[str, object]:
        """Plain values for results and reports."""
        def plain(v: object) -> object:
            return np.asarray(v, dtype=float).tolist()
        return {
            "torque_noise_std": plain(self.torque_noise_std),
            "position_noise_std": plain(self.position_noise_std),
            "velocity_noise_std": plain(self.velocity_noise_std),
            "load": plain(self.load),
            "load_time": self.load_time,
        }


class DisturbanceStream:
    """Draws one run's disturbance chunk by chunk; the concatenated chunks equal
    :meth:`Disturbance.sample` bit for bit (NumPy's generators fill arrays sequentially)."""

    def __init__(self, dist: Disturbance, *, n_joints: int, Ts: float, seed: int) -> None:
        n = n_joints
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        torque_ss, meas_ss = np.random.SeedSequence(int(seed)).spawn(2)
        self.n = n
        self.torque_sd = _nonneg("torque_noise_std", dist.torque_noise_std, n)
        self.meas_sd = np.concatenate([
            _nonneg("position_noise_std", dist.position_noise_std, n),
            _nonneg("velocity_noise_std", dist.velocity_noise_std, n),
        ])
        load = np.asarray(dist.load, dtype=float)
        load = np.full(n, float(load)) if load.ndim == 0 else load
        if load.shape != (n,):
            raise ValueError(f"load must be a scalar or have shape ({n},), got shape {load.shape}")
        self.load = load
        self.load_start = int(np.ceil(dist.load_time / Ts - 1e-9))
        self._torque = np.random.default_rng(torque_ss) if self.torque_sd.any() else None
        self._meas = np.random.default_rng(meas_ss) if self.meas_sd.any() else None
        self._next = 0

    @property
    def has_measurement_noise(self) -> bool:
        return self._meas is not None

    def draw(self, k0: int, count: int) -> DisturbanceSamples:
        """Samples k0 .. k0 + count - 1; chunks must be drawn in order, without gaps."""
        d = np.empty((count, self.n))
        noise = np.empty((count, 2 * self.n))
        self.draw_into(k0, d, noise)
        return DisturbanceSamples(d=d, noise=noise)

    def draw_into(self, k0: int, d: np.ndarray, noise: np.ndarray | None) -> None:
        """Like :meth:`draw`, filling ``d`` (count, n) and ``noise`` (count, 2n) in place;
        ``noise=None`` skips the measurement noise (only allowed when there is none)."""
        count = d.shape[0]
        if k0 != self._next:
            raise ValueError(f"chunks must be drawn in order: expected k0={self._next}, got {k0}")
        self._next = k0 + count
        if self._torque is not None:
            self._torque.standard_normal(out=d)
            d *= self.torque_sd
        else:
            d[:] = 0.0
        if self.load.any():
            d[max(self.load_start - k0, 0) :] += self.load
        if self._meas is not None:
            if noise is None:
                raise ValueError("noise buffer required: this stream has measurement noise")
            self._meas.standard_normal(out=noise)
            noise *= self.meas_sd
        elif noise is not None:
            noise[:] = 0.0
