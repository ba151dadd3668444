"""Stage 5 -- metrics of a run (paper eq. 63-66), plus max |e| and RMS per joint."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import positive_float
from .results import SimulationResult

__all__ = ["Metrics", "evaluate", "iafv", "mse"]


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


@dataclass(frozen=True)
class Metrics:
    """Scores of one run.

    Attributes
    ----------
    mse : float
        Eq. 65 over the whole run, rad^2.
    iafv : float
        Eq. 66 over the whole run, N*m.
    max_abs_error : ndarray, shape (n,)
        max_k |e_i(k)| for t >= ``transient``, rad.
    rms_error : ndarray, shape (n,)
        RMS of e_i for t >= ``transient``, rad.
    transient : float
        s.
    status : {"ok", "diverged"}
        The run's status: a diverged run is scored over the samples it kept.
    n_samples : int
        How many samples were scored (T_t of eq. 65-66).
    """

    mse: float
    iafv: float
    max_abs_error: np.ndarray
    rms_error: np.ndarray
    transient: float
    status: str = "ok"
    n_samples: int = 0

    def as_dict(self) -> dict[str, float]:
        out = {"mse": self.mse, "iafv": self.iafv}
        for i, (m, r) in enumerate(zip(self.max_abs_error, self.rms_error)):
            out[f"max_abs_e{i + 1}"] = float(m)
            out[f"rms_e{i + 1}"] = float(r)
        return out


def evaluate(result: SimulationResult, *, transient: float = 20.0) -> Metrics:
    """MSE and IAFV exactly as printed (whole run), and max |e|, RMS per joint after ``transient``.

    Parameters
    ----------
    result : SimulationResult
    transient : float
        Seconds excluded from the max and RMS (default 20 s, as in the paper's claim
        "|e| <= 0.004 rad" read off its figures after the start-up).

    Raises
    ------
    ValueError
        If the run has no sample after ``transient`` or is not finite.
    """
    transient = positive_float("transient", transient, allow_zero=True)
    if len(result.t) == 0:
        raise ValueError(f"result has no samples to score (status {result.status!r}, stopped at step "
                         f"{result.diverged_at}: {result.cause})")
    e, u = result.e, result.u
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(u))):
        raise ValueError("result holds non-finite values; metrics are defined only for finite runs")
    late = result.t >= transient - 1e-9
    if not late.any():
        raise ValueError(f"transient={transient} s leaves no sample (the run ends at {result.t[-1]:.3f} s)")
    el = e[late]
    return Metrics(
        mse=mse(e),
        iafv=iafv(u),
        max_abs_error=np.max(np.abs(el), axis=0),
        rms_error=np.sqrt(np.mean(el**2, axis=0)),
        transient=transient,
        status=result.status,
        n_samples=len(result.t),
    )
