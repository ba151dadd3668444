"""The shipped arms described once (:class:`~ditsmc.arms.ChainSpec`); their URDF and MJCF files in
this folder are written from these by ``python -m ditsmc.robots.build`` and a test checks they
are up to date.
"""

from __future__ import annotations

import math

from ..arms.writer import Body, ChainSpec, JointSpec
from ..model import LinkData

__all__ = ["SPECS", "panda_spec", "paper_spec", "planar3_spec"]


def paper_spec(**links: float) -> ChainSpec:
    """The paper's planar two-link arm from :class:`~ditsmc.model.LinkData` (``TwoLinkArm.from_links``).

    The same layout as :func:`ditsmc.mjcf.two_link_mjcf`: hinges about z, links along x,
    gravity along -y, so the angles are measured from the horizontal as in the paper. Each
    link's inertia about its centre of mass is ``I`` about every axis (only the z entry acts).
    """
    k = LinkData(**links)
    comment = (
        "The paper's two-link arm (ditsmc.model.LinkData, TwoLinkArm.from_links): hinges about z,\n"
        f"links along x, gravity {k.g!r} m/s^2 along -y (angles from the horizontal).\n"
        f"URDF has no gravity field: load this URDF with load_arm(path, gravity=(0, -{k.g!r}, 0));\n"
        "ditsmc.robots.load('paper') does. Written by ditsmc (python -m ditsmc.robots.build)."
    )
    return ChainSpec(
        name="paper",
        bodies=(
            Body("link1", joint=JointSpec("j1", "continuous", axis=(0, 0, 1)),
                 mass=k.m1, com=(k.lc1, 0, 0), inertia=(k.I1, k.I1, k.I1, 0, 0, 0)),
            Body("link2", parent="link1", joint=JointSpec("j2", "continuous", axis=(0, 0, 1)),
                 xyz=(k.l1, 0, 0), mass=k.m2, com=(k.lc2, 0, 0), inertia=(k.I2, k.I2, k.I2, 0, 0, 0)),
        ),
        gravity=(0.0, -k.g, 0.0),
        comment=comment,
    )


def _rod(mass: float, length: float, radius: float = 0.03) -> tuple[float, ...]:
    """Inertia of a solid cylinder along x about its centre, (ixx, iyy, izz, 0, 0, 0)."""
    axial = 0.5 * mass * radius**2
    transverse = mass * (3 * radius**2 + length**2) / 12
    return (axial, transverse, transverse, 0.0, 0.0, 0.0)


def planar3_spec() -> ChainSpec:
    """A planar three-joint arm in the vertical x-z plane: links of 0.5, 0.4 and 0.3 m along x,
    solid aluminium-like cylinders of 3, 2 and 1 kg (radius 3 cm) with their centres of mass at
    mid-length, hinges about -y (so a positive angle lifts the link, angles from the
    horizontal), gravity -9.81 m/s^2 along z, joint ranges ±pi, torque limits 80, 40 and 15 N*m
    (about 2.5, 4.3 and 10 times the torque that holds the arm out horizontally: 31.4, 9.3 and
    1.5 N*m).
    """
    lengths, masses, efforts = (0.5, 0.4, 0.3), (3.0, 2.0, 1.0), (80.0, 40.0, 15.0)
    bodies = []
    parent, offset = None, 0.0
    for i, (length, mass, effort) in enumerate(zip(lengths, masses, efforts), start=1):
        bodies.append(Body(
            f"link{i}", parent=parent,
            joint=JointSpec(f"joint{i}", "revolute", axis=(0, -1, 0), lower=-math.pi, upper=math.pi, effort=effort),
            xyz=(offset, 0, 0), mass=mass, com=(length / 2, 0, 0), inertia=_rod(mass, length),
        ))
        parent, offset = f"link{i}", length
    return ChainSpec(
        name="planar3", bodies=tuple(bodies), gravity=(0.0, 0.0, -9.81),
        comment=("A planar three-joint arm (ditsmc.robots.specs.planar3_spec): links 0.5, 0.4, 0.3 m,\n"
                 "3, 2, 1 kg, torque limits 80, 40, 15 N*m, gravity -9.81 m/s^2 along z.\n"
                 "Written by ditsmc (python -m ditsmc.robots.build)."),
    )


# Franka Emika Panda, arm only (no hand, no meshes).
#   Kinematics, joint limits, damping: franka_description in https://github.com/frankaemika/franka_ros
#     (robots/common/franka_arm.xacro at commit b2a62ff6052db4deff8b5ad734658deea2403390,
#      robots/panda/joint_limits.yaml), licence Apache-2.0 (franka_description/package.xml).
#   Inertial parameters: franka_description robots/common/inertial.yaml (commit c11f000c2737),
#     which states they are not official but the identification of C. Gaz, M. Cognetti,
#     A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification of the Franka Emika
#     Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based Optimization",
#     IEEE RA-L 4(4), 2019.
_PANDA_JOINTS = (  # origin xyz, origin rpy, lower, upper, velocity, effort
    ((0, 0, 0.333), (0, 0, 0), -2.8973, 2.8973, 2.1750, 87.0),
    ((0, 0, 0), (-math.pi / 2, 0, 0), -1.7628, 1.7628, 2.1750, 87.0),
    ((0, -0.316, 0), (math.pi / 2, 0, 0), -2.8973, 2.8973, 2.1750, 87.0),
    ((0.0825, 0, 0), (math.pi / 2, 0, 0), -3.0718, -0.0698, 2.1750, 87.0),
    ((-0.0825, 0.384, 0), (-math.pi / 2, 0, 0), -2.8973, 2.8973, 2.6100, 12.0),
    ((0, 0, 0), (math.pi / 2, 0, 0), -0.0175, 3.7525, 2.6100, 12.0),
    ((0.088, 0, 0), (math.pi / 2, 0, 0), -2.8973, 2.8973, 2.6100, 12.0),
)
_PANDA_INERTIALS = (  # mass, com xyz, (ixx, iyy, izz, ixy, ixz, iyz); link0 first
    (0.629769, (-0.041018, -0.00014, 0.049974), (0.00315, 0.00388, 0.004285, 8.2904e-07, 0.00015, 8.2299e-06)),
    (4.970684, (0.003875, 0.002081, -0.04762), (0.70337, 0.70661, 0.0091170, -0.00013900, 0.0067720, 0.019169)),
    (0.646926, (-0.003141, -0.02872, 0.003495), (0.0079620, 2.8110e-02, 2.5995e-02, -3.9250e-3, 1.0254e-02, 7.0400e-04)),
    (3.228604, (2.7518e-02, 3.9252e-02, -6.6502e-02), (3.7242e-02, 3.6155e-02, 1.0830e-02, -4.7610e-03, -1.1396e-02, -1.2805e-02)),
    (3.587895, (-5.317e-02, 1.04419e-01, 2.7454e-02), (2.5853e-02, 1.9552e-02, 2.8323e-02, 7.7960e-03, -1.3320e-03, 8.6410e-03)),
    (1.225946, (-1.1953e-02, 4.1065e-02, -3.8437e-02), (3.5549e-02, 2.9474e-02, 8.6270e-03, -2.1170e-03, -4.0370e-03, 2.2900e-04)),
    (1.666555, (6.0149e-02, -1.4117e-02, -1.0517e-02), (1.9640e-03, 4.3540e-03, 5.4330e-03, 1.0900e-04, -1.1580e-03, 3.4100e-04)),
    (7.35522e-01, (1.0517e-02, -4.252e-03, 6.1597e-02), (1.2516e-02, 1.0027e-02, 4.8150e-03, -4.2800e-04, -1.1960e-03, -7.4100e-04)),
)
PANDA_DAMPING = 0.003  # N*m*s/rad, <dynamics damping="0.003" friction="0.0"> on every joint


def panda_spec() -> ChainSpec:
    """The 7-joint Franka Emika Panda arm (no hand), from Franka's franka_description (see the
    comment in the files for the source and licence); gravity -9.81 m/s^2 along z."""
    m0, c0, i0 = _PANDA_INERTIALS[0]
    bodies = [Body("panda_link0", mass=m0, com=c0, inertia=i0)]
    for k, ((xyz, rpy, lo, hi, vel, eff), (mass, com, inertia)) in enumerate(
            zip(_PANDA_JOINTS, _PANDA_INERTIALS[1:]), start=1):
        bodies.append(Body(
            f"panda_link{k}", parent=f"panda_link{k - 1}",
            joint=JointSpec(f"panda_joint{k}", "revolute", axis=(0, 0, 1), lower=lo, upper=hi,
                            effort=eff, velocity=vel, damping=PANDA_DAMPING),
            xyz=xyz, rpy=rpy, mass=mass, com=com, inertia=inertia,
        ))
    comment = (
        "Franka Emika Panda, 7-joint arm without hand and without meshes.\n"
        "Kinematics, joint limits (position, velocity, torque 87/87/87/87/12/12/12 N*m) and joint\n"
        "damping from Franka's franka_description (https://github.com/frankaemika/franka_ros,\n"
        "franka_description/robots/common/franka_arm.xacro and robots/panda/joint_limits.yaml),\n"
        "Copyright Franka Emika GmbH, licensed under the Apache License, Version 2.0\n"
        "(http://www.apache.org/licenses/LICENSE-2.0); this file is a derived work in another format.\n"
        "Inertial parameters from franka_description/robots/common/inertial.yaml, which states they\n"
        "are not official but the identification by C. Gaz, M. Cognetti, A. Oliva, P. Robuffo\n"
        "Giordano and A. De Luca (IEEE Robotics and Automation Letters 4(4), 2019).\n"
        "Gravity -9.81 m/s^2 along z. Written by ditsmc (python -m ditsmc.robots.build)."
    )
    return ChainSpec(name="panda", bodies=tuple(bodies), gravity=(0.0, 0.0, -9.81), comment=comment)


SPECS = {"paper": paper_spec, "planar3": planar3_spec, "panda": panda_spec}
