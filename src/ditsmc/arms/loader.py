"""``load_arm``: a URDF or MJCF file -> :class:`~ditsmc.arms.rigid_body.RigidBodyArm`.

URDF is read by pinocchio's parser (after our own pass over the XML, which names the element at
fault); MJCF is compiled by MuJoCo itself (``pip install 'ditsmc[mujoco]'``), so defaults classes,
includes and inertia from geoms mean exactly what they mean to MuJoCo, and the pinocchio tree is
built from MuJoCo's compiled bodies. Either way the dynamics come from pinocchio.

Every problem is a ValueError that starts with the file's path and names the element.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from .rigid_body import JointData, RigidBodyArm

__all__ = ["load_arm"]

_SUPPORTED = "fixed-base trees of revolute, continuous and prismatic joints"
_URDF_OK = ("revolute", "continuous", "prismatic", "fixed")
_HUGE = 1e300  # pinocchio marks "no limit" with the largest double


def load_arm(path: str | os.PathLike, *, gravity=None) -> RigidBodyArm:
    """Load a fixed-base arm from a URDF (``.urdf``) or MJCF (``.xml``) file.

    Parameters
    ----------
    path : str or path-like
        The file: URDF when its root element is ``<robot>``, MJCF when ``<mujoco>`` (whatever
        the suffix). In an MJCF file q is MuJoCo's ``qpos`` (a joint's ``ref`` is its value at
        the pose the file draws).
    gravity : 3 floats or None
        Gravity in the base frame, m/s^2. None: what the file states -- MJCF
        ``<option gravity>`` (MuJoCo's default (0, 0, -9.81)); URDF, which has no field for
        it, (0, 0, -9.81).

    Returns
    -------
    RigidBodyArm
        With ``joint_names`` in the file's tree order, ``torque_limits`` (URDF
        ``<limit effort>``, 0 meaning none; MJCF: the smaller of a joint's
        ``actuatorfrcrange`` and its actuator's ``gear`` x ``ctrlrange``/``forcerange``),
        ``position_limits`` (URDF ``lower``/``upper``; MJCF ``range`` of limited joints),
        ``damping``, ``friction`` (URDF ``<dynamics>``; MJCF ``damping``, ``frictionloss``) and
        ``armature`` (MJCF only). An asymmetric torque range counts by its smaller side.

    Raises
    ------
    ValueError
        Starting with the path: the file is missing or not XML; no movable joint; a floating,
        planar, ball or other unsupported joint; a mimic joint; MJCF tendons, equality
        constraints, joint springs or gravity compensation (forces a rigid-body model would
        silently drop); an actuator not acting on one joint; a negative mass or an inertia
        that is not positive semi-definite; a link whose zero mass or inertia makes M(q)
        singular.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path must be a file path (str or os.PathLike), got {type(path).__name__}")
    p = Path(path)
    if not p.is_file():
        what = ("is a directory" if p.is_dir() else "is not a regular file" if p.exists() else "no such file")
        raise ValueError(f"{p}: {what}; load_arm reads a URDF (.urdf) or MJCF (.xml) file")
    g = None
    if gravity is not None:
        g = np.asarray(gravity, dtype=float) if _is_numeric(gravity) else None
        if g is None or g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity must be 3 finite numbers (m/s^2) or None, got {gravity!r}")
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{p}: not an XML file ({exc})") from None
    except OSError as exc:
        raise ValueError(f"{p}: cannot be read ({exc})") from None
    if root.tag == "robot":
        joints, file_gravity = _urdf_joints(p, root)
    elif root.tag == "mujoco":
        joints, file_gravity = _mjcf_joints(p)
    else:
        raise ValueError(f"{p}: neither URDF (<robot>) nor MJCF (<mujoco>): root element <{root.tag}>")
    arm = RigidBodyArm(joints, gravity=file_gravity if g is None else g, source=str(p))
    _check_mass_matrix(p, arm)
    return arm


class _Said:
    text = ""


@contextlib.contextmanager
def _stderr_of_c() -> Iterator[_Said]:
    """Capture what C/C++ code writes to file descriptor 2 inside the block (``said.text``).

    fd 2 is pointed at a temporary file with ``os.dup2`` and restored in ``finally``.  If the
    block succeeds, what was captured is written back to stderr (a warning is not lost); if fd 2
    is not open, nothing is captured.  Python's own ``sys.stderr`` is left alone (under pytest's
    capsys it is not fd 2 at all).
    """
    said = _Said()
    try:
        saved = os.dup(2)
    except OSError:  # no fd 2 (a daemon with its descriptors closed): capture nothing
        yield said
        return
    ok = False
    with tempfile.TemporaryFile() as tmp:
        try:
            with contextlib.suppress(Exception):
                sys.stderr.flush()  # what Python had buffered goes out before the switch
            os.dup2(tmp.fileno(), 2)
            try:
                yield said
                ok = True
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                tmp.seek(0)
                said.text = tmp.read(1 << 16).decode("utf-8", "replace")
        finally:
            if ok and said.text:
                with contextlib.suppress(OSError):
                    os.write(2, said.text.encode("utf-8", "replace"))


def _is_numeric(value) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _el(tag: str, name: str | None) -> str:
    return f"<{tag} name={name!r}>" if name is not None else f"<{tag}>"


# ---------------------------------------------------------------------- URDF
def _urdf_joints(p: Path, root: ET.Element) -> tuple[list[JointData], np.ndarray]:
    import pinocchio as pin

    child_link: dict[str, str] = {}
    axes: dict[str, np.ndarray] = {}
    limits: dict[str, tuple[float, float]] = {}
    movable = 0
    for j in root.iter("joint"):
        if j.find("parent") is None and j.find("child") is None:
            continue  # e.g. <transmission><joint>: not a kinematic joint
        name, kind = j.get("name"), j.get("type")
        if kind not in _URDF_OK:
            what = {"floating": "a floating base", "planar": "a planar joint"}.get(kind, "an unsupported joint type")
            raise ValueError(f"{p}: {_el('joint', name)} has type={kind!r}, {what}; "
                             f"ditsmc loads {_SUPPORTED}")
        if j.find("mimic") is not None:
            raise ValueError(f"{p}: {_el('joint', name)} is a <mimic> joint, which a rigid-body "
                             "model would treat as independent; remove it or make it fixed")
        child = j.find("child")
        child_link[name] = child.get("link") if child is not None else "?"
        if kind == "fixed":
            continue
        axis_el = j.find("axis")
        axes[name] = _axis(p, axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0", name)
        movable += 1
        lim = j.find("limit")
        if kind in ("revolute", "prismatic"):
            if lim is None:
                raise ValueError(f"{p}: {_el('joint', name)} ({kind}) has no <limit>; URDF requires "
                                 "one (a revolute joint without limits is type='continuous')")
            lo, hi = (_attr_float(p, lim, key, name) for key in ("lower", "upper"))
            if not lo < hi:
                raise ValueError(f"{p}: {_el('joint', name)}: <limit lower={lo} upper={hi}> leaves "
                                 "no range of motion (lower must be < upper)")
            limits[name] = (lo, hi)
        if lim is not None and lim.get("effort") is not None and _attr_float(p, lim, "effort", name) < 0:
            raise ValueError(f"{p}: {_el('joint', name)}: <limit effort> must be >= 0")
        dyn = j.find("dynamics")
        for key in ("damping", "friction"):  # urdfdom refuses nan, not a negative one (energy in)
            if dyn is not None and dyn.get(key) is not None and _attr_float(p, dyn, key, name) < 0:
                raise ValueError(f"{p}: {_el('joint', name)}: <dynamics {key}={dyn.get(key)}> must be >= 0")
    for link in root.iter("link"):
        _check_urdf_inertial(p, link)
    if movable == 0:
        raise ValueError(f"{p}: no movable joint (type revolute, continuous or prismatic)")
    try:
        with _stderr_of_c() as said:
            model = pin.buildModelFromUrdf(str(p))
    except Exception as exc:  # noqa: BLE001 -- pinocchio raises ValueError/RuntimeError with urdfdom's text
        # urdfdom prints its reason ("parent link [x] of joint [j] not found") on stderr from
        # C++ and pinocchio's exception only says the file is not valid: the message has both
        why = " ".join(said.text.split())
        raise ValueError(f"{p}: pinocchio cannot read this URDF: {' '.join(str(exc).split())}"
                         + (f" (urdfdom: {why})" if why else "")) from None
    if model.njoints - 1 != movable:
        raise ValueError(f"{p}: pinocchio found {model.njoints - 1} movable joints where the file "
                         f"has {movable}; only {_SUPPORTED} are loaded")
    out: list[JointData] = []
    for i in range(1, model.njoints):
        jm, name = model.joints[i], model.names[i]
        kind, axis = _pin_joint_kind(p, jm, name, axes[name])
        inertia = model.inertias[i]
        lo, hi = limits.get(name, (-np.inf, np.inf))
        effort = float(model.effortLimit[jm.idx_v])
        out.append(JointData(
            name=name, link=child_link.get(name, name), parent=model.parents[i] - 1, type=kind,
            axis=axis, placement=np.array(model.jointPlacements[i].homogeneous),
            mass=float(inertia.mass), com=np.array(inertia.lever), inertia=np.array(inertia.inertia),
            lower=lo, upper=hi, effort=effort if 0 < effort < _HUGE else np.inf,
            damping=float(model.damping[jm.idx_v]), friction=float(model.friction[jm.idx_v]),
        ))
    return out, np.array([0.0, 0.0, -9.81])


def _attr_float(p: Path, el: ET.Element, key: str, joint: str | None) -> float:
    raw = el.get(key, "0")
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{p}: {_el('joint', joint)}: <{el.tag} {key}={raw!r}> is not a number") from None
    if not np.isfinite(value):
        raise ValueError(f"{p}: {_el('joint', joint)}: <{el.tag} {key}={raw!r}> is not finite")
    return value


def _check_urdf_inertial(p: Path, link: ET.Element) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    name = link.get("name")
    where = f"{p}: {_el('link', name)}"
    mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
    try:
        mass = float(mass_el.get("value")) if mass_el is not None else 0.0
        keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        ixx, iyy, izz, ixy, ixz, iyz = (float(inertia_el.get(k, "0")) if inertia_el is not None else 0.0
                                        for k in keys)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: <inertial> has a mass or inertia that is not a number") from None
    if not np.isfinite(mass) or mass < 0:
        raise ValueError(f"{where}: <mass value={mass!r}> must be a finite number >= 0")
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if not np.all(np.isfinite(inertia)):
        raise ValueError(f"{where}: <inertia> must be finite")
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] < -1e-12 * max(1.0, abs(eig[-1])):
        raise ValueError(f"{where}: <inertia> is not positive semi-definite "
                         f"(eigenvalues {np.array2string(eig, precision=4)})")


def _axis(p: Path, text: str, joint: str | None) -> np.ndarray:
    try:
        axis = np.array([float(v) for v in text.split()])
    except ValueError:
        axis = np.zeros(0)
    if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) == 0:
        raise ValueError(f"{p}: {_el('joint', joint)}: <axis xyz={text!r}> must be 3 numbers, not all zero")
    return axis / np.linalg.norm(axis)


def _pin_joint_kind(p: Path, jm, name: str, xml_axis: np.ndarray) -> tuple[str, np.ndarray]:
    """The joint's kind and unit axis; pinocchio uses the URDF axis (normalised) for its
    unaligned joints, whose Python bindings do not all expose it."""
    short = jm.shortname()
    aligned = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
    for prefix, kind in (("JointModelRUB", "revolute"), ("JointModelR", "revolute"), ("JointModelP", "prismatic")):
        if short.startswith(prefix) and short[len(prefix):] in aligned:
            return kind, np.array(aligned[short[len(prefix):]])
    if short in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        return "revolute", xml_axis
    if short == "JointModelPrismaticUnaligned":
        return "prismatic", xml_axis
    raise ValueError(f"{p}: {_el('joint', name)} became pinocchio's {short}; ditsmc loads {_SUPPORTED}")


# ---------------------------------------------------------------------- MJCF
def _mjcf_joints(p: Path) -> tuple[list[JointData], np.ndarray]:
    try:
        import mujoco
    except ImportError:
        raise ValueError(f"{p}: loading an MJCF file needs MuJoCo: pip install 'ditsmc[mujoco]'") from None
    try:
        m = mujoco.MjModel.from_xml_path(str(p))
    except ValueError as exc:
        text = "; ".join(line.strip() for line in str(exc).strip().removeprefix("Error:").splitlines() if line.strip())
        raise ValueError(f"{p}: MuJoCo cannot compile this MJCF: {text}") from None

    def nm(obj, i: int) -> str | None:
        return mujoco.mj_id2name(m, obj, i)

    OBJ = mujoco.mjtObj
    if m.ntendon:
        raise ValueError(f"{p}: {_el('tendon', nm(OBJ.mjOBJ_TENDON, 0))}: tendons couple joints in ways "
                         "a rigid-body arm model would silently drop; remove them")
    if m.neq:
        raise ValueError(f"{p}: {_el('equality', nm(OBJ.mjOBJ_EQUALITY, 0))}: equality constraints "
                         "would be silently dropped by a rigid-body arm model; remove them")
    if m.njnt == 0:
        raise ValueError(f"{p}: no movable joint (<joint type='hinge'> or type='slide')")
    kinds = {int(mujoco.mjtJoint.mjJNT_HINGE): "revolute", int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic"}
    for j in range(m.njnt):
        jt = int(m.jnt_type[j])
        if jt not in kinds:
            label = {int(mujoco.mjtJoint.mjJNT_FREE): "a free joint (floating base)",
                     int(mujoco.mjtJoint.mjJNT_BALL): "a ball joint"}.get(jt, f"joint type {jt}")
            raise ValueError(f"{p}: {_el('joint', nm(OBJ.mjOBJ_JOINT, j))} is {label}; ditsmc loads "
                             "fixed-base trees of hinge and slide joints")
        for key, values in (("damping", m.dof_damping), ("frictionloss", m.dof_frictionloss)):
            if values[m.jnt_dofadr[j]] < 0:  # MuJoCo compiles a negative one: energy put in
                raise ValueError(f"{p}: {_el('joint', nm(OBJ.mjOBJ_JOINT, j))} has {key}="
                                 f"{values[m.jnt_dofadr[j]]:g}; it must be >= 0")
        if m.jnt_stiffness[j] != 0:
            raise ValueError(f"{p}: {_el('joint', nm(OBJ.mjOBJ_JOINT, j))} has stiffness="
                             f"{m.jnt_stiffness[j]:g}, a spring a rigid-body arm model would drop")
    for b in range(1, m.nbody):
        if m.body_jntnum[b] > 1:
            raise ValueError(f"{p}: {_el('body', nm(OBJ.mjOBJ_BODY, b))} has {m.body_jntnum[b]} joints; "
                             "give each body one joint (nest bodies instead)")
        if hasattr(m, "body_gravcomp") and m.body_gravcomp[b] != 0:
            raise ValueError(f"{p}: {_el('body', nm(OBJ.mjOBJ_BODY, b))} has gravcomp, a force a "
                             "rigid-body arm model would drop")
    effort = np.full(m.njnt, np.inf)
    acted = [False] * m.njnt
    for a in range(m.nu):
        if int(m.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            raise ValueError(f"{p}: {_el('actuator', nm(OBJ.mjOBJ_ACTUATOR, a))} does not act on a single "
                             "joint; ditsmc arms take joint torques")
        j = int(m.actuator_trnid[a, 0])
        if acted[j]:
            raise ValueError(f"{p}: {_el('joint', nm(OBJ.mjOBJ_JOINT, j))} has more than one actuator")
        acted[j] = True
        effort[j] = min(effort[j], _actuator_limit(mujoco, m, a))
    for j in range(m.njnt):
        if m.jnt_actfrclimited[j]:
            lo, hi = m.jnt_actfrcrange[j]
            effort[j] = min(effort[j], min(-lo, hi))
        if effort[j] <= 0:
            raise ValueError(f"{p}: {_el('joint', nm(OBJ.mjOBJ_JOINT, j))}: its torque range "
                             "does not contain 0 on both sides")

    # Walk the compiled bodies (parents come first): each body's frame relative to the frame of
    # the joint it rides on (or to the world for welded bodies).
    frame_in_joint: dict[int, tuple[int, np.ndarray]] = {0: (-1, np.eye(4))}
    welded_to: dict[int, list[tuple[int, np.ndarray]]] = {}
    out: list[JointData] = []
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        pj, T_pj = frame_in_joint[parent]
        T = T_pj @ _pose(m.body_pos[b], m.body_quat[b])
        if m.body_jntnum[b] == 0:
            frame_in_joint[b] = (pj, T)
            welded_to.setdefault(pj, []).append((b, T))
            continue
        j = int(m.body_jntadr[b])
        kind = kinds[int(m.jnt_type[j])]
        axis = np.array(m.jnt_axis[j], dtype=float)
        axis /= np.linalg.norm(axis)
        pos = np.array(m.jnt_pos[j], dtype=float)
        ref = float(m.qpos0[m.jnt_qposadr[j]])
        # q is MuJoCo's qpos; the file's pose is the one at q = ref (qpos0):
        # body = T * Tr(pos) * Motion(q - ref) * Tr(-pos).
        offset = _rotation(axis, -ref) if kind == "revolute" else _translation(-ref * axis)
        placement = T @ _translation(pos) @ offset
        body_in_joint = _translation(-pos)
        frame_in_joint[b] = (len(out), body_in_joint)
        mass, com, inertia = _body_inertia(m, b, body_in_joint)
        dof = int(m.jnt_dofadr[j])
        lo, hi = m.jnt_range[j] if m.jnt_limited[j] else (-np.inf, np.inf)
        out.append(JointData(
            name=nm(OBJ.mjOBJ_JOINT, j) or f"joint{j}", link=nm(OBJ.mjOBJ_BODY, b) or f"body{b}",
            parent=pj, type=kind, axis=axis, placement=placement, mass=mass, com=com, inertia=inertia,
            lower=float(lo), upper=float(hi),
            effort=float(effort[j]), damping=float(m.dof_damping[dof]),
            friction=float(m.dof_frictionloss[dof]), armature=float(m.dof_armature[dof]),
        ))
    # Welded bodies add their inertia to the joint they ride on (those welded to the world do
    # not move and are dropped).
    merged = []
    for k, jd in enumerate(out):
        extra = [_body_inertia(m, b, Tb) for b, Tb in welded_to.get(k, [])]
        merged.append(_merge_inertia(jd, extra) if extra else jd)
    gravity = np.array(m.opt.gravity, dtype=float)
    if m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY):
        gravity = np.zeros(3)
    return merged, gravity


def _actuator_limit(mujoco, m, a: int) -> float:
    """Largest joint torque actuator ``a`` can apply: |gear| times its force bound, where a
    motor's force is ``gain * ctrl`` bounded by ``ctrlrange`` and any actuator's by ``forcerange``."""
    bound = np.inf
    if m.actuator_forcelimited[a]:
        lo, hi = m.actuator_forcerange[a]
        bound = min(bound, min(-lo, hi))
    is_motor = (int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
                and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
                and int(m.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE))
    if is_motor and m.actuator_ctrllimited[a]:
        lo, hi = m.actuator_ctrlrange[a]
        bound = min(bound, abs(m.actuator_gainprm[a, 0]) * min(-lo, hi))
    return float(abs(m.actuator_gear[a, 0]) * bound)


def _quat_matrix(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _pose(pos, quat) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _quat_matrix(quat)
    T[:3, 3] = pos
    return T


def _translation(v) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = v
    return T


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    return T


def _body_inertia(m, b: int, T: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Body ``b``'s mass, centre of mass and inertia about it, in the frame where the body's own
    frame sits at ``T``."""
    R_i = _quat_matrix(m.body_iquat[b])
    I_body = R_i @ np.diag(m.body_inertia[b]) @ R_i.T
    R = T[:3, :3]
    return float(m.body_mass[b]), R @ m.body_ipos[b] + T[:3, 3], R @ I_body @ R.T


def _merge_inertia(jd: JointData, extra: list[tuple[float, np.ndarray, np.ndarray]]) -> JointData:
    parts = [(jd.mass, jd.com, jd.inertia), *extra]
    mass = sum(mp for mp, _, _ in parts)
    if mass <= 0:
        return jd
    com = sum(mp * cp for mp, cp, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for mp, cp, ip in parts:
        d = cp - com
        inertia += ip + mp * (d @ d * np.eye(3) - np.outer(d, d))
    return replace(jd, mass=mass, com=com, inertia=inertia)


# ---------------------------------------------------------------------- both
def _check_mass_matrix(p: Path, arm: RigidBodyArm) -> None:
    """M(q) must be positive definite: checked at q = 0 (clipped into the limits) and at 8
    seeded configurations within the limits (±pi where unlimited)."""
    n = arm.n_joints
    lim = arm.position_limits if arm.position_limits is not None else np.tile([-np.inf, np.inf], (n, 1))
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -np.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], np.pi)
    rng = np.random.default_rng(0)
    for q in [np.clip(np.zeros(n), lo, hi), *rng.uniform(lo, hi, size=(8, n))]:
        M = arm.mass_matrix(q)
        eig, vec = np.linalg.eigh(M)
        scale = max(eig[-1], 1e-300)
        if eig[0] > 1e-10 * scale:
            continue
        diag = np.diag(M)
        bad = [i for i in range(n) if diag[i] <= 1e-10 * scale]
        if bad:
            i = bad[-1]
            raise ValueError(
                f"{p}: <link name={arm.link_names[i]!r}> (moved by joint {arm.joint_names[i]!r}) and "
                "the links after it have no mass or inertia about that joint's axis, so M(q) is "
                "singular; give the link a positive mass and inertia"
            )
        culprits = [arm.joint_names[i] for i in np.argsort(-np.abs(vec[:, 0]))[:2]]
        raise ValueError(
            f"{p}: M(q) is singular at q = {np.array2string(q, precision=3)} (smallest eigenvalue "
            f"{eig[0]:.3g}): joints {culprits} move the same inertia; check the links' masses, "
            "inertias and joint axes"
        )
