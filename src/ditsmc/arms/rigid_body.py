"""Stage 1 for any fixed-base arm: rigid-body dynamics M(q) q'' + C(q, q') q' + G(q) = tau (paper
eq. 1) computed by pinocchio (the PyPI package ``pin``).

:class:`RigidBodyArm` satisfies :class:`ditsmc.model.Arm`. It is built from a list of
one-degree-of-freedom joints (:class:`JointData`) by the file readers in ``ditsmc.arms.loader``;
every joint is revolute or prismatic with a position of one number (URDF ``continuous`` joints are
rebuilt as revolute joints without limits, not as pinocchio's cos/sin pair), so ``q`` has
``n_joints`` entries like ``qd``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from .._validation import vector

__all__ = ["ArmTree", "JointData", "RigidBodyArm"]

_UNIT = {(1.0, 0.0, 0.0): "X", (0.0, 1.0, 0.0): "Y", (0.0, 0.0, 1.0): "Z"}


@dataclass(frozen=True)
class JointData:
    """One joint of the tree and the rigid body it carries, as the readers hand it over.

    ``placement`` is the joint frame in its parent joint's frame (or the base frame) at q = 0,
    a 4x4 homogeneous matrix; ``axis`` is a unit vector in the joint frame; ``mass`` (kg),
    ``com`` (m, joint frame) and ``inertia`` (3x3 about the centre of mass, joint-frame axes,
    kg*m^2) are the body's, fixed bodies welded to it included. ``link`` names that body in the
    file, for error messages.
    """

    name: str
    link: str
    parent: int  # index into the joint list, -1 for the base
    type: Literal["revolute", "prismatic"]
    axis: np.ndarray
    placement: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    lower: float = -np.inf
    upper: float = np.inf
    effort: float = np.inf
    damping: float = 0.0
    friction: float = 0.0
    armature: float = 0.0


@dataclass(frozen=True)
class ArmTree:
    """The kinematic tree pinocchio computes with, as plain arrays (for a compiled engine).

    Attributes
    ----------
    parents : ndarray of int, shape (n,)
        Parent joint of each joint, -1 for the base; parents come first.
    joint_types : tuple of str
        ``"revolute"`` or ``"prismatic"``.
    axes : ndarray, shape (n, 3)
        Unit joint axes in each joint's frame.
    placements : ndarray, shape (n, 4, 4)
        Each joint frame in its parent's frame at q = 0.
    masses : ndarray, shape (n,)
        kg.
    coms : ndarray, shape (n, 3)
        Centres of mass in the joint frames, m.
    inertias : ndarray, shape (n, 3, 3)
        About the centres of mass, kg*m^2.
    armature, damping, friction : ndarray, shape (n,)
    gravity : ndarray, shape (3,)
        In the base frame, m/s^2.
    """

    parents: np.ndarray
    joint_types: tuple[str, ...]
    axes: np.ndarray
    placements: np.ndarray
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    armature: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    gravity: np.ndarray

    def spatial_inertias(self) -> np.ndarray:
        """6x6 spatial inertias about each joint frame's origin, ``[[I_o, m c^], [m c^T, m 1]]``
        in (angular, linear) order, shape (n, 6, 6)."""
        out = np.zeros((len(self.masses), 6, 6))
        for i, (m, c, ic) in enumerate(zip(self.masses, self.coms, self.inertias)):
            cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
            out[i, :3, :3] = ic + m * cx @ cx.T
            out[i, :3, 3:] = m * cx
            out[i, 3:, :3] = m * cx.T
            out[i, 3:, 3:] = m * np.eye(3)
        return out


def _joint_model(kind: str, axis: np.ndarray) -> pin.JointModel:
    key = tuple(float(a) for a in axis)
    letter = _UNIT.get(key)
    if kind == "revolute":
        return getattr(pin, f"JointModelR{letter}")() if letter else pin.JointModelRevoluteUnaligned(axis)
    return getattr(pin, f"JointModelP{letter}")() if letter else pin.JointModelPrismaticUnaligned(axis)


def _limits_or_none(arr: np.ndarray) -> np.ndarray | None:
    if np.all(np.isinf(arr)):
        return None
    arr = arr.copy()
    arr.flags.writeable = False
    return arr


def _vec(name: str, value, size: int) -> np.ndarray:
    """``vector(name, value, size)`` with a fast path for a finite float64 array of the right
    shape (the controllers' hot loop): its sum is finite unless an entry is NaN or inf (or the
    sum overflows, which falls back to the full check)."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,) \
            and math.isfinite(value.sum()):
        return value
    return vector(name, value, size)


def _readonly(arr) -> np.ndarray:
    out = np.array(arr, dtype=float)
    out.flags.writeable = False
    return out


class RigidBodyArm:
    """A fixed-base tree of revolute and prismatic joints whose dynamics pinocchio computes.

    Built by :func:`ditsmc.load_arm` (or ``ditsmc.robots.load``); satisfies
    :class:`ditsmc.model.Arm`. Positions in rad or m, velocities in rad/s or m/s, torques in
    N*m or N; ``x = [q, qd]``, shape ``(2n,)``.

    The forward dynamics (eq. 1) include what the file states beyond the rigid bodies:

    .. math::

        (M(q) + \\operatorname{diag}(a))\\,\\ddot q = \\tau - C(q,\\dot q)\\dot q - G(q)
            - \\operatorname{diag}(b)\\,\\dot q - f \\odot \\operatorname{sign}(\\dot q),

    with armature ``a`` (part of :meth:`mass_matrix`), viscous damping ``b`` and dry friction
    ``f`` (:attr:`damping`, :attr:`friction`). The dry friction is the ideal Coulomb law, zero
    at qd = 0 (no stiction); MuJoCo's ``frictionloss`` is a soft constraint instead, so a plant
    with friction differs from this model near qd = 0.

    Not thread-safe (it keeps one pinocchio ``Data`` workspace); ``copy.deepcopy`` or pickle it
    for another thread or process.
    """

    def __init__(self, joints: list[JointData], *, gravity, source: str = "") -> None:
        self._joints = tuple(joints)
        self._gravity = _readonly(gravity)
        self.source = source
        self._build()

    # ------------------------------------------------------------------ construction
    def _build(self) -> None:
        joints = self._joints
        model = pin.Model()
        ids: list[int] = []
        for jd in joints:
            parent = 0 if jd.parent < 0 else ids[jd.parent]
            jid = model.addJoint(parent, _joint_model(jd.type, jd.axis), pin.SE3(jd.placement), jd.name)
            model.appendBodyToJoint(jid, pin.Inertia(jd.mass, jd.com, jd.inertia), pin.SE3.Identity())
            ids.append(jid)
        n = len(joints)
        model.armature = np.array([jd.armature for jd in joints], dtype=float)
        model.damping = np.array([jd.damping for jd in joints], dtype=float)
        model.friction = np.array([jd.friction for jd in joints], dtype=float)
        model.effortLimit = np.array([jd.effort for jd in joints], dtype=float)
        model.lowerPositionLimit = np.array([jd.lower for jd in joints], dtype=float)
        model.upperPositionLimit = np.array([jd.upper for jd in joints], dtype=float)
        model.gravity = pin.Motion(np.asarray(self._gravity, dtype=float), np.zeros(3))
        assert model.nq == model.nv == n
        model0 = model.copy()
        model0.gravity = pin.Motion.Zero()
        self._model, self._data = model, model.createData()
        self._model0, self._data0 = model0, model0.createData()
        self.n_joints = n
        self.joint_names = tuple(jd.name for jd in joints)
        self.link_names = tuple(jd.link for jd in joints)
        self._damping = _readonly([jd.damping for jd in joints])
        self._friction = _readonly([jd.friction for jd in joints])
        self._armature = _readonly([jd.armature for jd in joints])
        self._has_damping = bool(np.any(self._damping))
        self._has_friction = bool(np.any(self._friction))
        self._lower = np.tril_indices(n, -1)
        self._torque_limits = _limits_or_none(np.array([jd.effort for jd in joints], dtype=float))
        pos = np.array([[jd.lower, jd.upper] for jd in joints], dtype=float)
        self._position_limits = _limits_or_none(pos)

    def __getstate__(self) -> dict:
        return {"joints": self._joints, "gravity": self._gravity, "source": self.source}

    def __setstate__(self, state: dict) -> None:
        self._joints = state["joints"]
        self._gravity = state["gravity"]
        self.source = state["source"]
        self._build()

    def __repr__(self) -> str:
        where = f" from {self.source!r}" if self.source else ""
        return f"RigidBodyArm({self.n_joints} joints {list(self.joint_names)}{where})"

    # ------------------------------------------------------------------ data
    @property
    def torque_limits(self) -> np.ndarray | None:
        """Symmetric actuator limits |tau_i| <= limit_i, shape (n,), N*m (N for prismatic);
        ``inf`` where one joint has none; None when no joint has one."""
        return self._torque_limits

    @property
    def position_limits(self) -> np.ndarray | None:
        """``[[lower, upper], ...]``, shape (n, 2), rad or m; ``±inf`` for an unlimited joint;
        None when no joint is limited."""
        return self._position_limits

    @property
    def damping(self) -> np.ndarray:
        """Viscous joint damping, shape (n,), N*m*s/rad."""
        return self._damping

    @property
    def friction(self) -> np.ndarray:
        """Dry (Coulomb) joint friction, shape (n,), N*m."""
        return self._friction

    @property
    def armature(self) -> np.ndarray:
        """Rotor inertia added to M's diagonal, shape (n,), kg*m^2."""
        return self._armature

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravity in the base frame, shape (3,), m/s^2."""
        return self._gravity

    @property
    def pinocchio_model(self) -> pin.Model:
        """A copy of the pinocchio model (gravity, armature, damping, limits set)."""
        return self._model.copy()

    def tree(self) -> ArmTree:
        """The tree as plain arrays (see :class:`ArmTree`)."""
        js = self._joints
        return ArmTree(
            parents=np.array([j.parent for j in js], dtype=np.int64),
            joint_types=tuple(j.type for j in js),
            axes=np.array([j.axis for j in js], dtype=float),
            placements=np.array([j.placement for j in js], dtype=float),
            masses=np.array([j.mass for j in js], dtype=float),
            coms=np.array([j.com for j in js], dtype=float),
            inertias=np.array([j.inertia for j in js], dtype=float),
            armature=np.array(self._armature), damping=np.array(self._damping),
            friction=np.array(self._friction), gravity=np.array(self._gravity),
        )

    # ------------------------------------------------------------------ dynamics
    def _q(self, q) -> np.ndarray:
        return _vec("q", q, self.n_joints)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix M(q) including armature (pinocchio ``crba``), shape (n, n), or
        (..., n, n) for a stack of configurations (..., n).

        pinocchio 3 fills only the upper triangle, 4 returns the full matrix; mirroring the
        upper triangle is right for both and makes M exactly symmetric.
        """
        q = np.asarray(q, dtype=float)
        if q.ndim > 1:
            flat = q.reshape(-1, q.shape[-1])
            return np.stack([self.mass_matrix(qi) for qi in flat]).reshape(q.shape[:-1] + (self.n_joints,) * 2)
        M = np.array(pin.crba(self._model, self._data, self._q(q)))
        M[self._lower] = M.T[self._lower]
        return M

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis and centrifugal matrix C(q, qd) (pinocchio ``computeCoriolisMatrix``, the
        Christoffel form: dM/dt - 2C is skew-symmetric), shape (n, n)."""
        qd = _vec("qd", qd, self.n_joints)
        return np.array(pin.computeCoriolisMatrix(self._model, self._data, self._q(q), qd))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque G(q), shape (n,), N*m."""
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, self._q(q)))

    def passive_torque(self, qd: np.ndarray) -> np.ndarray:
        """Joint damping and dry friction, ``-b qd - f sign(qd)``, shape (n,), N*m."""
        qd = _vec("qd", qd, self.n_joints)
        return -self._damping * qd - self._friction * np.sign(qd)

    def energy(self, x: np.ndarray) -> float:
        """Kinetic plus potential energy in J (armature included in the kinetic part)."""
        x = vector("x", x, 2 * self.n_joints)
        q, qd = x[: self.n_joints], x[self.n_joints:]
        return float(0.5 * qd @ self.mass_matrix(q) @ qd
                     + pin.computePotentialEnergy(self._model, self._data, q))

    def forward_dynamics(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """State derivative ``[qd, qdd]`` of eq. 1 with damping and friction (pinocchio ``aba``).

        Parameters
        ----------
        x : array_like, shape (2n,)
        tau : array_like, shape (n,)
            Joint torques in N*m (control plus disturbance).

        Returns
        -------
        ndarray, shape (2n,)
        """
        n = self.n_joints
        x = _vec("x", x, 2 * n)
        tau = _vec("tau", tau, n)
        q, qd = x[:n], x[n:]
        if self._has_damping:
            tau = tau - self._damping * qd
        if self._has_friction:
            tau = tau - self._friction * np.sign(qd)
        out = np.empty(2 * n)
        out[:n] = qd
        out[n:] = pin.aba(self._model, self._data, q, qd, tau)
        return out

    def dynamics_jacobian(
        self, x: np.ndarray, tau: np.ndarray, *, include_gravity: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        r"""Jacobians of the state equation (eq. 3-4), :math:`A_l = \partial f/\partial x`,
        :math:`B_l = \partial f/\partial u`, from pinocchio's analytic ``computeABADerivatives``.

        Parameters
        ----------
        x : array_like, shape (2n,)
        tau : array_like, shape (n,)
        include_gravity : bool
            ``False`` linearizes f without G (the paper's eq. 2, whose delay estimate absorbs
            gravity), ``True`` the full eq. 1.

        Returns
        -------
        A_l : ndarray, shape (2n, 2n)
        B_l : ndarray, shape (2n, n)

        Notes
        -----
        The dry-friction term ``-f sign(qd)`` is differentiated as constant (its derivative is
        zero away from qd = 0 and undefined at it); damping contributes ``-M^-1 diag(b)``.
        """
        if not isinstance(include_gravity, bool):
            raise ValueError(f"include_gravity must be a bool, got {include_gravity!r}")
        n = self.n_joints
        x = _vec("x", x, 2 * n)
        tau = _vec("tau", tau, n)
        q, qd = x[:n], x[n:]
        model, data = (self._model, self._data) if include_gravity else (self._model0, self._data0)
        dq, dv, minv = pin.computeABADerivatives(model, data, q, qd, tau + self.passive_torque(qd))
        minv = np.array(minv)
        A_l = np.zeros((2 * n, 2 * n))
        A_l[:n, n:] = np.eye(n)
        A_l[n:, :n] = dq
        A_l[n:, n:] = np.asarray(dv) - minv * self._damping[None, :]
        B_l = np.vstack([np.zeros((n, n)), minv])
        return A_l, B_l
