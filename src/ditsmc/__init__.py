"""ditsmc -- discrete-time (integral terminal) sliding-mode trajectory control of manipulators.

The package reads as the data flows: model -> discretize -> controllers -> simulate -> metrics
-> report.

>>> import ditsmc
>>> model = ditsmc.discretize(ditsmc.TwoLinkArm(), Ts=0.01)
>>> ctrl = ditsmc.ADITSMC(model)
>>> res = ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=1.0)
>>> res.u.shape
(100, 2)
"""

from .batch import BatchResult, Scenario, simulate_batch
from .check import DesignCheck, check_design
from .controllers import (
    ADITSMC,
    DITSMC,
    DSMC,
    Controller,
    SlidingModeController,
    StepInternals,
    sig,
)
from .discretize import DiscreteModel, discretize, zoh
from .disturbances import Disturbance
from .metrics import Metrics, evaluate, iafv, mse
from .model import Arm, TwoLinkArm
from .mujoco_plant import MujocoPlant
from .references import (
    ComplexReference,
    FunctionReference,
    PaperReference,
    SampledReference,
)
from .results import SimulationDiverged, SimulationResult
from .simulation import simulate

__version__ = "0.1.0"

# Arms from files need pinocchio (about 0.2 s to import): loaded on first use, so the paper's
# study and the CLI do not pay for it.
_LAZY = {"load_arm": "ditsmc.arms", "RigidBodyArm": "ditsmc.arms", "robots": None}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module = importlib.import_module(_LAZY[name] or f"ditsmc.{name}")
        value = module if _LAZY[name] is None else getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ditsmc' has no attribute {name!r}")

__all__ = [
    "ADITSMC",
    "DITSMC",
    "DSMC",
    "Arm",
    "BatchResult",
    "ComplexReference",
    "Controller",
    "DesignCheck",
    "DiscreteModel",
    "Disturbance",
    "FunctionReference",
    "Metrics",
    "MujocoPlant",
    "PaperReference",
    "RigidBodyArm",
    "SampledReference",
    "Scenario",
    "SimulationDiverged",
    "SimulationResult",
    "SlidingModeController",
    "StepInternals",
    "TwoLinkArm",
    "check_design",
    "discretize",
    "evaluate",
    "iafv",
    "load_arm",
    "mse",
    "robots",
    "sig",
    "simulate",
    "simulate_batch",
    "zoh",
]
