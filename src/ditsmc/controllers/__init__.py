"""Stage 3 -- controllers.  One file per law; all keep the contract of :class:`Controller`."""

from .aditsmc import ADITSMC
from .baselines import PID, ComputedTorque
from .base import Controller, SlidingModeController, StepInternals, sig
from .ditsmc import DITSMC
from .dsmc import DSMC
from .estimators import (DelayEstimate, Estimator, ExtendedStateObserver, FilteredDelayEstimate,
                         MomentumObserver)

__all__ = ["ADITSMC", "DITSMC", "DSMC", "PID", "ComputedTorque", "DelayEstimate", "Estimator",
           "ExtendedStateObserver", "FilteredDelayEstimate", "MomentumObserver", "Controller", "SlidingModeController", "StepInternals", "sig"]
