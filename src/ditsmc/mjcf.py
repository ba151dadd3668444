"""The paper's arm as a MuJoCo model (MJCF text), for an independent check and as a plant.

MuJoCo is an optional dependency (``pip install 'ditsmc[mujoco]'``); this module only writes
text and never imports it.
"""

from __future__ import annotations

from ._validation import positive_float
from .model import LinkData

__all__ = ["two_link_mjcf"]

_INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")


def two_link_mjcf(*, timestep: float = 0.005, integrator: str = "RK4", **links: float) -> str:
    """MJCF of the planar two-link arm of :meth:`ditsmc.TwoLinkArm.from_links`.

    Two hinges about z, links along x, gravity along -y (angles from the horizontal), no
    contacts, damping or armature: its M(q), C(q, qd) qd + G(q) equal the lumped model's
    (``tests/test_model.py`` checks 1e-10).

    Parameters
    ----------
    timestep : float
        MuJoCo's physics step, s (> 0).
    integrator : {"Euler", "RK4", "implicit", "implicitfast"}
    **links : float
        Fields of :class:`ditsmc.model.LinkData` (``m1, l1, lc1, I1, m2, lc2, I2, g``); MuJoCo
        also needs I1, I2 > 0.

    Returns
    -------
    str
        The MJCF document; every number is written as a plain decimal (the validated float),
        whatever the argument's type (``np.float64``, ``int``, a numeric string).

    Raises
    ------
    ValueError
        Naming the argument, if a link value is out of range (see ``LinkData``), ``I1`` or
        ``I2`` is 0, ``timestep`` is not a finite number > 0, or ``integrator`` is unknown.
    """
    k = LinkData(**links)
    for name in ("I1", "I2"):
        positive_float(name, getattr(k, name))  # MuJoCo refuses a zero inertia
    # Write the validated Python floats, never the raw arguments: repr(np.float64(10)) is
    # "np.float64(10.0)" and repr("10") is "'10'", neither of which MuJoCo can parse.
    timestep = repr(positive_float("timestep", timestep))
    m1, l1, lc1, I1, m2, lc2, I2 = (repr(v) for v in (k.m1, k.l1, k.lc1, k.I1, k.m2, k.lc2, k.I2))
    g = k.g
    if not isinstance(integrator, str) or integrator not in _INTEGRATORS:
        raise ValueError(
            f"integrator must be one of {', '.join(map(repr, _INTEGRATORS))}, got {integrator!r}"
        )
    minus_g = repr(-float(g))
    # MuJoCo wants a full 3-D inertia; only the z entry matters for hinges about z.
    return f"""<mujoco model="ditsmc two-link arm">
  <compiler angle="radian"/>
  <option gravity="0 {minus_g} 0" timestep="{timestep}" integrator="{integrator}"/>
  <worldbody>
    <body name="link1">
      <joint name="j1" type="hinge" axis="0 0 1"/>
      <inertial pos="{lc1} 0 0" mass="{m1}" diaginertia="{I1} {I1} {I1}"/>
      <body name="link2" pos="{l1} 0 0">
        <joint name="j2" type="hinge" axis="0 0 1"/>
        <inertial pos="{lc2} 0 0" mass="{m2}" diaginertia="{I2} {I2} {I2}"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
