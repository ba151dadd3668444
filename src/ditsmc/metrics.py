"""Stage 5 -- metrics of a run (paper eq. 63-66), plus max |e| and RMS per joint."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._validation import positive_float
from .results import SimulationResult

__all__ = ["MIN_SCORED_SAMPLES", "Metrics", "evaluate", "iafv", "mse"]


def _matrix(name: str, a: np.ndarray) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 1:
        raise ValueError(f"{name} must have shape (T_t, n) with T_t >= 1, got {arr.shape}")
    return arr


def mse(e: np.ndarray) -> float:
    """MSE = 1/(n T_t) sum_i sum_{k=1}^{T_t} |e_i(k)|^2  (eq. 65).

    Parameters
    ----------
    e : ndarray, shape (T_t, n)
        Tracking error, rad.

    Returns
    -------
    float
        rad^2.
    """
    e = _matrix("e", e)
    return float(np.sum(e**2) / e.size)


def iafv(u: np.ndarray) -> float:
    """IAFV = sum_i sum_{k=2}^{T_t} |u_i(k) - u_i(k-1)|  (eq. 66).

    Parameters
    ----------
    u : ndarray, shape (T_t, n)
        Control torque, N*m.

    Returns
    -------
    float
        N*m.
    """
    u = _matrix("u", u)
    return float(np.sum(np.abs(np.diff(u, axis=0))))


MIN_SCORED_SAMPLES = 2
"""Fewer kept samples than this leave MSE and IAFV unscored (NaN): eq. 66 has no term with one
sample, and eq. 65 would score only e(0), which x0 sets before any torque acts -- a run that
diverges at step 1 would otherwise read MSE = 0, perfect tracking."""


@dataclass(frozen=True)
class Metrics:
    """Scores of one run.

    A score that rests on no sample is NaN, never 0: MSE and IAFV of a run that kept fewer
    than :data:`MIN_SCORED_SAMPLES` samples, max |e| and RMS of a diverged run that stopped
    before ``transient``.

    Attributes
    ----------
    mse : float
        Eq. 65 over the samples kept, rad^2 (NaN if fewer than two).
    iafv : float
        Eq. 66 over the samples kept, N*m (NaN if fewer than two).
    max_abs_error : ndarray, shape (n,)
        max_k |e_i(k)| for t >= ``transient``, rad (NaN if no such sample was kept).
    rms_error : ndarray, shape (n,)
        RMS of e_i for t >= ``transient``, rad (NaN likewise).
    transient : float
        s.
    status : {"ok", "diverged"}
        The run's status: a diverged run is scored over the samples it kept, before it stopped.
    n_samples : int
        How many samples were kept and scored (T_t of eq. 65-66).
    """

    mse: float
    iafv: float
    max_abs_error: np.ndarray
    rms_error: np.ndarray
    transient: float
    status: str = "ok"
    n_samples: int = 0

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def as_dict(self) -> dict[str, float | int | str]:
        """``status``, ``n_samples``, then the scores (NaN where nothing was scored)."""
        out: dict[str, float | int | str] = {"status": self.status, "n_samples": self.n_samples,
                                             "mse": self.mse, "iafv": self.iafv}
        for i, (m, r) in enumerate(zip(self.max_abs_error, self.rms_error)):
            out[f"max_abs_e{i + 1}"] = float(m)
            out[f"rms_e{i + 1}"] = float(r)
        return out

    def format(self) -> str:
        """One line for people; a stopped run says so, and "not scored" stands for NaN."""
        def num(v: float, unit: str) -> str:
            return f"{v:.4g} {unit}" if np.isfinite(v) else "not scored"

        def per_joint(a: np.ndarray) -> str:
            return "not scored" if not np.all(np.isfinite(a)) else "(" + ", ".join(f"{v:.4g}" for v in a) + ") rad"

        head = (f"ok, {self.n_samples} samples" if self.ok else
                f"{self.status.upper()}: scored over the {self.n_samples} sample{'' if self.n_samples == 1 else 's'} "
                f"kept before it stopped")
        return (f"{head}; MSE {num(self.mse, 'rad^2')}, IAFV {num(self.iafv, 'N*m')}; after "
                f"{self.transient:g} s: max |e| {per_joint(self.max_abs_error)}, RMS {per_joint(self.rms_error)}")

    __str__ = format


def evaluate(result: SimulationResult, *, transient: float = 20.0) -> Metrics:
    """MSE and IAFV exactly as printed (whole run), and max |e|, RMS per joint after ``transient``.

    A diverged run is scored over the samples it kept, and the :class:`Metrics` say so
    (``status``, ``n_samples``); what it did not keep is NaN, not 0 (see :class:`Metrics`).

    Parameters
    ----------
    result : SimulationResult
    transient : float
        Seconds excluded from the max and RMS (default 20 s, as in the paper's claim
        "|e| <= 0.004 rad" read off its figures after the start-up).

    Raises
    ------
    ValueError
        If a run that did not diverge has no sample after ``transient``, or the result holds
        non-finite values.
    """
    transient = positive_float("transient", transient, allow_zero=True, strings=False)
    n = result.u.shape[1] if result.u.ndim == 2 else 0
    N = len(result.t)
    if N == 0 and result.ok:
        raise ValueError("result has no samples to score")
    e, u = result.e, result.u
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(u))):
        raise ValueError("result holds non-finite values; metrics are defined only for finite runs")
    late = result.t >= transient - 1e-9
    if not late.any() and result.ok:
        raise ValueError(f"transient={transient} s leaves no sample (the run ends at {result.t[-1]:.3f} s)")
    scored = N >= MIN_SCORED_SAMPLES
    el = e[late]
    with np.errstate(invalid="ignore"):  # no late sample: NaN, as documented
        max_e = np.max(np.abs(el), axis=0) if late.any() else np.full(n, np.nan)
        rms_e = np.sqrt(np.mean(el**2, axis=0)) if late.any() else np.full(n, np.nan)
    return Metrics(
        mse=mse(e) if scored else math.nan,
        iafv=iafv(u) if scored else math.nan,
        max_abs_error=max_e,
        rms_error=rms_e,
        transient=transient,
        status=result.status,
        n_samples=N,
    )
