"""Stage 2 -- the discrete model x(k+1) = A x(k) + B u(k) + D(k), y = C x (paper eq. 2-8).

Jacobian linearization of the arm at an explicit operating point (eq. 3-6), then an exact
zero-order hold by the augmented matrix exponential (eq. 7):

    expm([[A_l, B_l], [0, 0]] * Ts) = [[A, B], [0, I]].

The A_l^-1 (A - I) B formula is avoided on purpose: A_l is singular for this arm.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ._validation import (
    NonFiniteResult,
    angle_vector,
    flag,
    overflow,
    positive_float,
    real_array,
    vector,
)
from .model import Arm

__all__ = ["DiscreteModel", "discretize", "zoh"]


def zoh(A_l: np.ndarray, B_l: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization (paper eq. 7: A = e^{A_l Ts}, B = int_0^Ts e^{A_l t} B_l dt).

    Parameters
    ----------
    A_l : ndarray, shape (..., nx, nx)
    B_l : ndarray, shape (..., nx, nu)
        A stack of systems (leading dimensions) is discretized in one call.
    Ts : float
        Sampling period in s, > 0.

    Returns
    -------
    A : ndarray, shape (..., nx, nx)
    B : ndarray, shape (..., nx, nu)

    Raises
    ------
    ValueError
        Naming ``Ts``, ``A_l`` or ``B_l``: not a finite number > 0, not finite real arrays of
        at least 2 dimensions, shapes that do not match, or so large that the matrix
        exponential overflows (:class:`~ditsmc._validation.NonFiniteResult`).
    """
    Ts = positive_float("Ts", Ts)
    A_l, B_l = (_finite_matrix(name, m) for name, m in (("A_l", A_l), ("B_l", B_l)))
    nx, nu = B_l.shape[-2:]
    if A_l.shape[-2:] != (nx, nx) or A_l.shape[:-2] != B_l.shape[:-2]:
        raise ValueError(f"A_l must have shape (..., {nx}, {nx}) matching B_l {B_l.shape}, got {A_l.shape}")
    from scipy.linalg import (
        expm,  # imported here: scipy.linalg is 0.2 s of `import ditsmc`
    )

    aug = np.zeros(A_l.shape[:-2] + (nx + nu, nx + nu))
    aug[..., :nx, :nx] = A_l
    aug[..., :nx, nx:] = B_l
    with np.errstate(over="ignore", invalid="ignore"):
        phi = expm(aug * Ts)
    if not np.isfinite(phi).all():  # e^{A_l Ts} or its integral beyond the doubles
        raise overflow("the zero-order hold", {"A_l": A_l, "B_l": B_l, "Ts": Ts},
                       "the matrix exponential of [[A_l, B_l], [0, 0]] Ts is not finite")
    return phi[..., :nx, :nx], phi[..., :nx, nx:]


def _finite_matrix(name: str, value: object) -> np.ndarray:
    """``value`` as a finite float array with at least 2 dimensions, else ValueError naming ``name``."""
    arr = real_array(name, value)
    if arr.ndim < 2:
        raise ValueError(f"{name} must have at least 2 dimensions (..., rows, cols), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _double_integrator_zoh(minv: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form ZOH of A_l = [[0, I], [0, 0]], B_l = [[0], [M^-1]]: the exact result of
    :func:`zoh` for that case (tested against it), without a matrix exponential per step."""
    n = minv.shape[0]
    eye = np.eye(n)
    A = np.block([[eye, Ts * eye], [np.zeros((n, n)), eye]])
    B = np.vstack([0.5 * Ts**2 * minv, Ts * minv])
    return A, B


@dataclass(frozen=True)
class DiscreteModel:
    """The sampled linear model of eq. 7 at one operating point.

    Attributes
    ----------
    A : ndarray, shape (2n, 2n)
        State matrix ``e^{A_l Ts}`` of x(k+1) = A x(k) + B u(k) + D(k) (eq. 7).
    B : ndarray, shape (2n, n)
        Input matrix ``int_0^Ts e^{A_l t} B_l dt``; u in N*m.
    C : ndarray, shape (n, 2n)
        The paper's output matrix ``[I 0]`` (y = q, §2.2).
    Ts : float
        Sampling period in s.
    A_l : ndarray, shape (2n, 2n)
        Continuous state Jacobian df/dx at the operating point (eq. 3), blocks
        ``[[0, I], [d qdd/dq, d qdd/dqd]]``: the lower-left in 1/s^2, the lower-right in 1/s.
    B_l : ndarray, shape (2n, n)
        Continuous input Jacobian df/du (eq. 4): ``[0; M(q*)^-1]``, in 1/(kg*m^2)
        (rad/s^2 per N*m).  A and B sample this pair with a zero-order hold over ``Ts``.
    x_op : ndarray, shape (2n,)
        Operating state ``[q*, qd*]``.
    u_op : ndarray, shape (n,)
        Operating torque in N*m.
    arm : Arm
        The arm that was linearized (the controller's model, not necessarily the plant).
    include_gravity : bool
        Whether G(q) was part of f when linearizing.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Ts: float
    A_l: np.ndarray
    B_l: np.ndarray
    x_op: np.ndarray
    u_op: np.ndarray
    arm: Arm = field(repr=False)
    include_gravity: bool = False

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.B.shape[1]

    def at(self, q: np.ndarray) -> "DiscreteModel":
        """Re-linearize at joint angles ``q`` with this model's qd*, u* and Ts (same arm).

        With qd* = 0, u* = 0 and gravity left out (the defaults), A_l is the double integrator
        and only B depends on q, through M(q)^-1; that case takes a closed form equal to the
        matrix exponential (see ``tests/test_discretize.py``) and reuses this model's A and C.
        """
        n = self.n_joints
        if self._closed_form:
            q = vector("q", q, n)
            minv = np.linalg.inv(self.arm.mass_matrix(q))
            _, B = _double_integrator_zoh(minv, self.Ts)
            B_l = np.vstack([np.zeros((n, n)), minv])
            x_op = np.concatenate([q, self.x_op[n:]])
            return replace(self, B=B, B_l=B_l, x_op=x_op)
        return discretize(self.arm, self.Ts, q_op=q, qd_op=self.x_op[n:], u_op=self.u_op,
                          include_gravity=self.include_gravity)

    @property
    def _closed_form(self) -> bool:
        """Whether this operating point is the double-integrator case (qd* = 0, u* = 0, no G)."""
        return not self.include_gravity and not self.x_op[self.n_joints :].any() and not self.u_op.any()


def discretize(
    arm: Arm,
    Ts: float = 0.01,
    *,
    q_op: np.ndarray | None = None,
    qd_op: np.ndarray | None = None,
    u_op: np.ndarray | None = None,
    include_gravity: bool = False,
) -> DiscreteModel:
    """Linearize ``arm`` (eq. 3-6) and sample it with a zero-order hold (eq. 7).

    Parameters
    ----------
    arm : Arm
        The controller's model of the arm.
    Ts : float
        Sampling period in s (Table 1: 0.01).
    q_op : array_like, shape (n,), optional
        Joint angles of the operating point, rad.  Default ``0`` (both links horizontal).
        The paper says only "the desired equilibrium point"; the controllers re-linearize
        along the reference by default (see :mod:`ditsmc.controllers`), so this default
        matters only for ``linearization="fixed"``.
    qd_op : array_like, shape (n,), optional
        Joint velocities of the operating point, rad/s.  Default ``0`` (an equilibrium).
    u_op : array_like, shape (n,), optional
        Operating torque in N*m.  Default ``0``.
    include_gravity : bool
        Keep G(q) in f.  Default ``False``, as eq. 2 prints it: the one-step delay estimate
        (eq. 16) absorbs gravity into D(k).

    Returns
    -------
    DiscreteModel

    Raises
    ------
    ValueError
        Naming the argument: ``arm`` is not an :class:`~ditsmc.model.Arm`, ``Ts`` is not a
        finite number > 0, an operating point has the wrong shape or is not finite (or an
        angle or velocity of it is beyond +-1e5 rad, rad/s: :data:`ditsmc._validation.MAX_ANGLE`),
        or ``include_gravity`` is not a bool.
    """
    if not isinstance(arm, Arm):
        raise ValueError(
            "arm must be an Arm (n_joints, mass_matrix, dynamics_jacobian, ...; e.g. "
            f"ditsmc.TwoLinkArm()), got {type(arm).__name__}"
        )
    n = arm.n_joints
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"arm.n_joints must be a positive integer, got {n!r}")
    n = int(n)
    Ts = positive_float("Ts", Ts)
    include_gravity = flag("include_gravity", include_gravity)
    q = np.zeros(n) if q_op is None else angle_vector("q_op", q_op, n)
    qd = np.zeros(n) if qd_op is None else angle_vector("qd_op", qd_op, n, unit="rad/s")
    u = np.zeros(n) if u_op is None else vector("u_op", u_op, n)
    x = np.concatenate([q, qd])
    try:
        if not include_gravity and not qd.any() and not u.any():  # DiscreteModel._closed_form
            minv = np.linalg.inv(arm.mass_matrix(q))
            A_l = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, 2 * n))]])
            B_l = np.vstack([np.zeros((n, n)), minv])
            A, B = _double_integrator_zoh(minv, Ts)  # Ts**2 raises OverflowError past 1e154
        else:
            A_l, B_l = arm.dynamics_jacobian(x, u, include_gravity=include_gravity)
            A, B = zoh(A_l, B_l, Ts)
    except (NonFiniteResult, OverflowError):  # named here by the operating point or Ts
        raise overflow("the linearization", {"q_op": q, "qd_op": qd, "u_op": u, "Ts": Ts},
                       "the Jacobian or its zero-order hold is not finite") from None
    C = np.hstack([np.eye(n), np.zeros((n, n))])
    return DiscreteModel(
        A=A, B=B, C=C, Ts=Ts, A_l=A_l, B_l=B_l, x_op=x, u_op=u, arm=arm,
        include_gravity=include_gravity,
    )
