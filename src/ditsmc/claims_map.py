"""Where the paper's claims hold: a map over beta's scaling, zeta, the noise and c (issue 11 §7).

Each axis of the map is a sweep of the experiments machinery (:mod:`ditsmc.experiments`): one
experiment per axis and control law, built as TOML text here, checked by
:func:`ditsmc.experiments.parse_text` and the :class:`~ditsmc.experiments.Builder` exactly as a
file given to ``ditsmc sweep`` is, and run by :func:`ditsmc.experiments.run_sweep` (local
executor) into a store of its own.  ``ditsmc reproduce`` writes the stores to
``OUT/claims_map/<axis>-<law>/`` beside the experiment files ``OUT/claims_map/<axis>-<law>.toml``,
so ``ditsmc summarize OUT/claims_map/zeta-ADITSMC`` reads one, and
``ditsmc sweep OUT/claims_map/zeta-ADITSMC.toml --out DIR`` reruns it bit for bit.

The map is read back from the stores (:func:`read_map`) and judged point by point
(:func:`judge`):

* the four ordering claims of Table 2 (ADITSMC lowest MSE / IAFV, DSMC highest MSE / IAFV) by
  the rule of :func:`ditsmc.seed_stats.paired_claims` -- the Wilcoxon signed-rank test,
  one-sided, paired by replica (:data:`ditsmc.seed_stats.PAIRED_TEST`), every pair of a claim
  significant at :data:`~ditsmc.seed_stats.ALPHA` for "holds", one pair significant the other
  way for "fails" -- but over every replica: a diverged run counts as worse than any finished
  one, and "has the lowest" cannot hold for a law that diverged in any replica;
* the headline (ADITSMC's max |e| per joint after the transient <= 0.004 rad, §4.3), a bound
  on every run: "holds" when every replica finished within it, "fails" when one diverged or the
  median of max_j |e_j| - 0.004 is significantly above zero (one-sample signed-rank), otherwise
  "mixed (k of R above)";
* whether ADITSMC differs from DITSMC at all: the same test, two-sided, on their MSE and IAFV,
  and the effect beside the noise: |median paired difference| over the seed-to-seed standard
  deviation of DITSMC's metric (> 1: their runs differ by more than the noise moves one of them).

Replica r of every store has the same noise seed (``seed_scope = "replica"``, one root seed), so
runs of different stores at the same replica are paired.  A point without noise (torque and
joint-angle noise both 0) gives every replica the same run: the replicas are then one
observation, not independent ones, and the point is judged by that one deterministic run (the
sign of each difference), said so in the verdict.

Stages, as the data flows: :func:`experiment_texts` -> :func:`run_map` (sweeps into stores) ->
:func:`read_map` (stores -> :class:`ClaimsMap`) -> :func:`judge` -> :func:`draw` (figures,
matplotlib imported there) and :func:`report_section` (Markdown).
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .paper import PAPER_TORQUE_NOISE_STD, PAPER_TS
from .seed_stats import (
    ALPHA,
    PAIRED_TEST,
    PairedTest,
    SeedTable,
    paired_test,
)
from .study import HEADLINE_BOUND, TABLE2_ORDER, md_cell

__all__ = [
    "AXES", "CLAIMS", "FIGURE_KEYS", "GAINS_STORE", "Axis", "ClaimsMap", "Difference", "MapSettings", "PointData", "Verdict",
    "difference", "draw", "experiment_texts", "judge", "load_text", "read_map", "report_section", "run_map",
    "settings_for", "sibling", "summary_line", "sweep_steps", "swept_beside", "verdict_table", "with_claims_map", "write",
]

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


# ====================================================================== experiments
def _toml(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(float(v))


def _experiment_text(axis: Axis, law: str, settings: MapSettings, *, keep: bool = False,
                     seeds: int | None = None, grid: bool | None = None) -> str:
    varied = law in axis.varied if grid is None else grid
    ctrl = {"law": law, **(axis.controller if varied else {})}
    dist: dict[str, Any] = {"torque_noise_std": axis.torque_noise}
    lines = [f"# ditsmc claims map, axis {axis.name!r} ({axis.label}), {law}"
             + ("" if varied else " at the axis' base (the axis does not apply to it)"),
             "# written by ditsmc reproduce (ditsmc.claims_map); rerun: ditsmc sweep THIS.toml --out DIR", "",
             "[arm]", 'name = "paper"', "", "[controller]", *(f"{k} = {_toml(v)}" for k, v in ctrl.items()), "",
             "[reference]", 'kind = "paper"', "", "[disturbance]", *(f"{k} = {_toml(v)}" for k, v in dist.items()), "",
             "[run]", f"duration = {_toml(settings.duration)}", f"transient = {_toml(settings.transient)}",
             f"seed = {settings.seed}", f"keep_trajectories = {'true' if keep else 'false'}", "", "[sweep]"]
    if varied:
        lines.append(f'grid = {{ "{axis.key}" = {_toml(axis.values)} }}')
    lines += [f"seeds = {settings.seeds if seeds is None else seeds}", 'seed_scope = "replica"', ""]
    return "\n".join(lines)


#: The store of ADITSMC's kept trajectories along the zeta axis (one replica), for beta_hat.
GAINS_STORE = "zeta-ADITSMC-gains"


def experiment_texts(settings: MapSettings = MapSettings(), axes: Sequence[Axis] = AXES) -> dict[str, str]:
    """Every experiment of the map: store name (``"<axis>-<law>"``) -> TOML text.

    Plus, when ``axes`` has one named ``"zeta"``, :data:`GAINS_STORE`: ADITSMC along it at
    replica 0 with its trajectories kept (beta_hat(k) of eq. 19 is read from them).
    """
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        raise ValueError(f"axes must have distinct names, got {names}")
    out = {f"{axis.name}-{law}": _experiment_text(axis, law, settings) for axis in axes for law in TABLE2_ORDER}
    zeta = next((a for a in axes if a.name == "zeta"), None)
    if zeta is not None:
        out[GAINS_STORE] = _experiment_text(zeta, "ADITSMC", settings, keep=True, seeds=1)
    return out


def load_text(text: str, name: str) -> tuple[Any, Any]:
    """:func:`ditsmc.experiments.load` for a file's text: parse and check it, build every grid
    point, resolve it.  ``name`` is recorded as the file's path in the store's manifest.

    Raises
    ------
    ditsmc.experiments.ConfigError
    """
    from .experiments import parse_text
    from .experiments.build import prepare

    return prepare(parse_text(text, name=name, path=Path(name)))


def sweep_steps(root: str | Path, settings: MapSettings = MapSettings(), *, axes: Sequence[Axis] = AXES,
                workers: int | None = None, log: Callable[[str], None] | None = None) -> list[Callable[[], None]]:
    """:func:`run_map`'s experiments, one callable each, to be called in order (by :func:`run_map`,
    or submitted one by one to a thread, which ``ditsmc reproduce`` can then stop between two of
    them).  Each writes ``root/<name>.toml`` and sweeps into the store ``root/<name>/``."""
    from .experiments import run_sweep
    from .results import atomic_write

    root = Path(root)

    def step(name: str, text: str) -> None:
        root.mkdir(parents=True, exist_ok=True)
        atomic_write(root / f"{name}.toml", lambda fh: fh.write(text), mode="w")
        exp, builder = load_text(text, f"claims_map/{name}.toml")
        done = run_sweep(exp, builder, root / name, executor="local", workers=workers)
        if log is not None:
            log(f"claims map: {done.line()}")

    return [lambda name=name, text=text: step(name, text) for name, text in experiment_texts(settings, axes).items()]


def run_map(root: str | Path, settings: MapSettings = MapSettings(), *, axes: Sequence[Axis] = AXES,
            workers: int | None = None, log: Callable[[str], None] | None = None) -> float:
    """Run every experiment of the map into ``root``: ``root/<name>.toml`` and the store
    ``root/<name>/`` (created, or resumed if made from the same file).

    Returns
    -------
    float
        Wall time, s.
    """
    Path(root).mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    for step in sweep_steps(root, settings, axes=axes, workers=workers, log=log):
        step()
    return time.perf_counter() - start


# ====================================================================== reading the stores
@dataclass(frozen=True)
class PointData:
    """Every law's metrics at one point of one axis, by replica.

    Attributes
    ----------
    mse, iafv : dict of str to ndarray (R,)
    max_abs_error : dict of str to ndarray (R, 2)
    ok : dict of str to ndarray (R,) bool
    replicas : int
    """

    mse: dict[str, np.ndarray]
    iafv: dict[str, np.ndarray]
    max_abs_error: dict[str, np.ndarray]
    ok: dict[str, np.ndarray]
    replicas: int

    def table(self, settings: MapSettings) -> SeedTable:
        """As a :class:`~ditsmc.seed_stats.SeedTable` (replica r as seed r)."""
        return SeedTable(seeds=tuple(range(self.replicas)), mse=self.mse, iafv=self.iafv,
                         max_abs_error=self.max_abs_error, ok=self.ok, transient=settings.transient,
                         horizon=settings.duration)

    @property
    def deterministic(self) -> bool:
        """True when every replica of every law gave the same metrics (no noise at the point)."""
        return all(np.ptp(a) == 0 for d in (self.mse, self.iafv) for a in d.values()) and all(
            np.all(self.ok[name]) for name in self.ok)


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
    from .experiments import Store
    from .results import SimulationResult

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


# ====================================================================== verdicts
@dataclass(frozen=True)
class Verdict:
    """One claim at one point.

    Attributes
    ----------
    holds : bool or None
        True "holds", False "fails", None "not established" (or no run finished).
    evidence : str
    deterministic : bool
        Judged from one noise-free run (every replica identical), not by the test.
    tests : dict of str to PairedTest
        The tests behind it (pair or ``"bound"`` -> test).
    diverged : int
        Replicas with a diverged run (of any law for an ordering claim, of ADITSMC for the
        headline); an ordering claim counts them, as worse than any finished run.
    label : str or None
        The headline's "mixed (k of R above)" (``holds`` None).
    """

    holds: bool | None
    evidence: str
    deterministic: bool = False
    tests: Mapping[str, PairedTest] = field(default_factory=dict)
    diverged: int = 0
    label: str | None = None

    @property
    def word(self) -> str:
        """"holds", "fails", "not established", or "mixed" (the headline: some replicas above
        the bound, see :func:`judge`)."""
        if self.holds is None and self.label is not None:
            return "mixed"
        return {True: "holds", False: "fails", None: "not established"}[self.holds]

    @property
    def cell(self) -> str:
        """The word with its detail, for a table cell."""
        text = self.label if self.word == "mixed" and self.label else self.word
        if self.deterministic:
            text += " (noise-free)"
        if self.diverged:
            text += f" ({self.diverged} replicas with a diverged run)"
        return text


@dataclass(frozen=True)
class Difference:
    """ADITSMC against DITSMC at one point, for one metric.

    Attributes
    ----------
    p_two_sided : float
        Wilcoxon signed-rank, two-sided (twice the smaller one-sided p, at most 1).
    relative : float
        Median over replicas of (ADITSMC - DITSMC) / DITSMC.
    effect : float
        |median of ADITSMC - DITSMC| / standard deviation over replicas of DITSMC's metric
        (inf when that is 0 and the difference is not).
    differs : bool
        Significant (p < ALPHA; for a noise-free point: unequal) and effect > 1: the two runs
        differ by more than the noise moves one of them.
    """

    p_two_sided: float
    relative: float
    effect: float
    differs: bool


def _deterministic_ordering(d: PointData, key: str) -> Verdict:
    metric, who = key.split("_")[0], key.split("_")[1].upper()
    values = {n: float(getattr(d, metric)[n][0]) for n in TABLE2_ORDER}
    others = [v for n, v in values.items() if n != who]
    holds = all(values[who] < v for v in others) if key.endswith("best") else all(values[who] > v for v in others)
    shown = ", ".join(f"{n} {values[n]:.6g}" for n in TABLE2_ORDER)
    return Verdict(holds, f"one noise-free run: {shown}", deterministic=True)


def _diverged_note(d: PointData) -> str:
    """"k of R replicas diverged (LAW k, ...)", or "" when every run finished."""
    bad = {n: int(np.count_nonzero(~d.ok[n])) for n in TABLE2_ORDER}
    if not any(bad.values()):
        return ""
    rows = int(np.count_nonzero(~np.logical_and.reduce([d.ok[n] for n in TABLE2_ORDER])))
    return (f"{rows} of {d.replicas} replicas have a diverged run ("
            + ", ".join(f"{n} {k}" for n, k in bad.items() if k) + "), each counted as worse than any finished run")


def _ordering(d: PointData, *, alpha: float, known: Mapping[str, Verdict] | None = None) -> dict[str, Verdict]:
    """The four ordering claims over every replica, diverged runs included.

    Unlike :func:`ditsmc.seed_stats.paired_claims` (Table 2, which leaves diverged seeds out) a
    diverged run is not dropped: it scores worse than any finished run (a value above every
    finished one at the point, so that a pair where only one law diverged is a difference larger
    than any between finished runs, and a pair where both diverged a tie), and a claim that a law
    has the lowest metric cannot hold where that law diverged in any replica ("not established"
    at best).  The evidence says how many replicas had a diverged run.  ``known``: this point's
    verdicts at another alpha (:func:`judge`'s), whose tests are taken instead of computed again.
    """
    note = _diverged_note(d)
    out: dict[str, Verdict] = {}
    for metric in ("mse", "iafv"):
        raw = getattr(d, metric)
        finite = np.concatenate([raw[n][d.ok[n]] for n in TABLE2_ORDER])
        finite = finite[np.isfinite(finite)]
        worst = 2.0 * float(np.max(np.abs(finite))) + 1.0 if finite.size else 1.0
        vals = {n: np.where(d.ok[n] & np.isfinite(raw[n]), raw[n], worst) for n in TABLE2_ORDER}
        for who, role in (("ADITSMC", "best"), ("DSMC", "worst")):
            key = f"{metric}_{who.lower()}_{role}"
            tests: dict[str, PairedTest] = {}
            parts = []
            for other in (n for n in TABLE2_ORDER if n != who):
                lo, hi = (who, other) if role == "best" else (other, who)
                t = known[key].tests[other] if known is not None else paired_test(vals[lo], vals[hi])
                tests[other] = t
                parts.append(f"{lo} < {hi} in {100 * t.fraction:.0f} % of {t.n} replicas "
                             f"(p = {t.p_less:.2g}; reverse p = {t.p_greater:.2g})")
            holds: bool | None
            if all(t.p_less < alpha for t in tests.values()):
                holds = True
            elif any(t.p_greater < alpha for t in tests.values()):
                holds = False
            else:
                holds = None
            if holds is True and role == "best" and not np.all(d.ok[who]):
                holds = None  # the lowest metric is not claimed for a law that diverged
            out[key] = Verdict(holds, "; ".join(parts + ([note] if note else [])), tests=tests,
                               diverged=int(np.count_nonzero(~np.logical_and.reduce([d.ok[n] for n in TABLE2_ORDER]))))
    return {k: out[k] for k in ("mse_aditsmc_best", "iafv_aditsmc_best", "mse_dsmc_worst", "iafv_dsmc_worst")}


def _headline(d: PointData, *, det: bool, alpha: float, bound: float, known: Verdict | None = None) -> Verdict:
    """The headline, a bound on every run: see :func:`judge`."""
    e = np.max(d.max_abs_error["ADITSMC"], axis=1)
    ok = d.ok["ADITSMC"]
    R = d.replicas
    if not np.all(ok):
        k = int(np.count_nonzero(~ok))
        return Verdict(False, f"ADITSMC diverged in {k} of {R} replicas", diverged=k)
    if det:
        return Verdict(bool(e[0] <= bound), f"one noise-free run: max |e| = {e[0]:.3g} rad", deterministic=True)
    above = int(np.count_nonzero(e > bound))
    t = known.tests["bound"] if known is not None else paired_test(e, np.full_like(e, bound))
    evidence = (f"max |e| median {np.median(e):.3g} rad, worst {np.max(e):.3g} rad; above {bound:g} in {above} of "
                f"{R} replicas (median above: p = {t.p_greater:.2g})")
    if above == 0:
        return Verdict(True, evidence, tests={"bound": t})
    if t.p_greater < alpha:
        return Verdict(False, evidence, tests={"bound": t})
    return Verdict(None, evidence, tests={"bound": t}, label=f"mixed ({above} of {R} above)")


def judge(d: PointData, settings: MapSettings, *, alpha: float = ALPHA,
          bound: float = HEADLINE_BOUND, known: Mapping[str, Verdict] | None = None) -> dict[str, Verdict]:
    """Every claim of :data:`CLAIMS` at one point.

    * The ordering claims: :func:`_ordering` (every replica, a diverged run worse than any
      finished one), or at a noise-free point the one run's order.
    * The headline, a bound on every run (per run, per joint): "holds" when ADITSMC finished in
      every replica and stayed within ``bound`` in every one; "fails" when it diverged in any
      replica, or the median of max_j |e_j| - bound over the replicas is significantly above 0
      (one-sample signed-rank, p < ``alpha``); otherwise "mixed (k of R above)": some replicas
      exceed the bound but not a significant majority.  At a noise-free point: the one run.

    ``known``: this point's verdicts judged before (at another ``alpha``, the same ``bound``):
    their signed-rank tests do not depend on alpha and are reused, not computed again
    (:func:`bonferroni_changes` judges every point a second time).
    """
    det = d.deterministic
    if det:
        out = {key: _deterministic_ordering(d, key) for key in CLAIMS if key != "headline_paper"}
    else:
        out = _ordering(d, alpha=alpha, known=known)
    out["headline_paper"] = _headline(d, det=det, alpha=alpha, bound=bound,
                                      known=None if known is None else known["headline_paper"])
    return out


def difference(d: PointData, metric: str, *, alpha: float = ALPHA, test: PairedTest | None = None) -> Difference:
    """ADITSMC against DITSMC on ``metric`` (``"mse"`` or ``"iafv"``) at one point.

    ``test``: ``paired_test(ADITSMC, DITSMC)`` of ``metric`` if already computed (by
    :func:`judge`, for the claim "ADITSMC has the lowest ..."), to not compute it twice."""
    keep = d.ok["ADITSMC"] & d.ok["DITSMC"]
    a, b = getattr(d, metric)["ADITSMC"][keep], getattr(d, metric)["DITSMC"][keep]
    if a.size < 2:
        return Difference(math.nan, math.nan, math.nan, False)
    diff = a - b
    rel = float(np.median(diff / b))
    spread = 0.0 if d.deterministic else float(np.std(b, ddof=1))  # identical copies: no spread
    med = abs(float(np.median(diff)))
    effect = med / spread if spread > 0 else (math.inf if med > 0 else 0.0)
    if d.deterministic:
        p = 0.0 if med > 0 else 1.0
    else:
        t = test if test is not None and test.n == a.size else paired_test(a, b)
        p = min(1.0, 2.0 * min(t.p_less, t.p_greater))
    return Difference(p, rel, effect, bool(p < alpha and effect > 1.0))




# ====================================================================== text
def _coord(axis: Axis, c: float) -> str:
    return f"{c:g}"


def verdict_table(cmap: ClaimsMap) -> str:
    """The per-claim verdict table (Markdown): a row per claim, a column per axis; each cell
    lists where on the axis the claim holds, fails and is not established."""
    judged = cmap.judged
    head = ["claim", *(f"{a.label}: {', '.join(_coord(a, c) for c in a.coords)}" for a in cmap.axes)]
    rows = []
    for key, paper in CLAIMS.items():
        cells = [paper]
        for a in cmap.axes:
            parts = []
            for word, mark in (("holds", "holds"), ("fails", "fails"), ("mixed", "mixed"),
                               ("not established", "n.e.")):
                at = [(_coord(a, c), ("*" if v.deterministic else "")
                       + (f" ({v.label.removeprefix('mixed (')}" if word == "mixed" and v.label else "")
                       + (f" ({v.diverged} diverged)" if v.diverged else ""))
                      for c in a.coords for v in [judged[a.name][c][key]] if v.word == word]
                if at and len(at) < len(a.coords):
                    parts.append(f"{mark} at {', '.join(x + note for x, note in at)}")
                elif at:
                    noted = [x + note for x, note in at if note]  # starred, mixed or with diverged runs
                    parts.append(f"{mark} everywhere" + (f" ({', '.join(noted)})" if noted else ""))
            cells.append("; ".join(parts))
        rows.append(cells)
    cells = ["ADITSMC differs from DITSMC beyond the noise (MSE / IAFV)"]
    for a in cmap.axes:
        at = []
        for m in ("mse", "iafv"):
            where = [_coord(a, c) for c in a.coords if cmap.diffs[a.name][c][m].differs]
            at.append(f"{m.upper()}: " + (", ".join(where) if where else "nowhere"))
        cells.append("; ".join(at))
    rows.append(cells)
    lines = ["| " + " | ".join(md_cell(h) for h in head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    lines += ["| " + " | ".join(md_cell(x) for x in r) + " |" for r in rows]
    return "\n".join(lines)


def _axis_table(cmap: ClaimsMap, axis: Axis, judged: Mapping[float, Mapping[str, Verdict]]) -> str:
    head = [axis.label, *CLAIMS, "MSE A-D (rel., effect)", "IAFV A-D (rel., effect)"]
    lines = ["| " + " | ".join(md_cell(h) for h in head) + " |", "|" + "|".join(["---:"] + ["---"] * (len(head) - 1)) + "|"]
    for c in axis.coords:
        cells = [_coord(axis, c)]
        for key in CLAIMS:
            cells.append(judged[c][key].cell)
        for m in ("mse", "iafv"):
            df = cmap.diffs[axis.name][c][m]
            cells.append(f"{100 * df.relative:+.3g} %, {df.effect:.3g}{' **differs**' if df.differs else ''}")
        lines.append("| " + " | ".join(md_cell(x) for x in cells) + " |")
    return "\n".join(lines)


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


def _what_it_takes(cmap: ClaimsMap, zeta: Axis) -> str:
    """The zeta table in one sentence, from the numbers: where along zeta ADITSMC's IAFV and MSE
    first differ from DITSMC's beyond the noise, and by more than 10 %."""
    d = cmap.diffs["zeta"]
    first = zeta.coords[0]

    def where_(test: Callable[[Difference], bool], m: str) -> str:
        where = [c for c in zeta.coords if test(d[c][m])]
        return f"ζ = {', '.join(f'{c:g}' for c in where)}" if where else f"no ζ down to {min(zeta.coords):g}"

    a = d[first]["mse"]
    b = d[first]["iafv"]
    return (f"At ζ = {first:g} the RMS of β̂ is {cmap.beta_hat.get(first, math.nan) / cmap.beta_fixed:.3g} times β·Ts², "
            f"and ADITSMC's runs differ from DITSMC's by {100 * a.relative:+.3g} % in MSE (effect {a.effect:.3g}) and "
            f"{100 * b.relative:+.3g} % in IAFV (effect {b.effect:.3g}). The IAFV differs beyond the noise for "
            f"{where_(lambda x: x.differs, 'iafv')}; the MSE by more than 10 % for "
            f"{where_(lambda x: abs(x.relative) > 0.1, 'mse')}.")


#: Below this fraction of the reference's period after the transient (a quarter: from a zero
#: crossing of the sine to its peak, where its speed and acceleration are extreme), the report
#: warns that the runs see only part of the reference's cycle.
COVERAGE_WARN = 0.25


def _adequacy(s: MapSettings, *, alpha: float = ALPHA) -> str:
    """What the settings can show, worded from the numbers: the coverage of the reference's
    period after the transient, and whether the signed-rank test's smallest one-sided p over
    ``s.seeds`` replicas (2^-seeds, all differences of one sign) is below ``alpha``."""
    after = s.duration - s.transient
    cover = after / REFERENCE_PERIOD
    p_min = 2.0 ** -s.seeds
    if cover >= COVERAGE_WARN:
        first = (f"{after:g} s after the transient cover {100 * cover:.0f} % of the reference's "
                 f"{REFERENCE_PERIOD:g} s period")
    else:
        first = (f"**Caution:** {after:g} s after the transient cover only {100 * cover:.2g} % of the reference's "
                 f"{REFERENCE_PERIOD:g} s period, so the metrics see part of its cycle only")
    if p_min < alpha:
        second = (f"{s.seeds} replicas give the signed-rank test a smallest one-sided p of 2^-{s.seeds} "
                  f"({p_min:.2g}) < α = {alpha:g}, so an ordering consistent over the replicas can be detected")
    else:
        second = (f"**Caution:** {s.seeds} replicas give the signed-rank test a smallest one-sided p of "
                  f"2^-{s.seeds} ({p_min:.2g}) >= α = {alpha:g}, so no ordering can be significant: every "
                  "noisy ordering claim is \"not established\" whatever the runs")
    return (f"What these settings can show: {first}; {second}. Every metric's seed-to-seed spread is measured, "
            "not assumed. MSE here includes the start-up over a shorter run than Table 2's 500 s, so it weighs "
            "the start-up more; section 2 is the check at the paper's length.")


def _tests_of(cmap: ClaimsMap) -> int:
    return sum(len(v.tests) for row in cmap.judged.values() for vs in row.values() for v in vs.values())


def bonferroni_changes(cmap: ClaimsMap, *, alpha: float = ALPHA) -> list[tuple[str, float, str, str, str]]:
    """The verdicts that change when every point is judged at alpha / m (Bonferroni), m the
    number of signed-rank tests behind the map's verdicts: (axis, coordinate, claim, word at
    alpha, word at alpha / m)."""
    m = max(1, _tests_of(cmap))
    out = []
    for a in cmap.axes:
        for c, d in cmap.points[a.name].items():
            strict = judge(d, cmap.settings, alpha=alpha / m, known=cmap.judged[a.name][c])
            for key, v in cmap.judged[a.name][c].items():
                if strict[key].word != v.word:
                    out.append((a.name, c, key, v.word, strict[key].word))
    return out


def _multiplicity(cmap: ClaimsMap, *, alpha: float = ALPHA) -> str:
    """The sentence on multiple comparisons, from the map's p-values."""
    n_points = sum(len(r) for r in cmap.points.values())
    m = _tests_of(cmap)
    changes = bonferroni_changes(cmap, alpha=alpha)
    head = (f"Multiple comparisons: each verdict is per point at α = {alpha:g}, without correction for the "
            f"{n_points} points × {len(CLAIMS)} claims ({m} signed-rank tests behind the noisy verdicts; "
            "noise-free points are judged without a test). ")
    if m == 0:
        return head + "No verdict rests on a test."
    if not changes:
        return head + f"Under Bonferroni (α / {m} = {alpha / m:.2g} per test) no verdict would change."
    shown = "; ".join(f"{ax} {c:g} {CLAIMS[k].replace('|', chr(92) + '|')}: {w0} -> {w1}" for ax, c, k, w0, w1 in changes)
    return head + (f"Under Bonferroni (α / {m} = {alpha / m:.2g} per test) {len(changes)} verdicts would change: "
                   f"{shown}.")


def _zeta_section(cmap: ClaimsMap, zeta: Axis) -> list[str]:
    """The subsection on what it takes for ADITSMC to differ from DITSMC (the zeta axis)."""
    out: list[str] = []
    rows = []
    for c in zeta.coords:
        bh = cmap.beta_hat.get(c, math.nan)
        dm, di = cmap.diffs["zeta"][c]["mse"], cmap.diffs["zeta"][c]["iafv"]
        rows.append(f"| {c:g} | {PAPER_TS / c:.3g} | {bh:.3g} | {bh / cmap.beta_fixed:.3g} | "
                    f"{100 * dm.relative:+.3g} % ({dm.effect:.3g}) | {100 * di.relative:+.3g} % ({di.effect:.3g}) |")
    out += ["### What it takes for ADITSMC to differ from DITSMC", "",
            "The only difference between the two laws is the switching term: DITSMC's fixed β·sgn(s) (β·Ts² = "
            f"{cmap.beta_fixed:.3g} in units of s with the corrected scaling) against ADITSMC's β̂·sgn(s) = (Ts/ζ)·s "
            "(eq. 19, 21). RMS of β̂(k) after the transient at replica 0 (from the kept trajectories of "
            f"`claims_map/{GAINS_STORE}`), and the paired differences (ADITSMC - DITSMC) / DITSMC with their effect "
            "(median difference over DITSMC's seed-to-seed standard deviation):", "",
            "| ζ | Ts/ζ | RMS β̂ | RMS β̂ / (β Ts²) | MSE A-D (effect) | IAFV A-D (effect) |",
            "|---:|---:|---:|---:|---:|---:|", *rows, ""]
    out += [_what_it_takes(cmap, zeta), ""]
    return out


def report_section(cmap: ClaimsMap, figures: Mapping[str, Path], *, title: str) -> list[str]:
    """The report's section on the map (Markdown lines)."""
    judged = cmap.judged
    s = cmap.settings
    out = [title, "",
           f"Where each of the paper's claims holds, over {len(cmap.axes)} axes ({', '.join(a.label for a in cmap.axes)}), "
           f"each point judged over its replicas: {s.describe()}. Corrected formulation, §4.2's reference, Table 1 "
           f"gains but for the swept one, torque noise {PAPER_TORQUE_NOISE_STD:g} N·m but on the noise axes. "
           f"{cmap.runs} runs in {cmap.elapsed:.1f} s (stores read from `claims_map/`).", "",
           f"Test: the ordering claims as in section 2, by the {PAIRED_TEST}, at α = {ALPHA:g} per pair "
           "(replica r meets the same noise in every store, which pairs the runs); \"holds\" needs every pair "
           "significant in the claimed direction, \"fails\" one pair significant the other way, otherwise "
           "\"not established\". A diverged run is not dropped: it counts as worse than any finished run, "
           "and \"has the lowest\" cannot hold for a law that diverged in any replica (the cell says how many "
           f"replicas had a diverged run). The headline is a bound on every run: \"holds\" when ADITSMC finished "
           f"in every replica with max_j |e_j| after {s.transient:g} s at most {HEADLINE_BOUND:g} rad in every "
           "one; \"fails\" when it diverged in a replica or the median of max_j |e_j| - "
           f"{HEADLINE_BOUND:g} rad is significantly above zero (one-sample signed-rank); otherwise \"mixed "
           "(k of R above)\". A point without any noise gives every replica the same "
           "run, so it is judged by that one run (marked * or \"noise-free\"), not by a test over copies of it.", "",
           _multiplicity(cmap), "",
           _adequacy(s), "",
           "Per claim, where it holds along each axis:", "", verdict_table(cmap), ""]
    out += ["\"ADITSMC differs from DITSMC beyond the noise\": the two-sided signed-rank test of their paired "
            "difference is significant and the median difference exceeds the seed-to-seed standard deviation "
            "of DITSMC's metric (effect > 1); at a noise-free point there is no spread, so any difference "
            "counts. * marks a noise-free point.", ""]
    for key, paper in CLAIMS.items():
        if key in figures:
            out += [f"![{paper}]({Path(figures[key]).as_posix()})", f"*Claims map: {paper}.*", ""]
    # what it takes for ADITSMC to differ from DITSMC
    zeta = next((a for a in cmap.axes if a.name == "zeta"), None)
    if zeta is not None:
        out += _zeta_section(cmap, zeta)
    if "aditsmc_vs_ditsmc" in figures:
        out += [f"![ADITSMC against DITSMC]({Path(figures['aditsmc_vs_ditsmc']).as_posix()})",
                "*Claims map: ADITSMC against DITSMC, median paired relative difference along each axis; filled "
                "where it exceeds the noise.*", ""]
    for a in cmap.axes:
        out += [f"#### Axis {a.label}" + ("" if a.name != "position" else " (no torque noise)"), "",
                f"Store per law: `claims_map/{a.name}-<law>/` (laws at the axis' base where it does not apply: "
                f"{', '.join(n for n in TABLE2_ORDER if n not in a.varied) or 'none'}).", "",
                _axis_table(cmap, a, judged[a.name]), ""]
    return out


# ====================================================================== figures
def _ratios(d: PointData, key: str) -> dict[str, float]:
    """Median over finished replicas of claimed-better / claimed-worse, per pair of the claim."""
    metric, who = key.split("_")[0], key.split("_")[1].upper()
    vals = getattr(d, metric)
    keep = np.logical_and.reduce([d.ok[n] for n in TABLE2_ORDER])
    out = {}
    for other in (n for n in TABLE2_ORDER if n != who):
        lo, hi = (who, other) if key.endswith("best") else (other, who)
        out[f"{lo}/{hi}"] = float(np.median(vals[lo][keep] / vals[hi][keep])) if np.any(keep) else math.nan
    return out


def _panels(plt: Any, n: int) -> tuple[Any, list[Any]]:
    """A figure with a panel per axis and one more, three to a row; the unused ones hidden."""
    rows = -(-(n + 1) // 3)
    fig, grid = plt.subplots(rows, 3, figsize=(12.0, 3.2 * rows), squeeze=False)
    axes = list(grid.flat)
    for ax in axes[n + 1:]:
        ax.set_axis_off()
    return fig, axes


def _finish(fig: Any) -> None:
    """Plain tick labels, no minor ticks and a fixed layout: mathtext labels of log axes, their
    minor ticks and constrained layout cost seconds per figure."""
    from matplotlib.ticker import FuncFormatter

    plain = FuncFormatter(lambda v, _pos: f"{v:.3g}")
    for ax in fig.axes:
        ax.minorticks_off()
        ax.xaxis.set_major_formatter(plain)
        ax.yaxis.set_major_formatter(plain)
        ax.tick_params(labelsize=7)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.09, top=0.92, wspace=0.28, hspace=0.35)


_COLOR = {"holds": "tab:green", "fails": "tab:red", "mixed": "tab:orange", "not established": "0.6"}


#: The keys of :func:`draw`'s figures, in its order.
FIGURE_KEYS: tuple[str, ...] = (*CLAIMS, "aditsmc_vs_ditsmc")


def draw(cmap: ClaimsMap, directory: str | Path, *, keys: Sequence[str] | None = None) -> dict[str, Path]:
    """One figure per claim (and ADITSMC against DITSMC) into ``directory``: key -> path.

    Each figure has a panel per axis: the quantity behind the claim (the median ratio of the
    claimed-better to the claimed-worse law per pair, or ADITSMC's max |e| against the bound),
    each point coloured by its verdict.  The sixth panel: the legend of the verdicts, or (ADITSMC
    against DITSMC) the RMS of beta_hat along zeta against DITSMC's fixed beta Ts^2.
    ``keys``: only these of :data:`FIGURE_KEYS` (each figure is drawn alone, the same whatever
    else is drawn; ``ditsmc reproduce`` draws them in two processes).
    """
    unknown = set(keys or ()) - set(FIGURE_KEYS)
    if unknown:
        raise ValueError(f"keys must be among {FIGURE_KEYS}, got {sorted(unknown)}")
    wanted = FIGURE_KEYS if keys is None else tuple(keys)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    judged = cmap.judged
    out: dict[str, Path] = {}
    for key, paper in CLAIMS.items():
        if key not in wanted:
            continue
        fig, axes = _panels(plt, len(cmap.axes))
        for ax, a in zip(axes, cmap.axes):
            xs = list(a.coords)
            if key == "headline_paper":
                med = [float(np.median(np.max(cmap.points[a.name][c].max_abs_error["ADITSMC"], axis=1))) for c in xs]
                worst = [float(np.max(cmap.points[a.name][c].max_abs_error["ADITSMC"])) for c in xs]
                ax.plot(xs, med, "-", color="0.3", lw=1, label="median")
                ax.plot(xs, worst, ":", color="0.3", lw=1, label="worst")
                ax.axhline(HEADLINE_BOUND, color="k", lw=0.8, ls="--")
                ys = med
                ax.set_ylabel("ADITSMC max |e| (rad)" if a is cmap.axes[0] else "")
            else:
                series: dict[str, list[float]] = {}
                for c in xs:
                    for pair, r in _ratios(cmap.points[a.name][c], key).items():
                        series.setdefault(pair, []).append(r)
                for (pair, ys_), style in zip(series.items(), ("-", "--")):
                    ax.plot(xs, ys_, style, color="0.3", lw=1, label=pair)
                ax.axhline(1.0, color="k", lw=0.8)
                ys = [max(v) for v in zip(*series.values())]  # the pair closest to breaking the claim
                ax.set_ylabel("median ratio" if a is cmap.axes[0] else "")
            marks = [judged[a.name][x][key] for x in xs]
            ax.scatter(xs, ys, s=40, zorder=3, c=[_COLOR[v.word] if not v.deterministic else "w" for v in marks],
                       edgecolors=[_COLOR[v.word] for v in marks])
            ax.set_yscale("log")
            if a.log:
                ax.set_xscale("log")
                ax.set_xticks(xs)
            ax.set_xlabel(a.label)
            ax.grid(True, alpha=0.3)
            if a is cmap.axes[0]:
                ax.legend(fontsize=7)
        _finish(fig)
        key_ax = axes[len(cmap.axes)]
        for word, color in _COLOR.items():
            key_ax.scatter([], [], s=40, c=color, label=word)
        key_ax.scatter([], [], s=40, c="w", edgecolors="k", label="noise-free point: one run")
        key_ax.legend(loc="center", fontsize=9, title=f"verdict ({ALPHA:g}, signed-rank)")
        key_ax.set_axis_off()
        fig.suptitle(f"Claims map: {paper}", fontsize=10)
        path = directory / f"claims_map_{key}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        out[key] = path
    if "aditsmc_vs_ditsmc" not in wanted:
        return out
    fig, axes = _panels(plt, len(cmap.axes))
    for ax, a in zip(axes, cmap.axes):
        xs = list(a.coords)
        for m, style in (("mse", "-"), ("iafv", "--")):
            dfs = [cmap.diffs[a.name][c][m] for c in xs]
            ys = [100 * df.relative for df in dfs]
            ax.plot(xs, ys, style, color="0.3", lw=1, label=m.upper())
            ax.scatter(xs, ys, s=30, zorder=3, c=["tab:blue" if df.differs else "w" for df in dfs],
                       edgecolors="tab:blue")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_yscale("symlog", linthresh=1.0)  # linear within ±1 %, logarithmic beyond
        if a.log:
            ax.set_xscale("log")
            ax.set_xticks(xs)
        ax.set_xlabel(a.label)
        ax.set_ylabel("(ADITSMC - DITSMC) / DITSMC (%)" if a is cmap.axes[0] else "")
        ax.grid(True, alpha=0.3)
        if a is cmap.axes[0]:
            ax.legend(fontsize=7)
    gain_ax = axes[len(cmap.axes)]
    zetas = sorted(cmap.beta_hat)
    if not zetas:  # no zeta axis in the map (or no gains run finished): nothing to show
        gain_ax.set_axis_off()
    else:
        _gains_panel(gain_ax, cmap, zetas)
    _finish(fig)
    fig.suptitle("ADITSMC against DITSMC: median paired relative difference (filled: beyond the noise)", fontsize=9)
    path = directory / "claims_map_aditsmc_vs_ditsmc.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    out["aditsmc_vs_ditsmc"] = path
    return out


def _gains_panel(gain_ax: Any, cmap: ClaimsMap, zetas: list[float]) -> None:
    gain_ax.plot(zetas, [cmap.beta_hat.get(z, math.nan) for z in zetas], "o-", color="tab:blue", lw=1, label="RMS β̂ (ADITSMC)")
    gain_ax.axhline(cmap.beta_fixed, color="k", lw=0.8, ls="--", label="β Ts² (DITSMC)")
    gain_ax.set_xscale("log")
    gain_ax.set_yscale("log")
    gain_ax.set_xlabel("ζ")
    gain_ax.set_ylabel("switching gain (units of s)")
    gain_ax.grid(True, alpha=0.3)
    gain_ax.legend(fontsize=7)


# ====================================================================== reproduce's hook
def settings_for(study_settings: Any, *, seeds: int = MapSettings.seeds) -> MapSettings:
    """The map's settings for a study's: runs of min(120 s, the study's horizon) with the study's
    transient (20 s, or half a shorter horizon) and root seed."""
    duration = min(MapSettings.duration, float(study_settings.horizon))
    return MapSettings(duration=duration, transient=min(float(study_settings.transient), duration / 2),
                       seeds=seeds, seed=int(study_settings.seed))


def with_claims_map(study: Any, root: str | Path, settings: MapSettings = MapSettings(), *,
                    workers: int | None = None, log: Callable[[str], None] | None = None) -> Any:
    """``study`` with its claims map: :func:`run_map` into ``root``, then :func:`read_map`."""
    elapsed = run_map(root, settings, workers=workers, log=log)
    cmap = replace(read_map(root, settings), elapsed=elapsed)
    return replace(study, claims_map=cmap)


@contextmanager
def sibling(out: str | Path) -> Iterator[Path]:
    """A temporary sibling directory of ``out`` for the map's stores, that lives while the block
    runs and is removed after, also on error or Ctrl-C.  Named like :func:`ditsmc._outdir.staged`'s
    siblings, so that a sibling left by a killed run is removed by the next run into ``out``."""
    from . import _outdir

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    root = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.{os.getpid()}.claims-map.",
                                 suffix=_outdir.PARTIAL_SUFFIX))
    try:
        yield root
    finally:
        shutil.rmtree(root, ignore_errors=True)


@contextmanager
def swept_beside(study: Any, out: str | Path, *, skip: bool = False,
                 log: Callable[[str], None] | None = None) -> Iterator[Any]:
    """``study`` with its claims map (:func:`settings_for` the study), swept into a :func:`sibling`
    of ``out`` that lives while the block runs (the output is written in it, :func:`write` copies
    the stores in).  ``skip``: yield ``study`` unchanged.  (``ditsmc reproduce`` runs the map's
    sweeps beside its other work instead: :func:`sweep_steps`, then :func:`read_map`.)
    """
    if skip:
        yield study
        return
    with sibling(out) as root:
        settings = settings_for(study.settings)
        if log is not None:
            log(f"claims map: {settings.describe()}")
        study = with_claims_map(study, root, settings)
        if log is not None:
            log(study.claims_map.summary_line())
        yield study


def write(cmap: ClaimsMap, out: str | Path, figures_dir: str | Path | None) -> tuple[list[Path], dict[str, Path]]:
    """Copy the map's experiment files and stores to ``out/claims_map`` and draw its figures
    into ``figures_dir`` (None: no figures, drawn elsewhere); returns (files written, figure key
    -> path)."""
    dest = Path(out) / "claims_map"
    shutil.copytree(cmap.root, dest)
    files = sorted(p for p in dest.rglob("*") if p.is_file())
    figs = draw(cmap, figures_dir) if figures_dir is not None else {}
    return files + list(figs.values()), figs

