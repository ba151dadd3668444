"""Arms shipped with ditsmc, by name, as URDF and MJCF files.

>>> import ditsmc
>>> ditsmc.robots.names()
('paper', 'planar3', 'panda')
>>> ditsmc.robots.load("panda").torque_limits
array([87., 87., 87., 87., 12., 12., 12.])

- ``"paper"``: the paper's two-link arm, generated from :class:`~ditsmc.model.LinkData`; its
  M, C and G equal ``TwoLinkArm()``'s.
- ``"planar3"``: a planar three-joint arm with torque limits (:func:`~ditsmc.robots.specs.planar3_spec`).
- ``"panda"``: the 7-joint Franka Emika Panda from Franka's ``franka_description`` (Apache-2.0;
  source in the files' header).

Where the optional ``example-robot-data`` package is installed, :func:`load` also finds its
fixed-base robots by name (``"ur5"``, ``"kinova"``, ...) from their URDF.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..arms.loader import load_arm
from ..arms.rigid_body import RigidBodyArm
from .specs import SPECS

__all__ = ["load", "names", "path"]

_FORMATS = {"urdf": ".urdf", "mjcf": ".xml"}


def names() -> tuple[str, ...]:
    """The names of the shipped arms."""
    return tuple(SPECS)


def path(name: str, format: str = "urdf") -> Path:
    """The file of a shipped arm.

    Parameters
    ----------
    name : str
        One of :func:`names`.
    format : {"urdf", "mjcf"}
    """
    if format not in _FORMATS:
        raise ValueError(f"format must be 'urdf' or 'mjcf', got {format!r}")
    if name not in SPECS:
        raise ValueError(f"name must be one of {', '.join(map(repr, SPECS))}, got {name!r}")
    return Path(str(resources.files(__name__).joinpath(name + _FORMATS[format])))


def load(name: str, *, format: str = "urdf") -> RigidBodyArm:
    """Load a shipped arm (or an ``example-robot-data`` robot) by name.

    Parameters
    ----------
    name : str
        One of :func:`names`, or, when ``example-robot-data`` is installed, one of its robots.
    format : {"urdf", "mjcf"}
        Which of the shipped files to read (MJCF needs MuJoCo); example-robot-data robots are
        URDF only.

    Returns
    -------
    RigidBodyArm
        With the gravity of the arm's description (the paper's arm: 9.8 m/s^2 along -y, which
        its URDF cannot state, so it is passed to :func:`~ditsmc.load_arm` here).

    Raises
    ------
    ValueError
        For an unknown name (listing the known ones) or format, or a robot
        example-robot-data has but ditsmc cannot load (e.g. a floating base).
    """
    if not isinstance(name, str):
        raise ValueError(f"name must be a string, got {name!r}")
    if format not in _FORMATS:
        raise ValueError(f"format must be 'urdf' or 'mjcf', got {format!r}")
    if name in SPECS:
        gravity = SPECS[name]().gravity if format == "urdf" else None
        return load_arm(path(name, format), gravity=gravity)
    erd = _example_robot_data_path(name)
    if erd is None:
        extra = " (or, with example-robot-data installed, one of its robots)"
        raise ValueError(f"name must be one of {', '.join(map(repr, SPECS))}{extra}, got {name!r}")
    if format != "urdf":
        raise ValueError(f"example-robot-data's {name!r} is URDF only; use format='urdf'")
    return load_arm(erd)


def _example_robot_data_path(name: str) -> Path | None:
    """The URDF of example-robot-data's robot ``name``, or None when the package is absent or
    does not know the name. A floating-base robot is refused here, as its URDF does not say so."""
    try:
        from example_robot_data import robots_loader
    except ImportError:
        return None
    loader = getattr(robots_loader, "ROBOTS", {}).get(name)
    if loader is None or not getattr(loader, "urdf_filename", ""):
        return None
    if getattr(loader, "free_flyer", False):
        raise ValueError(f"example-robot-data's {name!r} has a floating base; ditsmc loads fixed-base arms")
    sub = "/".join(s for s in (loader.path, loader.urdf_subpath, loader.urdf_filename) if s)
    base = loader.model_path if getattr(loader, "model_path", None) else robots_loader.getModelPath(sub)
    return Path(base) / sub
