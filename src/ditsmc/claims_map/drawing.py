"""The claims map's figures (:func:`draw`): one per claim and one of ADITSMC against DITSMC, a
panel per axis.  matplotlib is imported when they are drawn, not with the package."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..seed_stats import ALPHA
from ..study import HEADLINE_BOUND, TABLE2_ORDER
from .definition import CLAIMS
from .reading import ClaimsMap
from .verdicts import PointData

__all__ = ["FIGURE_KEYS", "draw"]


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
