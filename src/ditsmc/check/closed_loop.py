"""Part (a): the sampled closed loop's linear part along the reference, its eigenvalues and
their frozen-time growth (see :mod:`ditsmc.check`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import overflow
from ..controllers import ADITSMC
from ..controllers.base import SlidingModeController
from .sampling import _joint_of_mode, _law, _one_or_per_joint, _sort_eigs


def linear_part_gain(controller: SlidingModeController) -> float | np.ndarray:
    """Target gain G of the law's linear part: target = G sigma with the lambda2 terms and the
    switching removed (see the module docstring).

    Returns
    -------
    float or ndarray, shape (n,)
        1 for DSMC (eq. 61) and DITSMC (eq. 17); 1 - lambda1 Ts / zeta for ADITSMC (eq. 19-21:
        J = (Ts/zeta) s = (Ts/zeta) lambda1 sigma without the lambda2 E term).  With per-joint
        lambda1 or zeta, one G_i per joint (target_i = G_i sigma_i: diag(G) in the loop); a float
        when every joint has the same.
    """
    _law(controller)
    if isinstance(controller, ADITSMC):
        return _one_or_per_joint(1.0 - controller.lambda1 * controller.Ts / controller.zeta, controller.n_joints)
    return 1.0


def closed_loop_matrix(
    S: np.ndarray, A_p: np.ndarray, B_p: np.ndarray, A_c: np.ndarray, B_c: np.ndarray, gain: float
) -> np.ndarray:
    """The sampled closed loop in deviations from the reference, z(k+1) = Phi z(k).

    z(k) = [dx(k), dx(k-1), du(k-1)]: the plant's state error, the delay estimate's memory
    x(k-1) and u(k-1) (eq. 16).  The controller's law is u = (S B_c)^-1 [G sigma + S x_r(k+1)
    - S A_c x(k) - S D_hat(k)] (eq. 17/20/61 with the lambda2 terms and switching removed and
    target gain G); the plant is x(k+1) = A_p x(k) + B_p u(k) (its ZOH model, eq. 7).

    Parameters
    ----------
    S : ndarray, shape (n, 2n)
        Sliding-variable matrix (literal [I 0], corrected [c I, I]).
    A_p, B_p : ndarray, shape (..., 2n, 2n) and (..., 2n, n)
        The plant's sampled model; leading axes are broadcast (one matrix per reference point).
    A_c, B_c : ndarray, shape (..., 2n, 2n) and (..., 2n, n)
        The controller's model.
    gain : float or ndarray, shape (n,)
        Target gain G (see :func:`linear_part_gain`; the loop about the 2-cycle uses G_c); per
        joint, target = diag(G) sigma -- the loop is the coupled arm's either way.

    Returns
    -------
    ndarray, shape (..., 5n, 5n)

    Raises
    ------
    NonFiniteResult
        A ValueError naming the largest of the arguments, when Phi is not finite: a gain so large
        (lambda1 Ts/zeta of ADITSMC's G near 1e308, say) that the products overflow.
    """
    S = np.asarray(S, dtype=float)
    A_p, B_p, A_c, B_c = (np.asarray(a, dtype=float) for a in (A_p, B_p, A_c, B_c))
    n, n2 = S.shape
    lead = np.broadcast_shapes(A_p.shape[:-2], B_p.shape[:-2], A_c.shape[:-2], B_c.shape[:-2])
    A_p, A_c = (np.broadcast_to(a, lead + (n2, n2)) for a in (A_p, A_c))
    B_p, B_c = (np.broadcast_to(b, lead + (n2, n)) for b in (B_p, B_c))
    # finite gains may still overflow the products (G = 1 - lambda1 Ts/zeta of 1e308): refused
    # below by a finite check that names the cause, not warned about on the way
    with np.errstate(over="ignore", invalid="ignore"):
        K = np.linalg.inv(S @ B_c)
        SA = S @ A_c
        # target = diag(G) sigma: a per-joint G scales S's rows (a scalar G all of them)
        L_x = K @ (np.asarray(gain, dtype=float)[..., None] * S - SA - S)
        L_p = K @ SA
        top = (A_p + B_p @ L_x, B_p @ L_p)
    if not all(np.isfinite(a).all() for a in (L_x, L_p, *top)):
        raise overflow("the closed loop Phi", {"gain": gain, "S": S, "A_p": A_p, "B_p": B_p, "A_c": A_c, "B_c": B_c},
                       "its entries are not finite")
    phi = np.zeros(lead + (5 * n, 5 * n))
    phi[..., :n2, :n2] = top[0]
    phi[..., :n2, n2 : 2 * n2] = top[1]
    phi[..., :n2, 2 * n2 :] = B_p
    phi[..., n2 : 2 * n2, :n2] = np.eye(n2)
    phi[..., 2 * n2 :, :n2] = L_x
    phi[..., 2 * n2 :, n2 : 2 * n2] = L_p
    phi[..., 2 * n2 :, 2 * n2 :] = np.eye(n)
    return phi



@dataclass(frozen=True)
class LoopReport:
    """Eigenvalues of one linearized closed loop along the reference (part (a)).

    Attributes
    ----------
    name : str
        ``"linear part"`` or ``"2-cycle"``.
    gain : float or ndarray, shape (n,)
        Target gain G used (dimensionless); per joint when the gains are.
    t : ndarray, shape (N,)
        Reference times checked, s.
    spectral_radius : ndarray, shape (N,)
        max |lambda| of the loop at each time.
    critical_radius : ndarray, shape (N,)
        max |lambda| over the modes tested for "on the unit circle": all but the n
        sliding-variable modes in the linear part (those sit at G by design, and a mode at
        G = 1 is the reaching law's business); all modes about the 2-cycle.  A mode outside the
        unit circle counts in ``spectral_radius`` whichever it is.
    eigenvalues_start, eigenvalues_worst : ndarray, shape (5n,), complex
        At t = 0 and at the worst time (largest spectral radius if it exceeds 1 + tol, else the
        largest critical radius).
    sliding_modes_worst : ndarray, shape (n,), complex
        The n eigenvalues nearest G at that time (linear part only; empty otherwise).
    t_worst : float
        s.
    q_worst : ndarray, shape (n,)
        Reference angles there, rad.
    growth : float
        Natural log of the largest amplification exp(sum_k log rho(k)) over any stretch of the
        run (frozen-time estimate, rho the spectral radius; 0 if it never exceeds 1).
    growth_window : tuple of float
        Start and end of that stretch, s.
    first_outside : float or None
        First time the critical radius exceeds 1 + tol, s.
    joint_worst : int
        The joint (0-based) whose channel carries most of the worst mode (the largest |lambda| at
        ``t_worst``): its eigenvector's energy over that joint's entries of z.  The loop is the
        coupled arm's; with per-joint gains this names the joint whose gain is at fault.
    """

    name: str
    gain: float
    t: np.ndarray
    spectral_radius: np.ndarray
    critical_radius: np.ndarray
    eigenvalues_start: np.ndarray
    eigenvalues_worst: np.ndarray
    sliding_modes_worst: np.ndarray
    t_worst: float
    q_worst: np.ndarray
    growth: float
    growth_window: tuple[float, float]
    first_outside: float | None
    joint_worst: int = 0

    @property
    def max_radius(self) -> float:
        """max |lambda| over every mode and time."""
        return float(self.spectral_radius.max())

    @property
    def max_critical(self) -> float:
        """max |lambda| over the modes tested for "on the unit circle" (sliding modes excepted)."""
        return float(self.critical_radius.max())



def _max_window(logs: np.ndarray) -> tuple[float, int, int]:
    """Kadane: the largest sum of a contiguous run of ``logs`` (0 if all <= 0) and its ends."""
    best, best_i, best_j = 0.0, 0, -1
    cur, start = 0.0, 0
    for j, v in enumerate(logs):
        if cur <= 0.0:
            cur, start = v, j
        else:
            cur += v
        if cur > best:
            best, best_i, best_j = cur, start, j
    return best, best_i, best_j


def _growth(radius: np.ndarray, weights: np.ndarray, t: np.ndarray) -> tuple[float, tuple[float, float]]:
    """Largest frozen-time amplification (natural log) over a stretch, and the stretch in s.

    Radii within 1e-9 of 1 (a mode at exactly 1 plus rounding) count as 1."""
    r = np.where(np.abs(radius - 1.0) <= 1e-9, 1.0, np.maximum(radius, 1e-300))
    logs = weights * np.log(r)
    g, i, j = _max_window(logs)
    if j < i:
        return 0.0, (float(t[0]), float(t[0]))
    pos = np.nonzero(logs[i : j + 1] > 0)[0]
    return float(g), (float(t[i + pos[0]]), float(t[i + pos[-1]]))


def _loop_report(name, phi, gain, n, t, qr, weights, tol, *, exempt_sliding) -> LoopReport:
    ev = np.linalg.eigvals(phi)
    radius = np.abs(ev).max(axis=1)
    if exempt_sliding:
        # the n modes nearest the target gains (one G_i per joint, or one G for all)
        G = np.atleast_1d(np.asarray(gain, dtype=float))
        order = np.argsort(np.abs(ev[..., None] - G).min(axis=-1), axis=1)
        sliding = np.take_along_axis(ev, order[:, :n], axis=1)
        rest = np.take_along_axis(ev, order[:, n:], axis=1)
        critical = np.abs(rest).max(axis=1)
    else:
        sliding = np.zeros((len(t), 0), dtype=complex)
        critical = radius
    # the worst point: the largest radius if any mode is outside, else the largest critical one
    j = int(np.argmax(radius)) if radius.max() > 1 + tol else int(np.argmax(critical))
    outside = np.nonzero(radius > 1 + tol)[0]
    growth, window = _growth(radius, weights, t)
    w, v = np.linalg.eig(phi[j])
    joint = _joint_of_mode(v[:, int(np.argmax(np.abs(w)))], n)
    return LoopReport(
        name=name, gain=_one_or_per_joint(gain, n), t=t, spectral_radius=radius, critical_radius=critical,
        eigenvalues_start=_sort_eigs(ev[0]), eigenvalues_worst=_sort_eigs(ev[j]),
        sliding_modes_worst=_sort_eigs(sliding[j]), t_worst=float(t[j]), q_worst=qr[j].copy(),
        growth=growth, growth_window=window,
        first_outside=None if len(outside) == 0 else float(t[outside[0]]),
        joint_worst=joint,
    )
