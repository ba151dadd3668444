"""The claims map (issue 11 §7): verdicts against scipy computed independently from the stores'
``metrics.csv``, planted points where a claim must fail, the stores' metrics against
:func:`ditsmc.simulate_batch` bit for bit, the output layout, and the report section.

Runs are short (3 s and 20 s, a handful of replicas): the oracles are about the judging and the
machinery, not about the numbers of the 120 s map that ``ditsmc reproduce`` runs.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from ditsmc import Disturbance, PaperReference
from ditsmc import claims_map as cm
from ditsmc._outdir import STORES, check
from ditsmc.batch import Scenario, simulate_batch
from ditsmc.claims_map import hook as cm_hook
from ditsmc.claims_map import text as cm_text
from ditsmc.claims_map import verdicts as cm_verdicts
from ditsmc.cli import main
from ditsmc.experiments import Store
from ditsmc.paper import make_controller
from ditsmc.seed_stats import ALPHA
from ditsmc.study import HEADLINE_BOUND, TABLE2_ORDER

SMALL = cm.MapSettings(duration=3.0, transient=1.5, seeds=6)
PLANTED = cm.MapSettings(duration=20.0, transient=10.0, seeds=6)
#: Points where a claim must fail: with zeta = 1e6 ADITSMC's reaching term (Ts/zeta) s is 1e-8 s,
#: nothing beside DITSMC's beta Ts^2 switch, so ADITSMC's MSE is not the lowest; with no noise at
#: all ADITSMC's IAFV is above DSMC's (measured: 673 against 666 N·m over 120 s).
PLANTED_AXES = (
    cm.Axis("hugezeta", "controller.zeta", "ζ", (1e6,), (1e6,), ("ADITSMC",)),
    cm.Axis("quiet", "disturbance.torque_noise_std", "σ", (0.0,), (0.0,), TABLE2_ORDER),
)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    root = tmp_path_factory.mktemp("map") / "claims_map"
    elapsed = cm.run_map(root, SMALL)
    return cm.read_map(root, SMALL), elapsed


@pytest.fixture(scope="module")
def planted(tmp_path_factory):
    root = tmp_path_factory.mktemp("planted")
    cm.run_map(root, PLANTED, axes=PLANTED_AXES)
    return cm.read_map(root, PLANTED, axes=PLANTED_AXES)


def _csv_metrics(store_dir, key, value):
    """Replica -> row of ``metrics.csv`` at ``key = value`` (every row if ``key`` is None, for a
    store without a grid), read with the csv module, not through the store's reader."""
    with open(store_dir / "metrics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    if key is not None:
        rows = [r for r in rows if float(r[key]) == value]
    return {int(r["replica"]): r for r in rows}


def _column(root, axis, law, coord, metric):
    key = axis.key if law in axis.varied else None
    rows = _csv_metrics(root / f"{axis.name}-{law}", key, axis.value_of(coord))
    return np.array([float(rows[r][metric]) for r in sorted(rows)])


def _wilcoxon_verdict(pairs):
    """The intersection-union rule by hand from scipy: pairs of (claimed lower, claimed higher)."""
    less = [stats.wilcoxon(a - b, zero_method="wilcox", alternative="less").pvalue for a, b in pairs]
    greater = [stats.wilcoxon(a - b, zero_method="wilcox", alternative="greater").pvalue for a, b in pairs]
    if all(p < ALPHA for p in less):
        return True, less, greater
    if any(p < ALPHA for p in greater):
        return False, less, greater
    return None, less, greater


# ---------------------------------------------------------------------- verdicts against scipy
@pytest.mark.parametrize("axis_name, coord", [("torque", 0.1), ("zeta", 1.0), ("beta", 0.0), ("c", 40.0)])
def test_each_ordering_verdict_is_scipys_wilcoxon_on_the_stores_csv(small, axis_name, coord):
    """Oracle: scipy.stats.wilcoxon on the per-replica differences read straight from each store's
    metrics.csv, the intersection-union rule applied by hand; the verdicts and every p-value agree
    exactly (same data, same test)."""
    cmap, _ = small
    axis = next(a for a in cm.AXES if a.name == axis_name)
    for key in ("mse_aditsmc_best", "iafv_aditsmc_best", "mse_dsmc_worst", "iafv_dsmc_worst"):
        metric, who = key.split("_")[0], key.split("_")[1].upper()
        col = {law: _column(cmap.root, axis, law, coord, metric) for law in TABLE2_ORDER}
        others = [n for n in TABLE2_ORDER if n != who]
        pairs = [(col[who], col[o]) if key.endswith("best") else (col[o], col[who]) for o in others]
        holds, less, greater = _wilcoxon_verdict(pairs)
        v = cmap.judged[axis_name][coord][key]
        assert v.holds is holds and not v.deterministic, (key, v.evidence)
        assert [v.tests[o].p_less for o in others] == less
        assert [v.tests[o].p_greater for o in others] == greater


def test_the_headline_p_value_is_scipys_one_sample_signed_rank_test_against_the_bound(small):
    """Oracle for the number: scipy's one-sided p of max_j |e_j| - bound, read from the CSV (the
    rule on top of it is checked on hand-computed points below)."""
    cmap, _ = small
    axis = next(a for a in cm.AXES if a.name == "c")
    for coord in axis.coords:
        e1 = _column(cmap.root, axis, "ADITSMC", coord, "max_abs_e1")
        e2 = _column(cmap.root, axis, "ADITSMC", coord, "max_abs_e2")
        d = np.maximum(e1, e2) - HEADLINE_BOUND
        v = cmap.judged["c"][coord]["headline_paper"]
        assert v.tests["bound"].p_greater == stats.wilcoxon(d, zero_method="wilcox", alternative="greater").pvalue
        assert (v.word == "holds") == bool(np.all(d <= 0))


def _headline_point(e):
    e = np.asarray(e, float)
    return cm.PointData(
            mse={n: np.arange(e.size) + k for k, n in enumerate(TABLE2_ORDER)},
            iafv={n: np.arange(e.size) + k for k, n in enumerate(TABLE2_ORDER)},
            max_abs_error={n: np.column_stack([e, e / 2]) for n in TABLE2_ORDER},
            ok={n: np.ones(e.size, bool) for n in TABLE2_ORDER}, replicas=e.size)


def test_the_headline_is_a_bound_on_every_replica_hand_computed():
    """Hand-computed: the bound must hold in every run.

    * 20 replicas, 7 above by 1e-4 and 13 below by 1e-3: the old median test said "holds"
      (p_less tiny); now "mixed (7 of 20 above)" (p_greater > 0.05: 7 positive ranks 1..7,
      W+ = 28, far below the mean 105);
    * 6 replicas, 5 above and the one below the largest |difference|: W+ = 1+...+5 = 15,
      P(W+ >= 15) = 14/64 = 0.219 (the subsets of {1..6} with sum <= 6 are 14) -> mixed;
    * the same with the one below the smallest |difference|: W+ = 20, P = 2/64 -> fails;
    * every replica at or below the bound -> holds; one diverged -> fails.
    """
    b = HEADLINE_BOUND
    seven = np.r_[b + 1e-4 + 1e-7 * np.arange(7), b - 1e-3 - 1e-7 * np.arange(13)]
    v = cm.judge(_headline_point(seven), SMALL)["headline_paper"]
    assert v.word == "mixed" and v.label == "mixed (7 of 20 above)" and v.holds is None, v.evidence
    assert "7 of 20" in v.cell
    five_big_below = np.r_[b + 1e-4 * np.arange(1, 6), b - 6e-4]
    v = cm.judge(_headline_point(five_big_below), SMALL)["headline_paper"]
    assert v.tests["bound"].p_greater == pytest.approx(14 / 64, rel=1e-12) and v.word == "mixed"
    five_small_below = np.r_[b + 1e-4 * np.arange(2, 7), b - 1e-4]
    v = cm.judge(_headline_point(five_small_below), SMALL)["headline_paper"]
    assert v.tests["bound"].p_greater == pytest.approx(2 / 64, rel=1e-12) and v.word == "fails"
    within = np.r_[b, b - 1e-4 * np.arange(1, 6)]  # at the bound counts as within
    assert cm.judge(_headline_point(within), SMALL)["headline_paper"].word == "holds"
    d = _headline_point(within)
    d.ok["ADITSMC"][2] = False
    v = cm.judge(d, SMALL)["headline_paper"]
    assert v.word == "fails" and v.diverged == 1


def test_a_diverged_run_is_worse_than_any_finished_one_and_the_best_cannot_have_diverged():
    """Hand-computed: 12 replicas all in the claimed order.  ADITSMC diverged in 5: leaving them
    out (Table 2's rule) gave p = 2^-7 and "holds"; counted as worse, ADITSMC - DITSMC has 7
    negative differences (-1, tied ranks 1..7) and 5 positive ones (ranks 8..12, W+ = 50): not "holds",
    and the evidence says 5 replicas had a diverged run.  DSMC diverged in 3: "DSMC has the
    highest MSE" holds with p = 2^-12 (a diverged run is the highest), and the cell says 3."""
    r = np.arange(12.0)
    d = _point(1.0 + r, 2.0 + r, 3.0 + r)
    d.ok["ADITSMC"][[0, 3, 5, 8, 11]] = False
    v = cm.judge(d, SMALL)
    best = v["mse_aditsmc_best"]
    assert best.word != "holds" and best.diverged == 5 and "5 of 12 replicas" in best.evidence
    w_plus = sum(range(8, 13))
    assert w_plus == 50
    # the signed-rank test sees ranks only: seven ties at -1, then five larger positive ones
    exact = stats.wilcoxon(np.r_[-np.ones(7), 100.0 + np.arange(5)], alternative="greater").pvalue
    assert best.tests["DITSMC"].p_greater == pytest.approx(exact, rel=1e-12)
    assert "5 replicas with a diverged run" in best.cell
    d = _point(1.0 + r, 2.0 + r, 3.0 + r)
    d.ok["DSMC"][[1, 2, 9]] = False
    v = cm.judge(d, SMALL)
    worst = v["mse_dsmc_worst"]
    assert worst.word == "holds" and worst.tests["DITSMC"].p_less == pytest.approx(2.0**-12) and worst.diverged == 3
    assert v["mse_aditsmc_best"].word == "holds"  # ADITSMC finished everywhere and beats a diverged DSMC
    d.ok["ADITSMC"][4] = False  # one diverged run is enough: the best cannot have diverged
    assert cm.judge(d, SMALL)["mse_aditsmc_best"].word != "holds"


def test_aditsmc_against_ditsmc_is_the_two_sided_test_and_the_effect_beside_the_noise(small):
    """Oracle: scipy's two-sided p (= twice the smaller one-sided one for the signed-rank
    statistic's symmetric null) and the effect computed by hand from the CSV."""
    cmap, _ = small
    axis = next(a for a in cm.AXES if a.name == "zeta")
    for coord in axis.coords:
        for metric in ("mse", "iafv"):
            a = _column(cmap.root, axis, "ADITSMC", coord, metric)
            b = _column(cmap.root, axis, "DITSMC", coord, metric)
            df = cmap.diffs["zeta"][coord][metric]
            p = stats.wilcoxon(a - b, zero_method="wilcox", alternative="two-sided").pvalue
            assert df.p_two_sided == pytest.approx(p, rel=1e-12)
            effect = abs(np.median(a - b)) / np.std(b, ddof=1)
            assert df.effect == pytest.approx(effect, rel=1e-12)
            assert df.relative == pytest.approx(np.median((a - b) / b), rel=1e-12)
            assert df.differs == (p < ALPHA and effect > 1)


def test_replica_r_has_the_same_noise_seed_in_every_store(small):
    """What pairs runs of different stores: one root seed, seed_scope = "replica"."""
    cmap, _ = small
    seeds = {}
    for name in cm.experiment_texts(SMALL):
        for rec in Store.read(cmap.root / name).records().values():
            seeds.setdefault(rec["replica"], set()).add(rec["seed"])
    assert sorted(seeds) == list(range(SMALL.seeds)) and all(len(s) == 1 for s in seeds.values())
    assert len({next(iter(s)) for s in seeds.values()}) == SMALL.seeds


# ---------------------------------------------------------------------- planted failures
def test_planted_points_where_a_claim_must_fail_give_fails(planted):
    huge = planted.judged["hugezeta"][1e6]
    assert huge["mse_aditsmc_best"].word == "fails", huge["mse_aditsmc_best"].evidence
    quiet = planted.judged["quiet"][0.0]
    assert planted.points["quiet"][0.0].deterministic
    assert quiet["iafv_aditsmc_best"].word == "fails" and quiet["iafv_aditsmc_best"].deterministic
    # a noise-free point is one run, judged by its sign, not by a test over copies of it
    d = planted.points["quiet"][0.0]
    iafv = {n: d.iafv[n][0] for n in TABLE2_ORDER}
    assert quiet["iafv_aditsmc_best"].holds == all(iafv["ADITSMC"] < v for n, v in iafv.items() if n != "ADITSMC")
    assert planted.diffs["quiet"][0.0]["mse"].effect == math.inf  # no spread: any difference exceeds it


def _point(a_mse, d_mse, s_mse, *, e=1e-4):
    r = len(a_mse)
    z = np.zeros(r)
    return cm.PointData(mse={"ADITSMC": np.asarray(a_mse, float), "DITSMC": np.asarray(d_mse, float),
                             "DSMC": np.asarray(s_mse, float)},
                        iafv={n: z + 1.0 + np.arange(r) for n in TABLE2_ORDER},
                        max_abs_error={n: np.full((r, 2), e) + np.arange(r)[:, None] * 1e-6 for n in TABLE2_ORDER},
                        ok={n: np.ones(r, bool) for n in TABLE2_ORDER}, replicas=r)


def test_hand_made_points():
    """Hand-computed cases: 8 replicas all in the claimed order give the exact p = 2^-8; equal
    laws are not established; max |e| above the bound fails the headline."""
    rng = np.arange(8.0)
    order = _point(1.0 + rng, 2.0 + rng, 3.0 + rng)
    v = cm.judge(order, SMALL)
    assert v["mse_aditsmc_best"].holds is True and v["mse_dsmc_worst"].holds is True
    assert v["mse_aditsmc_best"].tests["DITSMC"].p_less == pytest.approx(2.0**-8)
    same = cm.judge(_point(1.0 + rng, 1.0 + rng, 3.0 + rng), SMALL)
    assert same["mse_aditsmc_best"].word == "not established"
    assert cm.judge(_point(1.0 + rng, 2.0 + rng, 3.0 + rng, e=0.01), SMALL)["headline_paper"].word == "fails"
    assert cm.judge(order, SMALL)["headline_paper"].word == "holds"
    diverged = _point(1.0 + rng, 2.0 + rng, 3.0 + rng)
    diverged.ok["ADITSMC"][3] = False
    assert cm.judge(diverged, SMALL)["headline_paper"].word == "fails"


# ---------------------------------------------------------------------- the stores
#: (store, swept key, values checked, law, the scenario's controller gains and disturbance by hand)
BIT_CASES = [
    ("c-DSMC", "controller.c", (5.0, 80.0), "DSMC",
     lambda v: ({"c": v}, {"torque_noise_std": 0.039})),
    ("zeta-ADITSMC", "controller.zeta", (0.1,), "ADITSMC",
     lambda v: ({"zeta": v}, {"torque_noise_std": 0.039})),
    ("beta-DITSMC", "controller.beta", (0.05,), "DITSMC",
     lambda v: ({"beta": v, "beta_scaling": "none"}, {"torque_noise_std": 0.039})),
    ("position-ADITSMC", "disturbance.position_noise_std", (1e-5,), "ADITSMC",
     lambda v: ({}, {"torque_noise_std": 0.0, "position_noise_std": v})),
]


@pytest.mark.parametrize("name, key, values, law, build", BIT_CASES, ids=[c[0] for c in BIT_CASES])
def test_the_stores_metrics_are_simulate_batchs_bit_for_bit(small, name, key, values, law, build):
    """The same scenarios built by hand (make_controller, Disturbance, the record's seed) through
    one simulate_batch: MSE, IAFV, max |e| and RMS equal the stores' to the last bit -- torque
    noise, joint-angle measurement noise and each law's swept gain alike."""
    cmap, _ = small
    store = Store.read(cmap.root / name)
    assert store.manifest["resolved"]["run"]["substeps"] == 2
    recs = sorted((r for r in store.records().values() if r["point"][key] in values),
                  key=lambda r: (r["point"][key], r["replica"]))
    assert len(recs) == len(values) * SMALL.seeds
    scenarios = []
    for r in recs:
        gains, noise = build(r["point"][key])
        scenarios.append(Scenario(controller=make_controller(law, **gains), disturbance=Disturbance(**noise),
                                  seed=r["seed"]))
    res = simulate_batch(scenarios, PaperReference(), duration=SMALL.duration, transient=SMALL.transient,
                         substeps=2, state_bound=1e3)
    for i, r in enumerate(recs):
        m = r["metrics"]
        assert m["mse"] == float(res.mse[i]) and m["iafv"] == float(res.iafv[i])
        for j in range(2):
            assert m[f"max_abs_e{j + 1}"] == float(res.max_abs_error[i, j])
            assert m[f"rms_e{j + 1}"] == float(res.rms_error[i, j])
    # and metrics.csv holds the same bits (repr of floats)
    with open(store.root / "metrics.csv", newline="") as fh:
        by_key = {row["run_key"]: row for row in csv.DictReader(fh)}
    assert len(by_key) == len(store.records())
    for r in recs:
        assert float(by_key[r["run_key"]]["mse"]) == r["metrics"]["mse"]
        assert float(by_key[r["run_key"]]["iafv"]) == r["metrics"]["iafv"]


def test_a_point_shared_by_two_axes_has_the_same_runs_in_both_stores(small):
    """torque = 0.039 N·m on the torque axis is every other axis' base point: same bits."""
    cmap, _ = small
    on_axis = cmap.points["torque"][0.039]
    base = cmap.points["c"][20.0]  # c = 20 is the default
    for law in TABLE2_ORDER:
        assert np.array_equal(on_axis.mse[law], base.mse[law])
        assert np.array_equal(on_axis.iafv[law], base.iafv[law])


def test_the_stores_can_be_summarized_and_rerun_from_their_files(small, tmp_path, capsys):
    cmap, _ = small
    assert main(["summarize", str(cmap.root / "zeta-ADITSMC")]) == 0
    assert "controller.zeta" in capsys.readouterr().out
    assert main(["sweep", str(cmap.root / "c-DITSMC.toml"), "--out", str(tmp_path / "again"), "--quiet"]) == 0
    assert (tmp_path / "again" / "metrics.csv").read_bytes() == (cmap.root / "c-DITSMC" / "metrics.csv").read_bytes()


def test_beta_hat_is_eq_19_over_the_kept_trajectories(small):
    """RMS beta_hat = (Ts/zeta) RMS |s| (eq. 19), from the gains store's trajectories."""
    cmap, _ = small
    assert sorted(cmap.beta_hat) == sorted(next(a for a in cm.AXES if a.name == "zeta").coords)
    for zeta, bh in cmap.beta_hat.items():
        assert bh == pytest.approx(0.01 / zeta * cmap.s_rms[zeta], rel=1e-12)


def test_the_output_layout_accepts_the_map_and_refuses_anything_else(small, tmp_path):
    cmap, _ = small
    import shutil

    out = tmp_path / "out"
    shutil.copytree(cmap.root, out / "claims_map")
    ours = {"claims_map": STORES}
    assert check(out, name="--out", ours=ours) == out.resolve()
    (out / "claims_map" / "zeta-DSMC" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="zeta-DSMC/notes.txt"):
        check(out, name="--out", ours=ours)
    (out / "claims_map" / "zeta-DSMC" / "notes.txt").unlink()
    (out / "claims_map" / "stray").mkdir()
    with pytest.raises(ValueError, match="claims_map/stray"):
        check(out, name="--out", ours=ours)


# ---------------------------------------------------------------------- text and settings
def test_the_report_section_has_the_verdict_table_and_the_figures(small, tmp_path):
    cmap, _ = small
    figs = cm.draw(cmap, tmp_path)
    assert set(figs) == {*cm.CLAIMS, "aditsmc_vs_ditsmc"} and all(p.stat().st_size > 20_000 for p in figs.values())
    text = "\n".join(cm.report_section(cmap, {k: p.name for k, p in figs.items()}, title="## X"))
    assert "Wilcoxon signed-rank test (scipy.stats.wilcoxon)" in text
    first = cmap.diffs["zeta"][100.0]["mse"]
    assert f"At ζ = 100 the RMS of β̂ is {cmap.beta_hat[100.0] / cmap.beta_fixed:.3g} times β·Ts²" in text
    assert f"{100 * first.relative:+.3g} % in MSE (effect {first.effect:.3g})" in text
    for key, paper in cm.CLAIMS.items():
        assert paper.replace("|", "\\|") in text and f"({figs[key].name})" in text
    torque = cmap.judged["torque"]
    words = {v["iafv_dsmc_worst"].word for v in torque.values()}
    row = next(line for line in text.splitlines() if line.startswith("| DSMC has the highest IAFV"))
    assert all(w.replace("not established", "n.e.") in row for w in words)


def test_settings_are_checked_and_follow_a_short_study():
    with pytest.raises(ValueError, match="seeds must be an integer >= 2"):
        cm.MapSettings(seeds=1)
    with pytest.raises(ValueError, match="duration .* must exceed transient"):
        cm.MapSettings(duration=10.0, transient=20.0)

    class S:
        horizon, transient, seed = 30.0, 15.0, 3

    st = cm.settings_for(S)
    assert (st.duration, st.transient, st.seed, st.seeds) == (30.0, 15.0, 3, 20)
    S.horizon, S.transient = 500.0, 20.0
    assert cm.settings_for(S).duration == 120.0
    with pytest.raises(ValueError, match="distinct names"):
        cm.experiment_texts(SMALL, axes=(PLANTED_AXES[0], PLANTED_AXES[0]))


def test_reproduces_hook_removes_its_sibling_after_the_block_and_on_error(tmp_path, monkeypatch):
    """swept_beside sweeps into a sibling of --out named like _outdir's staged ones, and removes it
    when the block ends, normally or not (nothing of the map is left beside the output)."""
    import types

    seen = []

    def fake(study, root, settings):
        seen.append((root, settings))
        assert root.parent == tmp_path and root.name.startswith(".paper.") and root.name.endswith(".partial")
        return study

    # where swept_beside looks it up: replaced on the package, the real map would run
    monkeypatch.setattr(cm_hook, "with_claims_map", fake)
    study = types.SimpleNamespace(settings=types.SimpleNamespace(horizon=500.0, transient=20.0, seed=0),
                                  claims_map=types.SimpleNamespace(summary_line=lambda: "x"))
    with cm.swept_beside(study, tmp_path / "paper") as got:
        assert got is study and seen[0][0].is_dir() and seen[0][1] == cm.MapSettings()
    assert not seen[0][0].exists()
    with pytest.raises(KeyboardInterrupt), cm.swept_beside(study, tmp_path / "paper"):
        raise KeyboardInterrupt
    assert not seen[1][0].exists() and list(tmp_path.iterdir()) == []
    with cm.swept_beside(study, tmp_path / "paper", skip=True) as got:
        assert got is study and len(seen) == 2


# ---------------------------------------------------------------------- review fixes
def test_a_map_without_a_zeta_axis_has_a_report_section_and_figures(planted, tmp_path):
    """``axes`` is a parameter: a map of other axes (PLANTED_AXES has no zeta) reports and draws
    without the zeta subsection and with the gains panel left empty."""
    figs = cm.draw(planted, tmp_path)
    assert set(figs) == {*cm.CLAIMS, "aditsmc_vs_ditsmc"} and all(p.stat().st_size > 5_000 for p in figs.values())
    text = "\n".join(cm.report_section(planted, {k: p.name for k, p in figs.items()}, title="## X"))
    assert "What it takes for ADITSMC" not in text and "#### Axis σ" in text


def test_figures_drawn_a_few_at_a_time_are_those_drawn_all_at_once(planted, tmp_path):
    """``ditsmc reproduce`` draws the map's figures in two processes, a share of the keys each
    (draw(keys=)): every PNG is byte for byte the one a single draw() of all of them writes, and
    a key that is not a figure is refused by name."""
    whole = cm.draw(planted, tmp_path / "whole")
    parts = {}
    for i in range(2):
        parts.update(cm.draw(planted, tmp_path / f"part{i}", keys=cm.FIGURE_KEYS[i::2]))
    assert list(whole) == list(cm.FIGURE_KEYS) and set(parts) == set(whole)
    for key, path in whole.items():
        assert parts[key].read_bytes() == path.read_bytes(), key
    with pytest.raises(ValueError, match="fig99"):
        cm.draw(planted, tmp_path, keys=["fig99"])


def test_the_settings_sentence_warns_from_the_numbers():
    """Coverage of the 250 s period after the transient: 0.01 s is 0.004 %; 2^-4 = 0.0625 >= 0.05
    cannot be significant, 2^-5 = 0.03125 can; the defaults (100 s = 40 %, 2^-20) do not warn."""
    short = cm_text._adequacy(cm.MapSettings(duration=0.02, transient=0.01, seeds=20))
    assert "**Caution:** 0.01 s after the transient cover only 0.004 % of the reference's 250 s period" in short
    assert "can be detected" in short and short.count("Caution") == 1
    few = cm_text._adequacy(cm.MapSettings(seeds=4))
    assert "2^-4 (0.062) >= α = 0.05, so no ordering can be significant" in few and "40 %" in few
    assert "Caution" not in cm_text._adequacy(cm.MapSettings(seeds=5))
    default = cm_text._adequacy(cm.MapSettings())
    assert "Caution" not in default and "cover 40 % of the reference's 250 s period" in default


def _one_point_map(planted, d):
    axis = cm.Axis("h", "controller.zeta", "h", (1.0,), (1.0,), ("ADITSMC",))
    return replace(planted, axes=(axis,), points={"h": {1.0: d}}, judged={"h": {1.0: cm.judge(d, PLANTED)}})


def test_multiple_comparisons_are_counted_and_bonferroni_applied_to_the_p_values(planted):
    """Hand-computed: one point, 4 ordering claims x 2 pairs + the headline's test = 9 tests.  MSE
    in the claimed order in every replica: p = 2^-R per pair.  R = 8: 2^-8 = 0.0039 < 0.05/9 =
    0.0056, nothing changes; R = 6: 2^-6 = 0.0156 > 0.0056, both MSE claims become not established
    (the IAFVs are equal, not established either way; the headline's "holds" needs no test)."""
    r = np.arange(8.0)
    cmap = _one_point_map(planted, _point(1.0 + r, 2.0 + r, 3.0 + r))
    assert cm_text._tests_of(cmap) == 9 and cm.bonferroni_changes(cmap) == []
    assert "Under Bonferroni (α / 9 = 0.0056 per test) no verdict would change." in cm_text._multiplicity(cmap)
    assert "1 points × 5 claims (9 signed-rank tests" in cm_text._multiplicity(cmap)
    r = np.arange(6.0)
    cmap = _one_point_map(planted, _point(1.0 + r, 2.0 + r, 3.0 + r))
    assert cm.bonferroni_changes(cmap) == [("h", 1.0, "mse_aditsmc_best", "holds", "not established"),
                                           ("h", 1.0, "mse_dsmc_worst", "holds", "not established")]
    assert "2 verdicts would change" in cm_text._multiplicity(cmap)


def test_judging_again_at_another_alpha_reuses_the_tests_and_gives_what_judging_afresh_gives(monkeypatch):
    """judge(known=...) takes the signed-rank tests of an earlier judgement (bonferroni_changes
    judges every point twice): the verdicts equal a fresh judgement at that alpha, field for
    field, and no test is computed again (paired_test refused while it runs)."""
    r = np.arange(7.0)
    points = [_point(1.0 + r, 2.0 + r, 3.0 + r), _point(1.0 + r, 1.0 + r[::-1], 3.0 + r, e=0.01),
              _headline_point([0.003, 0.005, 0.0035, 0.0045, 0.002, 0.006])]
    for d in points:
        first = cm.judge(d, SMALL)
        fresh = cm.judge(d, SMALL, alpha=0.05 / 9)
        with monkeypatch.context() as m:
            # where judge looks it up (verdicts; the package does not re-export paired_test)
            m.setattr(cm_verdicts, "paired_test", lambda *a, **k: pytest.fail("a test computed again"))
            again = cm.judge(d, SMALL, alpha=0.05 / 9, known=first)
        assert again == fresh


def test_no_sample_after_the_transient_is_a_clear_error(tmp_path):
    s = cm.MapSettings(duration=0.01, transient=0.005, seeds=2)
    axes = PLANTED_AXES[:1]
    cm.run_map(tmp_path, s, axes=axes)
    with pytest.raises(ValueError, match=r"duration \(0.01 s\) leaves no sample after transient \(0.005 s\)"):
        cm.read_map(tmp_path, s, axes=axes)


SHORT = ["--horizon", "2", "--seeds", "0", "--no-beyond", "--noise-levels", "", "--quiet"]


def test_reproduce_then_plot_a_store_then_reproduce_again(tmp_path, capsys):
    """``ditsmc plot OUT/claims_map/<store>`` writes ``plots/*.png`` into the store: ditsmc's own,
    so the next ``ditsmc reproduce --out OUT`` replaces the output instead of refusing."""
    out = tmp_path / "paper"
    assert main(["reproduce", "--out", str(out), *SHORT]) == 0
    assert main(["plot", str(out / "claims_map" / "zeta-ADITSMC")]) == 0
    plots = sorted(p.name for p in (out / "claims_map" / "zeta-ADITSMC" / "plots").iterdir())
    assert plots and all(p.endswith(".png") for p in plots)
    capsys.readouterr()
    assert main(["reproduce", "--out", str(out), "--no-claims-map", *SHORT]) == 0, capsys.readouterr().err
    assert not (out / "claims_map").exists()  # replaced by the new output, which has no map
    # anything else in a store's plots/ is still refused
    assert main(["reproduce", "--out", str(out), *SHORT]) == 0
    (out / "claims_map" / "zeta-ADITSMC" / "plots").mkdir()
    (out / "claims_map" / "zeta-ADITSMC" / "plots" / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(["reproduce", "--out", str(out), "--no-claims-map", *SHORT]) == 2
    assert "zeta-ADITSMC/plots/notes.txt" in capsys.readouterr().err


def test_a_full_disk_while_the_map_runs_is_a_write_failure(tmp_path, monkeypatch, capsys):
    import errno

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(cm, "sweep_steps", lambda *a, **k: [full])  # reproduce sweeps step by step, beside
    out = tmp_path / "paper"
    assert main(["reproduce", "--out", str(out), *SHORT]) == 4
    err = capsys.readouterr().err
    assert "could not write --out" in err and "No space left on device" in err and "internal error" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == []  # nothing half-written, no sibling left


def test_the_stages_import_only_earlier_ones_and_neither_matplotlib_nor_scipy_stats():
    """The subpackage reads as the data flows: each module imports, when it is imported, only the
    stages before it (so no circle), and importing the package in a fresh process loads neither
    matplotlib (imported by draw) nor scipy.stats."""
    import ast
    import os
    import subprocess
    import sys
    from pathlib import Path

    import ditsmc

    order = ["definition", "sweeps", "verdicts", "reading", "text", "drawing", "hook"]
    here = Path(cm.__file__).parent
    assert sorted(p.stem for p in here.glob("*.py")) == sorted(["__init__", *order])
    for i, name in enumerate(order):
        tree = ast.parse((here / f"{name}.py").read_text())
        siblings = {n.module for n in tree.body if isinstance(n, ast.ImportFrom) and n.level == 1}
        assert siblings <= set(order[:i]), (name, siblings - set(order[:i]))
    code = "import sys, ditsmc.claims_map; print([m for m in ('matplotlib', 'scipy.stats') if m in sys.modules])"
    env = {**os.environ, "PYTHONPATH": str(Path(ditsmc.__file__).parents[1])}
    assert subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True).stdout.strip() == "[]"
