"""Stage 3 -- controllers.  One file per law; all keep the contract of :class:`Controller`."""

from .aditsmc import ADITSMC
from .base import Controller, SlidingModeController, StepInternals, sig
from .ditsmc import DITSMC
from .dsmc import DSMC

__all__ = ["ADITSMC", "DITSMC", "DSMC", "Controller", "SlidingModeController", "StepInternals", "sig"]
