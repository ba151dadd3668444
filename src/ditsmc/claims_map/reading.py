"""The claims map read back from its stores: :func:`read_map` gathers every law's runs at each
point into a :class:`~ditsmc.claims_map.verdicts.PointData`, judges it
(:mod:`ditsmc.claims_map.verdicts`) and returns the :class:`ClaimsMap`; :func:`summary_line` is
the map in one line for the terminal."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..paper import PAPER_TS
from ..study import TABLE2_ORDER
from .definition import AXES, TABLE1_BETA, Axis, MapSettings
from .sweeps import GAINS_STORE, experiment_texts
from .verdicts import Difference, PointData, Verdict, difference, judge

__all__ = ["ClaimsMap", "read_map", "summary_line"]


@dataclass(frozen=True)
class ClaimsMap:
    """The map as read from its stores.

    Attributes
    ----------
    root : Path
        Where the stores were read.
    settings : MapSettings
    points : dict of str to dict of float to PointData
        Axis name -> coordinate -> the point's runs.
    beta_hat : dict of float to float
        zeta -> RMS of ADITSMC's beta_hat(k) (eq. 19) after the transient, replica 0 (units of s).
    s_rms : dict of float to float
        zeta -> RMS of ADITSMC's s(k) after the transient, replica 0.
    judged : dict
        Axis -> coordinate -> claim key -> :class:`Verdict` (:func:`judge`).
    diffs : dict
        Axis -> coordinate -> ``"mse"`` / ``"iafv"`` -> :class:`Difference` (:func:`difference`).
    axes : tuple of Axis
    runs : int
        Runs in the stores.
    elapsed : float
        Wall time of :func:`run_map`, s (0 when not run here).
    """

    root: Path
    settings: MapSettings
    points: dict[str, dict[float, PointData]]
    beta_hat: dict[float, float]
    s_rms: dict[float, float]
    runs: int
    elapsed: float = 0.0
    judged: dict[str, dict[float, dict[str, Verdict]]] = field(default_factory=dict)
    diffs: dict[str, dict[float, dict[str, Difference]]] = field(default_factory=dict)
    axes: tuple[Axis, ...] = AXES

    def summary_line(self) -> str:
        return summary_line(self)

    @property
    def beta_fixed(self) -> float:
        """DITSMC's switch in s units at Table 1's beta with the corrected scaling: beta Ts^2."""
        return TABLE1_BETA * PAPER_TS**2


def _metric(rec: Mapping[str, Any], key: str) -> float:
    v = rec["metrics"].get(key)
    return math.nan if v is None else float(v)


def read_map(root: str | Path, settings: MapSettings = MapSettings(), *, axes: Sequence[Axis] = AXES) -> ClaimsMap:
    """Read the map's stores under ``root`` (written by :func:`run_map` with ``settings`` and
    ``axes``).

    Raises
    ------
    ditsmc.experiments.StoreError
        A store is missing or is not one.
    ValueError
        A store lacks a replica or a point of the map.
    """
    from ..experiments import Store
    from ..results import SimulationResult

    root = Path(root)
    R = settings.seeds
    n_runs = 0
    # store name -> point coordinate (None: unswept) -> (R,) records
    recs: dict[str, dict[Any, list[Any]]] = {}
    for name in experiment_texts(settings, axes):
        if name == GAINS_STORE:
            continue
        store = Store.read(root / name)
        by: dict[Any, list[Any]] = {}
        for rec in store.records().values():
            point = rec["point"]
            key = next(iter(point.values())) if point else None
            by.setdefault(key, [None] * R)
            if not 0 <= rec["replica"] < R:
                raise ValueError(f"{store.root}: replica {rec['replica']} outside 0..{R - 1}")
            by[key][rec["replica"]] = rec
            n_runs += 1
        for key, lst in by.items():
            missing = [i for i, r in enumerate(lst) if r is None]
            if missing:
                raise ValueError(f"{store.root}: point {key!r} lacks replicas {missing} (rerun the sweep to complete it)")
        recs[name] = by

    def column(lst: list[Any]) -> tuple[np.ndarray, ...]:
        ok = np.array([r["status"] == "ok" for r in lst])
        for r in lst:
            if r["status"] == "ok" and not math.isfinite(_metric(r, "max_abs_e1")):
                raise ValueError(
                    f"a finished run has no max |e| after the transient: duration ({settings.duration:g} s) leaves "
                    f"no sample after transient ({settings.transient:g} s); make duration - transient at least "
                    f"one sample period ({PAPER_TS:g} s)")
        mse = np.array([_metric(r, "mse") for r in lst])
        iafv = np.array([_metric(r, "iafv") for r in lst])
        e = np.array([[_metric(r, "max_abs_e1"), _metric(r, "max_abs_e2")] for r in lst])
        return mse, iafv, e, ok

    points: dict[str, dict[float, PointData]] = {}
    for axis in axes:
        row: dict[float, PointData] = {}
        for coord in axis.coords:
            mse, iafv, e, ok = {}, {}, {}, {}
            for law in TABLE2_ORDER:
                by = recs[f"{axis.name}-{law}"]
                key = axis.value_of(coord) if law in axis.varied else None
                if key not in by:
                    raise ValueError(f"{root / f'{axis.name}-{law}'}: no runs at {axis.key} = {key!r}")
                mse[law], iafv[law], e[law], ok[law] = column(by[key])
            row[coord] = PointData(mse=mse, iafv=iafv, max_abs_error=e, ok=ok, replicas=R)
        points[axis.name] = row

    beta_hat: dict[float, float] = {}
    s_rms: dict[float, float] = {}
    gains = Store.read(root / GAINS_STORE) if any(a.name == "zeta" for a in axes) else None
    for rec in gains.records().values() if gains is not None else ():
        n_runs += 1
        if rec["status"] != "ok" or not rec["trajectory"]:
            continue
        res = SimulationResult.load(gains.root / rec["trajectory"])
        after = res.t >= settings.transient
        zeta = float(rec["point"]["controller.zeta"])
        beta_hat[zeta] = float(np.sqrt(np.mean(res.internals["beta_hat"][after] ** 2)))
        s_rms[zeta] = float(np.sqrt(np.mean(res.internals["s"][after] ** 2)))
    judged = {ax: {c: judge(d, settings) for c, d in row.items()} for ax, row in points.items()}
    diffs = {ax: {c: {m: difference(d, m, test=judged[ax][c][f"{m}_aditsmc_best"].tests.get("DITSMC"))
                      for m in ("mse", "iafv")} for c, d in row.items()} for ax, row in points.items()}
    return ClaimsMap(root=root, settings=settings, points=points, beta_hat=beta_hat, s_rms=s_rms, runs=n_runs,
                     judged=judged, diffs=diffs, axes=tuple(axes))


def summary_line(cmap: ClaimsMap) -> str:
    """One line for the terminal: points, runs, time, and how many claim-points hold, fail, or
    are not established."""
    n_points = sum(len(r) for r in cmap.points.values())
    judged = cmap.judged
    counts = {w: 0 for w in ("holds", "fails", "mixed", "not established")}
    for row in judged.values():
        for v in row.values():
            for x in v.values():
                counts[x.word] += 1
    return (f"claims map: {len(cmap.axes)} axes, {n_points} points, {cmap.runs} runs in {cmap.elapsed:.1f} s; "
            f"{counts['holds']} claim-points hold, {counts['fails']} fail, "
            + (f"{counts['mixed']} mixed, " if counts["mixed"] else "") + f"{counts['not established']} not established")
