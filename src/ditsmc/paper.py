"""The paper's simulation study (§4) as named setups, with every unstated choice made explicit.

Each constant here is a choice the paper leaves open; the reproduction report lists them with
the reason for each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from .controllers import ADITSMC, DITSMC, DSMC
from .controllers.base import SlidingModeController
from .discretize import discretize
from .disturbances import Disturbance
from .model import TwoLinkArm
from .references import PaperReference, Reference, reference_by_name

__all__ = [
    "CONTROLLERS",
    "PAPER_DURATION",
    "PAPER_IAFV_ADITSMC",
    "PAPER_TABLE2",
    "PAPER_TORQUE_NOISE_STD",
    "PAPER_TS",
    "PaperSetup",
    "calibrate_noise",
    "make_controller",
    "setup",
]

PAPER_TS = 0.01  # Table 1
PAPER_DURATION = 500.0  # s; unstated; the figures reach t >= 320 s, two periods of 250 s
#: Paper's Table 2: (MSE in rad^2, IAFV in N*m).
PAPER_TABLE2 = {
    "ADITSMC": (2.19e-6, 5.85e3),
    "DITSMC": (4.37e-5, 1.37e4),
    "DSMC": (7.12e-4, 1.73e4),
}
PAPER_IAFV_ADITSMC = PAPER_TABLE2["ADITSMC"][1]
#: Standard deviation of the white torque noise d(k), N*m.  The paper does not state it; this
#: value makes the default ADITSMC's IAFV over 500 s (seed 0) equal the paper's 5.85e3:
#: ``calibrate_noise()`` returns 0.03896 (IAFV without noise is 1.72e3).
PAPER_TORQUE_NOISE_STD = 0.039
CONTROLLERS: dict[str, type[SlidingModeController]] = {"ADITSMC": ADITSMC, "DITSMC": DITSMC, "DSMC": DSMC}


def make_controller(
    name: str, *, formulation: Literal["corrected", "literal"] = "corrected", arm: TwoLinkArm | None = None,
    Ts: float = PAPER_TS, **gains: object,
) -> SlidingModeController:
    """One of the paper's controllers with Table 1 gains (override any by keyword)."""
    if name not in CONTROLLERS:
        raise ValueError(f"controller must be one of {sorted(CONTROLLERS)}, got {name!r}")
    model = discretize(arm or TwoLinkArm(), Ts)
    return CONTROLLERS[name](model, formulation=formulation, **gains)


@dataclass(frozen=True)
class PaperSetup:
    """A named run of §4: which reference, which disturbance, how long."""

    name: str
    reference: Reference
    disturbance: Disturbance = field(default_factory=lambda: Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD))
    duration: float = PAPER_DURATION
    seed: int = 0


def setup(name: Literal["paper", "complex"] = "paper", *, noise: float = PAPER_TORQUE_NOISE_STD) -> PaperSetup:
    """``"paper"``: §4.2's reference (Figures 3-10, Table 2); ``"complex"``: §4.3 (Figures 11-12)."""
    if name not in ("paper", "complex"):
        raise ValueError(f"setup must be 'paper' or 'complex', got {name!r}")
    return PaperSetup(name=name, reference=reference_by_name(name), disturbance=Disturbance(torque_noise_std=noise))


def calibrate_noise(*, target_iafv: float = PAPER_IAFV_ADITSMC, seed: int = 0, xtol: float = 1e-5) -> float:
    """The torque-noise level at which the default ADITSMC's IAFV on §4.2's reference over
    500 s equals ``target_iafv`` (the rule by which :data:`PAPER_TORQUE_NOISE_STD` was chosen).

    IAFV grows monotonically with the noise level (1.72e3 without noise, 8.7e3 at 0.06 N*m), so
    a bracketing root-finder on [0, 0.2] N*m converges.
    """
    from scipy.optimize import brentq

    from .metrics import evaluate
    from .simulation import simulate

    ctrl = make_controller("ADITSMC")

    def gap(sd: float) -> float:
        res = simulate(ctrl, PaperReference(), duration=PAPER_DURATION, seed=seed,
                       disturbance=Disturbance(torque_noise_std=sd))
        return evaluate(res).iafv - target_iafv

    return float(brentq(gap, 0.0, 0.2, xtol=xtol))
