"""Reference trajectories q_r(t), qd_r(t) (paper §4.2 and §4.3).

A reference is any object with ``n_joints`` and ``__call__(t) -> (q_r, qd_r)``, vectorized
over ``t`` (shape ``(N,)`` in, ``(N, n)`` out).  The simulator samples it at k Ts; the
controllers get x_r(k) and x_r(k+1) from those samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from ._validation import (
    MAX_ANGLE,
    finite_float,
    positive_float,
    positive_int,
    real_array,
)

__all__ = [
    "ComplexReference",
    "FunctionReference",
    "PaperReference",
    "Reference",
    "SampledReference",
    "reference_by_name",
]


@runtime_checkable
class Reference(Protocol):
    n_joints: int

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class PaperReference:
    """q1r = sin(w t), q2r = cos(w t), w = 0.008 pi rad/s (§4.2); starts at q = (0, 1).

    Its period is 2 pi / w = 250 s.
    """

    omega: float = 0.008 * np.pi
    name: str = "paper"
    n_joints: int = field(default=2, init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "omega", finite_float("omega", self.omega))

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = _times(t)
        w = self.omega
        sin, cos = np.sin(w * t), np.cos(w * t)  # each once (a long run's sampling is half trig)
        q = np.stack([sin, cos], axis=-1)
        qd = np.stack([w * cos, -w * sin], axis=-1)
        return q, qd


@dataclass(frozen=True)
class ComplexReference:
    """q_ir = 3 sin(0.035 t) + 2 cos(0.087 t) on both joints (§4.3, Figures 11-12).

    q2 sweeps through every angle, so M(q) varies over its whole range.
    """

    a: float = 3.0
    w1: float = 0.035
    b: float = 2.0
    w2: float = 0.087
    name: str = "complex"
    n_joints: int = field(default=2, init=False)

    def __post_init__(self) -> None:
        for name in ("a", "w1", "b", "w2"):
            object.__setattr__(self, name, finite_float(name, getattr(self, name)))

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = _times(t)
        q = self.a * np.sin(self.w1 * t) + self.b * np.cos(self.w2 * t)
        qd = self.a * self.w1 * np.cos(self.w1 * t) - self.b * self.w2 * np.sin(self.w2 * t)
        return np.stack([q, q], axis=-1), np.stack([qd, qd], axis=-1)


@dataclass(frozen=True)
class FunctionReference:
    """A user-given reference: ``fn(t) -> (q_r, qd_r)`` (vectorized), or ``fn(t) -> q_r`` with
    qd_r by central differences of step ``h`` s.

    Parameters
    ----------
    fn : callable
        Maps times (N,) to angles (N, n) in rad [and velocities (N, n) in rad/s].
    n_joints : int
        Number of joints n, > 0.
    h : float
        Finite-difference step in s (> 0) when ``fn`` returns angles only.

    Raises
    ------
    ValueError
        Naming the field, if ``fn`` is not callable, ``n_joints`` is not a positive integer or
        ``h`` is not a finite number > 0; when called, if ``fn`` does not return real arrays of
        shape (N, n).
    """

    fn: Callable[[np.ndarray], object]
    n_joints: int = 2
    h: float = 1e-6
    name: str = "function"

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ValueError(f"fn must be callable (t -> (q_r, qd_r) or t -> q_r), got {self.fn!r}")
        object.__setattr__(self, "n_joints", positive_int("n_joints", self.n_joints))
        object.__setattr__(self, "h", positive_float("h", self.h))

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.atleast_1d(_times(t))
        out = self.fn(t)
        if isinstance(out, tuple):
            if len(out) != 2:
                raise ValueError(f"reference function must return q_r or (q_r, qd_r), got a tuple of {len(out)}")
            q, qd = (_real_array("reference function's " + k, a) for k, a in zip(("q_r", "qd_r"), out))
        else:
            q = _real_array("reference function's q_r", out)
            ahead = _real_array("reference function's q_r", self.fn(t + self.h))
            behind = _real_array("reference function's q_r", self.fn(t - self.h))
            if ahead.shape != q.shape or behind.shape != q.shape:
                raise ValueError(
                    f"reference function must return q_r of one shape, got {q.shape}, "
                    f"{ahead.shape} and {behind.shape} for {t.size} times"
                )
            qd = (ahead - behind) / (2 * self.h)
        shape = (t.size, self.n_joints)
        if q.shape != shape or qd.shape != shape:
            raise ValueError(
                f"reference function must return arrays of shape {shape} for {t.size} times, "
                f"got {q.shape} and {qd.shape}"
            )
        return q, qd


@dataclass(frozen=True)
class SampledReference:
    """A reference given as samples, linearly interpolated.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Strictly increasing times in s.
    q : ndarray, shape (N, n)
        Angles in rad.
    qd : ndarray, shape (N, n), optional
        Velocities in rad/s; default ``np.gradient(q, t)``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None = None
    name: str = "sampled"

    def __post_init__(self) -> None:
        t = _real_array("t", self.t)
        q = _real_array("q", self.q)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
            raise ValueError("t must be a strictly increasing 1-D array of at least 2 times")
        if q.ndim != 2 or q.shape[0] != t.size or q.shape[1] < 1:
            raise ValueError(f"q must have shape ({t.size}, n_joints), got {q.shape}")
        qd = np.gradient(q, t, axis=0) if self.qd is None else _real_array("qd", self.qd)
        if qd.shape != q.shape:
            raise ValueError(f"qd must have the shape of q {q.shape}, got {qd.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(t))):
            raise ValueError("t, q and qd must be finite")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "qd", qd)

    @property
    def n_joints(self) -> int:
        return self.q.shape[1]

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.atleast_1d(_times(t))
        if t.min() < self.t[0] - 1e-9 or t.max() > self.t[-1] + 1e-9:
            raise ValueError(
                f"reference sampled on [{self.t[0]}, {self.t[-1]}] s is asked for t in "
                f"[{t.min()}, {t.max()}] s; give samples up to the run's end plus one period"
            )
        q = np.stack([np.interp(t, self.t, self.q[:, i]) for i in range(self.n_joints)], axis=-1)
        qd = np.stack([np.interp(t, self.t, self.qd[:, i]) for i in range(self.n_joints)], axis=-1)
        return q, qd


def reference_by_name(name: str) -> Reference:
    """``"paper"`` (§4.2) or ``"complex"`` (§4.3)."""
    table = {"paper": PaperReference, "complex": ComplexReference}
    if not isinstance(name, str) or name not in table:
        raise ValueError(f"reference must be one of {sorted(table)}, got {name!r}")
    return table[name]()


def sample(
    reference: Reference, Ts: float, n_steps: int, *, n_joints: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``reference`` at k Ts, k = 0..n_steps (one more than the run, for x_r(k+1)).

    Parameters
    ----------
    reference : Reference
        Callable ``t -> (q_r, qd_r)``, vectorized: times of shape (N,) in, two arrays of
        shape (N, n) out (rad, rad/s).
    Ts : float
        Sampling period in s, > 0.
    n_steps : int
        Number of samples of the run, >= 0.
    n_joints : int, optional
        Joints of the controller the reference is for; when given, q_r and qd_r must have
        shape (n_steps + 1, n_joints).

    Returns
    -------
    t : ndarray, shape (n_steps + 1,)
        Sample times in s.
    xr : ndarray, shape (n_steps + 1, 2n)
        ``[q_r, qd_r]`` at each sample, rad and rad/s.

    Raises
    ------
    ValueError
        If ``reference`` is not callable, does not return a pair of real arrays of shape
        (n_steps + 1, n) -- with n = ``n_joints`` when given -- or is not finite, or passes
        +-1e5 rad or rad/s (:data:`ditsmc._validation.MAX_ANGLE`); or if
        ``Ts``, ``n_steps`` or ``n_joints`` is invalid (each named).
    """
    if not callable(reference):
        hint = (f"; for a reference by name use ditsmc.references.reference_by_name({reference!r})"
                if isinstance(reference, str) else "")
        raise ValueError(
            "reference must be a Reference (callable t -> (q_r, qd_r)), e.g. "
            f"ditsmc.PaperReference(); got {type(reference).__name__} {reference!r}{hint}"
        )
    Ts = positive_float("Ts", Ts)
    n_steps = positive_int("n_steps", n_steps, allow_zero=True)
    if n_joints is not None:
        n_joints = positive_int("n_joints", n_joints)
    t = sample_times(Ts, n_steps)
    with np.errstate(all="ignore"):  # a non-finite sample is refused below, by its time
        out = reference(t)
    if not isinstance(out, (tuple, list)) or len(out) != 2:
        raise ValueError(f"reference must return (q_r, qd_r), got {type(out).__name__}")
    q, qd = (_real_array(f"reference's {k}", a) for k, a in zip(("q", "qd"), out))
    N = n_steps + 1
    if n_joints is not None:
        for k, arr in (("q", q), ("qd", qd)):
            if arr.shape != (N, n_joints):
                raise ValueError(
                    f"reference returns {k} of shape {arr.shape} for a {n_joints}-joint controller; "
                    f"expected ({N}, {n_joints}) for {N} sample times"
                )
    elif q.ndim != 2 or q.shape[0] != N or qd.shape != q.shape:
        raise ValueError(
            f"reference returns q of shape {q.shape} and qd of shape {qd.shape}; expected both "
            f"({N}, n_joints) for {N} sample times"
        )
    xr = np.empty((N, 2 * q.shape[1]))  # not np.hstack: for a long run that took as long as the trig
    xr[:, :q.shape[1]] = q
    xr[:, q.shape[1]:] = qd
    if not np.all(np.isfinite(xr)):
        k = int(np.argmax(~np.all(np.isfinite(xr), axis=1)))
        raise ValueError(f"reference is not finite at t = {t[k]} s (sample {k})")
    big = np.abs(xr) > MAX_ANGLE
    if big.any():
        k, col = divmod(int(np.argmax(big)), xr.shape[1])
        n = xr.shape[1] // 2
        what, unit = ("q", "rad") if col < n else ("qd", "rad/s")
        raise ValueError(f"reference {what}{col % n + 1} = {xr[k, col]:g} {unit} at t = {t[k]:g} s (sample {k}) is "
                         f"beyond +-{MAX_ANGLE:g} {unit}, where sin and cos of the angles lose accuracy "
                         "(ditsmc holds angles and angular velocities to that bound)")
    return t, xr


def sample_times(Ts: float, n_steps: int) -> np.ndarray:
    """The times :func:`sample` samples at, k Ts for k = 0..n_steps (s): ``float(k) * Ts``."""
    return np.arange(n_steps + 1, dtype=np.float64) * Ts  # the integers exactly, as float64 (faster than int64)


def _real_array(name: str, value: object) -> np.ndarray:
    """``value`` as a float array, else a ValueError naming ``name`` (not NumPy's own message;
    bools, complex numbers and strings are refused, not converted)."""
    return real_array(name, value)


def _times(t: object) -> np.ndarray:
    """The times a reference is asked for: a finite real scalar or 1-D array, in s."""
    t = real_array("t", t)
    if t.ndim > 1:
        raise ValueError(f"t must be a time or a 1-D array of times in s, got shape {t.shape}")
    if not np.isfinite(t).all():
        raise ValueError(f"t must be finite, got {t}")
    return t
