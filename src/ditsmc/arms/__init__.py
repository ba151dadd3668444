"""Arms from files: rigid-body dynamics by pinocchio for any fixed-base tree of revolute and
prismatic joints (:func:`load_arm`, :class:`RigidBodyArm`), and a writer of URDF/MJCF from one
Python description (:class:`ChainSpec`).

The :class:`~ditsmc.model.Arm` protocol and the paper's :class:`~ditsmc.model.TwoLinkArm` live in
``ditsmc.model``.
"""

from .loader import load_arm
from .rigid_body import ArmTree, JointData, RigidBodyArm
from .writer import Body, ChainSpec, JointSpec, write_mjcf, write_urdf

__all__ = ["ArmTree", "Body", "ChainSpec", "JointData", "JointSpec", "RigidBodyArm", "load_arm",
           "write_mjcf", "write_urdf"]
