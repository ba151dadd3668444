"""Results of a closed-loop run: arrays, the config and seed that made them, and safe saving."""

from __future__ import annotations

import functools
import json
import os
import tempfile
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SimulationDiverged", "SimulationResult", "atomic_write", "plain", "run_config"]


@functools.cache
def _umask() -> int:
    mask = os.umask(0)  # the only way to read it; read once per process
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike[str], write: Any, *, mode: str = "wb") -> Path:
    """Write a file through ``write(fileobj)`` into a temporary file beside ``path``, then
    ``os.replace`` it: a reader never sees a half-written file, and a crash leaves none.
    The file gets the permissions a plain ``open()`` would give (0666 less the umask), not
    the temporary file's private 0600."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def plain(obj: Any) -> Any:
    """A JSON-friendly summary of a run's ingredient: a dataclass as a dict of its fields (read,
    not deep-copied), arrays as shape and dtype, callables by qualified name."""
    if is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {"type": type(obj).__name__}
        for f in fields(obj):
            out[f.name] = plain(getattr(obj, f.name))
        return out
    if isinstance(obj, np.ndarray):
        return obj.tolist() if obj.size <= 16 else {"array": list(obj.shape), "dtype": str(obj.dtype)}
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if callable(obj):
        return getattr(obj, "__qualname__", type(obj).__name__)
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    return type(obj).__name__


def run_config(*, controller: Any, plant: Any, reference: Any, disturbance: Any, duration: float,
               n_steps: int, substeps: int | None, integrator: str, engine: str, state_bound: float,
               x0: np.ndarray, **extra: Any) -> dict[str, Any]:
    """The config a :class:`SimulationResult` carries: everything that made the run."""
    return {
        "controller": controller.describe() if hasattr(controller, "describe") else type(controller).__name__,
        "plant": plain(plant),
        "reference": plain(reference),
        "disturbance": disturbance.describe(),
        "duration": duration,
        "n_steps": n_steps,
        "substeps": substeps,
        "integrator": integrator,
        "engine": engine,
        "state_bound": state_bound,
        "x0": np.asarray(x0, dtype=float).tolist(),
        **extra,
    }


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run, sample k = 0..N-1 at t = k Ts.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times in s.
    x : ndarray, shape (N, 2n)
        True plant state [q, qd] at each sample, rad and rad/s.
    xr : ndarray, shape (N, 2n)
        Reference state at each sample.
    u : ndarray, shape (N, n)
        Control torque u(k) in N*m, held over [t_k, t_k+1).
    d : ndarray, shape (N, n)
        Torque disturbance d(k) in N*m, held likewise.
    internals : dict of str to ndarray
        Per-step controller internals, each shape (N, ...): ``sigma``, ``s``, ``E``,
        ``beta_hat``, ``switching``, ``D_hat`` (see :class:`ditsmc.controllers.StepInternals`).
    config : dict
        Everything that made the run (controller, plant, reference, disturbance, horizon).
    seed : int
    saturation : ndarray, shape (n,), or None
        Fraction of the samples whose torque the controller clipped to its model arm's torque
        limits, per joint; ``None`` when the controller applies no limits.
    status : {"ok", "diverged"}
    diverged_at : int or None
        The step at which the run stopped.
    cause : str or None
        Why it stopped.
    """

    t: np.ndarray
    x: np.ndarray
    xr: np.ndarray
    u: np.ndarray
    d: np.ndarray
    internals: dict[str, np.ndarray] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    saturation: np.ndarray | None = None
    status: str = "ok"
    diverged_at: int | None = None
    cause: str | None = None

    @property
    def n_joints(self) -> int:
        return self.u.shape[1]

    @property
    def q(self) -> np.ndarray:
        """Joint angles, shape (N, n), rad."""
        return self.x[:, : self.n_joints]

    @property
    def qd(self) -> np.ndarray:
        """Joint velocities, shape (N, n), rad/s."""
        return self.x[:, self.n_joints :]

    @property
    def q_ref(self) -> np.ndarray:
        """Reference angles q_r, shape (N, n), rad."""
        return self.xr[:, : self.n_joints]

    @property
    def qd_ref(self) -> np.ndarray:
        """Reference velocities qd_r, shape (N, n), rad/s."""
        return self.xr[:, self.n_joints :]

    @property
    def e(self) -> np.ndarray:
        """Tracking error q - q_r, shape (N, n), rad (eq. 10)."""
        return self.q - self.q_ref

    @property
    def s(self) -> np.ndarray:
        """Sliding variable s(k), shape (N, n)."""
        return self.internals["s"]

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    # ------------------------------------------------------------------ saving
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save to ``.npz`` (everything, loadable by :meth:`load`) or ``.csv`` (one row per
        sample; config and status as ``#`` comment lines).  Written atomically."""
        path = Path(path)
        meta = json.dumps(
            {"config": self.config, "seed": self.seed, "status": self.status,
             "diverged_at": self.diverged_at, "cause": self.cause,
             "saturation": None if self.saturation is None else np.asarray(self.saturation).tolist()},
            default=str,
        )
        if path.suffix == ".npz":
            arrays = {"t": self.t, "x": self.x, "xr": self.xr, "u": self.u, "d": self.d}
            arrays.update({f"internals__{k}": v for k, v in self.internals.items()})
            if self.saturation is not None:
                arrays["saturation"] = self.saturation
            return atomic_write(path, lambda fh: np.savez(fh, meta=np.array(meta), **arrays))
        if path.suffix == ".csv":
            cols, header = self._columns()
            def write(fh: Any) -> None:
                fh.write(f"# {meta}\n")
                np.savetxt(fh, cols, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
            return atomic_write(path, write, mode="w")
        raise ValueError(f"path must end in .npz or .csv, got {str(path)!r}")

    def _columns(self) -> tuple[np.ndarray, list[str]]:
        n = self.n_joints
        names = ["t"]
        blocks = [self.t[:, None]]
        for label, arr, parts in (
            ("", self.x, [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]),
            ("", self.xr, [f"q{i + 1}_ref" for i in range(n)] + [f"qd{i + 1}_ref" for i in range(n)]),
            ("", self.u, [f"u{i + 1}" for i in range(n)]),
            ("", self.d, [f"d{i + 1}" for i in range(n)]),
        ):
            names += parts
            blocks.append(arr)
        for key, arr in self.internals.items():
            arr2 = arr.reshape(arr.shape[0], int(np.prod(arr.shape[1:])))
            names += [f"{key}{i + 1}" for i in range(arr2.shape[1])]
            blocks.append(arr2)
        return np.hstack(blocks), names

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "SimulationResult":
        """Load a result saved with :meth:`save` to ``.npz``."""
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            internals = {k.split("__", 1)[1]: z[k] for k in z.files if k.startswith("internals__")}
            return cls(
                t=z["t"], x=z["x"], xr=z["xr"], u=z["u"], d=z["d"], internals=internals,
                config=meta["config"], seed=meta["seed"],
                saturation=z["saturation"] if "saturation" in z.files else None, status=meta["status"],
                diverged_at=meta["diverged_at"], cause=meta["cause"],
            )


class SimulationDiverged(RuntimeError):
    """A run stopped because the state or torque became NaN, infinite or too large.

    Attributes
    ----------
    step : int
        The sample index at which it stopped.
    cause : str
    result : SimulationResult
        Everything computed before that step (``status="diverged"``).
    """

    def __init__(self, message: str, *, step: int, cause: str, result: SimulationResult) -> None:
        super().__init__(message)
        self.step = step
        self.cause = cause
        self.result = result
