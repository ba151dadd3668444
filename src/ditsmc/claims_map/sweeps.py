"""The claims map's experiments and their sweeps: one TOML experiment per axis and law
(:func:`experiment_texts`), checked and built exactly as a file given to ``ditsmc sweep`` is
(:func:`load_text`), and run into a store each (:func:`sweep_steps`, :func:`run_map`)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..study import TABLE2_ORDER
from .definition import AXES, Axis, MapSettings

__all__ = ["GAINS_STORE", "experiment_texts", "load_text", "run_map", "sweep_steps"]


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
    from ..experiments import parse_text
    from ..experiments.build import prepare

    return prepare(parse_text(text, name=name, path=Path(name)))


def sweep_steps(root: str | Path, settings: MapSettings = MapSettings(), *, axes: Sequence[Axis] = AXES,
                workers: int | None = None, log: Callable[[str], None] | None = None) -> list[Callable[[], None]]:
    """:func:`run_map`'s experiments, one callable each, to be called in order (by :func:`run_map`,
    or submitted one by one to a thread, which ``ditsmc reproduce`` can then stop between two of
    them).  Each writes ``root/<name>.toml`` and sweeps into the store ``root/<name>/``."""
    from ..experiments import run_sweep
    from ..results import atomic_write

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
