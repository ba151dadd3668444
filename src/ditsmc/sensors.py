"""Sensors: what the controller measures of the arm's state, beside the disturbances.

A real arm measures its joint angles with encoders: noisy, quantized, and often without a
velocity sensor, the velocity then being a (filtered) backward difference of the angles.
:class:`Sensor` models these; :func:`ditsmc.simulate` takes it as ``sensor=`` and records
what the controller saw (``result.internals["measured"]``).

Per sample k, from the state x(k) = [q, qd] (plus any measurement noise of the
:class:`~ditsmc.Disturbance`, applied first):

    q_n(k)  = q(k) + nu(k),                 nu ~ N(0, angle_noise_std^2), white
    q_m(k)  = Delta floor(q_n(k) / Delta + 1/2),   Delta = 2 pi / counts_per_rev
              (the nearest count, ties upwards; q_n itself without an encoder)
    qd_m(k) = qd(k) + eta(k)                      velocity="measured", eta ~ N(0, velocity_noise_std^2)
    qd_m(k) = v(k), v_raw(k) = (q_m(k) - q_m(k-1)) / Ts,
              v(k) = a v(k-1) + (1 - a) v_raw(k), a = exp(-omega_f Ts)     velocity="difference"

(a = 0, no filter, without ``velocity_filter_bandwidth``).  At k = 0 there is no earlier angle:
v_raw(0) = 0 and v(0) = 0.

Seeds: the sensor's noise comes from the third child of ``numpy.random.SeedSequence(seed)``
(the first two are the disturbance's torque and measurement streams), so switching a sensor
on changes no other draw, and a run is the same bit for bit wherever it runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._validation import one_of, positive_float, positive_int, seed_value
from .disturbances import _per_joint

__all__ = ["Sensor", "SensorStream", "quantize"]


def quantize(q: np.ndarray, counts_per_rev: int) -> np.ndarray:
    """Encoder reading of angles ``q`` (rad): the nearest multiple of Delta = 2 pi /
    ``counts_per_rev``, ties upwards, |reading - q| <= Delta / 2."""
    delta = 2.0 * math.pi / counts_per_rev
    return delta * np.floor(np.asarray(q, dtype=float) / delta + 0.5)


@dataclass(frozen=True)
class Sensor:
    """Joint sensors of a run (see the module docstring for the equations).

    Parameters
    ----------
    angle_noise_std : float or array_like (n,)
        White Gaussian noise on the measured joint angles before quantization, rad (>= 0).
    counts_per_rev : int, optional
        Encoder counts per revolution (> 0; e.g. 4096 for a 12-bit encoder): the angle is read
        to the nearest count.  Default: no quantization.
    velocity : {"measured", "difference"}
        ``"measured"``: a velocity sensor (the state's velocity plus ``velocity_noise_std``);
        ``"difference"``: the backward difference of the measured angles, filtered when
        ``velocity_filter_bandwidth`` is given.
    velocity_noise_std : float or array_like (n,)
        White noise on a measured velocity, rad/s (>= 0); only with ``velocity="measured"``.
    velocity_filter_bandwidth : float, optional
        First-order low-pass of the differenced velocity, rad/s (> 0); only with
        ``velocity="difference"``.  Default: none (the raw difference).

    Raises
    ------
    ValueError
        Naming the field, for a negative or non-finite noise level, non-positive counts or
        bandwidth, an unknown ``velocity``, or an option that does not apply to ``velocity``.
    """

    angle_noise_std: float | tuple[float, ...] = 0.0
    counts_per_rev: int | None = None
    velocity: Literal["measured", "difference"] = "measured"
    velocity_noise_std: float | tuple[float, ...] = 0.0
    velocity_filter_bandwidth: float | None = None

    def __post_init__(self) -> None:
        _per_joint("angle_noise_std", self.angle_noise_std, None, nonneg=True, angle="rad")
        _per_joint("velocity_noise_std", self.velocity_noise_std, None, nonneg=True, angle="rad/s")
        if self.counts_per_rev is not None:
            object.__setattr__(self, "counts_per_rev", positive_int("counts_per_rev", self.counts_per_rev))
        one_of("velocity", self.velocity, ("measured", "difference"))
        if self.velocity_filter_bandwidth is not None:
            if self.velocity != "difference":
                raise ValueError("velocity_filter_bandwidth applies only to velocity='difference' "
                                 "(a measured velocity is not filtered)")
            object.__setattr__(self, "velocity_filter_bandwidth",
                               positive_float("velocity_filter_bandwidth", self.velocity_filter_bandwidth))
        if self.velocity == "difference" and np.any(np.asarray(self.velocity_noise_std, dtype=float) != 0):
            raise ValueError("velocity_noise_std applies only to velocity='measured': a differenced "
                             "velocity's noise comes from the angles")

    @property
    def ideal(self) -> bool:
        """Whether this sensor measures the state exactly (every option at its default)."""
        return (self.counts_per_rev is None and self.velocity == "measured"
                and not np.any(np.asarray(self.angle_noise_std, dtype=float))
                and not np.any(np.asarray(self.velocity_noise_std, dtype=float)))

    def stream(self, *, n_joints: int, Ts: float, seed: int) -> SensorStream:
        """The sensor of one run: call :meth:`SensorStream.measure` once per sample, in order."""
        return SensorStream(self, n_joints=n_joints, Ts=Ts, seed=seed)

    def describe(self) -> dict[str, object]:
        """Plain values for results and reports."""
        return {
            "angle_noise_std": np.asarray(self.angle_noise_std, dtype=float).tolist(),
            "counts_per_rev": self.counts_per_rev,
            "velocity": self.velocity,
            "velocity_noise_std": np.asarray(self.velocity_noise_std, dtype=float).tolist(),
            "velocity_filter_bandwidth": self.velocity_filter_bandwidth,
        }


class SensorStream:
    """One run's sensor: its noise draws and the velocity filter's memory."""

    def __init__(self, sensor: Sensor, *, n_joints: int, Ts: float, seed: int) -> None:
        n = self.n = positive_int("n_joints", n_joints)
        self.Ts = positive_float("Ts", Ts)
        seed = seed_value("seed", seed)
        self.sensor = sensor
        self.angle_sd = _per_joint("angle_noise_std", sensor.angle_noise_std, n, nonneg=True)
        self.velocity_sd = _per_joint("velocity_noise_std", sensor.velocity_noise_std, n, nonneg=True)
        # The third child: the disturbance's torque and measurement streams are the first two.
        ss = np.random.SeedSequence(seed).spawn(3)[2]
        self._rng = np.random.default_rng(ss) if (self.angle_sd.any() or self.velocity_sd.any()) else None
        bw = sensor.velocity_filter_bandwidth
        self._a = 0.0 if bw is None else math.exp(-bw * self.Ts)
        self._q_prev: np.ndarray | None = None
        self._v = np.zeros(n)

    def measure(self, x: np.ndarray) -> np.ndarray:
        """The measured state [q_m, qd_m], shape (2n,), of the state ``x`` at the next sample."""
        n, s = self.n, self.sensor
        q = x[:n]
        qd = x[n:]
        if self._rng is not None:
            # One draw of 2n normals per sample, angles then velocities, whatever is switched on.
            z = self._rng.standard_normal(2 * n)
            q = q + self.angle_sd * z[:n]
            qd = qd + self.velocity_sd * z[n:]
        if s.counts_per_rev is not None:
            q = quantize(q, s.counts_per_rev)
        if s.velocity == "difference":
            raw = np.zeros(n) if self._q_prev is None else (q - self._q_prev) / self.Ts
            self._v = raw if self._q_prev is None else self._a * self._v + (1.0 - self._a) * raw
            self._q_prev = q
            qd = self._v
        return np.concatenate([q, qd])
