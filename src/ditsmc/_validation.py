"""Argument checks shared by every stage: each error names the argument and what was wrong."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np


def positive_float(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (or >= 0), else raise ValueError naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    if out < 0 or (out == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {out!r}")
    return out


def finite_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, else raise ValueError naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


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


def vector(name: str, value: Any, size: int) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(size,)``.

    Raises
    ------
    ValueError
        Naming ``name`` when the shape is wrong or an entry is NaN or infinite.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of {size} real numbers, got {value!r}") from None
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def odd_ratio(name: str, value: Any) -> Fraction:
    """Return ``value`` as a Fraction p/q with p, q odd and 0 < p/q < 1.

    Accepts a ``Fraction``, a ``(p, q)`` tuple, a string ``"p/q"`` or a float that is
    (to 1e-12) such a ratio with denominator <= 999.  The real odd root of a negative
    base is defined only for such ratios, which is why the paper (after eq. 12) asks for one.
    """
    try:
        if isinstance(value, tuple):
            p, q = value
            frac = Fraction(int(p), int(q))
            if Fraction(p, q) != Fraction(int(p), int(q)):
                raise ValueError
        elif isinstance(value, (Fraction, str, int)):
            frac = Fraction(value)
        else:
            fv = float(value)
            frac = Fraction(fv).limit_denominator(999)
            if abs(float(frac) - fv) > 1e-12:
                raise ValueError(f"{name}={value!r} is not a ratio of small odd integers")
    except (TypeError, ValueError, ZeroDivisionError) as exc:
        msg = str(exc) if str(exc).startswith(name) else f"{name} must be a ratio of odd integers p/q, got {value!r}"
        raise ValueError(msg) from None
    if not 0 < frac < 1:
        raise ValueError(f"{name} must lie in (0, 1), got {frac}")
    if frac.numerator % 2 == 0 or frac.denominator % 2 == 0:
        raise ValueError(f"{name} must be a ratio of odd integers (e.g. 17/19), got {frac}")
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
