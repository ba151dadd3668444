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

Where it runs: the Python engine calls :meth:`SensorStream.measure` once per sample; the
compiled engines (:mod:`ditsmc.engine`, both the paper's arm and the n-joint arm, single runs
and batches) take the stream's kernel row (:meth:`SensorStream.kernel_row`) and its noise
drawn chunk by chunk beforehand (:meth:`SensorStream.draw_into`: the same 2n normals per
sample, angles then velocities, in the same order), and apply these equations in
:func:`ditsmc.engine._sensor.sense`, the same arithmetic as :meth:`~SensorStream.measure`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._validation import one_of, positive_float, positive_int, seed_value
from .disturbances import _per_joint, _scaled_normals, spawned_generators

__all__ = ["SENSOR_ROW", "Sensor", "SensorStream", "check_run_sensor", "quantize"]

#: The entries of a run's sensor row for the compiled engines (:meth:`SensorStream.kernel_row`):
#: noise on (0/1), Delta (rad; 0 = no encoder), velocity differenced (0/1), the filter's a.
SENSOR_ROW = ("noisy", "delta", "difference", "a")


def quantize(q: np.ndarray, counts_per_rev: int) -> np.ndarray:
    """Encoder reading of angles ``q`` (rad): the nearest multiple of Delta = 2 pi /
    ``counts_per_rev``, ties upwards, |reading - q| <= Delta / 2."""
    delta = 2.0 * math.pi / counts_per_rev
    return delta * np.floor(np.asarray(q, dtype=float) / delta + 0.5)


def check_run_sensor(sensor: object, disturbance: object, n_joints: int, *, scenario: int | None = None) -> None:
    """Refuse a run's ``sensor`` as :func:`ditsmc.simulate` and :func:`ditsmc.simulate_batch` do:
    not a :class:`Sensor`, a per-joint noise level not of ``n_joints`` (all-zero ones too), or a
    differenced velocity beside the ``disturbance``'s velocity noise (``None``: no disturbance).
    The ValueError names the argument, with ``scenarios[i]`` in front for a batch's ``scenario=i``."""
    where, run = ("", "") if scenario is None else (f"scenarios[{scenario}].", f"scenarios[{scenario}]: ")
    if not isinstance(sensor, Sensor):
        raise ValueError(f"{where}sensor must be a ditsmc.Sensor, got {type(sensor).__name__}")
    try:
        sensor.check_joints(n_joints)
    except ValueError as exc:
        raise ValueError(f"{where}sensor.{exc}") from None
    if sensor.velocity == "difference" and disturbance is not None and np.any(
            np.asarray(disturbance.velocity_noise_std, dtype=float) != 0):
        raise ValueError(f"{run}disturbance.velocity_noise_std does not apply with sensor velocity='difference' "
                         "(the velocity is differenced from the angles); set it to 0")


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

    def check_joints(self, n_joints: int) -> None:
        """Refuse per-joint noise levels whose length is not ``n_joints``, even all-zero ones (an
        ideal sensor is dropped before its streams are built): ValueError naming the field."""
        _per_joint("angle_noise_std", self.angle_noise_std, n_joints, nonneg=True)
        _per_joint("velocity_noise_std", self.velocity_noise_std, n_joints, nonneg=True)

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
        self._next = 0  # the next sample draw_into draws

    @property
    def has_noise(self) -> bool:
        """Whether the sensor draws noise (a normal per angle and velocity each sample)."""
        return self._rng is not None

    def kernel_row(self) -> np.ndarray:
        """The run's sensor for the compiled engines, shape (4,) (:data:`SENSOR_ROW`): noise on
        (1.0 / 0.0), Delta = 2 pi / counts_per_rev in rad (0.0: no encoder), velocity
        differenced (1.0 / 0.0) and the filter's a = exp(-omega_f Ts) (0.0: no filter), each
        computed as :meth:`measure` computes it (the same bits)."""
        s = self.sensor
        delta = 0.0 if s.counts_per_rev is None else 2.0 * math.pi / s.counts_per_rev  # as quantize()
        return np.array([float(self.has_noise), delta, float(s.velocity == "difference"), self._a])

    def draw_into(self, k0: int, out: np.ndarray) -> None:
        """The scaled noise of samples k0 .. k0 + count - 1 into ``out``, shape (count, 2n):
        row k is what :meth:`measure` adds at sample k0 + k, ``[angle_noise_std * z[:n],
        velocity_noise_std * z[n:]]`` from the same 2n normals z (rad, rad/s), the same bits.
        Chunks must be drawn in order, without gaps, and only when :attr:`has_noise`; a stream
        drawn this way is not also :meth:`measure`-d."""
        if self._rng is None:
            raise ValueError("this sensor draws no noise (angle_noise_std and velocity_noise_std are 0)")
        if k0 != self._next:
            raise ValueError(f"chunks must be drawn in order: expected k0={self._next}, got {k0}")
        if out.shape[1:] != (2 * self.n,):
            raise ValueError(f"out must have shape (count, {2 * self.n}), got {out.shape}")
        self._next = k0 + out.shape[0]
        _scaled_normals(self._rng, np.concatenate([self.angle_sd, self.velocity_sd]), out)

    def siblings(self, seeds: Sequence[int]) -> list[SensorStream]:
        """Streams with this one's (validated) settings, one per seed, each drawing exactly what
        ``SensorStream(sensor, n_joints=n, Ts=Ts, seed=seed)`` draws (the third child of
        ``SeedSequence(seed)``, seeded through
        :func:`ditsmc.disturbances.spawned_generators`, about 2 us a run instead of 20).
        ``seeds`` must be valid (:func:`ditsmc._validation.seed_value`)."""
        gens = spawned_generators(seeds, 2) if self._rng is not None else [None] * len(seeds)
        out = []
        for g in gens:
            sib = object.__new__(SensorStream)
            sib.__dict__.update(self.__dict__)
            sib._rng, sib._next, sib._q_prev, sib._v = g, 0, None, np.zeros(self.n)
            out.append(sib)
        return out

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
