"""Argument checks shared by every stage: each error names the argument and what was wrong."""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np


class NonFiniteResult(ValueError):
    """Finite arguments whose result is not finite (the arithmetic overflowed).

    A ValueError like every refusal of bad input; its own class so that a loop which treats
    an overflowing plant as a diverged run (:mod:`ditsmc.plant`) can tell it from a bug.
    """


def overflow(what: str, args: dict[str, Any], detail: str) -> NonFiniteResult:
    """The refusal of finite ``args`` whose result ``what`` is not finite, naming the argument
    that holds the largest entry (the likeliest cause): "``name = value`` makes ``what``
    overflow (``detail``)"."""
    def size(kv: tuple[str, Any]) -> float:
        return float(np.max(np.abs(np.asarray(kv[1], dtype=float)), initial=0.0))

    name, value = max(args.items(), key=size)
    arr = np.asarray(value)
    # one line: a few entries as they are, a larger array by its shape and largest entry
    shown = (" ".join(str(value).split()) if arr.size <= 4 else
             f"<array of shape {arr.shape}, largest |entry| {size((name, value)):.3g}>")
    return NonFiniteResult(f"{name} = {shown} makes {what} overflow ({detail})")


def real_number(name: str, value: Any, *, strings: bool = True) -> float:
    """``value`` as a float; bools, complex numbers and non-numbers refused, naming ``name``.

    A numeric string ("0.01") is read as the number it spells (documented on TwoLinkArm: the
    parameters of arms, references and disturbances may come from text); ``strings=False``
    refuses it, as simulate's run arguments do (``duration="5"`` is a mistake, not 5 s).
    ``True`` is not 1.0 here, unlike ``float(True)``.
    """
    kind = getattr(getattr(value, "dtype", None), "kind", None)
    if isinstance(value, bool) or kind == "b":
        raise ValueError(f"{name} must be a real number, not a bool (got {value!r})")
    if not strings and (isinstance(value, (str, bytes)) or kind in ("U", "S")):
        raise ValueError(f"{name} must be a real number, not a string (got {value!r})")
    if kind == "c" or isinstance(value, complex):
        raise ValueError(f"{name} must be a real number, got the complex {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None


def positive_float(name: str, value: Any, *, allow_zero: bool = False, strings: bool = True) -> float:
    """Return ``value`` as a finite float > 0 (or >= 0), else raise ValueError naming ``name``.

    Bools and complex numbers are refused (``True`` is not a 1 s sampling period), and with
    ``strings=False`` strings too (see :func:`real_number`).
    """
    out = real_number(name, value, strings=strings)
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    if out < 0 or (out == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {out!r}")
    return out


def finite_float(name: str, value: Any, *, strings: bool = True) -> float:
    """Return ``value`` as a finite float, else raise ValueError naming ``name`` (bools and
    complex numbers refused; strings too with ``strings=False``)."""
    out = real_number(name, value, strings=strings)
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


def flag(name: str, value: Any) -> bool:
    """Return ``value`` as a bool if it is one (``bool`` or ``numpy.bool_``), else raise
    ValueError naming ``name``: ``"no"``, 0 and 1 are not read as truth values."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def positive_int(name: str, value: Any, *, allow_zero: bool = False) -> int:
    """Return ``value`` as an int > 0 (or >= 0), else raise ValueError naming ``name``.

    Only integer types are accepted (``int``, ``numpy.integer``); ``bool``, floats and strings
    are refused rather than truncated or parsed.
    """
    bound = ">= 0" if allow_zero else "> 0"
    kind = "non-negative" if allow_zero else "positive"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be a {kind} integer, got {value!r}")
    if value < 0 or (value == 0 and not allow_zero):
        raise ValueError(f"{name} must be a {kind} integer ({bound}), got {value!r}")
    return int(value)


SAMPLE_TOLERANCE = 1e-9
"""How far (relative) a duration may be from a whole number of sampling periods and still count
as that number: the rounding of a decimal duration and Ts (``0.3 / 0.1`` is 2.9999999999999996)
is ~1e-16; a duration typed 1e-9 away from a multiple is a multiple meant.  MuJoCo's timestep
is held to Ts with the same tolerance (:meth:`ditsmc.MujocoPlant.substeps`)."""


def sample_count(name: str, duration: float, Ts: float, *, ts_name: str = "Ts") -> int:
    """The number of samples N of a run of ``duration`` s at ``Ts`` s: ``duration / Ts`` when it
    is a whole number N >= 1 to :data:`SAMPLE_TOLERANCE` (relative), else a ValueError naming
    ``name``, Ts and the two nearest durations that are (a run samples at k Ts, k = 0..N, and
    rounding another duration silently ran a different length).  ``duration`` and ``Ts`` are
    finite floats > 0, checked before."""
    steps = duration / Ts
    if not math.isfinite(steps):  # past 1.8e308 samples: exactly, and a whole number to ~1e-16 at that size
        return round(Fraction(duration) / Fraction(Ts))  # (what memory checks then refuse)
    k = round(steps)
    if k >= 1 and abs(steps - k) <= SAMPLE_TOLERANCE * k:
        return int(k)
    if steps < 1:
        raise ValueError(f"{name}={duration:g} s is shorter than one sample ({ts_name}={Ts:g} s); the shortest "
                         f"run is {Ts:g} s")
    lo = math.floor(steps)
    raise ValueError(f"{name} = {duration:.12g} s is {steps:.12g} samples of {ts_name} = {Ts:g} s, not a whole "
                     f"number; give {lo * Ts:.12g} s ({lo:,} sample{'s' if lo != 1 else ''}) or "
                     f"{(lo + 1) * Ts:.12g} s ({lo + 1:,} samples)")


MAX_SUBSTEPS = 10_000
"""The most RK4 steps per sample accepted.  RK4's truncation error falls as h**4, so at the
paper's Ts = 0.01 s it is below double rounding near 100 steps per sample; past ~10,000 more
steps only add rounding and time (10**9 would take hours for one 0.01 s sample)."""


def substeps_count(name: str, value: Any) -> int:
    """Return ``value`` as an int in 1 .. :data:`MAX_SUBSTEPS`, else raise ValueError naming ``name``."""
    out = positive_int(name, value)
    if out > MAX_SUBSTEPS:
        raise ValueError(f"{name} = {out:,} is more than {MAX_SUBSTEPS:,} RK4 steps per sample: past that "
                         f"RK4's error is below double rounding and more steps only cost time")
    return out


_PLAIN_NUMBERS = {float, int}  # type(True) is bool, not int


def _holds_bool(value: Any) -> bool:
    """Whether a (nested) list or tuple holds a bool, which ``np.asarray`` would turn into 1.0."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind == "b"
    if isinstance(value, (list, tuple)):
        if set(map(type, value)) <= _PLAIN_NUMBERS:  # the common flat case, at C speed
            return False
        return any(_holds_bool(v) for v in value)
    return False


def real_array(name: str, value: Any) -> np.ndarray:
    """Return ``value`` as a float64 array of real numbers (any shape), else raise ValueError
    naming ``name``.

    Integer and float arrays (and lists of them) are accepted; bools, complex numbers, strings
    and other objects are refused rather than converted (``np.asarray(..., dtype=float)``
    reads True as 1.0 and "1.5" as 1.5).  Finiteness is not checked here.
    """
    arr = None
    if isinstance(value, np.ndarray):
        arr = value
    elif type(value) in (list, tuple) and set(map(type, value)) <= _PLAIN_NUMBERS:
        return np.array(value, dtype=np.float64)  # the common flat list, quickly (step() takes them)
    elif not isinstance(value, (str, bytes)):
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):  # ragged nesting
            pass
    kind = "U" if isinstance(value, (str, bytes)) else None if arr is None else arr.dtype.kind
    if kind in ("i", "u", "f") and arr is not value and _holds_bool(value):
        kind = "b"  # np.asarray([1.0, True]) is a float array
    if kind not in ("i", "u", "f"):
        what = {"b": "bools", "c": "complex numbers", "U": "strings", "S": "strings"}.get(kind, "non-numbers")
        raise ValueError(f"{name} must be an array of real numbers, got {what}: {value!r}")
    return arr.astype(np.float64, copy=False)


def vector(name: str, value: Any, size: int) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(size,)``.

    Raises
    ------
    ValueError
        Naming ``name`` when an entry is not a real number (bools, complex numbers and strings
        are refused, see :func:`real_array`), the shape is wrong or an entry is NaN or infinite.
    """
    arr = value if type(value) is np.ndarray and value.dtype == np.float64 else real_array(name, value)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {arr.shape}")
    # a short vector is checked faster as Python floats than by np.isfinite (step() runs this)
    if not (all(map(math.isfinite, arr.tolist())) if size <= 16 else np.isfinite(arr).all()):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


MAX_ANGLE = 1e5
"""The largest |angle| (rad) and |angular velocity| (rad/s) an operating point or a reference
may hold, and the largest ``state_bound`` the compiled engines take: their sin/cos keep 1 ulp
below it (:mod:`ditsmc._fastmath`), and an angle of 1e5 rad is still known to 1.5e-11 rad (its
ulp); at 1e16 rad the ulp is 2 rad and the angle says nothing about where the joint is."""


def angle_vector(name: str, value: Any, size: int, *, unit: str = "rad") -> np.ndarray:
    """:func:`vector`, each entry also within +-:data:`MAX_ANGLE` (else a ValueError naming ``name``)."""
    arr = vector(name, value, size)
    if size and np.max(np.abs(arr)) > MAX_ANGLE:
        j = int(np.argmax(np.abs(arr)))
        raise ValueError(f"{name}[{j}] = {arr[j]:g} {unit} is beyond +-{MAX_ANGLE:g} {unit}, where sin and cos "
                         f"of the angles lose accuracy (ditsmc holds angles and angular velocities to that bound)")
    return arr


def initial_state(name: str, value: Any, n: int, state_bound: float) -> np.ndarray:
    """An initial state ``[q, qd]`` of shape ``(2n,)``, finite and within ``state_bound`` (a run
    started outside it would stop at its first step, or overflow), else a ValueError naming
    ``name``."""
    arr = vector(name, value, 2 * n)
    j = int(np.argmax(np.abs(arr)))
    if abs(arr[j]) > state_bound:
        what = f"q{j + 1} = {arr[j]:g} rad" if j < n else f"qd{j - n + 1} = {arr[j]:g} rad/s"
        raise ValueError(f"{name} has {what}, outside state_bound {state_bound:g} (the run would stop as "
                         "diverged at its first step)")
    return arr


def odd_ratio(name: str, value: Any) -> Fraction:
    """Return ``value`` as a Fraction p/q with p, q odd and 0 < p/q < 1.

    Accepts a ``Fraction``, a ``(p, q)`` tuple, a string ``"p/q"`` or a float that is
    (to 1e-12) such a ratio with denominator <= 999.  The real odd root of a negative
    base is defined only for such ratios, which is why the paper (after eq. 12) asks for one.
    """
    if _holds_bool(value):
        raise ValueError(f"{name} must be a ratio of odd integers p/q, not a bool (got {value!r})")
    try:
        if isinstance(value, tuple):
            p, q = value
            frac = Fraction(int(p), int(q))
            if Fraction(p, q) != Fraction(int(p), int(q)):
                raise ValueError
        elif isinstance(value, (Fraction, str, int)):
            frac = Fraction(value)
        else:
            fv = real_number(name, value)
            if not np.isfinite(fv):
                raise ValueError(f"{name} must be a ratio of odd integers p/q in (0, 1), got {fv!r}")
            frac = Fraction(fv).limit_denominator(999)
            if abs(float(frac) - fv) > 1e-12:
                raise ValueError(f"{name}={value!r} is not a ratio of small odd integers")
    except (TypeError, ValueError, ZeroDivisionError, OverflowError) as exc:
        msg = str(exc) if str(exc).startswith(name) else f"{name} must be a ratio of odd integers p/q, got {value!r}"
        raise ValueError(msg) from None
    shown = frac if len(str(frac)) <= 40 else repr(value)  # "1e300" as given, not its 301 digits
    if not 0 < frac < 1:
        raise ValueError(f"{name} must lie in (0, 1), got {shown}")
    if frac.numerator % 2 == 0 or frac.denominator % 2 == 0:
        raise ValueError(f"{name} must be a ratio of odd integers (e.g. 17/19), got {shown}")
    return frac


def one_of(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise ValueError naming ``name``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value


def seed_value(name: str, value: Any) -> int:
    """Return ``value`` as a non-negative int seed (not a bool), else raise ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


def gain(name: str, value: Any, n: int) -> float | np.ndarray:
    """A controller gain: a scalar (returned as a float > 0) or one value per joint (returned as
    a float array of shape ``(n,)``, every entry finite and > 0).

    A scalar stays a Python float, so a scalar-gain controller computes exactly what it did
    before per-joint gains existed.

    Raises
    ------
    ValueError
        Naming ``name``: not a real number or sequence of them, the wrong length (saying the
        number of joints), or an entry that is not finite and > 0.
    """
    if np.ndim(value) == 0:
        return positive_float(name, value)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number or one real number per joint, got {value!r}") from None
    if arr.shape != (n,):
        raise ValueError(
            f"{name} must be a scalar or have one value per joint, shape ({n},); got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be finite and > 0 on every joint, got {arr}")
    arr.setflags(write=False)
    return arr


def plain_gain(value: float | np.ndarray) -> float | list[float]:
    """A gain as a plain value for describe(): the float, or the per-joint list."""
    return value.tolist() if isinstance(value, np.ndarray) else value
