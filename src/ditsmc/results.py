"""Results of a closed-loop run: arrays, the config and seed that made them, and safe saving."""

from __future__ import annotations

import functools
import io
import json
import os
import tempfile
import zipfile
import zlib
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
        """Save to ``.npz`` or ``.csv``; :meth:`load` reads either back bit for bit.

        ``.npz`` holds the arrays as they are; ``.csv`` holds one row per sample, every number
        as its shortest exact decimal (Python's ``repr``, so ``float(text)`` gives the same
        bits, NaN and -0.0 included) under a header line of column names, with the config,
        seed, status and the column layout as JSON on a first ``#`` line.  Written atomically.

        Raises
        ------
        ValueError
            If ``path`` ends in neither, or (for ``.csv``) an array's values cannot be written
            exactly as float64 text (complex, object, or integers past 2**53).
        """
        path = Path(path)
        meta = self._meta()
        if path.suffix == ".npz":
            arrays = {name: getattr(self, name) for name in _ARRAYS}
            arrays.update({f"{_INTERNAL}{k}": v for k, v in self.internals.items()})
            text = json.dumps(meta, default=str)
            return atomic_write(path, lambda fh: np.savez(fh, meta=np.array(text), **arrays))
        if path.suffix == ".csv":
            cols, header, layout = self._columns()
            meta.update(n_samples=len(self.t), columns=layout)
            text = json.dumps(meta, default=str)

            def write(fh: Any) -> None:
                fh.write(f"# {text}\n{','.join(header)}\n")
                for row in cols.tolist():  # Python floats: repr is the shortest exact text
                    fh.write(",".join(map(repr, row)) + "\n")
            return atomic_write(path, write, mode="w")
        raise ValueError(f"path must end in .npz or .csv, got {str(path)!r}")

    def _meta(self) -> dict[str, Any]:
        return {"format": _FORMAT, "config": self.config, "seed": self.seed, "status": self.status,
                "diverged_at": self.diverged_at, "cause": self.cause,
                "saturation": None if self.saturation is None else np.asarray(self.saturation, float).tolist()}

    def _columns(self) -> tuple[np.ndarray, list[str], list[list[Any]]]:
        """The CSV table (N, columns), its header names and its layout: one ``[field, shape
        after the first axis, dtype]`` per array, in column order."""
        n = self.n_joints
        named = {
            "t": ["t"],
            "x": [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)],
            "xr": [f"q{i + 1}_ref" for i in range(n)] + [f"qd{i + 1}_ref" for i in range(n)],
            "u": [f"u{i + 1}" for i in range(n)],
            "d": [f"d{i + 1}" for i in range(n)],
        }
        entries = [(name, getattr(self, name)) for name in _ARRAYS]
        entries += [(f"{_INTERNAL}{k}", v) for k, v in self.internals.items()]
        names: list[str] = []
        blocks: list[np.ndarray] = []
        layout: list[list[Any]] = []
        for field_name, arr in entries:
            arr = np.asarray(arr)
            flat = arr.reshape(arr.shape[0], int(np.prod(arr.shape[1:])))  # (N,) -> (N, 1)
            exact = arr.dtype.kind in "fiub" and arr.dtype.itemsize <= 8
            values = flat.astype(np.float64) if exact else None
            if exact and arr.dtype.kind != "f":  # integers past 2**53 do not survive float64
                exact = bool(np.array_equal(values.astype(arr.dtype), flat))
            if not exact:
                raise ValueError(f"{field_name} has dtype {arr.dtype}, which a .csv cannot hold exactly; save to .npz")
            if field_name in named and flat.shape[1] == len(named[field_name]):
                names += named[field_name]
            else:
                key = field_name.removeprefix(_INTERNAL)
                names += [f"{key}{i + 1}" for i in range(flat.shape[1])]
            blocks.append(values)
            layout.append([field_name, list(arr.shape[1:]), arr.dtype.str])
        return np.hstack(blocks), names, layout

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimulationResult:
        """Load a result saved with :meth:`save` (``.npz`` or ``.csv``, by suffix), bit for bit.

        Nothing is unpickled (``allow_pickle=False``): a file holding object arrays is refused.

        Raises
        ------
        ValueError
            Naming the file and what is wrong, if it is empty, truncated, not of the kind its
            suffix says, or not a ditsmc result (another program's archive or arrays).
        OSError
            If it cannot be read (e.g. ``FileNotFoundError``).
        """
        path = Path(path)
        if path.suffix == ".npz":
            return cls._from_parts(path, *_read_npz(path))
        if path.suffix == ".csv":
            return cls._from_parts(path, *_read_csv(path))
        raise ValueError(f"path must end in .npz or .csv, got {str(path)!r}")

    @classmethod
    def _from_parts(cls, path: Path, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> SimulationResult:
        """Check what a file held against what :meth:`save` writes, then build the result."""
        def bad(what: str) -> ValueError:
            return ValueError(f"{path}: not a ditsmc SimulationResult: {what}")

        missing = [k for k in ("config", "seed", "status", "diverged_at", "cause") if k not in meta]
        if missing:
            raise bad(f"its metadata lacks {', '.join(missing)}")
        if not isinstance(meta["config"], dict):
            raise bad(f"config is {type(meta['config']).__name__}, not an object")
        seed = meta["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise bad(f"seed is {seed!r}, not an integer >= 0")
        if meta["status"] not in ("ok", "diverged"):
            raise bad(f"status is {meta['status']!r}, not 'ok' or 'diverged'")
        at = meta["diverged_at"]
        if not (at is None or (isinstance(at, int) and not isinstance(at, bool) and at >= 0)):
            raise bad(f"diverged_at is {at!r}, not null or an integer >= 0")
        if not (meta["cause"] is None or isinstance(meta["cause"], str)):
            raise bad(f"cause is {meta['cause']!r}, not null or text")
        absent = [k for k in _ARRAYS if k not in arrays]
        if absent:
            raise bad(f"it lacks the array(s) {', '.join(absent)} (it holds {', '.join(sorted(arrays)) or 'none'})")
        t, x, xr, u, d = (arrays[k] for k in _ARRAYS)
        extra = sorted(k for k in arrays if k not in _ARRAYS and not k.startswith(_INTERNAL))
        if extra:
            raise bad(f"it holds array(s) that ditsmc does not write: {', '.join(extra)}")
        N = t.shape[0] if t.ndim == 1 else -1
        n = u.shape[1] if u.ndim == 2 else -1
        expected = {"t": (N,), "x": (N, 2 * n), "xr": (N, 2 * n), "u": (N, n), "d": (N, n)}
        if N < 0 or n < 1:
            raise bad(f"t has shape {t.shape} and u {u.shape}; expected (N,) and (N, n)")
        for k in _ARRAYS:
            if arrays[k].shape != expected[k]:
                raise bad(f"{k} has shape {arrays[k].shape}, expected {expected[k]} (N={N}, n={n})")
            if arrays[k].dtype.kind != "f":
                raise bad(f"{k} has dtype {arrays[k].dtype}, expected floats")
        internals = {k.removeprefix(_INTERNAL): v for k, v in arrays.items() if k.startswith(_INTERNAL)}
        for k, v in internals.items():
            if v.ndim < 1 or v.shape[0] != N:
                raise bad(f"internals[{k!r}] has shape {v.shape}; expected {N} rows")
        saturation = meta.get("saturation")  # absent in files written before torque limits
        if saturation is not None:
            try:
                saturation = np.array(saturation, dtype=float)
            except (TypeError, ValueError):
                raise bad(f"saturation is {saturation!r}, not null or a list of numbers") from None
            if saturation.shape != (n,):
                raise bad(f"saturation has shape {saturation.shape}, expected ({n},)")
        return cls(t=t, x=x, xr=xr, u=u, d=d, internals=internals, config=meta["config"], seed=seed,
                   saturation=saturation, status=meta["status"], diverged_at=at, cause=meta["cause"])


_FORMAT = "ditsmc.SimulationResult"
_ARRAYS = ("t", "x", "xr", "u", "d")
_INTERNAL = "internals__"
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")  # a zip's first entry, or an empty zip


def _meta_object(path: Path, text: str) -> dict[str, Any]:
    try:
        meta = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"{path}: not a ditsmc SimulationResult: its metadata is not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: not a ditsmc SimulationResult: its metadata is {type(meta).__name__}, not an object")
    if meta.get("format", _FORMAT) != _FORMAT:  # files written before the marker have none
        raise ValueError(f"{path}: not a ditsmc SimulationResult: its format is {meta['format']!r}")
    return meta


def _read_npz(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metadata and arrays of an ``.npz`` written by :meth:`SimulationResult.save`."""
    with open(path, "rb") as fh:  # an unreadable or missing file raises its own OSError
        head = fh.read(4)
    if not head:
        raise ValueError(f"{path}: the file is empty")
    if head not in _ZIP_MAGIC:
        raise ValueError(f"{path}: not an .npz archive (an .npz is a zip file; this one starts with {head!r})")
    try:
        with np.load(path, allow_pickle=False) as z:
            contents = {key: z[key] for key in z.files}
    except (ValueError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as exc:
        if "pickle" in str(exc):
            raise ValueError(f"{path}: holds an object array, which only unpickling could read: refused "
                             "(ditsmc never writes one)") from None
        raise ValueError(f"{path}: is truncated or corrupt, or not an .npz archive ({exc})") from None
    if "meta" not in contents:
        raise ValueError(f"{path}: not a ditsmc SimulationResult: it has no 'meta' entry "
                         f"(it holds {', '.join(sorted(contents)) or 'nothing'})")
    for key, value in contents.items():
        if not isinstance(value, np.ndarray):  # a member that is not a .npy comes back as bytes
            raise ValueError(f"{path}: not a ditsmc SimulationResult: its entry {key!r} is not a NumPy array")
    meta = contents.pop("meta")
    if meta.ndim != 0 or meta.dtype.kind != "U":
        raise ValueError(f"{path}: not a ditsmc SimulationResult: its 'meta' entry is not text")
    return _meta_object(path, str(meta)), contents


def _read_csv(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metadata and arrays of a ``.csv`` written by :meth:`SimulationResult.save`."""
    raw = Path(path).read_bytes()
    if not raw:
        raise ValueError(f"{path}: the file is empty")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a ditsmc result .csv: it is not UTF-8 text") from None
    first, _, rest = text.partition("\n")
    if not first.startswith("# {"):
        raise ValueError(f"{path}: not a ditsmc result .csv: its first line is not the '# {{...}}' "
                         f"metadata line (it starts {first[:40]!r})")
    if not text.endswith("\n"):
        raise ValueError(f"{path}: the file is truncated (its last line is incomplete)")
    meta = _meta_object(path, first[2:])
    layout, n_rows = meta.pop("columns", None), meta.pop("n_samples", None)
    if not (isinstance(layout, list) and isinstance(n_rows, int) and n_rows >= 0):
        raise ValueError(f"{path}: not a ditsmc result .csv: its metadata has no column layout and sample count")
    header, _, body = rest.partition("\n")
    widths = []
    try:
        for name, tail, dtype in layout:
            widths.append((str(name), tuple(int(s) for s in tail), np.dtype(dtype)))
    except (TypeError, ValueError):
        raise ValueError(f"{path}: not a ditsmc result .csv: its column layout is malformed") from None
    for name, tail, dtype in widths:  # save() writes only these (see _columns)
        if dtype.kind not in "fiub" or dtype.itemsize > 8 or any(s < 0 for s in tail):
            raise ValueError(f"{path}: not a ditsmc result .csv: column {name!r} has layout {list(tail)}, {dtype}")
    n_cols = sum(int(np.prod(tail)) for _, tail, _ in widths)
    if len(header.split(",")) != n_cols:
        raise ValueError(f"{path}: its header has {len(header.split(','))} columns, the layout {n_cols}")
    lines = body.count("\n")
    if lines != n_rows:
        raise ValueError(f"{path}: the file is truncated or altered: it holds {lines} rows, "
                         f"its metadata says {n_rows}")
    if n_rows:
        try:
            table = np.loadtxt(io.StringIO(body), delimiter=",", dtype=np.float64, ndmin=2, comments=None)
        except ValueError as exc:
            raise ValueError(f"{path}: a row is not {n_cols} numbers ({exc})") from None
        if table.shape != (n_rows, n_cols):
            raise ValueError(f"{path}: expected {n_rows} rows of {n_cols} numbers, got shape {table.shape}")
    else:
        table = np.empty((0, n_cols))
    arrays = {}
    col = 0
    for name, tail, dtype in widths:
        w = int(np.prod(tail))
        arrays[name] = np.ascontiguousarray(table[:, col:col + w]).reshape((n_rows, *tail)).astype(dtype)
        col += w
    return meta, arrays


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
