"""The experiment file: TOML, its schema, and validation that names what is wrong and where.

An experiment file has the sections ``[arm]``, ``[plant]``, ``[controller]``, ``[reference]``,
``[disturbance]``, ``[sensor]``, ``[run]`` and, for a sweep, ``[sweep]`` (see the README's "Experiments and
sweeps").  :func:`parse` reads and checks the file *as data*: every key known, every value of
the right type and range.  Whether the objects it describes can be built together (a law's
gains, an arm by name) is checked by :func:`ditsmc.experiments.build.load`, which also checks
every point of a sweep's grid -- all before anything runs or is written.

Every problem is a :class:`ConfigError`: one line naming the file, the dotted path of the key
(``controller.lambda1``) and what was expected; an unknown key also names the nearest valid key
(:func:`difflib.get_close_matches`); a TOML syntax error names the file, line and column.
"""

from __future__ import annotations

import difflib
import functools
import hashlib
import inspect
import json
import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .._memory import available_bytes, format_bytes, format_count
from .._validation import MAX_ANGLE, MAX_SUBSTEPS, sample_count

__all__ = [
    "SECTIONS",
    "ConfigError",
    "Experiment",
    "canonical_json",
    "laws",
    "parse",
    "parse_text",
    "validate_sections",
]


class ConfigError(ValueError):
    """A problem in an experiment file; ``str(err)`` is one line, ready for the terminal."""


def _numbers_as_floats(value: Any) -> Any:
    """``value`` with every int (not bool) as a float, in arrays too: how a grid's values compare."""
    if isinstance(value, list):
        return [_numbers_as_floats(v) for v in value]
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) < 2**1023:
        return float(value)
    return value


def canonical_json(obj: Any) -> str:
    """One text per value: sorted keys, no spaces, floats by ``repr`` (exact round trip)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


# --------------------------------------------------------------------------- value kinds
def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(path: str, v: Any, *, lo: float | None = None, lo_open: bool = False, angle: str = "") -> float:
    if not _is_number(v):
        raise ConfigError(f"{path} must be a number, got {_show(v)}")
    try:
        v = float(v)
    except OverflowError:  # an integer beyond the largest double
        raise ConfigError(f"{path} must be finite, got an integer of {len(str(abs(v)))} digits") from None
    if not math.isfinite(v):
        raise ConfigError(f"{path} must be finite, got {v!r}")
    v += 0.0  # -0.0 is 0 (it printed "after -0 s")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ConfigError(f"{path} must be {'>' if lo_open else '>='} {lo:g}, got {v!r}")
    if angle and abs(v) > MAX_ANGLE:
        raise ConfigError(f"{path} = {v:g} {angle} is beyond +-{MAX_ANGLE:g} {angle}, where sin and cos of the "
                          "angles lose accuracy (ditsmc holds angles and angular velocities to that bound)")
    return v


def _show(v: Any) -> str:
    kind = {bool: "a boolean", str: "a string", list: "an array", dict: "a table"}.get(type(v))
    return f"{kind} {v!r}" if kind else repr(v)


@dataclass(frozen=True)
class Kind:
    """What one key accepts: ``check(path, value) -> normalized value`` and a description."""

    check: Callable[[str, Any], Any]
    default: Any = None
    required: bool = False


def number(*, lo: float | None = None, lo_open: bool = False, default: Any = None, required: bool = False,
           angle: str = "") -> Kind:
    return Kind(lambda p, v: _number(p, v, lo=lo, lo_open=lo_open, angle=angle), default, required)


def integer(*, lo: int = 0, hi: int | None = None, why: str = "", default: Any = None) -> Kind:
    def check(p: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(f"{p} must be an integer, got {_show(v)}")
        if v < lo:
            raise ConfigError(f"{p} must be an integer >= {lo}, got {v}")
        if hi is not None and v > hi:
            raise ConfigError(f"{p} must be an integer <= {hi:,}, got {v:,}{why}")
        return v
    return Kind(check, default)


def boolean(*, default: bool) -> Kind:
    def check(p: str, v: Any) -> bool:
        if not isinstance(v, bool):
            raise ConfigError(f"{p} must be true or false, got {_show(v)}")
        return v
    return Kind(check, default)


def string(*, choices: tuple[str, ...] | None = None, default: Any = None, required: bool = False) -> Kind:
    def check(p: str, v: Any) -> str:
        if not isinstance(v, str):
            raise ConfigError(f"{p} must be a string, got {_show(v)}")
        if choices is not None and v not in choices:
            near = difflib.get_close_matches(v, choices, n=1) or [c for c in choices if c.startswith(v[:3])][:1]
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ConfigError(f"{p} must be one of {', '.join(map(repr, choices))}; got {v!r}{hint}")
        return v
    return Kind(check, default, required)


def per_joint(*, lo: float | None = None, default: Any = None, required: bool = False, angle: str = "") -> Kind:
    """A number for every joint, or an array with one number per joint; ``angle`` (its unit)
    holds each to +-MAX_ANGLE."""
    def check(p: str, v: Any) -> Any:
        if isinstance(v, list):
            if not v:
                raise ConfigError(f"{p} must be a number or a non-empty array of numbers, got []")
            return [_number(f"{p}[{i}]", x, lo=lo, angle=angle) for i, x in enumerate(v)]
        if not _is_number(v):
            raise ConfigError(f"{p} must be a number or an array of numbers (one per joint), got {_show(v)}")
        return _number(p, v, lo=lo, angle=angle)
    return Kind(check, default, required)


def scalar(*, default: Any = None) -> Kind:
    """A number or a string (e.g. alpha = "17/19" or 0.8947...)."""
    def check(p: str, v: Any) -> Any:
        if isinstance(v, str):
            return v
        return _number(p, v)
    return Kind(check, default)


def numbers(*, default: Any = None) -> Kind:
    def check(p: str, v: Any) -> list[float]:
        if not isinstance(v, list) or not v:
            raise ConfigError(f"{p} must be a non-empty array of numbers, got {_show(v)}")
        return [_number(f"{p}[{i}]", x) for i, x in enumerate(v)]
    return Kind(check, default)


# --------------------------------------------------------------------------- the schema
ARM_KEYS = {"name": string(), "path": string()}
PLANT_KEYS = {
    "kind": string(choices=("builtin", "mujoco"), default="builtin"),
    "path": string(),
    "payload": number(lo=0.0, default=0.0),
    "payload_distance": number(default=0.875),
    # MuJoCo only (MujocoPlant's options; defaults: what the file states)
    "integrator": string(choices=("Euler", "RK4", "implicit", "implicitfast")),
    "timestep": number(lo=0.0, lo_open=True),
    "use_actuators": Kind(boolean(default=False).check),
}
MUJOCO_ONLY = ("path", "integrator", "timestep", "use_actuators")
REFERENCE_KEYS: dict[str, dict[str, Kind]] = {
    "paper": {"omega": number(lo=0.0, lo_open=True, default=0.008 * math.pi)},
    "complex": {"a": number(default=3.0, angle="rad"), "w1": number(default=0.035), "b": number(default=2.0, angle="rad"),
                "w2": number(default=0.087)},
    "sinusoid": {"amplitude": per_joint(required=True, angle="rad"), "omega": per_joint(lo=0.0, required=True),
                 "offset": per_joint(default=0.0, angle="rad"), "phase": per_joint(default=0.0, angle="rad")},
    "csv": {"path": string(required=True)},
}
DISTURBANCE_KEYS = {
    "torque_noise_std": per_joint(lo=0.0, default=0.0),
    "position_noise_std": per_joint(lo=0.0, default=0.0),
    "velocity_noise_std": per_joint(lo=0.0, default=0.0),
    "load": per_joint(default=0.0),
    "load_time": number(lo=0.0, default=0.0),
}
#: The fields of :class:`ditsmc.Sensor`, by name (``tests/test_experiments_config.py`` holds the
#: two to the same names).  Default: the ideal sensor (the state measured exactly).
SENSOR_KEYS = {
    "angle_noise_std": per_joint(lo=0.0, default=0.0),
    "counts_per_rev": integer(lo=1),
    "velocity": string(choices=("measured", "difference"), default="measured"),
    "velocity_noise_std": per_joint(lo=0.0, default=0.0),
    "velocity_filter_bandwidth": number(lo=0.0, lo_open=True),
}
RUN_KEYS = {
    "duration": number(lo=0.0, lo_open=True, default=500.0),
    "seed": integer(lo=0, default=0),
    "transient": number(lo=0.0, default=20.0),
    "Ts": number(lo=0.0, lo_open=True, default=0.01),
    "substeps": integer(lo=1, hi=MAX_SUBSTEPS, default=2,
                        why=": past that RK4's error is below double rounding and more steps only cost time"),
    "state_bound": number(lo=0.0, lo_open=True, default=1e3),
    "keep_trajectories": boolean(default=False),
    "x0": numbers(),
}
SWEEP_KEYS = {"grid": Kind(lambda p, v: v, None), "seeds": integer(lo=1, default=1),
              "seed_scope": string(choices=("replica", "run"), default="replica")}
SECTIONS = ("arm", "plant", "controller", "reference", "disturbance", "sensor", "run", "sweep")
#: Keys a grid may not sweep: the seeds have their own mechanism; a sweep cannot sweep itself.
UNSWEEPABLE = ("run.seed", "run.keep_trajectories")


def laws() -> dict[str, type]:
    """The control laws an experiment may name (``controller.law``): the paper's three and the
    baselines of :mod:`ditsmc.controllers.baselines`."""
    from ..controllers.baselines import PID, ComputedTorque
    from ..paper import CONTROLLERS

    return {**CONTROLLERS, "ComputedTorque": ComputedTorque, "PID": PID}


def estimator_names() -> tuple[str, ...]:
    """``controller.estimator``'s values (:data:`ditsmc.controllers.estimators.ESTIMATORS`)."""
    from ..controllers.estimators import ESTIMATORS

    return tuple(ESTIMATORS)


def estimators_with_bandwidth() -> tuple[str, ...]:
    """The estimators ``controller.estimator_bandwidth`` applies to (all but "tde" and "none")."""
    from ..controllers.estimators import ESTIMATORS

    return tuple(name for name, cls in ESTIMATORS.items() if cls.has_bandwidth)


#: Keys of a law beyond its constructor's: PID's gains from a closed-loop bandwidth
#: (:meth:`ditsmc.PID.from_bandwidth`), instead of kp and kd.
EXTRA_LAW_KEYS = {"PID": {"bandwidth": number(lo=0.0, lo_open=True)}}


@functools.cache
def law_keys(law: type) -> dict[str, Kind]:
    """The keywords of a law's constructor (its own and the shared ``formulation``, ``c``,
    ``linearization``, ``estimator``...), each with the kind of value its annotation says
    (required when it has no default), and the law's :data:`EXTRA_LAW_KEYS`."""
    out: dict[str, Kind] = {}
    for cls in law.__mro__:
        init = cls.__dict__.get("__init__")
        if init is None:
            continue
        for name, par in inspect.signature(init).parameters.items():
            if par.kind is not inspect.Parameter.KEYWORD_ONLY or name in out:
                continue
            ann = par.annotation if isinstance(par.annotation, str) else getattr(par.annotation, "__name__", "")
            required = par.default is inspect.Parameter.empty
            if name == "estimator":  # an Estimator object cannot be written in a file: a name
                out[name] = string(choices=estimator_names())
            elif name == "estimator_bandwidth":
                out[name] = number(lo=0.0, lo_open=True)
            elif "Any" in ann:
                out[name] = scalar()
            elif "float" in ann or "ndarray" in ann:  # gains: one value, or one per joint
                out[name] = per_joint()
            elif ann == "bool":
                out[name] = Kind(boolean(default=False).check)
            else:  # str, Literal[...], Formulation: a name
                out[name] = string()
            if required:
                out[name] = replace(out[name], required=True)
    out.update(EXTRA_LAW_KEYS.get(law.__name__, {}))
    return out


def reference_kinds() -> tuple[str, ...]:
    return tuple(REFERENCE_KEYS)


# --------------------------------------------------------------------------- the experiment
@dataclass(frozen=True)
class Experiment:
    """A checked experiment file.

    Attributes
    ----------
    path : Path or None
        The file (``None`` when parsed from text).
    text : str
        The file as given.
    base : dict
        The sections as checked, every default filled in (no ``sweep``): one run's settings.
    grid : dict of str to list
        Swept dotted keys and their values, in the file's order (empty for a single run).
    seeds : int
        Monte-Carlo replicas per grid point.
    seed_scope : {"replica", "run"}
        ``"replica"``: replica r gets the same noise at every grid point (paired comparisons);
        ``"run"``: every run key its own stream.
    base_dir : Path
        Where relative paths in the file start.
    """

    path: Path | None
    text: str
    base: dict[str, dict[str, Any]]
    grid: dict[str, list[Any]]
    seeds: int
    seed_scope: str
    base_dir: Path
    resolved: dict[str, Any] = field(default_factory=dict)

    @property
    def is_sweep(self) -> bool:
        return bool(self.grid) or self.seeds > 1

    @property
    def name(self) -> str:
        return str(self.path) if self.path else "<experiment>"

    def file_sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()

    def point_config(self, point: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
        """``base`` with the swept values of ``point`` (dotted key -> value) put in, checked
        (raises ConfigError)."""
        return validate_sections(_overlay(self.base, point))


def parse(path: str | Path) -> Experiment:
    """Read and check an experiment file (see the module docstring).

    Raises
    ------
    ConfigError
        One line: file, dotted key, what was expected.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not an experiment file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_text(text, name=str(path), base_dir=path.resolve().parent, path=path)


_WHERE = re.compile(r"^(?P<msg>.*?)\s*\(at line (?P<line>\d+), column (?P<col>\d+)\)$")


def parse_text(text: str, *, name: str = "<experiment>", base_dir: Path | None = None,
               path: Path | None = None) -> Experiment:
    """Like :func:`parse`, from the file's text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = _WHERE.match(msg)
        if m:
            raise ConfigError(f"{name}:{m['line']}:{m['col']}: TOML syntax error: {m['msg']}") from None
        raise ConfigError(f"{name}: TOML syntax error: {msg}") from None
    try:
        return _experiment(data, text=text, base_dir=base_dir or Path.cwd(), path=path)
    except ConfigError as exc:
        raise ConfigError(f"{name}: {exc}") from None


def _unknown(path: str, key: str, valid: list[str]) -> ConfigError:
    full = f"{path}.{key}" if path else key
    near = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
    if near:
        hint = f"did you mean {(path + '.' if path else '') + near[0]}?"
    else:
        hint = "valid keys: " + ", ".join(sorted(valid)) if valid else "it takes no keys"
    what = "section" if not path else "key"
    return ConfigError(f"unknown {what} {full} ({hint})")


def _table(path: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise ConfigError(f"{path} must be a table ([{path}]), got {_show(v)}")
    return v


def _check_keys(path: str, given: Mapping[str, Any], keys: Mapping[str, Kind]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in given.items():
        if key not in keys:
            raise _unknown(path, key, list(keys))
        out[key] = keys[key].check(f"{path}.{key}", value)
    for key, kind in keys.items():
        if key not in out:
            if kind.required:
                raise ConfigError(f"{path}.{key} is required")
            if kind.default is not None:
                out[key] = kind.default
    return out


def validate_sections(cfg: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Check every section but ``[sweep]`` and fill in defaults; returns a new dict."""
    out: dict[str, dict[str, Any]] = {}
    arm = _table("arm", cfg.get("arm", None)) if "arm" in cfg else None
    if arm is None:
        raise ConfigError('missing section [arm] (give name = "paper", or path = "my_arm.urdf")')
    arm = _check_keys("arm", arm, ARM_KEYS)
    if ("name" in arm) == ("path" in arm):
        raise ConfigError("arm needs exactly one of arm.name (a shipped arm) and arm.path (a file)"
                          + (", not both" if "name" in arm else ""))
    out["arm"] = arm

    plant = _check_keys("plant", _table("plant", cfg.get("plant", {})), PLANT_KEYS)
    if plant["kind"] == "mujoco" and "path" not in plant:
        raise ConfigError('plant.path is required with plant.kind = "mujoco" (the MJCF file)')
    for key in MUJOCO_ONLY:
        if plant["kind"] == "builtin" and key in plant:
            raise ConfigError(f'plant.{key} applies only to plant.kind = "mujoco"; the builtin plant is the arm '
                              f"itself, integrated by RK4 with run.substeps steps per sample")
    out["plant"] = plant

    if "controller" not in cfg:
        raise ConfigError(f"missing section [controller] (give law = one of {', '.join(map(repr, laws()))})")
    ctrl = dict(_table("controller", cfg["controller"]))
    table = laws()
    if "law" not in ctrl:
        raise ConfigError(f"controller.law is required (one of {', '.join(map(repr, table))})")
    law = string(choices=tuple(table)).check("controller.law", ctrl.pop("law"))
    keys = law_keys(table[law])
    checked = {"law": law}
    for key, value in ctrl.items():
        if key not in keys:
            err = _unknown("controller", key, list(keys) + ["law"])
            raise ConfigError(f"{err} -- {law} takes: law, {', '.join(keys)}")
        checked[key] = keys[key].check(f"controller.{key}", value)
    _check_law_options(law, checked, keys)
    out["controller"] = checked

    ref = dict(_table("reference", cfg.get("reference", {"kind": "paper"})))
    kind = string(choices=reference_kinds()).check("reference.kind", ref.pop("kind", "paper"))
    out["reference"] = {"kind": kind, **_check_keys("reference", ref, REFERENCE_KEYS[kind])}

    out["disturbance"] = _check_keys("disturbance", _table("disturbance", cfg.get("disturbance", {})),
                                     DISTURBANCE_KEYS)
    sensor = _check_keys("sensor", _table("sensor", cfg.get("sensor", {})), SENSOR_KEYS)
    if sensor["velocity"] == "measured" and "velocity_filter_bandwidth" in sensor:
        raise ConfigError('sensor.velocity_filter_bandwidth applies only to sensor.velocity = "difference" '
                          "(a measured velocity is not filtered)")
    if sensor["velocity"] == "difference":
        for sec, key in (("sensor", "velocity_noise_std"), ("disturbance", "velocity_noise_std")):
            if _nonzero(out[sec][key] if sec == "disturbance" else sensor[key]):
                raise ConfigError(f'{sec}.{key} does not apply with sensor.velocity = "difference": the velocity '
                                  f"is differenced from the measured angles (their noise: sensor.angle_noise_std)")
    out["sensor"] = sensor
    run_in = dict(_table("run", cfg.get("run", {})))
    if plant["kind"] == "mujoco" and "substeps" in run_in and run_in["substeps"] is None:
        del run_in["substeps"]  # a section checked before (a grid point is the base with its values)
    if plant["kind"] == "mujoco" and "substeps" in run_in:
        raise ConfigError('run.substeps does not apply to plant.kind = "mujoco": MuJoCo integrates with its own '
                          "timestep (set plant.timestep)")
    run = _check_keys("run", run_in, RUN_KEYS)
    if plant["kind"] == "mujoco":
        run["substeps"] = None
    if run["transient"] >= run["duration"]:
        raise ConfigError(f"run.transient ({run['transient']:g} s) must be shorter than run.duration "
                          f"({run['duration']:g} s): no sample would be scored after it")
    try:
        sample_count("run.duration", run["duration"], run["Ts"], ts_name="run.Ts")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    out["run"] = run
    return out


def _nonzero(v: Any) -> bool:
    return any(x != 0 for x in v) if isinstance(v, list) else v != 0


def _check_law_options(law: str, ctrl: Mapping[str, Any], keys: Mapping[str, Kind]) -> None:
    """What the keys of one law need together (beyond each key's own check)."""
    if law == "PID" and "bandwidth" in ctrl:
        given = [k for k in ("kp", "kd", "ki") if k in ctrl]
        if given:
            raise ConfigError(f"controller.{given[0]} and controller.bandwidth exclude each other: give the gains "
                              "kp, kd (and ki), or bandwidth (rad/s) to set all three (PID.from_bandwidth)")
    else:
        for key, kind in keys.items():
            if kind.required and key not in ctrl:
                alt = " (or controller.bandwidth, rad/s, for all three gains)" if law == "PID" else ""
                raise ConfigError(f"controller.{key} is required by {law}{alt}")
    est = ctrl.get("estimator", "tde")
    if "estimator_bandwidth" in ctrl and est not in estimators_with_bandwidth():
        raise ConfigError(f"controller.estimator_bandwidth applies only to controller.estimator = "
                          f"{', '.join(map(repr, estimators_with_bandwidth()))}; {est!r} has no bandwidth")


def _all_dotted(base: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Every dotted key a grid may name, for the given base (the law's keys, the reference kind's)."""
    keys = [f"arm.{k}" for k in ARM_KEYS] + [f"plant.{k}" for k in PLANT_KEYS]
    law = laws().get(base["controller"]["law"])
    keys += ["controller.law"] + [f"controller.{k}" for k in (law_keys(law) if law else {})]
    for ref in REFERENCE_KEYS.values():
        keys += [f"reference.{k}" for k in ref if f"reference.{k}" not in keys]
    keys += ["reference.kind"]
    keys += [f"disturbance.{k}" for k in DISTURBANCE_KEYS] + [f"sensor.{k}" for k in SENSOR_KEYS]
    keys += [f"run.{k}" for k in RUN_KEYS]
    return [k for k in keys if k not in UNSWEEPABLE]


def _experiment(data: dict[str, Any], *, text: str, base_dir: Path, path: Path | None) -> Experiment:
    for section in data:
        if section not in SECTIONS:
            raise _unknown("", section, list(SECTIONS))
        _table(section, data[section])
    base = validate_sections({k: v for k, v in data.items() if k != "sweep"})
    sweep = _check_keys("sweep", data.get("sweep", {}), SWEEP_KEYS)
    grid_in = sweep.get("grid", {})
    grid: dict[str, list[Any]] = {}
    if not isinstance(grid_in, dict):
        raise ConfigError(f"sweep.grid must be a table of dotted keys to arrays, e.g. "
                          f'grid = {{ "controller.lambda1" = [0.95, 0.975] }}; got {_show(grid_in)}')
    valid = _all_dotted(base)
    for key, values in _flatten_grid(grid_in):
        where = f"sweep.grid.{key}"
        if key in UNSWEEPABLE:
            why = ("seeds are set by sweep.seeds (replicas) from run.seed (the root)"
                   if key == "run.seed" else "it is a property of the store, not of a run")
            raise ConfigError(f"{where}: {key} cannot be swept ({why})")
        if key not in valid:
            near = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
            hint = f"did you mean {near[0]}?" if near else "give section.key, e.g. controller.lambda1"
            raise ConfigError(f"unknown key {where} ({hint})")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where} must be a non-empty array of values, got {_show(values)}")
        seen: list[str] = []
        for i, v in enumerate(values):
            if isinstance(v, dict):
                raise ConfigError(f"{where}[{i}] must be a value, got {_show(v)}")
            # 1 and 1.0 are one value of a number key (two points with the same runs otherwise)
            c = canonical_json(_numbers_as_floats(v)) if not (isinstance(v, float) and not math.isfinite(v)) else repr(v)
            if c in seen:
                raise ConfigError(f"{where}[{i}] repeats {v!r}: each value once (use sweep.seeds for replicas)")
            seen.append(c)
            point = {key: v}
            try:
                validate_sections(_overlay(data, point))
            except ConfigError as exc:
                raise ConfigError(f"{where}[{i}]: {exc}") from None
        grid[key] = list(values)
    _check_plan_size(grid, sweep["seeds"])
    return Experiment(path=path, text=text, base=base, grid=grid, seeds=sweep["seeds"],
                      seed_scope=sweep["seed_scope"], base_dir=base_dir)


#: Bytes the plan holds per run (its RunSpec, key and seed; measured with tracemalloc, 254 B on
#: examples/encoder.toml at 12,000 runs) with the store's metrics row beside it, rounded up.
PLAN_BYTES_PER_RUN = 512


def _check_plan_size(grid: Mapping[str, list[Any]], seeds: int) -> None:
    """Refuse a sweep whose plan alone cannot fit in memory (``sweep.seeds = 1e9`` would
    otherwise plan for hours and die there), naming sweep.seeds and the estimate."""
    points = math.prod(len(v) for v in grid.values())
    runs = points * seeds
    avail = available_bytes()
    if avail is not None and runs * PLAN_BYTES_PER_RUN > avail[0]:
        raise ConfigError(f"sweep.seeds = {seeds:,} x {points:,} grid point(s) = {format_count(runs)} runs: "
                          f"their plan alone needs about {format_bytes(runs * PLAN_BYTES_PER_RUN)} of memory "
                          f"({PLAN_BYTES_PER_RUN} B per run), and {format_bytes(avail[0])} is available "
                          f"({avail[1]}); lower sweep.seeds or the grid")


def _flatten_grid(grid: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """``{"controller.lambda1" = [...]}`` and ``[sweep.grid.controller] lambda1 = [...]`` alike."""
    out: list[tuple[str, Any]] = []
    for key, value in grid.items():
        if isinstance(value, dict):
            out += [(f"{key}.{k}", v) for k, v in _flatten_grid(value)]
        else:
            out.append((key, value))
    return out


def _overlay(data: Mapping[str, Any], point: Mapping[str, Any]) -> dict[str, Any]:
    cfg = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items() if k != "sweep"}
    for key, value in point.items():
        section, name = key.split(".", 1)
        sec = cfg.setdefault(section, {})
        if section == "reference" and name == "kind" and sec.get("kind", "paper") != value:
            cfg[section] = sec = {}  # another kind takes other keys: start from its defaults
        sec[name] = value
    return cfg
