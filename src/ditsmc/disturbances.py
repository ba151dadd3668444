"""Disturbances: the torque d of eq. 1 and noise on what the controller measures.

Every random draw comes from ``numpy.random.SeedSequence(seed)``: the torque noise and the
measurement noise each get their own child stream, so switching one on does not change the
other's samples, and a run is the same bit for bit wherever it runs.

Parameter mismatch (a payload, a wrong inertia) is not a disturbance object: give
:func:`ditsmc.simulate` a ``plant`` that differs from the controller's model, e.g.
``TwoLinkArm().with_payload(2.0)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.random.bit_generator import ISeedSequence

from ._validation import MAX_ANGLE, positive_float, positive_int, real_array, real_number, seed_value

__all__ = ["Disturbance", "DisturbanceSamples", "DisturbanceStream"]


def _per_joint(name: str, value: object, n: int | None, *, nonneg: bool, angle: str = "") -> np.ndarray:
    """``value`` as a finite float array of shape (n,) (a scalar applies to every joint).

    With ``n=None`` (when the number of joints is not known yet) any scalar or non-empty 1-D
    value passes and is returned as given; the length is checked once ``n`` is known.
    Every failure is a ValueError naming ``name``.
    """
    try:  # bools and complex numbers refused, not read as 1.0 (issue 8 §2)
        if isinstance(value, (list, tuple, np.ndarray)):
            arr = real_array(name, value)
        else:
            arr = np.asarray(real_number(name, value))
    except ValueError:
        raise ValueError(f"{name} must be a real number or one real number per joint, got {value!r}") from None
    if n is None:
        if arr.ndim > 1 or arr.size == 0:
            raise ValueError(f"{name} must be a scalar or have shape (n_joints,), got shape {arr.shape}")
    else:
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        if arr.shape != (n,):
            raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if nonneg and (not np.all(np.isfinite(arr)) or np.any(arr < 0)):
        raise ValueError(f"{name} must be finite and >= 0, got {arr}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    if angle and arr.size and np.max(np.abs(arr)) > MAX_ANGLE:  # noise on a measured angle or velocity
        raise ValueError(f"{name} = {np.max(np.abs(arr)):g} {angle} is beyond {MAX_ANGLE:g} {angle}: the measured "
                         "angles would be where sin and cos lose accuracy (ditsmc holds angles and angular "
                         "velocities to +-1e5)")
    return arr


def _nonneg(name: str, value: object, n: int) -> np.ndarray:
    """``value`` as a finite, non-negative array of shape (n,) (a scalar applies to every joint)."""
    return _per_joint(name, value, n, nonneg=True)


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
        When the load starts, s (>= 0; stored as a float).

    Raises
    ------
    ValueError
        Naming the field, if a value is not a real number (or a non-empty 1-D sequence of
        them), a noise level is negative or NaN, the load is not finite or ``load_time`` is
        not a finite number >= 0.  The per-joint length is checked against ``n_joints`` by
        :meth:`sample` and :meth:`stream`.
    """

    torque_noise_std: float | tuple[float, ...] = 0.0
    position_noise_std: float | tuple[float, ...] = 0.0
    velocity_noise_std: float | tuple[float, ...] = 0.0
    load: float | tuple[float, ...] = 0.0
    load_time: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "load_time", positive_float("load_time", self.load_time, allow_zero=True))
        # vs n_joints: in stream().  The measurement noise is not held to the angle bound (the
        # Sensor's is): a noise that overflows the law is a run that diverged (issue 8 §1, tested)
        for name in ("torque_noise_std", "position_noise_std", "velocity_noise_std"):
            _per_joint(name, getattr(self, name), None, nonneg=True)
        _per_joint("load", self.load, None, nonneg=False)

    def sample(self, *, n_steps: int, n_joints: int, Ts: float, seed: int) -> DisturbanceSamples:
        """Draw the disturbance of one run of ``n_steps`` samples.

        Parameters
        ----------
        n_steps : int
            Number of samples, >= 0.
        n_joints : int
            Number of joints n, > 0; per-joint values must have length n.
        Ts : float
            Sampling period in s, > 0 (for the load's start).
        seed : int
            Entropy for ``numpy.random.SeedSequence``: an int >= 0 (not a bool).

        Returns
        -------
        DisturbanceSamples
            ``d`` of shape (n_steps, n) in N*m, ``noise`` of shape (n_steps, 2n).

        Raises
        ------
        ValueError
            Naming the argument or field that is invalid.
        """
        n_steps = positive_int("n_steps", n_steps, allow_zero=True)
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


_COMPILED_FROM = 1_024  # draws: the break-even of the two ways' per-call and per-draw costs


@njit(nogil=True, cache=True)
def _fill_scaled_normals(gen, sd, out):  # pragma: no cover  (compiled)
    K, n = out.shape
    for k in range(K):
        for j in range(n):
            out[k, j] = gen.standard_normal() * sd[j]


def _scaled_normals(gen: np.random.Generator, sd: np.ndarray, out: np.ndarray) -> None:
    """``gen.standard_normal(out=out); out *= sd``, bit for bit, in compiled code: numba runs
    NumPy's own ziggurat on the generator's PCG64 state (and advances it), 2-3 times faster
    than NumPy's call here (13 against 5 ns per draw measured).  Passing a Generator into
    compiled code costs about 9 us a call (NumPy's call about 1 us), so fewer than
    ``_COMPILED_FROM`` draws, and any ``out`` the compiled loop does not take, go NumPy's way
    (which refuses a non-contiguous one).  ``tests/test_disturbances.py`` holds the two ways
    to each other."""
    if (out.size >= _COMPILED_FROM and out.flags.c_contiguous and out.ndim == 2
            and out.dtype == np.float64 and sd.dtype == np.float64):
        _fill_scaled_normals(gen, sd, out)
    else:
        gen.standard_normal(out=out)
        out *= sd


class DisturbanceStream:
    """Draws one run's disturbance chunk by chunk; the concatenated chunks equal
    :meth:`Disturbance.sample` bit for bit (NumPy's generators fill arrays sequentially)."""

    def __init__(self, dist: Disturbance, *, n_joints: int, Ts: float, seed: int) -> None:
        n = positive_int("n_joints", n_joints)
        Ts = positive_float("Ts", Ts)
        seed = seed_value("seed", seed)  # refuses bool, an int subclass
        torque_ss, meas_ss = np.random.SeedSequence(seed).spawn(2)
        self.n = n
        self.torque_sd = _nonneg("torque_noise_std", dist.torque_noise_std, n)
        self.meas_sd = np.concatenate([
            _nonneg("position_noise_std", dist.position_noise_std, n),
            _nonneg("velocity_noise_std", dist.velocity_noise_std, n),
        ])
        self.load = _per_joint("load", dist.load, n, nonneg=False)
        start = dist.load_time / Ts
        # a load that starts after any run (load_time = 1e300 s; past a float's range for 1e308)
        # starts at sample 2**62, which no run reaches and the compiled kernels hold as an int64
        self.load_start = min(int(np.ceil(start - 1e-9)), 2**62) if math.isfinite(start) else 2**62
        self._torque = np.random.default_rng(torque_ss) if self.torque_sd.any() else None
        self._meas = np.random.default_rng(meas_ss) if self.meas_sd.any() else None
        self._next = 0

    @property
    def has_measurement_noise(self) -> bool:
        return self._meas is not None

    def draw(self, k0: int, count: int) -> DisturbanceSamples:
        """Samples k0 .. k0 + count - 1; chunks must be drawn in order, without gaps."""
        count = positive_int("count", count, allow_zero=True)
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
            _scaled_normals(self._torque, self.torque_sd, d)
        else:
            d[:] = 0.0
        if self.load.any():
            d[max(self.load_start - k0, 0) :] += self.load
        if self._meas is not None:
            if noise is None:
                raise ValueError("noise buffer required: this stream has measurement noise")
            _scaled_normals(self._meas, self.meas_sd, noise)
        elif noise is not None:
            noise[:] = 0.0

    def hand_over(self, k0: int, count: int) -> tuple[np.random.Generator | None, np.random.Generator | None]:
        """The torque and the measurement noise generators (None: that noise is off), for a
        compiled loop that draws samples k0 .. k0 + count - 1 itself, as :meth:`draw_into`
        would: per sample, the torque noise ``standard_normal() * torque_sd[j]`` joint after
        joint plus ``load`` from sample ``load_start`` on (if any), and the measurement noise
        ``standard_normal() * meas_sd[i]`` component after component (the numbers
        ``_fill_scaled_normals`` gives in any chunks).  Those samples count as drawn."""
        if k0 != self._next:
            raise ValueError(f"chunks must be drawn in order: expected k0={self._next}, got {k0}")
        self._next = k0 + positive_int("count", count, allow_zero=True)
        return self._torque, self._meas

    def siblings(self, seeds: Sequence[int]) -> list[DisturbanceStream]:
        """Streams with this one's (validated) settings, one per seed, each drawing exactly what
        ``DisturbanceStream(dist, n_joints=n, Ts=Ts, seed=seed)`` draws: its generators are
        seeded from ``SeedSequence(seed).spawn(2)`` through :func:`spawned_generators`, which
        computes the children's PCG64 states for all seeds at once (NumPy's SeedSequence costs
        about 20 us per run, Python-side).  ``seeds`` must be valid (:func:`seed_value`)."""
        torque = spawned_generators(seeds, 0) if self._torque is not None else [None] * len(seeds)
        meas = spawned_generators(seeds, 1) if self._meas is not None else [None] * len(seeds)
        out = []
        for t, m in zip(torque, meas):
            sib = object.__new__(DisturbanceStream)
            sib.__dict__.update(self.__dict__)
            sib._torque, sib._meas, sib._next = t, m, 0
            out.append(sib)
        return out


# numpy.random.SeedSequence's hash (numpy/random/bit_generator.pyx), for a pool of 4 words
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_MULT_L, _MIX_MULT_R, _XSHIFT, _MASK32 = 0xCA01F9DD, 0x4973F715, 16, 0xFFFFFFFF


class _SpawnedState(ISeedSequence):
    """The 4 uint64 words ``SeedSequence(entropy, spawn_key=(child,)).generate_state(4,
    np.uint64)`` gives, computed beforehand: all that ``PCG64.__init__`` asks of its seed."""

    __slots__ = ("_state", "entropy", "spawn_key")

    def __init__(self, entropy: int, child: int, state: np.ndarray) -> None:
        self.entropy, self.spawn_key, self._state = entropy, (child,), state

    def generate_state(self, n_words: int, dtype=np.uint32) -> np.ndarray:
        if n_words != 4 or np.dtype(dtype) != np.uint64:
            raise ValueError("_SpawnedState holds PCG64's seed only: generate_state(4, np.uint64)")
        return self._state


def spawned_states(seeds: Sequence[int], child: int) -> np.ndarray:
    """``SeedSequence(seed).spawn(child + 1)[child].generate_state(4, np.uint64)`` for every seed
    below 2**64, vectorized over the seeds: shape (R, 4) uint64 (child 0 and 1: the
    disturbance's torque and measurement streams; 2: the sensor's, :mod:`ditsmc.sensors`).

    NumPy's algorithm word for word (``mix_entropy``, ``hashmix``, ``mix``, ``generate_state``):
    a child's entropy is the seed's 32-bit words, padded with zeros to the pool size (4,
    because the child has a spawn key), then the child's index.  ``tests/test_disturbances.py``
    holds it to NumPy's own SeedSequence bit for bit.
    """
    s = np.asarray(seeds, dtype=np.uint64)
    R = s.shape[0]
    u32 = np.uint32
    entropy = [(s & np.uint64(_MASK32)).astype(u32), (s >> np.uint64(32)).astype(u32),
               np.zeros(R, u32), np.zeros(R, u32), np.full(R, child, u32)]
    hc = [_INIT_A]  # the hash constant advances the same way for every seed

    def hashmix(v: np.ndarray) -> np.ndarray:
        v = v ^ u32(hc[0])
        hc[0] = (hc[0] * _MULT_A) & _MASK32
        v = v * u32(hc[0])
        return v ^ (v >> u32(_XSHIFT))

    def mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        r = u32(_MIX_MULT_L) * x - u32(_MIX_MULT_R) * y
        return r ^ (r >> u32(_XSHIFT))

    pool = [hashmix(entropy[i]) for i in range(4)]
    for i_src in range(4):
        for i_dst in range(4):
            if i_src != i_dst:
                pool[i_dst] = mix(pool[i_dst], hashmix(pool[i_src]))
    for i_dst in range(4):  # the fifth entropy word, the child's index
        pool[i_dst] = mix(pool[i_dst], hashmix(entropy[4]))
    words = np.empty((R, 8), dtype=u32)
    hb = _INIT_B
    for i in range(8):
        v = pool[i % 4] ^ u32(hb)
        hb = (hb * _MULT_B) & _MASK32
        v = v * u32(hb)
        words[:, i] = v ^ (v >> u32(_XSHIFT))
    # little-endian word pairs, as generate_state views them
    return words[:, 0::2].astype(np.uint64) | (words[:, 1::2].astype(np.uint64) << np.uint64(32))


def spawned_generators(seeds: Sequence[int], child: int) -> list[np.random.Generator]:
    """``np.random.default_rng(SeedSequence(seed).spawn(child + 1)[child])`` for every seed, the same
    generators (same PCG64 state, same draws) at about 2 us each instead of 20 us."""
    seeds = [int(x) for x in seeds]
    small = [x < 2**64 for x in seeds]
    states = spawned_states([x if ok else 0 for x, ok in zip(seeds, small)], child) if seeds else None
    out = []
    for i, (seed, ok) in enumerate(zip(seeds, small)):
        if ok:
            out.append(np.random.Generator(np.random.PCG64(_SpawnedState(seed, child, states[i]))))
        else:  # beyond 64 bits: NumPy's own path
            out.append(np.random.default_rng(np.random.SeedSequence(seed).spawn(child + 1)[child]))
    return out
