"""From a checked experiment to the objects a run needs: arm, plant, controller, reference,
disturbance, sensor -- and :func:`load`, which builds every point of a sweep's grid once before anything
runs, so that a bad combination is a one-line :class:`ConfigError`, not a failure mid-sweep.

Arms are resolved by one function, :func:`resolve_arm`: through ``ditsmc.robots`` (arms by name)
and ``ditsmc.load_arm`` (arms from files) when this ditsmc has them, else the paper's arm only.
The MuJoCo plant is resolved the same way through ``ditsmc.MujocoPlant``.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import itertools
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._memory import check_memory, format_count
from .._validation import initial_state, sample_count
from ..discretize import discretize
from ..disturbances import Disturbance
from ..model import TwoLinkArm
from ..references import ComplexReference, PaperReference, SampledReference, sample
from ..results import plain
from ..sensors import Sensor
from .config import ConfigError, Experiment, canonical_json, law_keys, laws, parse

__all__ = ["Builder", "Point", "SinusoidReference", "load", "resolve_arm", "resolve_plant"]


def _named(section: str, exc: Exception, keys: Any) -> ConfigError:
    """A library error ("lambda1 must be > 0, got -1.0") as one naming its dotted key."""
    msg = str(exc)
    for key in sorted(keys, key=len, reverse=True):
        if msg.startswith((f"{key} ", f"{key}:", f"{key}=")):
            return ConfigError(f"{section}.{msg}")
    return ConfigError(f"{section}: {msg}")


def _not_a_file(path: Path) -> str:
    """Why ``path``, which a key names as a file, is not one: missing, a directory, or neither."""
    if path.is_dir():
        return f"{path} is a directory, not a file"
    return f"{path} is not a regular file" if path.exists() else f"no such file {path}"


# --------------------------------------------------------------------------- arm and plant
def _optional(module: str) -> Any:
    """``ditsmc.<module>`` if this ditsmc has it, else None (arms and plants of later issues)."""
    if importlib.util.find_spec(f"ditsmc.{module}") is None:
        return None
    return importlib.import_module(f"ditsmc.{module}")


def resolve_arm(section: Mapping[str, Any], base_dir: Path) -> Any:
    """The arm of ``[arm]``: ``name`` (a shipped arm) or ``path`` (a URDF/MJCF file, relative
    to the experiment file).

    ``name = "paper"`` is :class:`~ditsmc.model.TwoLinkArm` (§4.2; ``ditsmc.robots``' file of
    the same arm has the same M, C and G, but only the closed form runs on the compiled batch
    engine).  Other names go to ``ditsmc.robots.load(name)``, paths to
    ``ditsmc.load_arm(path)``, when this ditsmc has them; without them only "paper" resolves.
    """
    import ditsmc

    if "name" in section:
        name = section["name"]
        if name == "paper":  # the closed form of eq. 57-60: the compiled batch engine runs it
            return TwoLinkArm()
        robots = _optional("robots")
        if robots is not None and hasattr(robots, "load"):
            try:
                return robots.load(name)
            except (ValueError, KeyError, LookupError, OSError) as exc:
                raise ConfigError(f"arm.name = {name!r}: {exc}") from None
        raise ConfigError(f"arm.name = {name!r} is not available yet in this ditsmc: only 'paper' ships "
                          f"(other arms arrive with ditsmc.robots)")
    path = Path(section["path"])
    path = path if path.is_absolute() else base_dir / path
    load_arm = getattr(ditsmc, "load_arm", None)
    if load_arm is None:
        raise ConfigError(f"arm.path = {section['path']!r}: arms from files are not available yet in this "
                          f"ditsmc (ditsmc.load_arm); use arm.name = 'paper'")
    if not path.is_file():
        raise ConfigError(f"arm.path: {_not_a_file(path)}")
    try:
        return load_arm(path)
    except (ValueError, OSError) as exc:
        raise ConfigError(f"arm.path = {section['path']!r}: {exc}") from None


def resolve_plant(section: Mapping[str, Any], arm: Any, base_dir: Path) -> Any:
    """The simulated arm of ``[plant]``; ``None`` means the controller's own model arm."""
    payload = section["payload"]
    if section["kind"] == "mujoco":
        import ditsmc

        cls = getattr(ditsmc, "MujocoPlant", None)
        if cls is None:
            raise ConfigError('plant.kind = "mujoco" is not available yet in this ditsmc (ditsmc.MujocoPlant); '
                              'use plant.kind = "builtin"')
        path = Path(section["path"])
        path = path if path.is_absolute() else base_dir / path
        if not path.is_file():
            raise ConfigError(f"plant.path: {_not_a_file(path)}")
        try:
            plant = cls(path, **{k: section[k] for k in ("integrator", "timestep", "use_actuators") if k in section})
        except (ValueError, OSError, TypeError) as exc:
            raise ConfigError(f"plant.path = {section['path']!r}: {exc}") from None
        base = plant
    elif payload == 0.0:
        return None
    else:
        base = arm
    if payload == 0.0:
        return base
    if not hasattr(base, "with_payload"):
        raise ConfigError(f"plant.payload: {type(base).__name__} cannot carry a payload (no with_payload)")
    try:
        return base.with_payload(payload, distance=section["payload_distance"])
    except ValueError as exc:
        if str(exc).startswith(("mass", "distance")):  # with_payload's own names for the two keys
            raise ConfigError(f"plant.payload = {payload:g} kg, plant.payload_distance = "
                              f"{section['payload_distance']:g} m: {exc}") from None
        raise _named("plant", exc, ("payload", "payload_distance")) from None


# --------------------------------------------------------------------------- reference
@dataclass(frozen=True)
class SinusoidReference:
    """q_ir(t) = offset_i + amplitude_i sin(omega_i t + phase_i), qd_ir its derivative.

    Parameters
    ----------
    amplitude, omega, offset, phase : tuple of n floats
        rad, rad/s, rad, rad.
    """

    amplitude: tuple[float, ...]
    omega: tuple[float, ...]
    offset: tuple[float, ...]
    phase: tuple[float, ...]
    name: str = "sinusoid"

    @property
    def n_joints(self) -> int:
        return len(self.amplitude)

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)[..., None]
        a, w, o, p = (np.asarray(v) for v in (self.amplitude, self.omega, self.offset, self.phase))
        return o + a * np.sin(w * t + p), a * w * np.cos(w * t + p)


def _joints(path: str, value: Any, n: int) -> tuple[float, ...]:
    if isinstance(value, list):
        if len(value) != n:
            raise ConfigError(f"{path} has {len(value)} values; the arm has {n} joints (give one per joint, or one number)")
        return tuple(value)
    return (value,) * n


def read_csv_reference(path: Path, n: int) -> tuple[SampledReference, str]:
    """A reference from a CSV file: columns t, q1..qn [, qd1..qn]; an optional header line."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"reference.path: cannot read {path} ({exc.strerror})") from None
    lines = [ln for ln in raw.decode("utf-8", "replace").splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if lines:
        try:
            [float(c) for c in lines[0].split(",")]
        except ValueError:
            lines = lines[1:]  # a header
    rows = []
    for i, ln in enumerate(lines):
        try:
            rows.append([float(c) for c in ln.split(",")])
        except ValueError:
            raise ConfigError(f"reference.path: {path}: row {i + 1} is not numbers: {ln[:60]!r}") from None
    if len(rows) < 2 or len({len(r) for r in rows}) != 1:
        raise ConfigError(f"reference.path: {path} must hold at least 2 rows of equally many columns (t, q1..q{n})")
    data = np.array(rows)
    cols = data.shape[1] - 1
    if cols not in (n, 2 * n):
        raise ConfigError(f"reference.path: {path} has {cols} columns after t; the arm has {n} joints "
                          f"(give t, q1..q{n} or t, q1..q{n}, qd1..qd{n})")
    try:
        ref = SampledReference(t=data[:, 0], q=data[:, 1:n + 1], qd=data[:, n + 1:] if cols == 2 * n else None)
    except ValueError as exc:
        raise ConfigError(f"reference.path: {path}: {exc}") from None
    return ref, hashlib.sha256(raw).hexdigest()


# --------------------------------------------------------------------------- one point
@dataclass(frozen=True)
class Point:
    """Everything one grid point's runs share.

    Attributes
    ----------
    controller : SlidingModeController or a baseline (ComputedTorque, PID)
    plant : Arm or None
    disturbance : Disturbance
    sensor : Sensor or None
        ``None``: the ideal sensor (the state measured exactly), as :func:`ditsmc.simulate`
        treats one.
    reference : Reference
    run : dict
        The point's ``[run]`` section.
    group : str
        Runs of one group can share one :func:`ditsmc.simulate_batch` call (same reference,
        number of joints, duration, Ts and engine settings).
    n_joints : int
    """

    controller: Any
    plant: Any
    disturbance: Disturbance
    reference: Any
    run: dict[str, Any]
    group: str
    n_joints: int
    sensor: Sensor | None = None


class Builder:
    """Builds points, remembering each arm, model, controller and reference it built."""

    def __init__(self, exp: Experiment) -> None:
        self.exp = exp
        self._memo: dict[tuple[str, str], Any] = {}
        self.csv_sha256: dict[str, str] = {}
        self._points: dict[str, Point] = {}

    def _get(self, kind: str, key: Any, make: Any) -> Any:
        k = (kind, key if isinstance(key, str) else canonical_json(key))
        if k not in self._memo:
            self._memo[k] = make()
        return self._memo[k]

    def point(self, values: Mapping[str, Any]) -> Point:
        """The built point for swept ``values`` (dotted key -> value); raises ConfigError."""
        key = canonical_json(values)
        pt = self._points.get(key)
        if pt is None:
            cfg = self.exp.point_config(values) if values else self.exp.base
            pt = self._points[key] = self._point(cfg)
        return pt

    def _point(self, cfg: dict[str, dict[str, Any]]) -> Point:
        base_dir = self.exp.base_dir
        j = {name: canonical_json(sec) for name, sec in cfg.items()}  # each section's text, once
        arm = self._get("arm", j["arm"], lambda: resolve_arm(cfg["arm"], base_dir))
        n = int(arm.n_joints)
        run = cfg["run"]
        Ts = run["Ts"]

        def model() -> Any:
            try:
                return discretize(arm, Ts)
            except ValueError as exc:
                raise ConfigError(f"run.Ts = {Ts}: {exc}") from None

        mdl = self._get("model", f"{j['arm']}|{Ts!r}", model)
        ctrl_cfg = dict(cfg["controller"])
        law_name = ctrl_cfg.pop("law")
        law = laws()[law_name]

        def controller() -> Any:
            try:
                if "bandwidth" in ctrl_cfg:  # PID's gains from a closed-loop bandwidth
                    opts = dict(ctrl_cfg)
                    return law.from_bandwidth(mdl, opts.pop("bandwidth"), **opts)
                return law(mdl, **ctrl_cfg)
            except ValueError as exc:
                raise _named("controller", exc, law_keys(law)) from None

        ctrl = self._get("controller", f"{j['arm']}|{Ts!r}|{j['controller']}", controller)
        plant = self._get("plant", f"{j['arm']}|{j['plant']}", lambda: resolve_plant(cfg["plant"], arm, base_dir))
        if hasattr(plant, "substeps"):  # a MujocoPlant: each sample must end on one of its steps
            try:
                plant.substeps(Ts)
            except ValueError as exc:
                key = "plant.timestep" if "timestep" in cfg["plant"] else "plant.path (its <option timestep>)"
                raise ConfigError(f"run.Ts = {Ts:g} s and {key}: {exc}") from None
        ref = self._get("reference", f"{j['reference']}|{n}", lambda: self._reference(cfg["reference"], n))
        dist = self._get("disturbance", f"{j['disturbance']}|{n}|{Ts!r}",
                         lambda: self._disturbance(cfg["disturbance"], n, Ts))
        sensor = self._get("sensor", f"{j['sensor']}|{n}|{Ts!r}", lambda: self._sensor(cfg["sensor"], n, Ts))
        if "x0" in run and len(run["x0"]) != 2 * n:
            raise ConfigError(f"run.x0 has {len(run['x0'])} values; the arm has {n} joints, so give 2 x {n} = "
                              f"{2 * n} ([q, qd] in rad and rad/s)")
        if "x0" in run:
            try:
                initial_state("run.x0", run["x0"], n, run["state_bound"])
            except ValueError as exc:
                raise ConfigError(str(exc).replace("outside state_bound", "outside run.state_bound")) from None
        n_steps = sample_count("run.duration", run["duration"], Ts)  # a whole number: checked by parse

        def sampled() -> bool:
            # the samples, and the reference's own arrays for them, must fit before anything runs
            # (1e9 s asked for 745 GiB: a MemoryError, exit 70; 1e300 s NumPy's "Maximum allowed size")
            try:
                check_memory((n_steps + 1) * 8 * (1 + 4 * n), f"run.duration = {run['duration']:g} s "
                             f"({format_count(n_steps)} samples of run.Ts = {Ts:g} s)", "shorten run.duration")
            except ValueError as exc:
                raise ConfigError(str(exc)) from None
            try:
                sample(ref, Ts, n_steps, n_joints=n)
            except ValueError as exc:
                raise ConfigError(f"reference: {exc}") from None
            return True

        self._get("sampled", f"{j['reference']}|{n}|{Ts!r}|{n_steps}", sampled)
        group = f"{j['reference']}|{n}|" + repr([run[k] for k in ("duration", "transient", "Ts", "substeps",
                                                                   "state_bound", "keep_trajectories")])
        return Point(controller=ctrl, plant=plant, disturbance=dist, reference=ref, run=run, group=group, n_joints=n,
                     sensor=sensor)

    def _reference(self, sec: Mapping[str, Any], n: int) -> Any:
        kind = sec["kind"]
        params = {k: v for k, v in sec.items() if k != "kind"}
        if kind in ("paper", "complex") and n != 2:
            raise ConfigError(f"reference.kind = {kind!r} is the paper's two-joint reference; the arm has {n} joints "
                              f"(use 'sinusoid' or 'csv')")
        if kind == "paper":
            return PaperReference(omega=params["omega"])
        if kind == "complex":
            return ComplexReference(**params)
        if kind == "sinusoid":
            return SinusoidReference(**{k: _joints(f"reference.{k}", params[k], n)
                                        for k in ("amplitude", "omega", "offset", "phase")})
        path = Path(params["path"])
        path = path if path.is_absolute() else self.exp.base_dir / path
        if not path.is_file():
            raise ConfigError(f"reference.path: {_not_a_file(path)}")
        ref, digest = read_csv_reference(path, n)
        self.csv_sha256[params["path"]] = digest
        return ref

    @staticmethod
    def _streamed(section: str, cls: type, sec: Mapping[str, Any], n: int, Ts: float) -> Any:
        """``cls(**sec)`` (a Disturbance or a Sensor), with its per-joint lengths checked against
        the arm by making a stream; an error names the section's key."""
        args = {k: tuple(v) if isinstance(v, list) else v for k, v in sec.items()}
        try:
            obj = cls(**args)
            obj.stream(n_joints=n, Ts=Ts, seed=0)  # per-joint lengths against the arm
        except ValueError as exc:
            raise _named(section, exc, sec) from None
        return obj

    @classmethod
    def _disturbance(cls, sec: Mapping[str, Any], n: int, Ts: float) -> Disturbance:
        return cls._streamed("disturbance", Disturbance, sec, n, Ts)

    @classmethod
    def _sensor(cls, sec: Mapping[str, Any], n: int, Ts: float) -> Sensor | None:
        sensor = cls._streamed("sensor", Sensor, sec, n, Ts)
        return None if sensor.ideal else sensor


def grid_points(exp: Experiment) -> list[dict[str, Any]]:
    """Every grid point (dotted key -> value), the first swept key varying slowest."""
    keys = list(exp.grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(exp.grid[k] for k in keys))]


def _point_name(values: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in values.items())


def load(path: str | Path, *, keep_trajectories: bool | None = None) -> tuple[Experiment, Builder]:
    """Parse an experiment file and build every grid point; return it with ``resolved`` filled
    in, and the :class:`Builder` holding the built objects.

    Parameters
    ----------
    path : str or Path
    keep_trajectories : bool, optional
        Overrides ``run.keep_trajectories`` (``ditsmc run --out`` keeps its one trajectory).

    Raises
    ------
    ConfigError
        One line naming the file, the dotted key (and grid point) and what is wrong.
    """
    exp = parse(path)
    if keep_trajectories is not None:
        base = dict(exp.base)
        base["run"] = {**base["run"], "keep_trajectories": keep_trajectories}
        exp = replace(exp, base=base)
    return prepare(exp)


def prepare(exp: Experiment) -> tuple[Experiment, Builder]:
    """Build every grid point of a parsed experiment (so that a bad one is refused before
    anything runs) and resolve it: ``exp`` with ``resolved`` filled, and its Builder.

    Raises
    ------
    ConfigError
        Naming the experiment, the grid point and the dotted key.
    """
    builder = Builder(exp)
    try:
        first = builder.point({})
        for values in grid_points(exp):
            try:
                builder.point(values)
            except ConfigError as exc:
                raise ConfigError(f"sweep point {_point_name(values)}: {exc}") from None
    except ConfigError as exc:
        raise ConfigError(f"{exp.name}: {exc}") from None
    exp = replace(exp, resolved=resolve(exp, first, builder))
    builder.exp = exp
    return exp, builder


def resolve(exp: Experiment, first: Point, builder: Builder) -> dict[str, Any]:
    """The experiment as run: every default filled in, the arm's parameters, the data files'
    hashes.  Two stores hold comparable runs exactly when these agree."""
    base = exp.base
    law = base["controller"]["law"]
    keys = law_keys(laws()[law])
    described = first.controller.describe()
    controller = {"law": law, **{k: described[k] for k in keys if k in described}, **base["controller"]}
    reference = dict(base["reference"])
    if reference["kind"] == "csv":
        reference["sha256"] = builder.csv_sha256.get(reference["path"])
    arm_obj = builder._get("arm", base["arm"], lambda: None)
    arm = {**base["arm"], "resolved": plain(arm_obj)}
    plant = dict(base["plant"])
    for sec in (arm, plant):  # the files a worker builds the arm and the MuJoCo model from
        if "path" in sec:
            sec["sha256"] = _file_sha256(sec["path"], exp.base_dir)
    return {
        "arm": arm,
        "plant": plant,
        "controller": _jsonable(controller),
        "reference": reference,
        "disturbance": dict(base["disturbance"]),
        "sensor": dict(base["sensor"]),
        "run": dict(base["run"]),
        "sweep": {"grid": exp.grid, "seeds": exp.seeds, "seed_scope": exp.seed_scope},
    }


def _file_sha256(path: str, base_dir: Path) -> str:
    p = Path(path)
    return hashlib.sha256((p if p.is_absolute() else base_dir / p).read_bytes()).hexdigest()


def _jsonable(d: Mapping[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.ndarray, np.generic)):
            v = v.tolist()
        out[k] = v if v is None or isinstance(v, (bool, int, float, str, list)) else str(v)
    return out
