"""What the claims map is: its axes (:class:`Axis`, :data:`AXES`), the claims judged at each of
their points (:data:`CLAIMS`) and how it runs (:class:`MapSettings`).  The first stage of
:mod:`ditsmc.claims_map`; every other imports it."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..paper import PAPER_TORQUE_NOISE_STD, PAPER_TS
from ..study import HEADLINE_BOUND, TABLE2_ORDER

__all__ = ["AXES", "CLAIMS", "REFERENCE_PERIOD", "TABLE1_BETA", "Axis", "MapSettings"]


#: Period of §4.2's reference, s (omega = 0.008 pi rad/s).
REFERENCE_PERIOD = 250.0
#: Table 1's switching gain beta (applied on the beta axis as beta_p = 0.05 * Ts^p, unscaled).
TABLE1_BETA = 0.05


@dataclass(frozen=True)
class Axis:
    """One axis of the map.

    Attributes
    ----------
    name : str
        Store-name prefix (``"zeta"``).
    key : str
        The swept dotted key of the experiment file.
    label : str
        For tables and figures.
    coords : tuple of float
        The axis' coordinates, as plotted.
    values : tuple of float
        The swept values (``values[i]`` at ``coords[i]``): equal to ``coords`` except on the
        beta axis, whose coordinate is the exponent p of beta = 0.05 Ts^p.
    varied : tuple of str
        The laws the key applies to; the others run once per replica at the axis' base.
    controller : dict
        Extra ``[controller]`` keys of the varied laws (the beta axis: ``beta_scaling = "none"``).
    torque_noise : float
        The axis' base torque-noise level, N*m (0 on the joint-angle noise axis, to see that
        kind alone).
    log : bool
        Logarithmic coordinate in the figures.
    """

    name: str
    key: str
    label: str
    coords: tuple[float, ...]
    values: tuple[float, ...]
    varied: tuple[str, ...]
    controller: Mapping[str, Any] = field(default_factory=dict)
    torque_noise: float = PAPER_TORQUE_NOISE_STD
    log: bool = False

    def value_of(self, coord: float) -> float:
        return self.values[self.coords.index(coord)]


_P = (0.0, 0.5, 1.0, 1.5, 2.0)
#: The map's axes: beta's scaling (p in beta * Ts^p, DSMC and DITSMC; p = 2 is the corrected
#: formulation's default, p = 0 beta as printed), zeta (Table 1's 100 down to where the reaching
#: term (Ts/zeta) s removes all of s in one sample, zeta = Ts), white torque noise (0-0.5 N*m),
#: white joint-angle measurement noise (0-1e-4 rad, no torque noise) and c of S = [c I, I].
AXES: tuple[Axis, ...] = (
    Axis("beta", "controller.beta", "p in β·Ts^p", _P, tuple(TABLE1_BETA * PAPER_TS**p for p in _P),
         ("DSMC", "DITSMC"), controller={"beta_scaling": "none"}),
    Axis("zeta", "controller.zeta", "ζ", (100.0, 10.0, 1.0, 0.1, 0.03, 0.01), (100.0, 10.0, 1.0, 0.1, 0.03, 0.01),
         ("ADITSMC",), log=True),
    Axis("torque", "disturbance.torque_noise_std", "torque noise σ (N·m)", (0.0, 0.01, 0.039, 0.1, 0.2, 0.5),
         (0.0, 0.01, 0.039, 0.1, 0.2, 0.5), TABLE2_ORDER),
    Axis("position", "disturbance.position_noise_std", "joint-angle noise σ (rad)", (0.0, 1e-6, 1e-5, 3e-5, 1e-4),
         (0.0, 1e-6, 1e-5, 3e-5, 1e-4), TABLE2_ORDER, torque_noise=0.0),
    Axis("c", "controller.c", "c (1/s)", (5.0, 10.0, 20.0, 40.0, 80.0), (5.0, 10.0, 20.0, 40.0, 80.0),
         TABLE2_ORDER, log=True),
)

#: The claims judged at each point: key -> what the paper claims.
CLAIMS: dict[str, str] = {
    "mse_aditsmc_best": "ADITSMC has the lowest MSE",
    "iafv_aditsmc_best": "ADITSMC has the lowest IAFV",
    "mse_dsmc_worst": "DSMC has the highest MSE",
    "iafv_dsmc_worst": "DSMC has the highest IAFV",
    "headline_paper": f"ADITSMC keeps |e| <= {HEADLINE_BOUND:g} rad per joint after the start-up",
}


@dataclass(frozen=True)
class MapSettings:
    """How the map runs.

    Attributes
    ----------
    duration : float
        Length of every run, s: the transient and 100 s after it by default.
    transient : float
        Start-up excluded from max |e|, s.
    seeds : int
        Replicas per point (>= 2).
    seed : int
        Root seed of every store.
    """

    duration: float = 120.0
    transient: float = 20.0
    seeds: int = 20
    seed: int = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.seeds, int) and not isinstance(self.seeds, bool) and self.seeds >= 2):
            raise ValueError(f"seeds must be an integer >= 2 (a paired test needs replicas), got {self.seeds!r}")
        for name in ("duration", "transient"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not self.duration > self.transient:
            raise ValueError(f"duration ({self.duration:g} s) must exceed transient ({self.transient:g} s)")
        if not (isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")

    def describe(self) -> str:
        return (f"{self.seeds} replicas per point, {self.duration:g} s per run ({self.duration - self.transient:g} s "
                f"after a {self.transient:g} s transient), root seed {self.seed}")
