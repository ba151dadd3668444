"""The claims map in the report (Markdown): the per-claim verdict table (:func:`verdict_table`),
a table per axis, the sentences on what the settings can show and on multiple comparisons
(:func:`bonferroni_changes`), the subsection on the zeta axis, and the whole section
(:func:`report_section`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path

from ..paper import PAPER_TORQUE_NOISE_STD, PAPER_TS
from ..seed_stats import ALPHA, PAIRED_TEST
from ..study import HEADLINE_BOUND, TABLE2_ORDER, md_cell
from .definition import CLAIMS, REFERENCE_PERIOD, Axis, MapSettings
from .reading import ClaimsMap
from .sweeps import GAINS_STORE
from .verdicts import Difference, Verdict, judge

__all__ = ["COVERAGE_WARN", "bonferroni_changes", "report_section", "verdict_table"]


def _coord(axis: Axis, c: float) -> str:
    return f"{c:g}"


def verdict_table(cmap: ClaimsMap) -> str:
    """The per-claim verdict table (Markdown): a row per claim, a column per axis; each cell
    lists where on the axis the claim holds, fails and is not established."""
    judged = cmap.judged
    head = ["claim", *(f"{a.label}: {', '.join(_coord(a, c) for c in a.coords)}" for a in cmap.axes)]
    rows = []
    for key, paper in CLAIMS.items():
        cells = [paper]
        for a in cmap.axes:
            parts = []
            for word, mark in (("holds", "holds"), ("fails", "fails"), ("mixed", "mixed"),
                               ("not established", "n.e.")):
                at = [(_coord(a, c), ("*" if v.deterministic else "")
                       + (f" ({v.label.removeprefix('mixed (')}" if word == "mixed" and v.label else "")
                       + (f" ({v.diverged} diverged)" if v.diverged else ""))
                      for c in a.coords for v in [judged[a.name][c][key]] if v.word == word]
                if at and len(at) < len(a.coords):
                    parts.append(f"{mark} at {', '.join(x + note for x, note in at)}")
                elif at:
                    noted = [x + note for x, note in at if note]  # starred, mixed or with diverged runs
                    parts.append(f"{mark} everywhere" + (f" ({', '.join(noted)})" if noted else ""))
            cells.append("; ".join(parts))
        rows.append(cells)
    cells = ["ADITSMC differs from DITSMC beyond the noise (MSE / IAFV)"]
    for a in cmap.axes:
        at = []
        for m in ("mse", "iafv"):
            where = [_coord(a, c) for c in a.coords if cmap.diffs[a.name][c][m].differs]
            at.append(f"{m.upper()}: " + (", ".join(where) if where else "nowhere"))
        cells.append("; ".join(at))
    rows.append(cells)
    lines = ["| " + " | ".join(md_cell(h) for h in head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    lines += ["| " + " | ".join(md_cell(x) for x in r) + " |" for r in rows]
    return "\n".join(lines)


def _axis_table(cmap: ClaimsMap, axis: Axis, judged: Mapping[float, Mapping[str, Verdict]]) -> str:
    head = [axis.label, *CLAIMS, "MSE A-D (rel., effect)", "IAFV A-D (rel., effect)"]
    lines = ["| " + " | ".join(md_cell(h) for h in head) + " |", "|" + "|".join(["---:"] + ["---"] * (len(head) - 1)) + "|"]
    for c in axis.coords:
        cells = [_coord(axis, c)]
        for key in CLAIMS:
            cells.append(judged[c][key].cell)
        for m in ("mse", "iafv"):
            df = cmap.diffs[axis.name][c][m]
            cells.append(f"{100 * df.relative:+.3g} %, {df.effect:.3g}{' **differs**' if df.differs else ''}")
        lines.append("| " + " | ".join(md_cell(x) for x in cells) + " |")
    return "\n".join(lines)


def _what_it_takes(cmap: ClaimsMap, zeta: Axis) -> str:
    """The zeta table in one sentence, from the numbers: where along zeta ADITSMC's IAFV and MSE
    first differ from DITSMC's beyond the noise, and by more than 10 %."""
    d = cmap.diffs["zeta"]
    first = zeta.coords[0]

    def where_(test: Callable[[Difference], bool], m: str) -> str:
        where = [c for c in zeta.coords if test(d[c][m])]
        return f"ζ = {', '.join(f'{c:g}' for c in where)}" if where else f"no ζ down to {min(zeta.coords):g}"

    a = d[first]["mse"]
    b = d[first]["iafv"]
    return (f"At ζ = {first:g} the RMS of β̂ is {cmap.beta_hat.get(first, math.nan) / cmap.beta_fixed:.3g} times β·Ts², "
            f"and ADITSMC's runs differ from DITSMC's by {100 * a.relative:+.3g} % in MSE (effect {a.effect:.3g}) and "
            f"{100 * b.relative:+.3g} % in IAFV (effect {b.effect:.3g}). The IAFV differs beyond the noise for "
            f"{where_(lambda x: x.differs, 'iafv')}; the MSE by more than 10 % for "
            f"{where_(lambda x: abs(x.relative) > 0.1, 'mse')}.")


#: Below this fraction of the reference's period after the transient (a quarter: from a zero
#: crossing of the sine to its peak, where its speed and acceleration are extreme), the report
#: warns that the runs see only part of the reference's cycle.
COVERAGE_WARN = 0.25


def _adequacy(s: MapSettings, *, alpha: float = ALPHA) -> str:
    """What the settings can show, worded from the numbers: the coverage of the reference's
    period after the transient, and whether the signed-rank test's smallest one-sided p over
    ``s.seeds`` replicas (2^-seeds, all differences of one sign) is below ``alpha``."""
    after = s.duration - s.transient
    cover = after / REFERENCE_PERIOD
    p_min = 2.0 ** -s.seeds
    if cover >= COVERAGE_WARN:
        first = (f"{after:g} s after the transient cover {100 * cover:.0f} % of the reference's "
                 f"{REFERENCE_PERIOD:g} s period")
    else:
        first = (f"**Caution:** {after:g} s after the transient cover only {100 * cover:.2g} % of the reference's "
                 f"{REFERENCE_PERIOD:g} s period, so the metrics see part of its cycle only")
    if p_min < alpha:
        second = (f"{s.seeds} replicas give the signed-rank test a smallest one-sided p of 2^-{s.seeds} "
                  f"({p_min:.2g}) < α = {alpha:g}, so an ordering consistent over the replicas can be detected")
    else:
        second = (f"**Caution:** {s.seeds} replicas give the signed-rank test a smallest one-sided p of "
                  f"2^-{s.seeds} ({p_min:.2g}) >= α = {alpha:g}, so no ordering can be significant: every "
                  "noisy ordering claim is \"not established\" whatever the runs")
    return (f"What these settings can show: {first}; {second}. Every metric's seed-to-seed spread is measured, "
            "not assumed. MSE here includes the start-up over a shorter run than Table 2's 500 s, so it weighs "
            "the start-up more; section 2 is the check at the paper's length.")


def _tests_of(cmap: ClaimsMap) -> int:
    return sum(len(v.tests) for row in cmap.judged.values() for vs in row.values() for v in vs.values())


def bonferroni_changes(cmap: ClaimsMap, *, alpha: float = ALPHA) -> list[tuple[str, float, str, str, str]]:
    """The verdicts that change when every point is judged at alpha / m (Bonferroni), m the
    number of signed-rank tests behind the map's verdicts: (axis, coordinate, claim, word at
    alpha, word at alpha / m)."""
    m = max(1, _tests_of(cmap))
    out = []
    for a in cmap.axes:
        for c, d in cmap.points[a.name].items():
            strict = judge(d, cmap.settings, alpha=alpha / m, known=cmap.judged[a.name][c])
            for key, v in cmap.judged[a.name][c].items():
                if strict[key].word != v.word:
                    out.append((a.name, c, key, v.word, strict[key].word))
    return out


def _multiplicity(cmap: ClaimsMap, *, alpha: float = ALPHA) -> str:
    """The sentence on multiple comparisons, from the map's p-values."""
    n_points = sum(len(r) for r in cmap.points.values())
    m = _tests_of(cmap)
    changes = bonferroni_changes(cmap, alpha=alpha)
    head = (f"Multiple comparisons: each verdict is per point at α = {alpha:g}, without correction for the "
            f"{n_points} points × {len(CLAIMS)} claims ({m} signed-rank tests behind the noisy verdicts; "
            "noise-free points are judged without a test). ")
    if m == 0:
        return head + "No verdict rests on a test."
    if not changes:
        return head + f"Under Bonferroni (α / {m} = {alpha / m:.2g} per test) no verdict would change."
    shown = "; ".join(f"{ax} {c:g} {CLAIMS[k].replace('|', chr(92) + '|')}: {w0} -> {w1}" for ax, c, k, w0, w1 in changes)
    return head + (f"Under Bonferroni (α / {m} = {alpha / m:.2g} per test) {len(changes)} verdicts would change: "
                   f"{shown}.")


def _zeta_section(cmap: ClaimsMap, zeta: Axis) -> list[str]:
    """The subsection on what it takes for ADITSMC to differ from DITSMC (the zeta axis)."""
    out: list[str] = []
    rows = []
    for c in zeta.coords:
        bh = cmap.beta_hat.get(c, math.nan)
        dm, di = cmap.diffs["zeta"][c]["mse"], cmap.diffs["zeta"][c]["iafv"]
        rows.append(f"| {c:g} | {PAPER_TS / c:.3g} | {bh:.3g} | {bh / cmap.beta_fixed:.3g} | "
                    f"{100 * dm.relative:+.3g} % ({dm.effect:.3g}) | {100 * di.relative:+.3g} % ({di.effect:.3g}) |")
    out += ["### What it takes for ADITSMC to differ from DITSMC", "",
            "The only difference between the two laws is the switching term: DITSMC's fixed β·sgn(s) (β·Ts² = "
            f"{cmap.beta_fixed:.3g} in units of s with the corrected scaling) against ADITSMC's β̂·sgn(s) = (Ts/ζ)·s "
            "(eq. 19, 21). RMS of β̂(k) after the transient at replica 0 (from the kept trajectories of "
            f"`claims_map/{GAINS_STORE}`), and the paired differences (ADITSMC - DITSMC) / DITSMC with their effect "
            "(median difference over DITSMC's seed-to-seed standard deviation):", "",
            "| ζ | Ts/ζ | RMS β̂ | RMS β̂ / (β Ts²) | MSE A-D (effect) | IAFV A-D (effect) |",
            "|---:|---:|---:|---:|---:|---:|", *rows, ""]
    out += [_what_it_takes(cmap, zeta), ""]
    return out


def report_section(cmap: ClaimsMap, figures: Mapping[str, Path], *, title: str) -> list[str]:
    """The report's section on the map (Markdown lines)."""
    judged = cmap.judged
    s = cmap.settings
    out = [title, "",
           f"Where each of the paper's claims holds, over {len(cmap.axes)} axes ({', '.join(a.label for a in cmap.axes)}), "
           f"each point judged over its replicas: {s.describe()}. Corrected formulation, §4.2's reference, Table 1 "
           f"gains but for the swept one, torque noise {PAPER_TORQUE_NOISE_STD:g} N·m but on the noise axes. "
           f"{cmap.runs} runs in {cmap.elapsed:.1f} s (stores read from `claims_map/`).", "",
           f"Test: the ordering claims as in section 2, by the {PAIRED_TEST}, at α = {ALPHA:g} per pair "
           "(replica r meets the same noise in every store, which pairs the runs); \"holds\" needs every pair "
           "significant in the claimed direction, \"fails\" one pair significant the other way, otherwise "
           "\"not established\". A diverged run is not dropped: it counts as worse than any finished run, "
           "and \"has the lowest\" cannot hold for a law that diverged in any replica (the cell says how many "
           f"replicas had a diverged run). The headline is a bound on every run: \"holds\" when ADITSMC finished "
           f"in every replica with max_j |e_j| after {s.transient:g} s at most {HEADLINE_BOUND:g} rad in every "
           "one; \"fails\" when it diverged in a replica or the median of max_j |e_j| - "
           f"{HEADLINE_BOUND:g} rad is significantly above zero (one-sample signed-rank); otherwise \"mixed "
           "(k of R above)\". A point without any noise gives every replica the same "
           "run, so it is judged by that one run (marked * or \"noise-free\"), not by a test over copies of it.", "",
           _multiplicity(cmap), "",
           _adequacy(s), "",
           "Per claim, where it holds along each axis:", "", verdict_table(cmap), ""]
    out += ["\"ADITSMC differs from DITSMC beyond the noise\": the two-sided signed-rank test of their paired "
            "difference is significant and the median difference exceeds the seed-to-seed standard deviation "
            "of DITSMC's metric (effect > 1); at a noise-free point there is no spread, so any difference "
            "counts. * marks a noise-free point.", ""]
    for key, paper in CLAIMS.items():
        if key in figures:
            out += [f"![{paper}]({Path(figures[key]).as_posix()})", f"*Claims map: {paper}.*", ""]
    # what it takes for ADITSMC to differ from DITSMC
    zeta = next((a for a in cmap.axes if a.name == "zeta"), None)
    if zeta is not None:
        out += _zeta_section(cmap, zeta)
    if "aditsmc_vs_ditsmc" in figures:
        out += [f"![ADITSMC against DITSMC]({Path(figures['aditsmc_vs_ditsmc']).as_posix()})",
                "*Claims map: ADITSMC against DITSMC, median paired relative difference along each axis; filled "
                "where it exceeds the noise.*", ""]
    for a in cmap.axes:
        out += [f"#### Axis {a.label}" + ("" if a.name != "position" else " (no torque noise)"), "",
                f"Store per law: `claims_map/{a.name}-<law>/` (laws at the axis' base where it does not apply: "
                f"{', '.join(n for n in TABLE2_ORDER if n not in a.varied) or 'none'}).", "",
                _axis_table(cmap, a, judged[a.name]), ""]
    return out
