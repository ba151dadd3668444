"""Figures of a store (matplotlib, imported here only, Agg backend): for each of MSE and IAFV,

* no swept key: a box plot over the seeds;
* one swept key: box plots over the seeds at each value, with the mean and its 95 %
  confidence band drawn across them;
* two swept keys: a heat map of the mean, and lines of the mean over the first key, one per
  value of the second, with 95 % confidence bands;
* more: lines over the first key, one per combination of the others.

PNG files go to ``STORE/plots/`` (written atomically).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..results import atomic_write
from .config import canonical_json
from .store import Store, StoreError
from .summary import GroupStats, summarize

__all__ = ["PLOTTED", "plot_store"]

PLOTTED = {"mse": "MSE (rad²), eq. 65", "iafv": "IAFV (N·m), eq. 66"}


def _values(store: Store) -> dict[str, dict[str, list[float]]]:
    """metric -> point json -> the ok runs' values."""
    out: dict[str, dict[str, list[float]]] = {m: {} for m in PLOTTED}
    for rec in store.records().values():
        if rec["status"] != "ok":
            continue
        for m in PLOTTED:
            v = rec["metrics"].get(m)
            if v is not None:
                out[m].setdefault(canonical_json(rec["point"]), []).append(v)
    return out


def _save(fig: Any, path: Path) -> Path:
    return atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=120, bbox_inches="tight"))


def _label(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _log_if_wide(ax: Any, values: list[float]) -> None:
    v = np.asarray(values, dtype=float)
    if v.size and v.min() > 0 and v.max() / v.min() > 50:
        ax.set_yscale("log")


def _band(ax: Any, x: np.ndarray, groups: list[GroupStats], metric: str, **kw: Any) -> None:
    mean = np.array([np.nan if g.metrics[metric].mean is None else g.metrics[metric].mean for g in groups])
    lo = np.array([np.nan if g.metrics[metric].ci95 is None else g.metrics[metric].ci95[0] for g in groups])
    hi = np.array([np.nan if g.metrics[metric].ci95 is None else g.metrics[metric].ci95[1] for g in groups])
    line, = ax.plot(x, mean, marker="o", **kw)
    if np.isfinite(lo).any():
        ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.25, linewidth=0)


def plot_store(store: Store, *, out_dir: str | Path | None = None) -> list[Path]:
    """Draw the store's figures (see the module docstring); return the files written."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    groups = summarize(store)
    keys = list(groups[0].point)
    values = _values(store)
    out = Path(out_dir) if out_dir is not None else store.root / "plots"
    title = Path(str(store.manifest.get("file", {}).get("path") or store.root)).name
    written = []
    for metric, label in PLOTTED.items():
        per_point = [values[metric].get(canonical_json(g.point), []) for g in groups]
        if not any(per_point):
            continue
        if len(keys) <= 1:
            fig = Figure(figsize=(max(5.0, 0.9 * len(groups) + 2), 4.0))
            ax = fig.add_subplot()
            x = np.arange(1, len(groups) + 1)
            ax.boxplot(per_point, positions=x, widths=0.5)
            if len(groups) > 1:
                _band(ax, x, groups, metric, label="mean, 95 % CI", color="tab:red")
                ax.legend(loc="best", fontsize=8)
            ax.set_xticks(x, [_label(g.point[keys[0]]) for g in groups] if keys else ["all runs"])
            ax.set_xlabel(keys[0] if keys else "")
            ax.set_ylabel(label)
            _log_if_wide(ax, [v for p in per_point for v in p])
            n = max(g.runs for g in groups)
            ax.set_title(f"{title}: {metric.upper()} over {n} seed{'s' if n != 1 else ''} per point", fontsize=10)
            ax.grid(alpha=0.3)
            written.append(_save(fig, out / f"{metric}_box.png"))
            continue
        first, rest = keys[0], keys[1:]
        xs = list(dict.fromkeys(g.point[first] for g in groups))
        combos = list(dict.fromkeys(tuple(g.point[k] for k in rest) for g in groups))
        if len(keys) == 2:
            fig = Figure(figsize=(1.1 * len(xs) + 3, 0.6 * len(combos) + 2.5))
            ax = fig.add_subplot()
            grid = np.full((len(combos), len(xs)), np.nan)
            for g in groups:
                m = g.metrics[metric].mean
                grid[combos.index(tuple(g.point[k] for k in rest)), xs.index(g.point[first])] = np.nan if m is None else m
            positive = np.isfinite(grid) & (grid > 0)
            use_log = positive.any() and np.nanmax(grid) / np.nanmin(np.where(positive, grid, np.nan)) > 50
            shown = np.log10(grid) if use_log else grid
            im = ax.imshow(shown, aspect="auto", origin="lower", cmap="viridis")
            fig.colorbar(im, ax=ax, label=("log10 " if use_log else "") + f"mean {label}")
            for (i, j), v in np.ndenumerate(grid):
                if np.isfinite(v):
                    ax.text(j, i, f"{v:.3g}", ha="center", va="center", fontsize=7, color="w")
            ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
            ax.set_yticks(range(len(combos)), [_label(c[0]) for c in combos])
            ax.set_xlabel(first)
            ax.set_ylabel(rest[0])
            ax.set_title(f"{title}: mean {metric.upper()} per grid point", fontsize=10)
            written.append(_save(fig, out / f"{metric}_heatmap.png"))
        fig = Figure(figsize=(6.5, 4.2))
        ax = fig.add_subplot()
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs)
        x = np.asarray(xs, dtype=float) if numeric else np.arange(len(xs), dtype=float)
        for combo in combos:
            sel = {v: g for g in groups if tuple(g.point[k] for k in rest) == combo for v in [g.point[first]]}
            row = [sel[v] for v in xs if v in sel]
            xr = np.array([x[xs.index(v)] for v in xs if v in sel])
            _band(ax, xr, row, metric, label=", ".join(f"{k} = {_label(v)}" for k, v in zip(rest, combo)))
        if not numeric:
            ax.set_xticks(x, [_label(v) for v in xs])
        ax.set_xlabel(first)
        ax.set_ylabel(f"mean {label}")
        _log_if_wide(ax, [v for p in per_point for v in p])
        ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
        ax.set_title(f"{title}: mean {metric.upper()} with 95 % confidence bands", fontsize=10)
        written.append(_save(fig, out / f"{metric}_lines.png"))
    if not written:
        raise StoreError(f"{store.root}: no finished ok runs to plot")
    return written

