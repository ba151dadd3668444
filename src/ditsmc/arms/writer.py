"""A rigid arm described once in Python, written out as URDF and as MJCF.

The shipped robots (``ditsmc.robots``) and the tests' random chains are generated from a
:class:`ChainSpec`, so the two files of one arm carry the same numbers by construction: every
number is written with ``repr`` (17 significant digits), and orientations go to MJCF as
quaternions computed from the URDF roll-pitch-yaw, so neither parser has to convert Euler angles.

Frames follow URDF: a body's frame is its joint's frame, placed by ``xyz``/``rpy`` in the parent
body's frame (URDF ``<joint><origin>``, MJCF ``<body pos quat>``), and the joint moves about or
along ``axis`` through that frame's origin. The inertia is about the centre of mass, in the body
frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal
from xml.sax.saxutils import quoteattr

import numpy as np

from .._validation import finite_float, positive_float

__all__ = ["Body", "ChainSpec", "JointSpec", "rpy_to_quat", "write_mjcf", "write_urdf"]

JointType = Literal["revolute", "continuous", "prismatic"]


def _triple(name: str, value) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return tuple(float(v) for v in arr)  # type: ignore[return-value]


@dataclass(frozen=True)
class JointSpec:
    """One movable joint.

    Parameters
    ----------
    name : str
    type : {"revolute", "continuous", "prismatic"}
        ``continuous`` is a revolute joint without position limits.
    axis : 3 floats
        In the body frame; normalised when written.
    lower, upper : float or None
        Position limits in rad or m (both or neither; not for ``continuous``).
    effort : float or None
        Torque (N*m) or force (N) limit, symmetric; None: unlimited.
    velocity : float or None
        Velocity limit in rad/s or m/s, written to URDF only (which requires one with a
        ``<limit>``; None writes 0, URDF's "not given").
    damping : float
        Viscous damping, N*m*s/rad (URDF ``<dynamics damping>``, MJCF ``damping``).
    friction : float
        Dry friction, N*m (URDF ``<dynamics friction>``, MJCF ``frictionloss``).
    armature : float
        Rotor inertia added to M's diagonal, kg*m^2 (MJCF only: URDF has no such field, so
        :func:`write_urdf` refuses a non-zero armature).
    """

    name: str
    type: JointType = "revolute"
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    damping: float = 0.0
    friction: float = 0.0
    armature: float = 0.0

    def __post_init__(self) -> None:
        if self.type not in ("revolute", "continuous", "prismatic"):
            raise ValueError(f"joint {self.name!r}: type must be revolute, continuous or prismatic, got {self.type!r}")
        axis = _triple(f"joint {self.name!r} axis", self.axis)
        if np.linalg.norm(axis) < 1e-9:
            raise ValueError(f"joint {self.name!r}: axis must not be zero")
        object.__setattr__(self, "axis", axis)
        if (self.lower is None) != (self.upper is None):
            raise ValueError(f"joint {self.name!r}: give both lower and upper, or neither")
        if self.lower is None and self.type != "continuous":
            raise ValueError(f"joint {self.name!r}: a {self.type} joint needs lower and upper "
                             "(a revolute joint without limits is 'continuous')")
        if self.lower is not None:
            if self.type == "continuous":
                raise ValueError(f"joint {self.name!r}: a continuous joint has no position limits")
            lo = finite_float(f"joint {self.name!r} lower", self.lower)
            hi = finite_float(f"joint {self.name!r} upper", self.upper)
            if not lo < hi:
                raise ValueError(f"joint {self.name!r}: lower must be < upper, got {lo} >= {hi}")
            object.__setattr__(self, "lower", lo)
            object.__setattr__(self, "upper", hi)
        for key in ("effort", "velocity"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, positive_float(f"joint {self.name!r} {key}", getattr(self, key)))
        for key in ("damping", "friction", "armature"):
            object.__setattr__(self, key, positive_float(f"joint {self.name!r} {key}", getattr(self, key), allow_zero=True))


@dataclass(frozen=True)
class Body:
    """One rigid body (URDF link, MJCF body).

    Parameters
    ----------
    name : str
    parent : str or None
        Parent body's name; None attaches the body to the world (the fixed base).
    joint : JointSpec or None
        None welds the body to its parent.
    xyz, rpy : 3 floats
        The body frame in the parent's frame: m, and URDF roll-pitch-yaw in rad
        (R = Rz(yaw) Ry(pitch) Rx(roll)).
    mass : float
        kg (>= 0).
    com : 3 floats
        Centre of mass in the body frame, m.
    inertia : 6 floats
        ``(ixx, iyy, izz, ixy, ixz, iyz)`` about the centre of mass in the body frame, kg*m^2.
    """

    name: str
    parent: str | None = None
    joint: JointSpec | None = None
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6

    def __post_init__(self) -> None:
        object.__setattr__(self, "xyz", _triple(f"body {self.name!r} xyz", self.xyz))
        object.__setattr__(self, "rpy", _triple(f"body {self.name!r} rpy", self.rpy))
        object.__setattr__(self, "com", _triple(f"body {self.name!r} com", self.com))
        object.__setattr__(self, "mass", positive_float(f"body {self.name!r} mass", self.mass, allow_zero=True))
        inertia = np.asarray(self.inertia, dtype=float)
        if inertia.shape != (6,) or not np.all(np.isfinite(inertia)):
            raise ValueError(f"body {self.name!r}: inertia must be 6 finite numbers (ixx, iyy, izz, ixy, ixz, iyz)")
        object.__setattr__(self, "inertia", tuple(float(v) for v in inertia))

    @property
    def inertia_matrix(self) -> np.ndarray:
        """The 3x3 inertia about the centre of mass, kg*m^2."""
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


@dataclass(frozen=True)
class ChainSpec:
    """A fixed-base arm: bodies listed parents first.

    Parameters
    ----------
    name : str
    bodies : tuple of Body
    gravity : 3 floats
        m/s^2, written to MJCF ``<option gravity>``; URDF cannot carry it (load it with
        ``load_arm(path, gravity=...)`` when it is not the URDF default (0, 0, -9.81)).
    comment : str
        Written at the top of both files (source, licence).
    """

    name: str
    bodies: tuple[Body, ...]
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    comment: str = ""
    joint_names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "bodies", tuple(self.bodies))
        object.__setattr__(self, "gravity", _triple("gravity", self.gravity))
        seen: set[str] = set()
        for b in self.bodies:
            if b.name in seen or b.name == "world":
                raise ValueError(f"body name {b.name!r} is repeated or reserved")
            if b.parent is not None and b.parent not in seen:
                raise ValueError(f"body {b.name!r}: parent {b.parent!r} must be listed before it")
            seen.add(b.name)
        names = tuple(b.joint.name for b in self.bodies if b.joint is not None)
        if len(set(names)) != len(names):
            raise ValueError(f"joint names must be unique, got {names}")
        if "--" in self.comment:
            raise ValueError("comment must not contain '--' (not allowed in an XML comment)")
        object.__setattr__(self, "joint_names", names)


def rpy_to_quat(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz Ry Rx) as a unit quaternion ``(w, x, y, z)``."""
    r, p, y = (0.5 * float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def _num(v: float) -> str:
    return repr(float(v))


def _nums(vs) -> str:
    return " ".join(_num(v) for v in vs)


def _comment(text: str) -> str:
    return f"<!--\n{text.rstrip()}\n-->\n" if text else ""


def write_urdf(spec: ChainSpec) -> str:
    """URDF text of ``spec``: a massless root link ``world`` and one link per body.

    Raises
    ------
    ValueError
        If a joint has a non-zero armature (URDF has no field for it).
    """
    out = ['<?xml version="1.0"?>', _comment(spec.comment) + f"<robot name={quoteattr(spec.name)}>",
           '  <link name="world"/>']
    for b in spec.bodies:
        ixx, iyy, izz, ixy, ixz, iyz = b.inertia
        out.append(f"  <link name={quoteattr(b.name)}>")
        if b.mass > 0 or any(b.inertia):
            out.append("    <inertial>")
            out.append(f'      <origin xyz="{_nums(b.com)}" rpy="0 0 0"/>')
            out.append(f'      <mass value="{_num(b.mass)}"/>')
            out.append(f'      <inertia ixx="{_num(ixx)}" ixy="{_num(ixy)}" ixz="{_num(ixz)}" '
                       f'iyy="{_num(iyy)}" iyz="{_num(iyz)}" izz="{_num(izz)}"/>')
            out.append("    </inertial>")
        out.append("  </link>")
        j = b.joint
        jname = j.name if j is not None else f"{b.name}_fixed"
        jtype = j.type if j is not None else "fixed"
        out.append(f"  <joint name={quoteattr(jname)} type=\"{jtype}\">")
        out.append(f"    <parent link={quoteattr(b.parent or 'world')}/>")
        out.append(f"    <child link={quoteattr(b.name)}/>")
        out.append(f'    <origin xyz="{_nums(b.xyz)}" rpy="{_nums(b.rpy)}"/>')
        if j is not None:
            if j.armature:
                raise ValueError(f"joint {j.name!r}: URDF has no armature field; write it as MJCF only")
            axis = np.asarray(j.axis) / np.linalg.norm(j.axis)
            out.append(f'    <axis xyz="{_nums(axis)}"/>')
            effort = _num(j.effort) if j.effort is not None else "0"
            velocity = _num(j.velocity) if j.velocity is not None else "0"
            limits = f' lower="{_num(j.lower)}" upper="{_num(j.upper)}"' if j.lower is not None else ""
            if j.effort is not None or j.lower is not None:
                out.append(f'    <limit effort="{effort}" velocity="{velocity}"{limits}/>')
            if j.damping or j.friction:
                out.append(f'    <dynamics damping="{_num(j.damping)}" friction="{_num(j.friction)}"/>')
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def write_mjcf(spec: ChainSpec, *, timestep: float = 0.002, integrator: str = "RK4") -> str:
    """MJCF text of ``spec``: no geoms (so no contacts), a ``motor`` actuator (gear 1) per joint,
    with ``ctrlrange`` = ±effort where the joint has an effort limit.

    Parameters
    ----------
    spec : ChainSpec
    timestep : float
        MuJoCo's step, s (> 0).
    integrator : {"Euler", "RK4", "implicit", "implicitfast"}
    """
    timestep = positive_float("timestep", timestep)
    if integrator not in ("Euler", "RK4", "implicit", "implicitfast"):
        raise ValueError(f"integrator must be one of 'Euler', 'RK4', 'implicit', 'implicitfast', got {integrator!r}")
    children: dict[str | None, list[Body]] = {}
    for b in spec.bodies:
        children.setdefault(b.parent, []).append(b)
    lines = [_comment(spec.comment) + f"<mujoco model={quoteattr(spec.name)}>",
             '  <compiler angle="radian" autolimits="true"/>',
             f'  <option gravity="{_nums(spec.gravity)}" timestep="{_num(timestep)}" integrator="{integrator}"/>',
             "  <worldbody>"]

    def emit(b: Body, depth: int) -> None:
        pad = "  " * depth
        quat = rpy_to_quat(b.rpy)
        lines.append(f'{pad}<body name={quoteattr(b.name)} pos="{_nums(b.xyz)}" quat="{_nums(quat)}">')
        j = b.joint
        if j is not None:
            kind = "slide" if j.type == "prismatic" else "hinge"
            attrs = f'name={quoteattr(j.name)} type="{kind}" axis="{_nums(j.axis)}"'
            if j.lower is not None:
                attrs += f' range="{_num(j.lower)} {_num(j.upper)}"'
            else:
                attrs += ' limited="false"'
            for key, val in (("damping", j.damping), ("frictionloss", j.friction), ("armature", j.armature)):
                if val:
                    attrs += f' {key}="{_num(val)}"'
            lines.append(f"{pad}  <joint {attrs}/>")
        if b.mass > 0:
            ixx, iyy, izz, ixy, ixz, iyz = b.inertia
            lines.append(f'{pad}  <inertial pos="{_nums(b.com)}" mass="{_num(b.mass)}" '
                         f'fullinertia="{_nums((ixx, iyy, izz, ixy, ixz, iyz))}"/>')
        for c in children.get(b.name, []):
            emit(c, depth + 1)
        lines.append(f"{pad}</body>")

    for b in children.get(None, []):
        emit(b, 2)
    lines.append("  </worldbody>")
    motors = []
    for b in spec.bodies:
        j = b.joint
        if j is None:
            continue
        rng = f' ctrlrange="{_num(-j.effort)} {_num(j.effort)}"' if j.effort is not None else ' ctrllimited="false"'
        motors.append(f"    <motor name={quoteattr(j.name + '_motor')} joint={quoteattr(j.name)} gear=\"1\"{rng}/>")
    if motors:
        lines += ["  <actuator>", *motors, "  </actuator>"]
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"

