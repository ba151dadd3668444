"""The paper's study as set up here (``ditsmc.paper``): the rule that chose the unstated noise
level, checked by running it rather than by its result.

The report's ADITSMC IAFV equals the paper's 5.85e3 by construction (the noise level is chosen
so); asserting that would only restate the choice.  What can be wrong is the rule: that
``calibrate_noise`` finds the level where the IAFV of the default ADITSMC over 500 s (seed 0)
equals the target, and that ``PAPER_TORQUE_NOISE_STD`` is that level.
"""

import pytest

from ditsmc import Disturbance, PaperReference, evaluate, simulate
from ditsmc.paper import (
    PAPER_IAFV_ADITSMC,
    PAPER_TORQUE_NOISE_STD,
    calibrate_noise,
    make_controller,
)


def iafv_at(sd: float) -> float:
    """The rule's function, written out: IAFV (eq. 66) of the default ADITSMC on §4.2's
    reference over 500 s, seed 0, white torque noise of std ``sd``."""
    res = simulate(make_controller("ADITSMC"), PaperReference(), duration=500.0, seed=0,
                   disturbance=Disturbance(torque_noise_std=sd))
    return evaluate(res).iafv


def test_the_noise_level_is_the_root_of_the_calibration_rule():
    """calibrate_noise() returns the level where iafv_at(sd) = 5850 N*m: IAFV grows with the
    level (1.72e3 without noise, 134 N*m per 1e-3 N*m near the root), the returned level gives
    the target to within what brentq's xtol = 1e-5 allows (1.4 N*m; measured 0.002), and
    levels 1e-4 either side fall on either side of it.  The default constant is that level
    rounded to the three digits the report prints (0.03896 -> 0.039)."""
    sd = calibrate_noise()
    assert iafv_at(0.0) == pytest.approx(1.72e3, rel=5e-3)  # the paper.py comment
    assert iafv_at(sd) == pytest.approx(PAPER_IAFV_ADITSMC, abs=1.4)
    assert iafv_at(sd - 1e-4) < PAPER_IAFV_ADITSMC - 10 < PAPER_IAFV_ADITSMC + 10 < iafv_at(sd + 1e-4)
    assert PAPER_TORQUE_NOISE_STD == round(sd, 3)
