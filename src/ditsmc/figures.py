"""Figures of the reproduction, one PNG per figure of the paper's §4.3 (Figures 3-12), plus the
literal formulation beside the corrected one.

Matplotlib is imported only inside the functions here (``matplotlib.use("Agg")``), so that the
rest of the package never pays for it.  Long series (50,000 samples) are drawn through a
min/max envelope (:func:`envelope`) of at most a few thousand points: every local extreme
stays visible, so chatter shows as a band, at a fraction of the drawing cost.

>>> import numpy as np
>>> t = np.arange(50_000) * 0.01
>>> te, ye = envelope(t, np.sin(t) + 1e-3 * (-1.0) ** np.arange(t.size), max_points=2000)
>>> te.size <= 2000
True
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os
import signal
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

import numpy as np

from .paper import PAPER_TS
from .results import SimulationResult, atomic_write
from .study import HEADLINE_BOUND, Run, Study

if TYPE_CHECKING:  # pragma: no cover
    from .reproduce import Run, Study

__all__ = ["FIGURES", "Ahead", "draw_ahead", "envelope", "write_figures", "zoom_window"]

#: key -> (file name, what it shows).  Keys are the report's handles.
FIGURES: dict[str, tuple[str, str]] = {
    "fig03": ("fig03_joint1_tracking.png", "Figure 3: joint 1 tracking, the three controllers, with enlarged detail"),
    "fig04": ("fig04_joint2_tracking.png", "Figure 4: joint 2 tracking, the three controllers, with enlarged detail"),
    "fig05": ("fig05_aditsmc_error.png", "Figure 5: ADITSMC tracking error, (a) joint 1, (b) joint 2"),
    "fig06": ("fig06_ditsmc_error.png", "Figure 6: DITSMC tracking error, (a) joint 1, (b) joint 2"),
    "fig07": ("fig07_dsmc_error.png", "Figure 7: DSMC tracking error, (a) joint 1, (b) joint 2"),
    "fig08": ("fig08_aditsmc_torque.png", "Figure 8: ADITSMC control torque, (a) joint 1, (b) joint 2"),
    "fig09": ("fig09_ditsmc_torque.png", "Figure 9: DITSMC control torque, (a) joint 1, (b) joint 2"),
    "fig10": ("fig10_dsmc_torque.png", "Figure 10: DSMC control torque, (a) joint 1, (b) joint 2"),
    "fig11": ("fig11_complex_joint1.png", "Figure 11: complex reference, joint 1, (a) tracking, (b) error"),
    "fig12": ("fig12_complex_joint2.png", "Figure 12: complex reference, joint 2, (a) tracking, (b) error"),
    "literal": ("fig_literal_vs_corrected.png",
                "Literal formulation beside the corrected one: joint-2 velocity and torque until divergence"),
}
#: The intervals the paper enlarges (§4.3): joint 1 in Figure 3, joint 2 in Figure 4, s.
PAPER_ZOOM = {0: (308.0, 320.0), 1: (240.0, 260.0)}
COLORS = {"reference": "black", "ADITSMC": "tab:blue", "DITSMC": "tab:orange", "DSMC": "tab:green"}
DPI = 100
MAX_POINTS = 2400


def envelope(t: np.ndarray, y: np.ndarray, *, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Decimate a series for plotting, keeping each bin's minimum and maximum.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Increasing sample times, s.
    y : ndarray, shape (N,)
        Values.
    max_points : int
        At most this many points are returned (>= 4).

    Returns
    -------
    te, ye : ndarray, shape (M,)
        ``M <= max_points``; the series itself when ``N <= max_points``.  Otherwise each of
        ``max_points // 2`` bins contributes its minimum and maximum, in the order they occur,
        so the drawn line spans every value of the bin.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"t and y must be 1-d arrays of one shape, got {t.shape} and {y.shape}")
    if not isinstance(max_points, (int, np.integer)) or max_points < 4:
        raise ValueError(f"max_points must be an integer >= 4, got {max_points!r}")
    n = t.size
    if n <= max_points:
        return t, y
    bins = max_points // 2
    edges = np.linspace(0, n, bins + 1).astype(int)
    starts = edges[:-1]
    # argmin/argmax per bin via reduceat on the values and a lexsort-free trick: compare
    # against the bin's extreme and take the first index reaching it.
    lo = np.minimum.reduceat(y, starts)
    hi = np.maximum.reduceat(y, starts)
    bin_of = np.repeat(np.arange(bins), np.diff(edges))
    idx = np.arange(n)
    big = n + 1
    i_lo = np.minimum.reduceat(np.where(y == lo[bin_of], idx, big), starts)
    i_hi = np.minimum.reduceat(np.where(y == hi[bin_of], idx, big), starts)
    first = np.minimum(i_lo, i_hi)
    second = np.maximum(i_lo, i_hi)
    order = np.empty(2 * bins, dtype=int)
    order[0::2] = first
    order[1::2] = second
    return t[order], y[order]


def zoom_window(paper: tuple[float, float], t_end: float) -> tuple[float, float]:
    """The paper's enlarged interval if the run reaches it, else one of the same length (at
    most 40 % of the run) at the end of the run.

    Parameters
    ----------
    paper : (float, float)
        The interval the paper enlarges, s.
    t_end : float
        The last sample time available, s.
    """
    a, b = paper
    if b <= t_end:
        return paper
    length = min(b - a, 0.4 * t_end)
    return (t_end - length, t_end)


# ====================================================================== drawing helpers
def _mpl() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure


#: The two-panel sheet's layout (figure fractions); a figure that narrows it gets it back on clear.
_LAYOUT = {"left": 0.12, "right": 0.97, "top": 0.9, "bottom": 0.09, "hspace": 0.45}


class _Sheet:
    """One two-panel figure, reused for every figure of that layout.

    Building axes and their ticks is half of matplotlib's cost for a figure like these;
    :meth:`clear` removes what a figure drew (lines, patches, texts, legends) and keeps the
    axes, so the next figure draws on warm objects.
    """

    def __init__(self) -> None:
        Figure = _mpl()
        self.fig = Figure(figsize=(8.0, 6.2), dpi=DPI)
        self.axes = list(self.fig.subplots(2, 1, squeeze=False)[:, 0])
        self.fig.subplots_adjust(**_LAYOUT)

    def clear(self) -> None:
        for ax in list(self.fig.axes):
            if ax not in self.axes:  # side axes belong to the figure that drew them
                ax.remove()
        self.fig.subplots_adjust(**_LAYOUT)
        for ax in self.axes:
            for artist in [*ax.lines, *ax.patches, *ax.texts, *ax.collections]:
                artist.remove()
            legend = ax.get_legend()
            if legend is not None:
                legend.remove()
            ax.relim()
            ax.set_autoscale_on(True)

    def save(self, path: Path) -> Path:
        # Fast zlib level: a third of the encoding time for files about 30 % larger.
        return atomic_write(path, lambda fh: self.fig.savefig(fh, format="png", dpi=DPI,
                                                              pil_kwargs={"compress_level": 1}))


def _plot(ax: Any, t: np.ndarray, y: np.ndarray, **kw: Any) -> None:
    te, ye = envelope(t, y)
    ax.plot(te, ye, **kw)


def _panel(ax: Any, letter: str, title: str, xlabel: str, ylabel: str) -> None:
    # An explicit y skips matplotlib's automatic title placement, which lays out every tick
    # label to find the axes' top: a third of the drawing time otherwise.
    ax.set_title(f"({letter}) {title}", fontsize=10, loc="left", y=1.0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _legend_on_top(ax: Any, *, ncol: int, frac: float = 0.32) -> None:
    """Add headroom above the data and put the legend there, clear of the curves."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + frac * (hi - lo))
    ax.legend(fontsize=8, loc="upper center", ncol=ncol)


def _window(res: SimulationResult, a: float, b: float) -> slice:
    i0, i1 = np.searchsorted(res.t, [a, b], side="left")
    return slice(int(i0), int(min(i1 + 1, len(res.t))))


def _status(run: "Run") -> str:
    return "" if run.ok else f" (diverged at step {run.result.diverged_at})"


def _dt(res: SimulationResult) -> float:
    """The sampling period of a run, s (Table 1's when it holds a single sample)."""
    return float(res.t[1] - res.t[0]) if len(res.t) > 1 else PAPER_TS


def _ran(runs: "list[Run]", horizon: float) -> str:
    """How long ``runs`` lasted: the horizon when every one finished, else what they ran."""
    if all(r.ok for r in runs):
        return f"{horizon:g} s"
    lengths = sorted({len(r.result.t) * _dt(r.result) for r in runs})
    span = f"{lengths[0]:.3g} s" if len(lengths) == 1 else f"{lengths[0]:.3g}-{lengths[-1]:.3g} s"
    return f"ran {span} of {horizon:g} s (diverged)"


def _suptitle(sheet: _Sheet, text: str, *, width: int = 108) -> None:
    """The figure's title, broken after the last "; " or ", " that keeps a line within ``width``
    characters (a run's real duration can make it too long for one), the axes moved down to
    make room."""
    lines = []
    while len(text) > width:
        cut = max(text.rfind("; ", 0, width), text.rfind(", ", 0, width), text.rfind(" -- ", 0, width))
        if cut <= 0:
            break
        sep = 4 if text.startswith(" -- ", cut) else 2
        lines.append(text[:cut + (0 if sep == 4 else 1)])
        text = text[cut + sep:]
    lines.append(text)
    if len(lines) > 1:
        sheet.fig.subplots_adjust(top=0.9 - 0.035 * (len(lines) - 1))
    sheet.fig.suptitle("\n".join(lines), fontsize=10)


def _subtitle(study: "Study", runs: "list[Run] | None" = None) -> str:
    """Settings of the figure's ``runs`` (default: Table 2's), with the time they really ran."""
    s = study.settings
    runs = list(study.table2.values()) if runs is None else runs
    return f"{s.variant} formulation, torque noise {s.noise:g} N·m, seed {s.seed}, {_ran(runs, s.horizon)}"


# ====================================================================== the figures
def _tracking(study: "Study", joint: int, sheet: _Sheet) -> None:
    runs = study.table2
    t_end = min((float(r.result.t[-1]) for r in runs.values() if len(r.result.t)), default=0.0)
    a, b = zoom_window(PAPER_ZOOM[joint], t_end)
    longest = max(runs.values(), key=lambda r: len(r.result.t)).result
    ax = sheet.axes[0]
    for name, r in runs.items():
        _plot(ax, r.result.t, r.result.q[:, joint], color=COLORS[name], lw=1.0, label=name + _status(r))
    _plot(ax, longest.t, longest.q_ref[:, joint], color=COLORS["reference"], lw=1.0, ls="--", label="reference")
    ax.axvspan(a, b, color="0.85", zorder=0, label=f"enlarged in (b): [{a:.4g}, {b:.4g}] s")
    _panel(ax, "a", f"Joint {joint + 1} tracking", "time t (s)", f"q{joint + 1} (rad)")
    _legend_on_top(ax, ncol=3)
    ax = sheet.axes[1]
    for name, r in runs.items():
        w = _window(r.result, a, b)
        ax.plot(r.result.t[w], r.result.q[w, joint], color=COLORS[name], lw=1.2, label=name)
    w = _window(longest, a, b)
    ax.plot(longest.t[w], longest.q_ref[w, joint], color=COLORS["reference"], lw=1.0, ls="--", label="reference")
    paper = PAPER_ZOOM[joint]
    note = "" if (a, b) == paper else f" (the paper's [{paper[0]:g}, {paper[1]:g}] s is beyond this run)"
    _panel(ax, "b", f"Enlarged detail, [{a:.4g}, {b:.4g}] s{note}", "time t (s)", f"q{joint + 1} (rad)")
    ax.legend(fontsize=8, loc="best", ncol=4)
    _suptitle(sheet, f"Figure {3 + joint}: joint {joint + 1} tracking -- {_subtitle(study)}")


def _startup_dominates(run: "Run", factor: float = 3.0) -> bool:
    """Whether the run finished and its peak |e| over the whole run exceeds ``factor`` times its
    peak after the transient (then a whole-run axis shows the steady state as a flat line)."""
    if not run.ok:
        return False
    after = run.result.t >= run.metrics.transient
    if not after.any() or after.all():
        return False
    e = np.abs(run.result.e)
    return bool(e.max() > factor * e[after].max())


def _per_joint(study: "Study", run: "Run", what: str, number: int, sheet: _Sheet) -> None:
    res = run.result
    m = run.metrics
    color = COLORS[run.spec.controller]
    # Where the start-up sets the whole run's y-scale (ADITSMC: 6e-3 rad against 1e-4 after it),
    # the error figure gives the steady state an axis of its own, on the right.
    steady = what == "error" and _startup_dominates(run)
    if steady:
        sheet.fig.subplots_adjust(right=0.58)
    for j in range(res.n_joints):
        ax = sheet.axes[j]
        if what == "torque":
            _plot(ax, res.t, res.u[:, j], color=color, lw=0.8, label=run.spec.controller + _status(run))
            ax.legend(fontsize=8, loc="best")
            _panel(ax, "ab"[j], f"Joint {j + 1} control torque", "time t (s)", f"u{j + 1} (N·m)")
            continue
        # One curve a panel: no legend to cover it, what it would say goes into the titles.
        _plot(ax, res.t, res.e[:, j], color=color, lw=0.8)
        lo, hi = ax.get_ylim()
        shown = [sgn * HEADLINE_BOUND for sgn in (-1, 1) if lo < sgn * HEADLINE_BOUND < hi]
        for b in shown:  # only where it is in view: no rescaling
            ax.axhline(b, color="red", lw=0.8, ls=":")
        bound = f" (red: the paper's ±{HEADLINE_BOUND:g} rad)" if shown else ""
        _panel(ax, "ab"[j], f"Joint {j + 1}, whole run{_status(run)}{bound}", "time t (s)", f"e{j + 1} (rad)")
        if steady:
            pos = ax.get_position()
            side = sheet.fig.add_axes((0.68, pos.y0, 0.29, pos.height))
            after = res.t >= m.transient
            _plot(side, res.t[after], res.e[after, j], color=color, lw=0.8)
            side.set_title(f"after {m.transient:g} s: max |e{j + 1}| = {m.max_abs_error[j]:.3g} rad",
                           fontsize=9, loc="left", y=1.0)
            side.set_xlabel("time t (s)")
            side.grid(True, alpha=0.3)
            side.tick_params(labelsize=8)
    title = "trajectory tracking error" if what == "error" else "control torque"
    _suptitle(sheet, f"Figure {number}: {run.spec.controller} {title} -- {_subtitle(study, [run])}")


def _complex(study: "Study", joint: int, sheet: _Sheet) -> None:
    run = study.complex
    res = run.result
    ax = sheet.axes[0]
    _plot(ax, res.t, res.q[:, joint], color=COLORS["ADITSMC"], lw=1.0, label="ADITSMC" + _status(run))
    _plot(ax, res.t, res.q_ref[:, joint], color=COLORS["reference"], lw=1.0, ls="--",
          label="reference 3 sin(0.035 t) + 2 cos(0.087 t)")
    _panel(ax, "a", f"Joint {joint + 1} tracking", "time t (s)", f"q{joint + 1} (rad)")
    _legend_on_top(ax, ncol=2, frac=0.2)
    ax = sheet.axes[1]
    # One curve filling the panel: no legend (it covered data), its note goes into the title.
    _plot(ax, res.t, res.e[:, joint], color=COLORS["ADITSMC"], lw=0.8)
    note = (f"; max |e{joint + 1}| after {run.metrics.transient:g} s: {run.metrics.max_abs_error[joint]:.3g} rad"
            if run.ok else "")
    _panel(ax, "b", f"Joint {joint + 1} tracking error, ADITSMC{_status(run)}{note}", "time t (s)",
           f"e{joint + 1} (rad)")
    _suptitle(sheet, f"Figure {11 + joint}: joint {joint + 1}, complex reference -- {_subtitle(study, [run])}")


def _literal(study: "Study", sheet: _Sheet) -> None:
    from matplotlib.ticker import FuncFormatter, MaxNLocator, NullLocator

    ax_v, ax_u = sheet.axes
    steps = [r.result.diverged_at or len(r.result.t) for r in study.literal.values()]
    k_max = max(steps, default=10) + 5
    for name, r in study.literal.items():
        res = r.result
        k = np.arange(len(res.t))
        lab = f"{name} literal" + ("" if r.ok else f", diverged at step {res.diverged_at}")
        ax_v.plot(k[:k_max], res.qd[:k_max, 1], color=COLORS[name], marker="o", ms=3, lw=1.0, label=lab)
        ax_u.plot(k[:k_max], np.abs(res.u[:k_max, 0]), color=COLORS[name], marker="o", ms=3, lw=1.0, label=lab)
        if not r.ok and len(res.t):
            ax_u.plot([k[-1]], [abs(res.u[-1, 0])], color=COLORS[name], marker="x", ms=9, mew=2)
    for name, r in study.corrected.items():
        res = r.result
        n = min(len(res.t), k_max)
        k = np.arange(n)
        ax_v.plot(k, res.qd[:n, 1], color=COLORS[name], ls="--", lw=1.0, label=f"{name} corrected")
        ax_u.plot(k, np.maximum(np.abs(res.u[:n, 0]), 1e-300), color=COLORS[name], ls="--", lw=1.0,
                  label=f"{name} corrected")
    ax_v.set_yscale("symlog", linthresh=1e-2)
    ax_u.set_yscale("log")
    for ax in (ax_v, ax_u):
        # Plain labels (mathtext is slow) and no minor ticks: the axes span dozens of decades.
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
        ax.yaxis.set_minor_locator(NullLocator())
        ax.set_xlim(-0.5, k_max)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    # Both panels draw the same six series: one legend, outside the axes, so it covers nothing.
    sheet.fig.subplots_adjust(right=0.68)
    handles, labels = ax_v.get_legend_handles_labels()
    sheet.fig.legend(handles, labels, fontsize=7, loc="center left", bbox_to_anchor=(0.69, 0.5),
                     frameon=False)
    _panel(ax_v, "a", "Joint-2 velocity: the (−1)^k mode of the zero at z = −1",
           "sample k (Ts = 0.01 s)", "qd2 (rad/s, symlog)")
    _panel(ax_u, "b", "Joint-1 torque magnitude; x: the last before divergence",
           "sample k (Ts = 0.01 s)", "|u1| (N·m)")
    literal = list(study.literal.values())
    ts = _dt(literal[0].result) if literal else PAPER_TS
    _suptitle(sheet, "Literal (y = q, as printed) vs corrected formulation, §4.2 reference, torque noise "
              f"{study.settings.noise:g} N·m; literal runs: {_ran(literal, study.settings.horizon)}; "
              f"corrected: their first {k_max * ts:.3g} s shown")


def _drawers(study: "Study") -> dict[str, Callable[[_Sheet], None]]:
    out: dict[str, Callable[[_Sheet], None]] = {
        "fig03": lambda sh: _tracking(study, 0, sh),
        "fig04": lambda sh: _tracking(study, 1, sh),
    }
    for i, name in enumerate(("ADITSMC", "DITSMC", "DSMC")):
        out[f"fig{5 + i:02d}"] = lambda sh, n=name, i=i: _per_joint(study, study.table2[n], "error", 5 + i, sh)
        out[f"fig{8 + i:02d}"] = lambda sh, n=name, i=i: _per_joint(study, study.table2[n], "torque", 8 + i, sh)
    out["fig11"] = lambda sh: _complex(study, 0, sh)
    out["fig12"] = lambda sh: _complex(study, 1, sh)
    if study.literal:
        out["literal"] = lambda sh: _literal(study, sh)
    return dict(sorted(out.items(), key=lambda kv: list(FIGURES).index(kv[0])))


def _render(study: "Study", out: Path, keys: list[str]) -> list[tuple[str, Path]]:
    """Draw ``keys`` in order on one reused sheet (the log-scaled literal figure on its own)."""
    drawers = _drawers(study)
    sheet: _Sheet | None = None
    done = []
    for key in keys:
        if _PARENT is not None and os.getppid() != _PARENT:
            os._exit(1)  # a drawing process whose parent is gone draws no more (where prctl is missing)
        if key == "literal" or sheet is None:
            sheet = _Sheet()
        else:
            sheet.clear()
        drawers[key](sheet)
        done.append((key, sheet.save(out / FIGURES[key][0])))
        if key == "literal":
            sheet = None  # its log scales must not carry over
    return done


_FORKED: tuple["Study", Path] | None = None
#: In a drawing process: the pid of the process that forked it.
_PARENT: int | None = None


def _render_forked(keys: list[str]) -> list[tuple[str, Path]]:
    assert _FORKED is not None
    return _render(_FORKED[0], _FORKED[1], keys)


def _call(task: tuple[Callable[..., Any], tuple, dict]) -> Any:
    """In a drawing process: one task of :meth:`Ahead.draw_more`."""
    fn, args, kwargs = task
    if _PARENT is not None and os.getppid() != _PARENT:
        os._exit(1)  # the parent is gone: draw no more (where prctl is missing)
    return fn(*args, **kwargs)


def _drawing_process(parent: int) -> None:
    """Pool initializer: a drawing process ignores Ctrl-C and ends with the process that started it.

    On Linux the kernel kills it when the parent dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)``),
    so that a parent killed outright (SIGKILL, the OOM killer) leaves nobody writing; elsewhere
    :func:`_render` checks its parent before each figure.
    """
    global _PARENT
    _PARENT = parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent's to handle (_children_ignore_sigint)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


def _can_fork() -> bool:
    import multiprocessing
    import threading

    return "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1


def _remove_temporaries(out: Path) -> None:
    """Remove the temporary files of drawing processes terminated mid-write."""
    for name, _ in FIGURES.values():
        for tmp in out.glob(f".{glob.escape(name)}.*.tmp"):
            tmp.unlink(missing_ok=True)


#: The parts of a study the figures are drawn from (a figure drawn ahead is valid for a later
#: study holding the same objects there: :meth:`Ahead.matches`).
_DRAWN_FROM = ("settings", "table2", "complex", "literal", "corrected")


class Ahead:
    """Figures being drawn in forked processes while the caller goes on (:func:`draw_ahead`),
    into a private temporary directory; :func:`write_figures` with ``ahead=`` waits for them
    and moves them into place.  :meth:`close` (always call it: ``with`` does) stops the
    processes and removes the temporary directory, whatever was collected."""

    def __init__(self, study: Study, keys: list[str], jobs: int, tmp: Path, pool: Any, pending: Any) -> None:
        self.study, self.keys, self.jobs, self.tmp = study, keys, jobs, tmp
        self._pool, self._pending = pool, pending
        self._more: list[Any] = []

    def matches(self, study: Study) -> bool:
        """Whether ``study``'s figures are these: the same runs and settings, object for object."""
        return all(getattr(study, name) is getattr(self.study, name) for name in _DRAWN_FROM)

    def collect(self, out: Path) -> dict[str, Path]:
        """Wait for the drawing processes and move the PNGs into ``out`` (created if needed)."""
        import shutil

        out.mkdir(parents=True, exist_ok=True)
        parts = self._pending.get()
        drawn = dict(pair for part in parts for pair in part)
        done = {}
        for key in self.keys:
            target = out / drawn[key].name
            shutil.move(drawn[key], target)
            done[key] = target
        return done

    def draw_more(self, draw: Callable[..., dict[str, Path]], shares: list[tuple[tuple, dict]]) -> Callable[[Path], dict[str, Path]]:
        """Queue more figures on the drawing processes, after this study's: ``draw(*args,
        directory=<a fresh directory under the temporary one>, **kwargs)`` for each ``(args,
        kwargs)`` of ``shares``, returning key -> PNG path.  ``draw`` and the arguments are
        pickled to the processes (a module-level function; data).  Returns ``collect(out)``,
        which waits for them, moves the PNGs into ``out`` and returns key -> path there, in the
        order of ``shares``."""
        tasks = []
        for i, (args, kwargs) in enumerate(shares):
            where = self.tmp / f"more{len(self._more)}-{i}"
            where.mkdir(parents=True)
            tasks.append((draw, args, {**kwargs, "directory": where}))
        pending = self._pool.map_async(_call, tasks)
        self._more.append(pending)

        def collect(out: Path) -> dict[str, Path]:
            import shutil

            out.mkdir(parents=True, exist_ok=True)
            done = {}
            for part in pending.get():
                for key, path in part.items():
                    done[key] = Path(shutil.move(path, out / Path(path).name))
            return done

        return collect

    def close(self) -> None:
        import shutil

        try:
            self._pool.terminate()
            self._pool.join()
        finally:
            global _FORKED
            _FORKED = None
            shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def draw_ahead(study: Study, *, jobs: int) -> Ahead | None:
    """Start drawing ``study``'s figures in ``jobs`` forked processes and return at once.

    The PNGs go into a temporary directory of their own (:func:`tempfile.mkdtemp`), from which
    :meth:`Ahead.collect` moves them into the output.  None where :func:`write_figures` would not fork either (``jobs`` 1, a platform
    without fork, another thread running): draw them later, as usual.  The processes are those
    of :func:`write_figures`: they ignore Ctrl-C and die with this process.
    """
    global _FORKED
    keys = list(_drawers(study))
    jobs = min(int(jobs), len(keys))
    if jobs <= 1 or not _can_fork():
        return None
    import tempfile

    _mpl()  # import before forking, so that children inherit it
    tmp = Path(tempfile.mkdtemp(prefix="ditsmc-figures-"))
    ordered = ["literal"] + [k for k in keys if k != "literal"] if "literal" in keys else keys
    shares = [ordered[i::jobs] for i in range(jobs)]
    _FORKED = (study, tmp)
    try:
        pool = _drawing_pool(jobs)
    except BaseException:
        _FORKED = None
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return Ahead(study, keys, jobs, tmp, pool, pool.map_async(_render_forked, shares))


def write_figures(study: "Study", out_dir: str | os.PathLike[str], *, jobs: int = 1,
                  ahead: Ahead | None = None) -> dict[str, Path]:
    """Draw every figure of the study into ``out_dir`` (created if needed), atomically.

    Parameters
    ----------
    study : ditsmc.reproduce.Study
    out_dir : path
    jobs : int
        Processes to draw in (>= 1).  More than one forks this process (where the platform can
        and no other thread runs), each child drawing a share; otherwise the figures are drawn
        here.  The files do not depend on it.  The children ignore Ctrl-C (this process stops
        them and removes their half-written files) and end when this process ends, however it
        ends.

    Returns
    -------
    dict of str to Path
        :data:`FIGURES` key -> written PNG, in :data:`FIGURES` order.  ``"literal"`` only when
        the study holds literal runs.
    ahead : Ahead, optional
        Figures already being drawn (:func:`draw_ahead`): when they are this study's, they are
        waited for and moved into ``out_dir`` instead of drawn again.
    """
    global _FORKED
    if not isinstance(jobs, (int, np.integer)) or isinstance(jobs, bool) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    out = Path(out_dir)
    if ahead is not None and ahead.matches(study):
        return ahead.collect(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = list(_drawers(study))
    _mpl()  # import before forking, so that children inherit it
    jobs = min(int(jobs), len(keys))
    if jobs > 1 and _can_fork():
        # The literal figure is the slowest: give it a share of its own.
        ordered = ["literal"] + [k for k in keys if k != "literal"] if "literal" in keys else keys
        shares = [ordered[i::jobs] for i in range(jobs)]
        _FORKED = (study, out)
        try:
            pool = _drawing_pool(jobs)
            with pool:  # leaving it, normally or not, terminates the children
                parts = pool.map(_render_forked, shares)
        except BaseException:
            _remove_temporaries(out)
            raise
        finally:
            _FORKED = None
        done = dict(pair for part in parts for pair in part)
    else:
        done = dict(_render(study, out, keys))
    return {key: done[key] for key in keys}


def _drawing_pool(jobs: int) -> Any:
    """``jobs`` forked drawing processes (a ``multiprocessing`` pool with :func:`_drawing_process`
    as initializer).  A Ctrl-C that lands while they start arrives as the signal block ends
    (:func:`_children_ignore_sigint`); the pool is terminated before it goes on."""
    import multiprocessing

    pool = None
    try:
        with _children_ignore_sigint():
            pool = multiprocessing.get_context("fork").Pool(jobs, initializer=_drawing_process,
                                                             initargs=(os.getpid(),))
    except BaseException:
        if pool is not None:
            pool.terminate()
            pool.join()
        raise
    return pool


@contextlib.contextmanager
def _children_ignore_sigint() -> Iterator[None]:
    """SIGINT held back while the drawing processes fork: Ctrl-C reaches the whole process group,
    and they must leave it to their parent (no KeyboardInterrupt traceback from each of them).

    This process blocks SIGINT for the block, rather than ignoring it, and the children, born
    with it blocked (any process forked inside the block is), ignore it in their initializer
    (:func:`_drawing_process`) before unblocking it: a Ctrl-C that lands while they are forked stays pending here and is delivered as the
    block ends.  Ignored instead, it was lost, and the run went on to exit 0.
    """
    try:
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    except (AttributeError, OSError, ValueError):  # no pthread_sigmask here: ignore, as before
        try:
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        except ValueError:  # not the main thread: signals are not ours to change
            yield
            return
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a pending Ctrl-C arrives here
