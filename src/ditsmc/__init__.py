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
from .controllers import ADITSMC, DITSMC, DSMC, Controller, SlidingModeController, StepInternals, sig
from .discretize import DiscreteModel, discretize, zoh
from .disturbances import Disturbance
from .metrics import Metrics, evaluate, iafv, mse
from .model import Arm, TwoLinkArm
from .mujoco_plant import MujocoPlant
from .references import ComplexReference, FunctionReference, PaperReference, SampledReference
from .results import SimulationDiverged, SimulationResult
from .simulation import simulate

__version__ = "0.1.0"

__all__ = [
    "ADITSMC", "BatchResult", "DITSMC", "DSMC", "Arm", "DesignCheck", "Scenario", "check_design",
    "simulate_batch", "ComplexReference", "Controller", "DiscreteModel",
    "Disturbance", "FunctionReference", "Metrics", "MujocoPlant", "PaperReference", "SampledReference",
    "SimulationDiverged", "SimulationResult", "SlidingModeController", "StepInternals",
    "TwoLinkArm", "discretize", "evaluate", "iafv", "mse", "sig", "simulate", "zoh",
]
