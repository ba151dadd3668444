"""Stage 1 -- the arm: Lagrangian dynamics M(q) q'' + C(q, q') q' + G(q) = tau + d (paper eq. 1, 57).

The controllers only see an arm through :class:`Arm` (``n_joints``, ``mass_matrix``, ...), so
an n-joint arm (URDF, MuJoCo) can stand in for :class:`TwoLinkArm` later without changing them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from ._validation import (
    finite_float,
    flag,
    one_of,
    overflow,
    positive_float,
    real_array,
    vector,
)

__all__ = ["Arm", "LinkData", "TwoLinkArm", "is_stock_two_link"]


@runtime_checkable
class Arm(Protocol):
    """What the rest of the package needs of a rigid arm with ``n_joints`` joints.

    All angles in rad, velocities in rad/s, torques in N*m (m, m/s and N for a prismatic
    joint).  ``x`` is ``[q, qd]``, shape ``(2n,)``.  Satisfied by :class:`TwoLinkArm` and by
    :class:`ditsmc.arms.RigidBodyArm` (``ditsmc.load_arm``, ``ditsmc.robots.load``).

    Attributes
    ----------
    n_joints : int
    joint_names : tuple of str, length n
    torque_limits : ndarray, shape (n,), or None
        Symmetric actuator limits |tau_i| <= limit_i in N*m (``inf`` for a joint without one);
        None when the arm has none.
    position_limits : ndarray, shape (n, 2), or None
        ``[lower, upper]`` per joint (``±inf`` where unlimited); None when the arm has none.
    damping, friction, armature : ndarray, shape (n,)
        Viscous damping (N*m*s/rad), dry friction (N*m) and rotor inertia (kg*m^2) that
        ``forward_dynamics`` includes (armature also ``mass_matrix``); zeros when there are none.
    """

    n_joints: int
    joint_names: tuple[str, ...]
    torque_limits: np.ndarray | None
    position_limits: np.ndarray | None
    damping: np.ndarray
    friction: np.ndarray
    armature: np.ndarray

    def mass_matrix(self, q: np.ndarray) -> np.ndarray: ...  # (n, n)

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...  # (n, n)

    def gravity(self, q: np.ndarray) -> np.ndarray: ...  # (n,)

    def forward_dynamics(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray: ...  # (2n,)

    def dynamics_jacobian(
        self, x: np.ndarray, tau: np.ndarray, *, include_gravity: bool = True
    ) -> tuple[np.ndarray, np.ndarray]: ...  # (2n, 2n), (2n, n)


@dataclass(frozen=True)
class LinkData:
    """Physical data of the planar two-link arm (defaults: the arm that has exactly the paper's
    lumped parameters, with the 2 in M11 -- see the analysis note).

    Parameters
    ----------
    m1, m2 : float
        Link masses in kg (> 0).
    l1 : float
        Length of link 1 in m, joint 1 to joint 2 (> 0).
    lc1, lc2 : float
        Distance from each link's joint to its centre of mass, in m (>= 0).
    I1, I2 : float
        Inertia of each link about its centre of mass, axis normal to the plane, kg*m^2 (>= 0).
    g : float
        Gravity in m/s^2 (> 0), along -y; angles are measured from the horizontal x axis.
    """

    m1: float = 10.0
    l1: float = 1.0
    lc1: float = 0.5
    I1: float = 0.83
    m2: float = 10.0
    lc2: float = 0.875
    I2: float = 1.32375
    g: float = 9.8

    def __post_init__(self) -> None:
        for f in fields(self):
            value = positive_float(f.name, getattr(self, f.name), allow_zero=f.name in ("lc1", "lc2", "I1", "I2"))
            object.__setattr__(self, f.name, value)


@dataclass(frozen=True)
class TwoLinkArm:
    r"""Planar two-link arm with the lumped parameters of the paper (eq. 57-60).

    .. math::

        M(q) = \begin{bmatrix} v + q_{01} + 2 q_{02}\cos q_2 & q_{01} + q_{02}\cos q_2 \\
                               q_{01} + q_{02}\cos q_2 & q_{01}\end{bmatrix},\quad
        C(q,\dot q) = q_{02}\sin q_2 \begin{bmatrix} -\dot q_2 & -(\dot q_1+\dot q_2) \\
                                                    \dot q_1 & 0\end{bmatrix},

        G(q) = g\,[\,g_1\cos q_1 + g_2\cos(q_1+q_2),\; g_2\cos(q_1+q_2)\,]^T .

    Parameters
    ----------
    v, q01, q02 : float
        Lumped inertia parameters in kg*m^2 (paper §4.2: 13.33, 8.98, 8.75).
    g : float
        Gravitational acceleration in m/s^2 (9.8).
    g1, g2 : float
        Gravity moment coefficients in kg*m (eq. 60 prints 15 and 8.75).
    l1 : float
        Length of link 1 in m; used only by :meth:`with_payload` (1.0 m for the arm of
        :meth:`from_links` that matches the paper).
    m11 : {"consistent", "printed"}
        ``"consistent"`` (default) uses ``M11 = v + q01 + 2 q02 cos q2``, the only form for which
        ``dM/dt - 2C`` is skew-symmetric with the printed C (eq. 59).  ``"printed"`` uses eq. 58
        as printed, ``v + q01 + q02 cos q2`` -- a typo: with the paper's values that M is not
        even positive definite for |q2| < 0.576 rad (det M < 0 at q2 = 0), and Mdot - 2C is not
        skew-symmetric.  Available to show this, not to simulate with.

    Numbers are stored as Python floats (a numeric string or NumPy scalar is converted).

    Raises
    ------
    ValueError
        Naming the parameter, if one is not a finite real number, ``v``, ``q01`` or ``l1`` is
        not > 0, ``m11`` is not one of the two forms, or (for ``"consistent"``)
        ``v q01 <= q02^2``, so that M(q) is not positive definite for every q2.
    """

    v: float = 13.33
    q01: float = 8.98
    q02: float = 8.75
    g: float = 9.8
    g1: float = 15.0
    g2: float = 8.75
    l1: float = 1.0
    m11: Literal["consistent", "printed"] = "consistent"
    n_joints: int = field(default=2, init=False)

    def __post_init__(self) -> None:
        # Store the converted floats (frozen: object.__setattr__), so a numeric string or a
        # NumPy scalar gives the same arm as the float it stands for.
        for name in ("v", "q01", "l1"):
            object.__setattr__(self, name, positive_float(name, getattr(self, name)))
        for name in ("q02", "g", "g1", "g2"):
            object.__setattr__(self, name, finite_float(name, getattr(self, name)))
        one_of("m11", self.m11, ("consistent", "printed"))
        if self.m11 == "printed":
            return  # indefinite near q2 = 0 for the paper's values: kept only to show that
        # det M = v q01 - q02^2 cos^2 q2 > 0 and M22 = q01 > 0 for every q2 iff v q01 > q02^2.
        if self.v * self.q01 - self.q02**2 <= 0:
            raise ValueError(
                f"v={self.v}, q01={self.q01}, q02={self.q02} give a mass matrix that is not "
                "positive definite for every q2"
            )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_links(cls, **links: float) -> TwoLinkArm:
        """Build the lumped parameters from physical link data.

        Parameters
        ----------
        **links : float
            Fields of :class:`LinkData` (``m1, l1, lc1, I1, m2, lc2, I2, g``); the defaults
            are the physical arm whose lumped parameters are exactly the paper's.

        Returns
        -------
        TwoLinkArm
            With ``v = m1 lc1^2 + I1 + m2 l1^2``, ``q01 = m2 lc2^2 + I2``, ``q02 = m2 l1 lc2``,
            ``g1 = m1 lc1 + m2 l1``, ``g2 = m2 lc2``.  The defaults give exactly the paper's
            v = 13.33, q01 = 8.98, q02 = 8.75, g1 = 15, g2 = 8.75.
        """
        k = LinkData(**links)
        return cls(
            v=k.m1 * k.lc1**2 + k.I1 + k.m2 * k.l1**2,
            q01=k.m2 * k.lc2**2 + k.I2,
            q02=k.m2 * k.l1 * k.lc2,
            g=k.g,
            g1=k.m1 * k.lc1 + k.m2 * k.l1,
            g2=k.m2 * k.lc2,
            l1=k.l1,
        )

    def with_payload(self, mass: float, *, distance: float = 0.875) -> TwoLinkArm:
        """Return this arm with a point mass added on link 2.

        Parameters
        ----------
        mass : float
            Payload in kg (>= 0).
        distance : float
            Its distance from joint 2 along link 2, in m.

        Returns
        -------
        TwoLinkArm
            ``v += m l1^2``, ``q01 += m r^2``, ``q02 += m l1 r``, ``g1 += m l1``, ``g2 += m r``.
        """
        m = positive_float("mass", mass, allow_zero=True)
        r = finite_float("distance", distance)
        try:
            return replace(
                self,
                v=self.v + m * self.l1**2,
                q01=self.q01 + m * r**2,
                q02=self.q02 + m * self.l1 * r,
                g1=self.g1 + m * self.l1,
                g2=self.g2 + m * r,
            )
        except ArithmeticError:  # v q01 - q02^2 overflows before the arm can check it
            raise ValueError(f"mass={m:g} kg at distance={r:g} m overflows the arm's inertia parameters") from None

    # ------------------------------------------------------------------ Arm data
    @property
    def joint_names(self) -> tuple[str, ...]:
        """``("j1", "j2")``, as in :func:`ditsmc.mjcf.two_link_mjcf` and ``robots.load("paper")``."""
        return ("j1", "j2")

    @property
    def torque_limits(self) -> None:
        """None: the paper's arm has no actuator limits."""
        return None

    @property
    def position_limits(self) -> None:
        """None: the paper's joints are unlimited."""
        return None

    @property
    def damping(self) -> np.ndarray:
        """Zeros: eq. 57 has no joint damping."""
        return np.zeros(2)

    @property
    def friction(self) -> np.ndarray:
        """Zeros: eq. 57 has no joint friction."""
        return np.zeros(2)

    @property
    def armature(self) -> np.ndarray:
        """Zeros: no rotor inertia beyond the lumped parameters."""
        return np.zeros(2)

    # ------------------------------------------------------------------ dynamics
    @property
    def k11(self) -> float:
        """Coefficient of ``q02 cos q2`` in M11: 2.0 for ``m11="consistent"``, 1.0 for ``"printed"``."""
        return 2.0 if self.m11 == "consistent" else 1.0

    @property
    def _k11(self) -> float:
        """Alias of :attr:`k11`, kept for modules that still use the private name."""
        return self.k11

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix M(q) (eq. 58, with the 2 in M11 unless ``m11="printed"``).

        Parameters
        ----------
        q : array_like, shape (2,) or (..., 2)
            Joint angles in rad; a stack of configurations gives a stack of matrices.

        Returns
        -------
        ndarray, shape (2, 2) or (..., 2, 2)
            Symmetric positive definite, kg*m^2.
        """
        if not (type(q) is np.ndarray and q.dtype == np.float64):  # the controllers' hot path is
            q = real_array("q", q)
        if q.ndim < 1 or q.shape[-1] != 2:
            raise ValueError(f"q must have shape (2,) or (..., 2), got shape {q.shape}")
        # one configuration (the controllers, per step) is checked faster as Python floats
        if not (all(map(math.isfinite, q.tolist())) if q.ndim == 1 else np.isfinite(q).all()):
            raise ValueError(f"q must be finite, got {q}")
        c2 = np.cos(q[..., 1])
        m12 = self.q01 + self.q02 * c2
        out = np.empty(q.shape[:-1] + (2, 2))
        out[..., 0, 0] = self.v + self.q01 + self._k11 * self.q02 * c2
        out[..., 0, 1] = m12
        out[..., 1, 0] = m12
        out[..., 1, 1] = self.q01
        return out

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis and centrifugal matrix C(q, qd) as printed in eq. 59.

        Parameters
        ----------
        q, qd : array_like, shape (2,)
            Joint angles (rad) and velocities (rad/s).

        Returns
        -------
        ndarray, shape (2, 2)
            In kg*m^2/s; ``C @ qd`` is the velocity torque in N*m.
        """
        q, qd = vector("q", q, 2), vector("qd", qd, 2)
        h = self.q02 * np.sin(q[1])
        return np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque G(q) (eq. 60), shape (2,), in N*m; ``q`` of shape (2,) in rad."""
        q = vector("q", q, 2)
        c12 = np.cos(q[0] + q[1])
        return self.g * np.array([self.g1 * np.cos(q[0]) + self.g2 * c12, self.g2 * c12])

    def energy(self, x: np.ndarray) -> float:
        """Kinetic plus potential energy in J of state ``x = [q, qd]`` (for the energy test)."""
        x = vector("x", x, 4)
        q, qd = x[:2], x[2:]
        potential = self.g * (self.g1 * np.sin(q[0]) + self.g2 * np.sin(q[0] + q[1]))
        return float(0.5 * qd @ self.mass_matrix(q) @ qd + potential)

    def forward_dynamics(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """State derivative of eq. 1: ``[qd, M^-1 (tau - C qd - G)]``.

        Parameters
        ----------
        x : array_like, shape (4,)
            ``[q1, q2, qd1, qd2]`` in rad and rad/s.
        tau : array_like, shape (2,)
            Joint torques in N*m (control plus disturbance).

        Returns
        -------
        ndarray, shape (4,)
            ``[qd1, qd2, qdd1, qdd2]`` in rad/s and rad/s^2.

        Raises
        ------
        ValueError
            Naming ``x`` or ``tau``: not a finite real array of its shape, or so large that the
            derivative overflows (:class:`~ditsmc._validation.NonFiniteResult`, which the plant
            integrator reports as a diverged run).
        """
        x, tau = vector("x", x, 4), vector("tau", tau, 2)
        q, qd = x[:2], x[2:]
        with np.errstate(over="ignore", invalid="ignore"):
            rhs = tau - self.coriolis_matrix(q, qd) @ qd - self.gravity(q)
            out = np.concatenate([qd, np.linalg.solve(self.mass_matrix(q), rhs)])
        if not np.isfinite(out).all():
            raise overflow("the dynamics", {"x": x, "tau": tau}, "a non-finite state derivative")
        return out

    # ------------------------------------------------------------------ derivatives
    def _mass_matrix_dq2(self, q: np.ndarray) -> np.ndarray:
        s2 = np.sin(q[1])
        return -self.q02 * s2 * np.array([[self._k11, 1.0], [1.0, 0.0]])

    @np.errstate(over="ignore", invalid="ignore")  # an overflow is refused below, not warned
    def dynamics_jacobian(
        self, x: np.ndarray, tau: np.ndarray, *, include_gravity: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        r"""Analytic Jacobians of the state equation (eq. 3-4): :math:`A_l = \partial f/\partial x`,
        :math:`B_l = \partial f/\partial u`.

        Parameters
        ----------
        x : array_like, shape (4,)
            Operating state ``[q, qd]``.
        tau : array_like, shape (2,)
            Operating torque in N*m.
        include_gravity : bool
            The paper's eq. 2 leaves G out of f (its one-step delay estimate absorbs gravity);
            ``False`` linearizes that f, ``True`` the full eq. 1.

        Returns
        -------
        A_l : ndarray, shape (4, 4)
        B_l : ndarray, shape (4, 2)

        Raises
        ------
        ValueError
            Naming ``x``, ``tau`` or ``include_gravity``: not a finite real array of its shape
            (not a bool), or so large that the Jacobian overflows.
        """
        include_gravity = flag("include_gravity", include_gravity)
        x = vector("x", x, 4)
        tau = vector("tau", tau, 2)
        q, qd = x[:2], x[2:]
        minv = np.linalg.inv(self.mass_matrix(q))
        h = self.q02 * np.sin(q[1])
        hc = self.q02 * np.cos(q[1])
        cqd = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
        rhs = tau - cqd - (self.gravity(q) if include_gravity else 0.0)
        # d(C qd)/dq: only q2 enters.
        dcqd_dq = np.zeros((2, 2))
        dcqd_dq[:, 1] = np.array([-hc * (2 * qd[0] * qd[1] + qd[1] ** 2), hc * qd[0] ** 2])
        dcqd_dqd = np.array([[-2 * h * qd[1], -2 * h * (qd[0] + qd[1])], [2 * h * qd[0], 0.0]])
        drhs_dq = -dcqd_dq
        if include_gravity:
            s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
            dg = self.g * np.array(
                [[-self.g1 * s1 - self.g2 * s12, -self.g2 * s12], [-self.g2 * s12, -self.g2 * s12]]
            )
            drhs_dq = drhs_dq - dg
        qdd = minv @ rhs
        dqdd_dq = minv @ drhs_dq
        # d(M^-1 rhs)/dq2 = -M^-1 (dM/dq2) M^-1 rhs + M^-1 d rhs/dq2
        dqdd_dq[:, 1] -= minv @ self._mass_matrix_dq2(q) @ qdd
        A_l = np.zeros((4, 4))
        A_l[:2, 2:] = np.eye(2)
        A_l[2:, :2] = dqdd_dq
        A_l[2:, 2:] = -minv @ dcqd_dqd
        B_l = np.vstack([np.zeros((2, 2)), minv])
        if not (np.isfinite(A_l).all() and np.isfinite(B_l).all()):
            raise overflow("the dynamics' Jacobian", {"x": x, "tau": tau}, "a non-finite A_l or B_l")
        return A_l, B_l


def is_stock_two_link(arm: object) -> bool:
    """A TwoLinkArm (or subclass) whose dynamics are TwoLinkArm's own, so that eq. 57-60 from
    its parameters is exactly what it computes."""
    if not isinstance(arm, TwoLinkArm):
        return False
    return all(getattr(type(arm), name) is getattr(TwoLinkArm, name)
               for name in ("mass_matrix", "coriolis_matrix", "gravity", "forward_dynamics"))
