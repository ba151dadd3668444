"""Part (a): the zeros of the sliding variable along the reference."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import overflow
from .sampling import _one_or_per_joint, _sort_eigs


@dataclass(frozen=True)
class ZeroDynamicsReport:
    """Zeros of the sliding variable, S (zI - A_p)^-1 B_p, along the reference (part (a)).

    Attributes
    ----------
    expected : float, ndarray (n,) or None
        Analytic zero for the ZOH double integrator: (1 - c Ts/2)/(1 + c Ts/2) for S = [c I, I]
        (one per joint, (1 - c_i Ts/2)/(1 + c_i Ts/2), for a per-joint c);
        -1 (the sampling zero) for S = [I 0]; None for another S.
    zeros_start, zeros_worst : ndarray, shape (n,), complex
        At t = 0 and where the largest modulus occurs.
    max_modulus : float
    t_worst : float
        s.
    on_or_outside : bool
        Whether a zero reaches |z| >= 1 - tol: then sigma -> 0 does not bring x -> x_r.
    """

    expected: float | None
    zeros_start: np.ndarray
    zeros_worst: np.ndarray
    max_modulus: float
    t_worst: float
    on_or_outside: bool



def sliding_zeros(S: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Invariant zeros of the sliding variable sigma = S x through x(k+1) = A x + B u (eq. 7).

    With S B invertible, sigma = 0 forces u = -(S B)^-1 S A x and x(k+1) = (I - B (S B)^-1 S)
    A x, a map of ker S into itself; its eigenvalues on ker S are the zeros.

    Parameters
    ----------
    S : ndarray, shape (n, 2n)
    A : ndarray, shape (..., 2n, 2n)
    B : ndarray, shape (..., 2n, n)
        A stack of models (leading dimensions) gives a stack of zeros.

    Returns
    -------
    ndarray, shape (..., n), complex
    """
    n = S.shape[0]
    _, _, vt = np.linalg.svd(S)
    Nk = vt[n:].T  # orthonormal basis of ker S, (2n, n)
    # S of finite but huge entries (c = 1e308) overflows S A: refused by name below, not warned
    with np.errstate(over="ignore", invalid="ignore"):
        Z = A - B @ np.linalg.solve(S @ B, S @ A)
    if not np.isfinite(Z).all():
        raise overflow("the zeros of sigma", {"S": S, "A": A, "B": B},
                       "A - B (S B)^-1 S A is not finite")
    return np.linalg.eigvals(Nk.T @ Z @ Nk)


def _zero_report(controller, S, A_p, B_p, t, tol) -> ZeroDynamicsReport:
    """The zeros of sigma (:func:`sliding_zeros`) along the reference, the worst flagged."""
    n, n2 = S.shape
    zeros = sliding_zeros(S, A_p, B_p)
    mod = np.abs(zeros).max(axis=1)
    j = int(np.argmax(mod))
    expected = None
    eye = np.eye(n)
    if controller.formulation == "literal" and np.allclose(S, np.hstack([eye, 0 * eye])):
        expected = -1.0
    elif controller.c is not None and np.allclose(S, np.hstack([controller.c * eye, eye])):
        # per joint with a per-joint c: S = [diag(c), I] decouples sigma_i = c_i e_i + e_dot_i
        ct = np.asarray(controller.c, float) * controller.Ts
        expected = _one_or_per_joint((1 - ct / 2) / (1 + ct / 2), n)
    return ZeroDynamicsReport(
        expected=expected, zeros_start=_sort_eigs(zeros[0]), zeros_worst=_sort_eigs(zeros[j]),
        max_modulus=float(mod[j]), t_worst=float(t[j]), on_or_outside=bool(mod[j] >= 1 - tol),
    )
