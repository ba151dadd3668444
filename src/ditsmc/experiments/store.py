"""The results store of a sweep: a directory that survives any interruption.

``STORE/manifest.json``
    The experiment file as given and as resolved, their hashes, ditsmc version and commit,
    Python/NumPy/SciPy/numba versions, machine, start time.  Written once, atomically.
``STORE/runs.jsonl``
    One JSON line per finished run, appended with one ``write`` per block and ``fsync``-ed: the
    record of truth.  A torn last line (a kill during the append) is cut off when the store is
    opened again, and its runs run again.
``STORE/metrics.csv``
    One row per run in plan order, rewritten atomically from ``runs.jsonl`` at the end of a
    sweep: equal bytes after any number of interruptions.
``STORE/runs/<run_key>.npz``
    Trajectories, when ``run.keep_trajectories = true``; written atomically before their line.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import platform
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..results import atomic_write
from .config import canonical_json

__all__ = ["FORMAT", "Store", "StoreError", "differing_keys", "flatten"]

FORMAT = "ditsmc-store/1"


class StoreError(ValueError):
    """A store that cannot be used as asked (one line, for the terminal)."""


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def differing_keys(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
    fa, fb = flatten(a), flatten(b)
    return sorted(k for k in set(fa) | set(fb) if canonical_json(fa.get(k)) != canonical_json(fb.get(k)))


def _versions() -> dict[str, str]:
    import numba
    import numpy
    import scipy

    from .. import __version__
    from ..study import _git_revision

    return {"ditsmc": __version__, "git": _git_revision(), "python": platform.python_version(),
            "numpy": numpy.__version__, "scipy": scipy.__version__, "numba": numba.__version__}


def _machine() -> dict[str, Any]:
    from ..study import _cpu_count, _cpu_model

    return {"platform": platform.platform(), "processor": _cpu_model(), "cpus": _cpu_count(),
            "node": platform.node()}


def _plain_number(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


class Store:
    """A store directory; see the module docstring.

    Use :meth:`open` (create or reopen for a given experiment) or :meth:`read` (read only).
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.manifest_path = self.root / "manifest.json"
        self.runs_path = self.root / "runs.jsonl"
        self.csv_path = self.root / "metrics.csv"
        self.runs_dir = self.root / "runs"
        self._manifest: dict[str, Any] | None = None

    # ------------------------------------------------------------------ opening
    @classmethod
    def read(cls, root: str | os.PathLike[str]) -> Store:
        """An existing store, for reading (raises StoreError if ``root`` is not one)."""
        store = cls(root)
        store.manifest  # noqa: B018 -- checks it is a store
        return store

    @classmethod
    def open(cls, root: str | os.PathLike[str], exp: Any, *, n_runs: int, swept: list[str],
             n_joints: int) -> Store:
        """Create the store for ``exp``, or reopen it if it was made from the same experiment.

        Raises
        ------
        StoreError
            If ``root`` is a file, a non-empty directory that is not a store, or a store made
            from an experiment that differs (the differing dotted keys are named).
        """
        store = cls(root)
        if store.root.exists() and not store.root.is_dir():
            raise StoreError(f"{store.root}: exists and is not a directory")
        ancestor = store.root.parent
        while not ancestor.exists():
            ancestor = ancestor.parent
        if not ancestor.is_dir():  # mkdir would raise NotADirectoryError once the runs are planned
            raise StoreError(f"{store.root}: is under {ancestor}, which is not a directory")
        if store.manifest_path.exists():
            old = _upgrade(store.manifest.get("resolved", {}), exp.resolved)
            diff = differing_keys(old, exp.resolved)
            if diff:
                shown = ", ".join(diff[:8]) + (f" and {len(diff) - 8} more" if len(diff) > 8 else "")
                raise StoreError(f"{store.root} was made from a different experiment "
                                 f"({store.manifest.get('file', {}).get('path')}); keys that differ: {shown}. "
                                 f"Use another --out, or the file the store was made from")
            store.repair()
            store._remove_stale_temporaries()
            return store
        if store.root.is_dir() and any(store.root.iterdir()):
            raise StoreError(f"{store.root}: a non-empty directory without manifest.json is not a ditsmc store; "
                             f"give an empty or new directory")
        manifest = {
            "format": FORMAT,
            "file": {"path": str(exp.path) if exp.path else None, "sha256": exp.file_sha256(), "text": exp.text},
            "resolved": exp.resolved,
            "resolved_sha256": _sha(canonical_json(exp.resolved)),
            "runs_planned": n_runs,
            "swept_keys": swept,
            "seeds": exp.seeds,
            "n_joints": n_joints,
            "versions": _versions(),
            "machine": _machine(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        store.root.mkdir(parents=True, exist_ok=True)
        atomic_write(store.manifest_path, lambda fh: fh.write(json.dumps(manifest, indent=1) + "\n"), mode="w")
        store._manifest = manifest
        return store

    @property
    def manifest(self) -> dict[str, Any]:
        if self._manifest is None:
            try:
                self._manifest = json.loads(self.manifest_path.read_text())
            except FileNotFoundError:
                raise StoreError(f"{self.root}: not a ditsmc store (no manifest.json)") from None
            except NotADirectoryError:  # the store path is a file (or under one)
                raise StoreError(f"{self.root}: not a ditsmc store (a file, not a directory)") from None
            except IsADirectoryError:
                raise StoreError(f"{self.manifest_path}: is a directory, not a store's manifest") from None
            except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                raise StoreError(f"{self.manifest_path}: not readable JSON ({exc})") from None
            if self._manifest.get("format") != FORMAT:
                raise StoreError(f"{self.manifest_path}: format {self._manifest.get('format')!r}, expected {FORMAT!r}")
        return self._manifest

    def _remove_stale_temporaries(self) -> None:
        """Delete the temporary files a killed sweep left (``.NAME.*.tmp``, only ever ours:
        :func:`~ditsmc.results.atomic_write` names them so)."""
        for folder in (self.root, self.runs_dir):
            if folder.is_dir():
                for tmp in folder.glob(".*.tmp"):
                    tmp.unlink(missing_ok=True)

    # ------------------------------------------------------------------ runs.jsonl
    def repair(self) -> int:
        """Cut a torn last line off ``runs.jsonl`` (bytes after the last newline); return how
        many bytes were cut."""
        try:
            size = self.runs_path.stat().st_size
        except FileNotFoundError:
            return 0
        if size == 0:
            return 0
        with open(self.runs_path, "rb+") as fh:
            fh.seek(max(0, size - 1))
            if fh.read(1) == b"\n":
                return 0
            fh.seek(0)
            data = fh.read()
            keep = data.rfind(b"\n") + 1
            fh.truncate(keep)
            fh.flush()
            os.fsync(fh.fileno())
        return size - keep

    def records(self) -> dict[str, dict[str, Any]]:
        """Finished runs by run key (the first line of a key wins; a torn last line is ignored)."""
        out: dict[str, dict[str, Any]] = {}
        try:
            data = self.runs_path.read_bytes()
        except FileNotFoundError:
            return out
        lines = data.split(b"\n")
        complete = lines[:-1]  # the part after the last newline is torn (or empty)
        for i, line in enumerate(complete):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                raise StoreError(f"{self.runs_path}: line {i + 1} is not JSON; the store is damaged") from None
            out.setdefault(rec["run_key"], rec)
        return out

    def append(self, records: Iterable[Mapping[str, Any]]) -> int:
        """Append records as JSON lines in one write, then fsync; return how many."""
        text = "".join(json.dumps(_clean(r), separators=(",", ":")) + "\n" for r in records)
        if not text:
            return 0
        data = text.encode()
        fd = os.open(self.runs_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            view = memoryview(data)
            while view:
                n = os.write(fd, view)
                view = view[n:]
            os.fsync(fd)
        finally:
            os.close(fd)
        return text.count("\n")

    def trajectory_path(self, key: str) -> Path:
        return self.runs_dir / f"{key}.npz"

    # ------------------------------------------------------------------ metrics.csv
    def write_csv(self, order: list[str] | None = None) -> Path:
        """``metrics.csv`` from ``runs.jsonl``: in ``order`` (run keys; default the file's),
        one column per swept key, floats by ``repr`` (exact)."""
        recs = self.records()
        keys = order if order is not None else list(recs)
        swept = list(self.manifest.get("swept_keys", []))
        n = int(self.manifest.get("n_joints", 2))
        metric_cols = ["mse", "iafv"] + [f"{m}{i + 1}" for i in range(n) for m in ("max_abs_e", "rms_e")]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["run_key", *swept, "replica", "seed", "status", *metric_cols, "diverged_at", "cause"])
        for key in keys:
            r = recs.get(key)
            if r is None:
                continue
            m = r["metrics"]
            w.writerow([key, *(_cell(r["point"].get(k)) for k in swept), r["replica"], r["seed"], r["status"],
                        *(_cell(m.get(c)) for c in metric_cols), r["diverged_at"], r["cause"] or ""])
        text = buf.getvalue()
        return atomic_write(self.csv_path, lambda fh: fh.write(text), mode="w")


def _upgrade(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """A store's resolved experiment as this ditsmc resolves it: stores written before the
    ``[sensor]`` section had the ideal sensor, and before the files' hashes, no ``sha256`` of
    ``arm.path`` / ``plant.path`` (then taken as given: those stores cannot tell)."""
    from .config import SENSOR_KEYS, _check_keys

    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in old.items()}
    if out and "sensor" not in out:
        out["sensor"] = _check_keys("sensor", {}, SENSOR_KEYS)
    for sec in ("arm", "plant"):
        was, now = out.get(sec), new.get(sec, {})
        if (isinstance(was, dict) and "path" in was and "sha256" not in was and was["path"] == now.get("path")
                and "sha256" in now):
            was["sha256"] = now["sha256"]
    return out


def _sha(text: str) -> str:
    import hashlib

    return hashlib.sha256(text.encode()).hexdigest()


def _cell(v: Any) -> str:
    if v is None:
        return "nan"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list):
        return json.dumps(v)
    return str(v)


def _clean(rec: Mapping[str, Any]) -> dict[str, Any]:
    """Non-finite metrics as null (strict JSON); read back as NaN by the summaries."""
    out = dict(rec)
    out["metrics"] = {k: _plain_number(v) for k, v in rec["metrics"].items()}
    return out

