"""Statistics of a store: per grid point and metric, the mean, the standard deviation and the
95 % confidence interval of the mean over the seeds (Student's t, ``scipy.stats.t``).

The interval is mean +- t_{0.975, n-1} s / sqrt(n), with s the sample standard deviation
(ddof = 1), over the runs of the point that finished ``ok``; diverged runs are counted apart,
not averaged (their scores cover a shorter run).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import canonical_json
from .store import Store, StoreError

__all__ = ["GroupStats", "MetricStats", "format_table", "metric_names", "summarize"]


@dataclass(frozen=True)
class MetricStats:
    """One metric over the seeds of one grid point.

    Attributes
    ----------
    n : int
        Finite values.
    mean, std : float or None
        std with ddof = 1 (None for n < 2).
    ci95 : tuple of 2 floats, or None
        The 95 % interval of the mean (None for n < 2).
    """

    n: int
    mean: float | None
    std: float | None
    ci95: tuple[float, float] | None

    def as_dict(self) -> dict[str, Any]:
        return {"n": self.n, "mean": self.mean, "std": self.std,
                "ci95": list(self.ci95) if self.ci95 else None}


@dataclass(frozen=True)
class GroupStats:
    point: dict[str, Any]
    runs: int
    ok: int
    diverged: int
    metrics: dict[str, MetricStats]

    def as_dict(self) -> dict[str, Any]:
        return {"point": self.point, "runs": self.runs, "ok": self.ok, "diverged": self.diverged,
                "metrics": {k: v.as_dict() for k, v in self.metrics.items()}}


def stats(values: np.ndarray) -> MetricStats:
    """Mean, std (ddof = 1) and 95 % t interval of the finite ``values``."""
    from scipy import stats as st

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return MetricStats(0, None, None, None)
    mean = float(np.mean(v))
    if n < 2:
        return MetricStats(n, mean, None, None)
    std = float(np.std(v, ddof=1))
    half = float(st.t.ppf(0.975, n - 1)) * std / math.sqrt(n)
    return MetricStats(n, mean, std, (mean - half, mean + half))


def metric_names(n_joints: int) -> list[str]:
    return ["mse", "iafv"] + [f"{m}{i + 1}" for i in range(n_joints) for m in ("max_abs_e", "rms_e")]


def summarize(store: Store) -> list[GroupStats]:
    """One :class:`GroupStats` per grid point with runs, in the grid's order."""
    records = store.records()
    if not records:
        raise StoreError(f"{store.root}: no finished runs yet (runs.jsonl is empty)")
    man = store.manifest
    grid = man.get("resolved", {}).get("sweep", {}).get("grid", {})
    keys = list(grid)
    names = metric_names(int(man.get("n_joints", 2)))
    by_point: dict[str, list[dict[str, Any]]] = {}
    for rec in records.values():
        by_point.setdefault(canonical_json(rec["point"]), []).append(rec)
    order = [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]
    out = []
    for point in order:
        recs = by_point.get(canonical_json(point))
        if not recs:
            continue
        recs.sort(key=lambda r: r["replica"])
        ok = [r for r in recs if r["status"] == "ok"]
        metrics = {m: stats(np.array([np.nan if r["metrics"].get(m) is None else r["metrics"][m] for r in ok]))
                   for m in names}
        out.append(GroupStats(point=point, runs=len(recs), ok=len(ok), diverged=len(recs) - len(ok), metrics=metrics))
    return out


def _g(x: float | None) -> str:
    return "nan" if x is None else f"{x:.4g}"


def format_table(groups: list[GroupStats], *, metrics: list[str] | None = None) -> str:
    """A plain-text table: one row per grid point, ``mean +- half-width (std)`` per metric."""
    if not groups:
        return "(no runs)"
    keys = list(groups[0].point)
    names = metrics or list(groups[0].metrics)
    header = [*keys, "runs", "diverged"] + [f"{m} mean ± 95% CI (std)" for m in names]
    rows = []
    for g in groups:
        cells = [str(g.point[k]) for k in keys] + [str(g.runs), str(g.diverged)]
        for m in names:
            s = g.metrics[m]
            if s.n == 0:  # every run of the point diverged (or none reached the transient's end)
                cells.append("no ok run" if g.ok == 0 else "none scored")
            elif s.ci95 is None:
                cells.append(_g(s.mean))
            else:
                cells.append(f"{_g(s.mean)} ± {_g(s.ci95[1] - s.mean)} ({_g(s.std)})")
        rows.append(cells)
    widths = [max(len(header[i]), *(len(r[i]) for r in rows)) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)), "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(lines)
