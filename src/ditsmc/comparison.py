"""Beyond the paper: disturbance estimators and baselines compared under equal conditions.

The rules that make the comparison fair (Mamedov & Mikhel, Front. Robot. AI 2020): every
design runs on the same arm and model (no model error unless ``plant`` says otherwise, and
then the same for all), the same reference, torque noise and seed, the same sensor (angle noise,
velocity measured or differenced), and every estimator with a bandwidth at the same bandwidth.
The sliding-mode designs keep Table 1's gains and the corrected formulation; only the estimator
changes.  The baselines: DSMC with no estimator (the model's gravity and Coriolis terms only)
and a high switching gain; computed torque (kp = 400, kd = 40); a PID with gravity compensation
tuned to the same bandwidth (:meth:`ditsmc.PID.from_bandwidth`).

Three parts:

* :func:`tracking` -- closed-loop runs of every design: tracking RMS and max |e| after the
  transient, IAFV, controller time per step;
* :func:`estimator_response` -- every estimator fed the same measurements of one arm driven
  along a reference by an ideal computed torque, with a known extra torque: a step, a
  sinusoid, Coulomb friction; the error and lag of its estimate, and its std at rest;
* :func:`noise_sweep` -- IAFV and tracking against the angle-noise level.

``ditsmc compare`` (:func:`run`) runs them at full length and writes a table and figures;
``ditsmc reproduce`` runs a short version for its report's section "Beyond the paper".
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .controllers import ADITSMC, DSMC, PID, ComputedTorque, Controller
from .controllers.estimators import ESTIMATORS
from .discretize import DiscreteModel, discretize
from .disturbances import Disturbance
from .metrics import evaluate
from .model import TwoLinkArm
from .paper import PAPER_TORQUE_NOISE_STD, PAPER_TS
from .plant import make_sample_map
from .references import PaperReference
from .sensors import Sensor
from .simulation import simulate

__all__ = ["DESIGNS", "Beyond", "BeyondRun", "EstimatorResponse", "FORKED_SHARE", "TrackingRow", "estimator_response", "format_estimators",
           "format_tracking", "noise_sweep", "run", "run_beyond", "start_beyond", "step_load_recovery", "tracking"]

#: The issue's scenario: 1e-4 rad of angle noise; the estimators at 30 rad/s, the lowest bandwidth at
#: which the best of them brings a 20 N*m step load back within 0.004 rad in under 1 s (20 rad/s:
#: 0.98 s, 30 rad/s: 0.71 s, measured with step_load_recovery; README "Beyond the paper").
ANGLE_NOISE = 1e-4
BANDWIDTH = 30.0
#: DSMC without an estimator: beta on the Ts^2 scale, beta Ts^2 (S B)^-1 = 5 to 20 N*m per switch here.
HIGH_BETA = 50.0
TRANSIENT = 20.0
#: The PID's own closed-loop bandwidth, rad/s: a baseline's tuning, not an estimation
#: bandwidth (at 30 rad/s, kp = 3 m w^2 with the arm's coupling diverges at Ts = 10 ms).
PID_BANDWIDTH = 10.0
BOUND = 0.004  # rad: the paper's headline


def _q_center() -> np.ndarray:
    return np.array([0.0, 1.0])  # the paper's reference starts at q = (0, 1)


#: label -> builder(model, bandwidth).  The first four differ only in the estimator.
DESIGNS: dict[str, Callable[[DiscreteModel, float], Controller]] = {
    "ADITSMC + tde (paper)": lambda m, bw: ADITSMC(m),
    "ADITSMC + filtered-tde": lambda m, bw: ADITSMC(m, estimator="filtered-tde", estimator_bandwidth=bw),
    "ADITSMC + momentum": lambda m, bw: ADITSMC(m, estimator="momentum", estimator_bandwidth=bw),
    "ADITSMC + eso": lambda m, bw: ADITSMC(m, estimator="eso", estimator_bandwidth=bw),
    "DSMC, no estimator, high beta": lambda m, bw: DSMC(m, estimator="none", beta=HIGH_BETA),
    "computed torque": lambda m, bw: ComputedTorque(m),
    "PID + gravity": lambda m, bw: PID.from_bandwidth(m, PID_BANDWIDTH, q=_q_center()),
}


@dataclass(frozen=True)
class TrackingRow:
    """One design's closed-loop run.

    Attributes
    ----------
    label : str
    status : str
        ``"ok"`` or ``"diverged"``.
    rms, max_abs : float
        Largest over the joints of the RMS and max |e| after the transient, rad.
    iafv : float
        Total variation of u (the paper's IAFV, N*m).
    mse : float
        The paper's MSE (whole run).
    us_per_step : float
        Controller time per sample, microseconds (its ``step`` on the run's measurements).
    engine : str
    """

    label: str
    status: str
    rms: float
    max_abs: float
    iafv: float
    mse: float
    us_per_step: float
    engine: str


def _time_controller(ctrl: Controller, measured: np.ndarray, xr: np.ndarray, repeat: int = 1000) -> float:
    """Microseconds per ``step`` call, replaying the first ``repeat`` samples of a run."""
    k = min(repeat, len(measured) - 1)
    ctrl.reset()
    for i in range(min(k, 5)):  # warm up (a compiled law's first call compiles or loads it)
        ctrl.step(measured[i], xr[i], xr[i + 1])
    ctrl.reset()
    t0 = time.perf_counter()
    for i in range(k):
        ctrl.step(measured[i], xr[i], xr[i + 1])
    dt = (time.perf_counter() - t0) / max(k, 1)
    ctrl.reset()
    return dt * 1e6


def _engine(sensor: Sensor) -> str:
    """The engine of a comparison run: with a (non-ideal) sensor the Python engine, for every
    design alike, as before the compiled engines modelled sensors.  So the tables keep their
    bits, and ``ditsmc reproduce`` (whose report runs these) does not compile the batch kernel's
    sensor specialization on a cold start; without a sensor, wherever ``simulate`` puts the run."""
    return "auto" if sensor.ideal else "python"


def tracking(
    *,
    duration: float = 100.0,
    sensor: Sensor | None = None,
    angle_noise: float | None = None,
    torque_noise: float = PAPER_TORQUE_NOISE_STD,
    plant: Any = None,
    bandwidth: float = BANDWIDTH,
    labels: Sequence[str] | None = None,
    seed: int = 0,
    transient: float = TRANSIENT,
    disturbance: Disturbance | None = None,
    designs: dict[str, Callable[[DiscreteModel, float], Controller]] | None = None,
) -> list[TrackingRow]:
    """Run every design (or ``labels``) on the paper's arm and reference.

    Parameters
    ----------
    duration : float
        s per run.
    sensor : Sensor, optional
        The sensor all designs share.  Default: ``Sensor(angle_noise_std=angle_noise)``.
    angle_noise : float, optional
        rad; used only without ``sensor`` (default :data:`ANGLE_NOISE`).
    torque_noise : float
        N*m, the torque noise of Table 2's runs.
    plant : Arm or MujocoPlant, optional
        Default: the model arm (the paper's TwoLinkArm).
    bandwidth : float
        rad/s, for every estimator with one (the PID keeps :data:`PID_BANDWIDTH`).
    disturbance : Disturbance, optional
        Replaces the torque noise (e.g. with a step load).
    designs : dict, optional
        label -> builder(model, bandwidth); default :data:`DESIGNS`.
    """
    designs = DESIGNS if designs is None else designs
    if sensor is None:
        sensor = Sensor(angle_noise_std=ANGLE_NOISE if angle_noise is None else angle_noise)
    model = discretize(TwoLinkArm(), PAPER_TS)
    dist = disturbance or Disturbance(torque_noise_std=torque_noise)
    rows = []
    for label in labels or designs:
        ctrl = designs[label](model, bandwidth)
        r = simulate(ctrl, PaperReference(), duration=duration, disturbance=dist, sensor=sensor, seed=seed,
                     plant=plant, on_divergence="return", engine=_engine(sensor))
        if not r.ok or len(r.t) * PAPER_TS <= transient:
            rows.append(TrackingRow(label, r.status, math.nan, math.nan, math.nan, math.nan, math.nan,
                                    r.config["engine"]))
            continue
        m = evaluate(r, transient=transient)
        seen = r.internals.get("measured", r.x)
        us = _time_controller(designs[label](model, bandwidth), seen, r.xr)
        rows.append(TrackingRow(label, r.status, float(np.max(m.rms_error)), float(np.max(m.max_abs_error)),
                                m.iafv, m.mse, us, r.config["engine"]))
    return rows


def step_load_recovery(label: str, *, load: float = 20.0, at: float = 100.0, after: float = 10.0,
                       plant: Any = None, sensor: Sensor | None = None, bandwidth: float = BANDWIDTH,
                       seed: int = 0) -> float:
    """Seconds after a step load of ``load`` N*m on both joints at ``at`` s until |e| stays
    within :data:`BOUND` on every joint (``inf`` if it does not within ``after`` s)."""
    model = discretize(TwoLinkArm(), PAPER_TS)
    dist = Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD, load=load, load_time=at)
    sensor = sensor or Sensor(angle_noise_std=ANGLE_NOISE)
    r = simulate(DESIGNS[label](model, bandwidth), PaperReference(), duration=at + after, disturbance=dist,
                 sensor=sensor, seed=seed, plant=plant, on_divergence="return", engine=_engine(sensor))
    if not r.ok:
        return math.inf
    k0 = int(round(at / PAPER_TS))
    bad = np.flatnonzero(np.max(np.abs(r.e[k0:]), axis=1) > BOUND)
    if len(bad) == 0:
        return 0.0
    if bad[-1] == len(r.t) - k0 - 1:
        return math.inf
    return float((bad[-1] + 1) * PAPER_TS)


# ---------------------------------------------------------------------- estimators alone
@dataclass(frozen=True)
class EstimatorResponse:
    """How one estimator followed a known torque, in N*m (the largest joint).

    Attributes
    ----------
    label : str
    step_settle : float
        s after a step until the estimate's change stays within 10 % of the step's size of the
        true change (both against the same run without the step: the estimator's own response).
    step_rms : float
        RMS error over the second after the step, N*m.
    sine_rms, sine_lag : float
        RMS error (N*m) and time lag (s) for a sinusoidal torque.
    coulomb_rms : float
        RMS error for Coulomb friction, N*m.
    rest_std : float
        Std of the estimate with the arm at rest, N*m (sensor noise only).
    """

    label: str
    step_settle: float
    step_rms: float
    sine_rms: float
    sine_lag: float
    coulomb_rms: float
    rest_std: float


STEP = 20.0  # N*m
SINE = (10.0, math.pi)  # N*m, rad/s (0.5 Hz)
COULOMB = 5.0  # N*m


def _harness(extra: Callable[[float, np.ndarray], np.ndarray], *, duration: float, sensor: Sensor,
             estimators: dict[str, Any], seed: int, at_rest: bool = False) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Drive the paper's arm with an ideal computed torque (the true model) along q_c + 0.3 sin(1.5 t)
    (or hold it at rest with u = G(q_c)), add ``extra(t, x)``, and feed each estimator the
    sensor's measurements.  Returns the true lumped torque w(k) as the law sees it,
    w = (S B(k))^-1 S D(k) with D(k) = x(k+1) - A x(k) - B(k) u(k) and S = [c I, I], c = 20 (the
    torque the law subtracts for D, eq. 17), and each estimate of it, (S B)^-1 S D_hat(k)."""
    arm = TwoLinkArm()
    model = discretize(arm, PAPER_TS)
    Ts = PAPER_TS
    n_steps = int(round(duration / Ts))
    qc = _q_center()
    t = np.arange(n_steps + 1) * Ts
    if at_rest:
        qr = np.tile(qc, (n_steps + 1, 1))
        qdr = np.zeros_like(qr)
    else:
        qr = qc + 0.3 * np.sin(1.5 * t)[:, None]
        qdr = 0.45 * np.cos(1.5 * t)[:, None] * np.ones(2)
    xr = np.hstack([qr, qdr])
    step_map = make_sample_map(arm, Ts, 2)
    ct = ComputedTorque(model)
    bound = {name: est.bind(model=model, d_hat0="gravity") for name, est in estimators.items()}
    stream = sensor.stream(n_joints=2, Ts=Ts, seed=seed)
    S = np.hstack([20.0 * np.eye(2), np.eye(2)])  # the corrected laws' S with Table 1's c
    x = xr[0].copy()
    w_true = np.empty((n_steps, 2))
    w_hat = {name: np.empty((n_steps, 2)) for name in bound}
    for k in range(n_steps):
        seen = stream.measure(x)
        A, B = model.A, model.at(xr[k, :2]).B
        SBinv_S = np.linalg.solve(S @ B, S)
        for name, est in bound.items():
            w_hat[name][k] = SBinv_S @ est.update(seen, A, B)
        u = arm.gravity(qc) if at_rest else ct.step(x, xr[k], xr[k + 1])  # ideal: the true state
        for est in bound.values():
            est.applied(u)
        x_next = step_map(x, u + extra(t[k], x))
        D_true = x_next - A @ x - B @ u
        w_true[k] = SBinv_S @ D_true
        x = x_next
    return w_true, w_hat


def _estimators(bandwidth: float) -> dict[str, Any]:
    return {name: (cls() if not cls.has_bandwidth else cls(bandwidth=bandwidth))
            for name, cls in ESTIMATORS.items() if name != "none"}


def estimator_response(*, sensor: Sensor | None = None, bandwidth: float = BANDWIDTH, seed: int = 0,
                       duration: float = 6.0) -> list[EstimatorResponse]:
    """Every estimator (at ``bandwidth``) on the same measurements: step, sinusoid, Coulomb
    friction, and at rest.  See :class:`EstimatorResponse`."""
    sensor = sensor or Sensor(angle_noise_std=ANGLE_NOISE)
    Ts = PAPER_TS
    t_step = duration / 2
    k_step = int(round(t_step / Ts))
    runs = {
        "step": lambda t, x: np.full(2, STEP if t >= t_step - 1e-9 else 0.0),
        "sine": lambda t, x: np.full(2, SINE[0] * math.sin(SINE[1] * t)),
        "coulomb": lambda t, x: -COULOMB * np.sign(x[2:]),
    }
    runs["without"] = lambda t, x: np.zeros(2)
    out = {key: _harness(fn, duration=duration, sensor=sensor, estimators=_estimators(bandwidth), seed=seed)
           for key, fn in runs.items()}
    rest = _harness(lambda t, x: np.zeros(2), duration=2.0, sensor=sensor, estimators=_estimators(bandwidth),
                    seed=seed, at_rest=True)
    skip = int(round(1.0 / Ts))  # the first second: every estimator's own start-up
    rows = []
    for name in _estimators(bandwidth):
        w, wh = out["step"][0], out["step"][1][name]
        change = np.abs((wh - out["without"][1][name]) - (w - out["without"][0]))
        off = np.flatnonzero(np.max(change[k_step:], axis=1) > 0.1 * STEP)
        settle = 0.0 if len(off) == 0 else (off[-1] + 1) * Ts
        step_rms = float(np.sqrt(np.mean((wh - w)[k_step:k_step + int(1 / Ts)] ** 2)))
        w, wh = out["sine"][0][skip:], out["sine"][1][name][skip:]
        e = wh - w
        wdot = np.gradient(w, Ts, axis=0)
        lag = float(-np.sum(e * wdot) / np.sum(wdot * wdot))  # w_hat(t) ~ w(t - lag)
        sine_rms = float(np.sqrt(np.mean(e**2)))
        w, wh = out["coulomb"][0][skip:], out["coulomb"][1][name][skip:]
        coulomb_rms = float(np.sqrt(np.mean((wh - w) ** 2)))
        rest_std = float(np.max(np.std(rest[1][name][int(0.5 / Ts):], axis=0)))
        rows.append(EstimatorResponse(name, settle, step_rms, sine_rms, lag, coulomb_rms, rest_std))
    return rows


def noise_sweep(levels: Sequence[float], *, duration: float = 60.0, velocity: str = "measured",
                labels: Sequence[str] | None = None, **kw: Any) -> dict[float, list[TrackingRow]]:
    """:func:`tracking` at each angle-noise level (rad)."""
    return {lv: tracking(duration=duration, sensor=Sensor(angle_noise_std=lv, velocity=velocity,
                                                          velocity_filter_bandwidth=None),
                         labels=labels, **kw) for lv in levels}


# ---------------------------------------------------------------------- the report's short version
#: Run length of the report's comparison (``ditsmc reproduce``), s: a short version of
#: ``ditsmc compare`` that keeps the reproduction's run time modest.
BEYOND_DURATION = 30.0
PAPER_DESIGNS = ("DSMC (paper, Table 1)", "DITSMC (paper, Table 1)", "ADITSMC (paper, Table 1)")


@dataclass(frozen=True)
class Beyond:
    """The report's comparison (section "Beyond the paper").

    Attributes
    ----------
    duration, transient : float
        s per closed-loop run, and the start-up excluded from max |e| and RMS.
    extended : list of TrackingRow
        Table 2's conditions (torque noise, exact measurements): the paper's three laws and the
        baselines, each over ``duration``.
    noisy : list of TrackingRow
        Every design of :data:`DESIGNS` with 1e-4 rad of angle noise (velocity measured).
    estimators : list of EstimatorResponse
    elapsed : float
        Wall time, s.
    """

    duration: float
    transient: float
    extended: list[TrackingRow]
    noisy: list[TrackingRow]
    estimators: list[EstimatorResponse]
    elapsed: float


#: The runs of "Beyond the paper" that :func:`start_beyond` computes in a forked process when asked
#: to: more than half of its CPU time (measured one by one, CPU s at load 3.5: these 3.7 of 6.6; the
#: paper's laws with the one-step delay estimate, whose timed ``step`` loads the compiled law, stay
#: in the calling process with the estimator responses, and ``ditsmc reproduce`` does more there
#: meanwhile: :meth:`BeyondRun.finish`).
FORKED_SHARE: tuple[tuple[str, str], ...] = (
    ("noisy", "ADITSMC + filtered-tde"), ("noisy", "ADITSMC + momentum"), ("noisy", "ADITSMC + eso"),
    ("noisy", "DSMC, no estimator, high beta"), ("noisy", "computed torque"), ("noisy", "PID + gravity"),
)


def _beyond_tasks(duration: float, transient: float, seed: int) -> dict[Any, Callable[[], Any]]:
    """Every independent part of the report's comparison: ``("extended", label)`` and ``("noisy",
    label)`` -> the design's :class:`TrackingRow` (:func:`tracking` of that label alone: each run
    has its own seed, so the row is the one a :func:`tracking` of every label gives), and
    ``"estimators"`` -> :func:`estimator_response`.  In the order of the :class:`Beyond`."""
    from .controllers import DITSMC

    paper = {PAPER_DESIGNS[0]: lambda m, bw: DSMC(m), PAPER_DESIGNS[1]: lambda m, bw: DITSMC(m),
             PAPER_DESIGNS[2]: lambda m, bw: ADITSMC(m)}
    baselines = ("DSMC, no estimator, high beta", "computed torque", "PID + gravity")
    extended = {**paper, **{k: DESIGNS[k] for k in baselines}}
    tasks: dict[Any, Callable[[], Any]] = {}
    for label in extended:
        tasks["extended", label] = lambda label=label: tracking(
            duration=duration, angle_noise=0.0, seed=seed, transient=transient, designs=extended, labels=[label])[0]
    for label in DESIGNS:
        tasks["noisy", label] = lambda label=label: tracking(duration=duration, seed=seed, transient=transient,
                                                             labels=[label])[0]
    tasks["estimators"] = lambda: estimator_response(seed=seed)
    return tasks


def _run_tasks(tasks: dict[Any, Callable[[], Any]], keys: Sequence[Any]) -> dict[Any, Any]:
    return {key: tasks[key]() for key in keys}


class BeyondRun:
    """The report's comparison under way (:func:`start_beyond`): :meth:`finish` runs what is left
    here and returns the :class:`Beyond`; :meth:`close` (``with`` does it) stops a forked share
    still running."""

    def __init__(self, *, horizon: float, seed: int, fork: bool) -> None:
        from ._forked import Forked, can_fork

        self._start = time.perf_counter()
        self.duration = min(horizon, BEYOND_DURATION)
        self.transient = min(TRANSIENT, self.duration / 2)
        self._tasks = _beyond_tasks(self.duration, self.transient, seed)
        self._forked = Forked(_run_tasks, self._tasks, FORKED_SHARE) if fork and can_fork() else None

    @property
    def forked(self) -> bool:
        """Whether a share of the runs is computed in a forked process."""
        return self._forked is not None

    def finish(self, *, meanwhile: Callable[[], object] | None = None) -> Beyond:
        """Run the parts not forked (all of them without a fork), then ``meanwhile()`` (other work
        of the caller's, done while the forked share may still run), wait for the forked share,
        and return the comparison; its ``elapsed`` is the wall time since :func:`start_beyond`."""
        forked = FORKED_SHARE if self._forked is not None else ()
        done = _run_tasks(self._tasks, [k for k in self._tasks if k not in forked])
        if meanwhile is not None:
            meanwhile()
        if self._forked is not None:
            done.update(self._forked.result())
        rows = lambda part: [done[k] for k in self._tasks if k[0] == part]  # noqa: E731
        return Beyond(self.duration, self.transient, rows("extended"), rows("noisy"), done["estimators"],
                      time.perf_counter() - self._start)

    def close(self) -> None:
        if self._forked is not None:
            self._forked.close()

    def __enter__(self) -> BeyondRun:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def start_beyond(*, horizon: float = BEYOND_DURATION, seed: int = 0, fork: bool = False) -> BeyondRun:
    """Start the report's comparison (:func:`run_beyond`); ``fork``: compute :data:`FORKED_SHARE`
    in a forked process started now (:mod:`ditsmc._forked`; only where :func:`ditsmc._forked.can_fork`,
    else everything runs in :meth:`BeyondRun.finish`).  The numbers do not depend on it."""
    return BeyondRun(horizon=horizon, seed=seed, fork=fork)


def run_beyond(*, horizon: float = BEYOND_DURATION, seed: int = 0) -> Beyond:
    """The short comparison for the report: runs of ``min(horizon, BEYOND_DURATION)`` s."""
    with start_beyond(horizon=horizon, seed=seed) as run:
        return run.finish()


# ---------------------------------------------------------------------- tables and figures
def _g(v: float) -> str:
    return "diverged" if not math.isfinite(v) else f"{v:.3g}"


def format_tracking(rows: Sequence[TrackingRow], *, reference: str | None = "ADITSMC + tde (paper)",
                    transient: float = TRANSIENT) -> str:
    """Markdown table of :func:`tracking` rows (IAFV also relative to ``reference``)."""
    base = next((r.iafv for r in rows if r.label == reference), math.nan)
    lines = [(f"| design | max abs(e) after {transient:g} s, rad | RMS e, rad | IAFV | IAFV / paper's | MSE "
              "| us/step |"),
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        ratio = f"{r.iafv / base:.3g}" if math.isfinite(base) and base > 0 and r.status == "ok" else "-"
        if r.status != "ok":
            lines.append(f"| {r.label} | diverged | | | | | |")
            continue
        lines.append(f"| {r.label} | {_g(r.max_abs)} | {_g(r.rms)} | {_g(r.iafv)} | {ratio} | {_g(r.mse)} "
                     f"| {_g(r.us_per_step)} |")
    return "\n".join(lines)


def format_estimators(rows: Sequence[EstimatorResponse]) -> str:
    lines = [("| estimator | step: settle to 10 %, s | step: RMS error 1st s, N*m | sine: RMS error, N*m "
              "| sine: lag, ms | Coulomb: RMS error, N*m | at rest: std, N*m |"),
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.label} | {r.step_settle:.3g} | {r.step_rms:.3g} | {r.sine_rms:.3g} | "
                     f"{1e3 * r.sine_lag:.3g} | {r.coulomb_rms:.3g} | {r.rest_std:.3g} |")
    return "\n".join(lines)


def plot_noise_sweep(sweep: dict[float, list[TrackingRow]], path: Path) -> Path:
    """IAFV and max |e| against the angle-noise level, one line per design."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .results import atomic_write

    levels = sorted(sweep)
    x = [max(lv, 1e-6) for lv in levels]  # 0 drawn at 1e-6 on the log axis
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for i, label in enumerate(r.label for r in sweep[levels[0]]):
        ys = [sweep[lv][i] for lv in levels]
        a1.loglog(x, [r.iafv for r in ys], "o-", label=label)
        a2.loglog(x, [r.max_abs for r in ys], "o-", label=label)
    a1.set_xlabel("angle noise std, rad (0 drawn at 1e-6)")
    a1.set_ylabel("IAFV, N*m")
    a2.set_xlabel("angle noise std, rad (0 drawn at 1e-6)")
    a2.set_ylabel("max |e| after 20 s, rad")
    a2.axhline(BOUND, color="k", lw=0.8, ls="--")
    a1.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110), mode="wb")
    plt.close(fig)
    return path


# ---------------------------------------------------------------------- command line
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=float, default=100.0, metavar="SECONDS",
                        help="length of each closed-loop run, a multiple of Ts = 0.01 s (default 100)")
    parser.add_argument("--angle-noise", type=float, default=ANGLE_NOISE, metavar="RAD",
                        help=f"angle-noise std of the shared sensor (default {ANGLE_NOISE:g})")
    parser.add_argument("--velocity", choices=("measured", "difference"), default="measured",
                        help="velocity sensor, or the backward difference of the measured angles")
    parser.add_argument("--velocity-filter", type=float, default=None, metavar="RAD_PER_S",
                        help="low-pass bandwidth of the differenced velocity (default none)")
    parser.add_argument("--bandwidth", type=float, default=BANDWIDTH, metavar="RAD_PER_S",
                        help=f"bandwidth of every estimator (default {BANDWIDTH:g}; the PID keeps {PID_BANDWIDTH:g})")
    parser.add_argument("--mujoco", action="store_true", help="the plant is the paper's arm in MuJoCo")
    parser.add_argument("--step-load", action="store_true",
                        help="also time the recovery from a 20 N*m step load at t = 100 s")
    parser.add_argument("--sweep", default="", metavar="L1,L2,...",
                        help="angle-noise levels (rad) for the IAFV/tracking figure, e.g. 0,1e-5,1e-4,3e-4,1e-3")
    parser.add_argument("--out", default="results/compare", metavar="DIR", help="where the table and figure go")


def _plant(mujoco: bool) -> Any:
    if not mujoco:
        return None
    from .mujoco_plant import MujocoPlant
    from .robots import path as robot_path

    return MujocoPlant(robot_path("paper", "mjcf"))


def run(args: argparse.Namespace) -> int:
    """Run ``ditsmc compare``; 0 when done, 2 for bad options (named, no traceback)."""
    from ._memory import check_memory, format_count
    from ._validation import positive_float, sample_count
    from .simulation import BYTES_PER_STEP

    try:
        # checked by the options' own names (Sensor would name its arguments)
        positive_float("--angle-noise", args.angle_noise, allow_zero=True)
        if args.velocity_filter is not None:
            positive_float("--velocity-filter", args.velocity_filter)
            if args.velocity != "difference":
                raise ValueError("--velocity-filter applies only to --velocity difference "
                                 "(a measured velocity is not filtered)")
        try:  # Sensor's own bound (within 1e5 rad), by the option's name
            Sensor(angle_noise_std=args.angle_noise)
        except ValueError as exc:
            raise ValueError(f"--angle-noise: {exc}") from None
        sensor = Sensor(angle_noise_std=args.angle_noise, velocity=args.velocity,
                        velocity_filter_bandwidth=args.velocity_filter)
        items = args.sweep.split(",") if args.sweep.strip() else []
        if not all(v.strip() for v in items):  # "1,,2" was read as 1,2
            raise ValueError(f"--sweep must be comma-separated numbers with none empty, got {args.sweep!r}")
        try:
            levels = [float(v) for v in items]
        except ValueError:
            raise ValueError(f"--sweep must be comma-separated numbers, got {args.sweep!r}") from None
        for lv in levels:
            positive_float("--sweep level", lv, allow_zero=True)
            try:
                Sensor(angle_noise_std=lv)
            except ValueError as exc:
                raise ValueError(f"--sweep level: {exc}") from None
        positive_float("--duration", args.duration)
        positive_float("--bandwidth", args.bandwidth)
        if args.duration <= TRANSIENT:
            raise ValueError(f"--duration must exceed the {TRANSIENT:g} s transient, got {args.duration:g}")
        # each run keeps its samples (Python engine): refused here, not as simulate's error mid-way
        n_steps = sample_count("--duration", args.duration, PAPER_TS)
        check_memory(n_steps * BYTES_PER_STEP["python"], f"--duration {args.duration:g} s "
                     f"({format_count(n_steps)} steps of Ts = {PAPER_TS:g} s per run)", "shorten --duration")
        plant = _plant(args.mujoco)
    except ValueError as exc:
        print(f"ditsmc compare: error: {exc}", file=sys.stderr)
        return 2
    return _run(args, sensor, levels, plant)


def _run(args: argparse.Namespace, sensor: Sensor, levels: list[float], plant: Any) -> int:
    from .results import atomic_write

    start = time.perf_counter()
    where = "MuJoCo" if args.mujoco else "built-in RK4"
    head = (f"Paper's arm and reference, plant {where}, {args.duration:g} s per run, torque noise "
            f"{PAPER_TORQUE_NOISE_STD:g} N*m, sensor {sensor.describe()}, bandwidth {args.bandwidth:g} rad/s, seed 0")
    parts = [f"# ditsmc compare\n\n{head}\n", "## Closed loop\n",
             format_tracking(tracking(duration=args.duration, sensor=sensor, plant=plant, bandwidth=args.bandwidth))]
    print(parts[0])
    print(parts[2], flush=True)
    if not args.mujoco:
        est = format_estimators(estimator_response(sensor=sensor, bandwidth=args.bandwidth))
        parts += ["\n## Estimators alone\n", est]
        print(est, flush=True)
    if args.step_load:
        lines = ["| design | back within 0.004 rad after a 20 N*m step at 100 s, s |", "|---|---|"]
        for label in DESIGNS:
            back = step_load_recovery(label, plant=plant, sensor=sensor, bandwidth=args.bandwidth)
            lines.append(f"| {label} | {'not within 10 s' if back == math.inf else f'{back:.3g}'} |")
        parts += ["\n## Step load\n", "\n".join(lines)]
        print("\n".join(lines), flush=True)
    out = Path(args.out)
    if levels:
        sweep = noise_sweep(levels, duration=args.duration, velocity=args.velocity, plant=plant,
                            bandwidth=args.bandwidth)
        fig = plot_noise_sweep(sweep, out / "noise_sweep.png")
        rows = ["| design | " + " | ".join(f"{lv:g} rad: IAFV / max abs(e)" for lv in levels) + " |",
                "|---|" + "---|" * len(levels)]
        for i, label in enumerate(DESIGNS):
            rows.append(f"| {label} | " + " | ".join(f"{_g(sweep[lv][i].iafv)} / {_g(sweep[lv][i].max_abs)}"
                                                     for lv in levels) + " |")
        parts += ["\n## Angle-noise sweep\n", "\n".join(rows), f"\n![noise sweep]({fig.name})"]
        print("\n".join(rows), flush=True)
    out.mkdir(parents=True, exist_ok=True)
    text = "\n".join(parts) + f"\n\nTotal time {time.perf_counter() - start:.0f} s.\n"
    atomic_write(out / "compare.md", lambda fh: fh.write(text), mode="w")
    print(f"Wrote {out / 'compare.md'} in {time.perf_counter() - start:.0f} s")
    return 0
