"""Stage 4's plant, as independent physics: a MuJoCo model integrated between samples.

:class:`MujocoPlant` stands where an :class:`~ditsmc.model.Arm` stands as ``plant=`` of
:func:`ditsmc.simulate`: the controller's model can be the URDF of a robot while the plant is
MuJoCo's model of it, with damping, friction, armature, joint limits and actuator limits as
MuJoCo applies them.  Over each sample the torque u(k) + d(k) is held (zero-order hold, as in
:mod:`ditsmc.plant`) and MuJoCo takes Ts / timestep steps of its own integrator.

MuJoCo is an optional dependency (``pip install 'ditsmc[mujoco]'``), imported when a plant is built.
"""

from __future__ import annotations

import copy
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ._validation import positive_float

__all__ = ["MujocoPlant"]

_INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:  # pragma: no cover - the extra is installed where tests run
        raise ImportError("MujocoPlant needs MuJoCo: pip install 'ditsmc[mujoco]'") from None
    return mujoco


def _file_integrator(text: str, where: str) -> str | None:
    """The ``<option integrator=...>`` a MJCF document states, or None (URDF, or not stated)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f"{where} is not XML: {exc}") from None
    stated = [opt.get("integrator") for opt in root.iter("option") if opt.get("integrator")]
    return stated[-1] if stated else None


class MujocoPlant:
    """A MuJoCo model as the simulated arm of :func:`ditsmc.simulate`.

    Parameters
    ----------
    path_or_model : str, os.PathLike or mujoco.MjModel
        A MJCF (``.xml``) or URDF (``.urdf``) file, a MJCF document as a string (starting
        with ``<``), or a compiled ``MjModel`` (copied, never modified).
    integrator : {"Euler", "RK4", "implicit", "implicitfast"}, optional
        MuJoCo's integrator.  Default: what the file states in ``<option integrator=...>``,
        else RK4 (MuJoCo's own default is Euler); an ``MjModel`` keeps its ``opt.integrator``.
    timestep : float, optional
        MuJoCo's step in s; default the model's ``opt.timestep``.  The sampling period must be
        an integer multiple of it (checked when a run starts).
    use_actuators : bool, optional
        Apply u(k) through the model's actuators (one direct motor per joint: ``ctrl = u /
        (gain * gear)``, so MuJoCo's ``ctrlrange``/``forcerange`` clip it as on the robot)
        instead of as a generalized force (``qfrc_applied``).  Default: ``True`` when the
        model has actuators.  The disturbance d(k) always enters as a generalized force.

    Attributes
    ----------
    n_joints : int
    joint_names : tuple of str
    model : mujoco.MjModel
        This plant's own copy.

    Raises
    ------
    ValueError
        Naming the file or argument: missing file, not XML or not a model MuJoCo compiles;
        a joint that is not a hinge or slide (free or ball joints have no one-angle state);
        actuators that are not one direct joint motor per joint; a bad integrator or timestep.
    """

    def __init__(
        self,
        path_or_model: Any,
        *,
        integrator: str | None = None,
        timestep: float | None = None,
        use_actuators: bool | None = None,
    ) -> None:
        mj = _mujoco()
        stated: str | None = None
        if isinstance(path_or_model, mj.MjModel):
            model = copy.deepcopy(path_or_model)
            self.source = "MjModel"
            keep_integrator = True
        elif isinstance(path_or_model, (str, os.PathLike)):
            keep_integrator = False
            text = str(path_or_model) if isinstance(path_or_model, str) else None
            if text is not None and text.lstrip().startswith("<"):
                self.source = "MJCF string"
                stated = _file_integrator(text, "path_or_model (MJCF string)")
                model = self._compile(mj, lambda: mj.MjModel.from_xml_string(text), "the MJCF string")
            else:
                path = Path(path_or_model)
                self.source = str(path)
                if not path.is_file():
                    raise ValueError(f"path_or_model: no such file {str(path)!r}")
                if path.suffix.lower() != ".urdf":
                    stated = _file_integrator(path.read_text(), str(path))
                model = self._compile(mj, lambda: mj.MjModel.from_xml_path(str(path)), str(path))
        else:
            raise ValueError(
                "path_or_model must be a MJCF/URDF path, a MJCF string or a mujoco.MjModel, "
                f"got {type(path_or_model).__name__}"
            )
        if integrator is not None:
            if integrator not in _INTEGRATORS:
                raise ValueError(f"integrator must be one of {', '.join(map(repr, _INTEGRATORS))}; got {integrator!r}")
            chosen = integrator
        elif keep_integrator:
            chosen = None
        else:
            chosen = stated or "RK4"
        if chosen is not None:
            model.opt.integrator = {
                "Euler": mj.mjtIntegrator.mjINT_EULER, "RK4": mj.mjtIntegrator.mjINT_RK4,
                "implicit": mj.mjtIntegrator.mjINT_IMPLICIT, "implicitfast": mj.mjtIntegrator.mjINT_IMPLICITFAST,
            }[chosen]
        if timestep is not None:
            model.opt.timestep = positive_float("timestep", timestep)
        self._check_joints(mj, model)
        self.model = model
        self.n_joints = int(model.nv)
        self.joint_names = tuple(mj.mj_id2name(model, mj.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
                                 for j in range(model.njnt))
        if use_actuators is None:
            use_actuators = model.nu > 0
        if not isinstance(use_actuators, (bool, np.bool_)):
            raise ValueError(f"use_actuators must be True, False or None, got {use_actuators!r}")
        self.use_actuators = bool(use_actuators)
        self._ctrl_scale = self._actuator_map(mj, model) if self.use_actuators else None
        self._mj = mj

    # ------------------------------------------------------------------ building
    @staticmethod
    def _compile(mj: Any, build: Callable[[], Any], where: str) -> Any:
        try:
            return build()
        except ValueError as exc:  # MuJoCo's compile errors are ValueErrors with its message
            raise ValueError(f"{where}: MuJoCo could not compile it: {exc}") from None

    @staticmethod
    def _check_joints(mj: Any, model: Any) -> None:
        if model.njnt == 0:
            raise ValueError("path_or_model has no joint: nothing to control")
        allowed = (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE))
        for j in range(model.njnt):
            if int(model.jnt_type[j]) not in allowed:
                name = mj.mj_id2name(model, mj.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
                kind = mj.mjtJoint(int(model.jnt_type[j])).name.removeprefix("mjJNT_").lower()
                raise ValueError(f"path_or_model: joint {name!r} is {kind}; only hinge and slide joints "
                                 "(one coordinate each) can be a controlled arm's joints")
        if model.nq != model.nv:  # cannot happen with hinges and slides only; kept as a guard
            raise ValueError(f"path_or_model: nq={model.nq} != nv={model.nv}")

    @staticmethod
    def _actuator_map(mj: Any, model: Any) -> np.ndarray:
        """(nu,) index of the joint each actuator drives and its torque per unit ctrl."""
        n = model.nv
        if model.nu != n:
            raise ValueError(f"use_actuators needs one actuator per joint: the model has {model.nu} "
                             f"actuators for {n} joints (use_actuators=False applies u as a generalized force)")
        scale = np.zeros(n)
        for a in range(model.nu):
            name = mj.mj_id2name(model, mj.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"
            direct = (int(model.actuator_trntype[a]) == int(mj.mjtTrn.mjTRN_JOINT)
                      and int(model.actuator_dyntype[a]) == int(mj.mjtDyn.mjDYN_NONE)
                      and int(model.actuator_gaintype[a]) == int(mj.mjtGain.mjGAIN_FIXED)
                      and int(model.actuator_biastype[a]) == int(mj.mjtBias.mjBIAS_NONE))
            if not direct:
                raise ValueError(f"actuator {name!r} is not a direct joint motor (trntype joint, no dynamics, "
                                 "fixed gain, no bias); use_actuators=False applies u as a generalized force")
            dof = model.jnt_dofadr[model.actuator_trnid[a, 0]]
            if dof != a:
                raise ValueError(f"actuator {name!r} drives joint dof {dof}; use_actuators needs actuator i "
                                 "to drive joint i")
            scale[a] = model.actuator_gainprm[a, 0] * model.actuator_gear[a, 0]
            if scale[a] == 0:
                raise ValueError(f"actuator {name!r} has zero gain or gear")
        return scale

    # ------------------------------------------------------------------ running
    @property
    def timestep(self) -> float:
        """MuJoCo's step, s."""
        return float(self.model.opt.timestep)

    @property
    def integrator(self) -> str:
        names = {int(getattr(self._mj.mjtIntegrator, f"mjINT_{k.upper()}")): k for k in _INTEGRATORS}
        return names[int(self.model.opt.integrator)]

    def substeps(self, Ts: float) -> int:
        """MuJoCo steps per sample, Ts / timestep.

        Raises
        ------
        ValueError
            If Ts is not an integer multiple of the timestep (to 1e-9 relative): holding the
            torque over a sample needs the sample to end on a MuJoCo step.
        """
        Ts = positive_float("Ts", Ts)
        ratio = Ts / self.timestep
        k = round(ratio)
        if k < 1 or not math.isclose(ratio, k, rel_tol=1e-9, abs_tol=0.0):
            raise ValueError(
                f"the sampling period Ts = {Ts:g} s is not an integer multiple of MuJoCo's timestep "
                f"{self.timestep:g} s (ratio {ratio:.6g}); give MujocoPlant(timestep=...) a divisor of Ts"
            )
        return int(k)

    def sample_map(self, Ts: float) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """Return ``advance(x, u, d) -> x_next``: fresh MuJoCo data, then one sample per call.

        ``u`` (n,) N*m is applied through the actuators or as ``qfrc_applied`` (see the class),
        ``d`` (n,) N*m always as ``qfrc_applied``; both held for ``substeps(Ts)`` MuJoCo steps.
        The state is written into ``qpos``/``qvel`` before each sample (the same bits when it is
        the state the previous call returned).  If MuJoCo reports an unstable acceleration
        (it would reset its state and carry on), the state returned is NaN, so the run stops
        as diverged instead of continuing from a reset.  (MuJoCo itself prints that warning and
        appends it to ``MUJOCO_LOG.TXT`` in the working directory.)
        """
        mj = self._mj
        m = self.model
        nsub = self.substeps(Ts)
        data = mj.MjData(m)
        n = self.n_joints
        bad = int(mj.mjtWarning.mjWARN_BADQACC)
        scale = self._ctrl_scale

        def advance(x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
            data.qpos[:] = x[:n]
            data.qvel[:] = x[n:]
            if scale is None:
                data.qfrc_applied[:] = u + d
            else:
                data.ctrl[:] = u / scale
                data.qfrc_applied[:] = d
            before = data.warning[bad].number
            mj.mj_step(m, data, nstep=nsub)
            if data.warning[bad].number != before:
                return np.full(2 * n, np.nan)
            return np.concatenate([data.qpos, data.qvel])

        return advance

    def describe(self) -> dict[str, Any]:
        """Plain values for a run's config."""
        return {
            "type": "MujocoPlant", "source": self.source, "n_joints": self.n_joints,
            "joint_names": list(self.joint_names), "timestep": self.timestep,
            "integrator": self.integrator, "use_actuators": self.use_actuators,
        }

    def __repr__(self) -> str:
        return (f"MujocoPlant({self.source!r}, n_joints={self.n_joints}, integrator={self.integrator!r}, "
                f"timestep={self.timestep:g})")
