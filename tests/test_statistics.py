"""Table 2 over many seeds (ditsmc.seed_stats, ditsmc.reproduce.run_seeds, ``--seeds``).

Oracles: hand-computed Student-t intervals and exact Wilcoxon signed-rank p-values (n = 5, the
null distribution enumerated by hand: 2**5 equally likely sign patterns), scipy.stats beside
them, and for the seeds the single runs of ``ditsmc.simulate`` of the same seeds.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from scipy import stats

from ditsmc import evaluate, simulate
from ditsmc.cli import main
from ditsmc.reproduce import _scenario, run_seeds, run_study
from ditsmc.seed_stats import PairedTest, SeedTable, format_seed_table, mean_ci, paired_claims, paired_test
from ditsmc.study import TABLE2_ORDER, RunSpec, claims_statement, check_claims
from ditsmc.paper import setup


# ---------------------------------------------------------------------- the interval
def test_mean_ci_hand_case_and_scipy():
    # x = 1..5: mean 3, s = sqrt(2.5), se = sqrt(0.5); t_{0.975, 4} = 2.776445105 (tables)
    mean, lo, hi = mean_ci([1.0, 2.0, 3.0, 4.0, 5.0])
    half = 2.776445105197799 * math.sqrt(0.5)
    assert mean == 3.0
    # 1e-12: the quantile is computed to double precision; only rounding differs
    assert lo == pytest.approx(3.0 - half, rel=1e-12) and hi == pytest.approx(3.0 + half, rel=1e-12)
    ref = stats.t.interval(0.95, 4, loc=3.0, scale=stats.sem([1, 2, 3, 4, 5]))
    np.testing.assert_allclose([lo, hi], ref, rtol=1e-13)


def test_mean_ci_other_level_and_constant_values():
    x = np.array([0.3, -1.2, 2.5, 0.7, 0.0, 1.1, -0.4])
    mean, lo, hi = mean_ci(x, confidence=0.9)
    ref = stats.t.interval(0.9, x.size - 1, loc=x.mean(), scale=x.std(ddof=1) / math.sqrt(x.size))
    np.testing.assert_allclose([lo, hi], ref, rtol=1e-13)
    assert mean_ci([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0)


@pytest.mark.parametrize(("values", "kw", "match"), [
    ([1.0], {}, "values must be a 1-D sequence of at least two"),
    ([[1.0, 2.0]], {}, "values must be a 1-D"),
    ([1.0, math.nan], {}, "values must be finite"),
    ([1.0, 2.0], {"confidence": 1.0}, "confidence must be a number in"),
])
def test_mean_ci_refuses(values, kw, match):
    with pytest.raises(ValueError, match=match):
        mean_ci(values, **kw)


# ---------------------------------------------------------------------- the paired test
def test_paired_test_exact_hand_case():
    # d = a - b = (1, 2, 3, 4, -5): W+ = 10; P(W+ >= 10) = P(W+ <= 5) = 10/32 (the subsets of
    # {1..5} with sum <= 5: {}, 1, 2, 3, 4, 5, 12, 13, 14, 23)
    b = np.array([10.0, 10.0, 10.0, 10.0, 10.0])
    a = b + np.array([1.0, 2.0, 3.0, 4.0, -5.0])
    t = paired_test(a, b)
    assert t.n == 5 and t.fraction == pytest.approx(0.2)
    assert t.p_greater == pytest.approx(10 / 32, rel=1e-12)
    # P(W+ <= 10) = 1 - P(W+ >= 11) = 1 - P(W+ <= 4) = 1 - 7/32 ({}, 1, 2, 3, 4, 12, 13)
    assert t.p_less == pytest.approx(25 / 32, rel=1e-12)
    ref = stats.wilcoxon(a - b, alternative="greater")
    assert t.p_greater == pytest.approx(ref.pvalue, rel=1e-12)


def test_paired_test_all_one_sign_and_all_zero():
    t = paired_test([1.0, 2.0, 3.0, 4.0, 5.0], [2.0, 4.0, 6.0, 8.0, 10.0])  # a < b at every seed
    assert t.p_less == pytest.approx(1 / 32, rel=1e-12) and t.p_greater == pytest.approx(1.0)
    assert t.fraction == 1.0
    assert paired_test([1.0, 2.0], [1.0, 2.0]) == PairedTest(n=2, p_less=1.0, p_greater=1.0, fraction=0.0)


@pytest.mark.parametrize(("a", "b", "match"), [
    ([1.0, 2.0], [1.0], "same length"), ([], [], "same length >= 1"), ([1.0, math.inf], [0.0, 0.0], "finite"),
])
def test_paired_test_refuses(a, b, match):
    with pytest.raises(ValueError, match=match):
        paired_test(a, b)


def _table(mse: dict[str, list[float]], iafv: dict[str, list[float]], ok=None) -> SeedTable:
    n = len(mse["ADITSMC"])
    return SeedTable(seeds=tuple(range(n)), mse={k: np.array(v) for k, v in mse.items()},
                     iafv={k: np.array(v) for k, v in iafv.items()},
                     max_abs_error={k: np.ones((n, 2)) for k in TABLE2_ORDER},
                     ok=ok or {k: np.ones(n, bool) for k in TABLE2_ORDER}, transient=20.0, horizon=500.0)


def test_paired_claims_verdicts():
    base = np.arange(1.0, 9.0)  # 8 seeds: the exact one-sided p of an all-one-sign pair is 1/256
    mse = {"ADITSMC": list(base), "DITSMC": list(base + 0.5), "DSMC": list(base + 1)}
    # IAFV: ADITSMC vs DITSMC mixed (4 up, 4 down, equal sizes) -> not established; DSMC lowest
    iafv = {"ADITSMC": list(base), "DITSMC": list(base + np.array([1, -1] * 4) * np.arange(1, 9) / 10),
            "DSMC": list(base - 3)}
    by = {c.key: c for c in paired_claims(_table(mse, iafv))}
    assert by["mse_aditsmc_best"].holds is True and by["mse_dsmc_worst"].holds is True
    assert by["mse_aditsmc_best"].tests["DITSMC"].p_less == pytest.approx(1 / 256, rel=1e-12)
    assert by["iafv_aditsmc_best"].holds is False  # DSMC is significantly below it
    assert by["iafv_dsmc_worst"].holds is False
    assert "ADITSMC < DITSMC in 100 % of 8 seeds" in by["mse_aditsmc_best"].evidence

    iafv2 = {**iafv, "DSMC": list(base + 5)}  # ADITSMC < DSMC everywhere, vs DITSMC undecided
    by2 = {c.key: c for c in paired_claims(_table(mse, iafv2))}
    assert by2["iafv_aditsmc_best"].holds is None and by2["iafv_aditsmc_best"].verdict == "not established"


def test_diverged_seeds_are_left_out():
    mse = {k: [1.0, 2.0, 3.0] for k in TABLE2_ORDER}
    ok = {k: np.array([True, True, True]) for k in TABLE2_ORDER}
    ok["DSMC"] = np.array([True, False, True])
    t = _table(mse, mse, ok=ok)
    assert t.n_finished == 2 and "1 seed left out" in t.describe()
    assert t.cells("ADITSMC")["mse"] == mean_ci([1.0, 3.0])
    ok["DITSMC"] = np.array([False, False, True])
    t = _table(mse, mse, ok=ok)
    assert t.cells("ADITSMC")["mse"] is None and "-" in format_seed_table(t)
    assert all(c.holds is None for c in paired_claims(t))


# ---------------------------------------------------------------------- the seeds, simulated
@pytest.fixture(scope="module")
def short_study():
    return run_study(horizon=2.0, seed=3, noise_levels=(), compare_beta=False, compare_formulations=False,
                     beyond=False, seeds=4)


def test_short_study_end_to_end(short_study):
    t = short_study.seeds
    assert t.seeds == (3, 4, 5, 6) and t.horizon == 2.0 and t.transient == 1.0 and t.n_finished == 4
    for name in TABLE2_ORDER:
        assert t.mse[name].shape == (4,) and t.max_abs_error[name].shape == (4, 2)
        assert t.cells(name)["iafv"] == mean_ci(t.iafv[name])
        # seed 3's row is Table 2's run: max |e| bit for bit, MSE and IAFV up to the summation
        # order (the engine's running sums vs evaluate()'s pairwise ones): 1e-12 relative
        run = short_study.table2[name]
        np.testing.assert_array_equal(t.max_abs_error[name][0], run.metrics.max_abs_error)
        np.testing.assert_allclose([t.mse[name][0], t.iafv[name][0]], [run.metrics.mse, run.metrics.iafv],
                                   rtol=1e-12, atol=0)
    text = claims_statement(check_claims(short_study.table2, short_study.complex), short_study.settings,
                            paired=paired_claims(t), n_seeds=4)
    assert "Over 4 seeds (Wilcoxon signed-rank" in text and "at seed 3 **" in text
    assert text.count("over the seeds **") == 4


def test_seeds_same_bits_as_single_runs(short_study):
    t = short_study.seeds
    s = short_study.settings
    again = run_seeds(s, 4, workers=1)
    for name in TABLE2_ORDER:
        for arr in ("mse", "iafv", "max_abs_error", "ok"):
            np.testing.assert_array_equal(getattr(again, arr)[name], getattr(t, arr)[name])
    ref = setup("paper").reference
    for i, seed in enumerate(t.seeds):
        for name in TABLE2_ORDER:
            sc = _scenario(RunSpec(controller=name, noise=s.noise, horizon=s.horizon, seed=seed))
            result = simulate(sc.controller, ref, duration=s.horizon, disturbance=sc.disturbance, seed=seed)
            m = evaluate(result, transient=s.transient)
            np.testing.assert_array_equal(t.max_abs_error[name][i], m.max_abs_error)
            np.testing.assert_allclose([t.mse[name][i], t.iafv[name][i]], [m.mse, m.iafv], rtol=1e-12, atol=0)
    # a different seed is different noise: the cells are not all one number
    assert np.unique(t.iafv["ADITSMC"]).size == 4


@pytest.mark.parametrize(("n", "match"), [(1, "at least 2"), (-1, "non-negative integer")])
def test_seeds_refused(n, match):
    with pytest.raises(ValueError, match=match):
        run_study(horizon=2.0, noise_levels=(), compare_beta=False, compare_formulations=False, beyond=False,
                  seeds=n)


def test_cli_seeds(tmp_path, capsys):
    assert main(["reproduce", "--horizon", "1", "--noise-levels", "", "--no-beyond", "--no-claims-map", "--seeds", "1", "--quiet",
                 "--out", str(tmp_path / "bad")]) == 2
    assert "--seeds must be 0" in capsys.readouterr().err
    out = tmp_path / "p"
    assert main(["reproduce", "--horizon", "1", "--noise-levels", "", "--no-beyond", "--no-claims-map", "--seeds", "3", "--quiet",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Table 2 over 3 seeds (0-2)" in printed and "Over 3 seeds (Wilcoxon signed-rank" in printed
    report = (out / "report.md").read_text()
    assert "### Table 2 over 3 seeds" in report and "`ditsmc reproduce --horizon 1 --seeds 3`" in report
    rows = list(csv.DictReader((out / "table2_seeds.csv").open()))
    assert [(int(r["seed"]), r["controller"]) for r in rows] == [(s, n) for s in range(3) for n in TABLE2_ORDER]
    # the CSV holds repr(float): the numbers round-trip exactly to a rerun of those seeds
    again = run_seeds(run_study(horizon=1.0, noise_levels=(), compare_beta=False, compare_formulations=False,
                                beyond=False).settings, 3)
    assert [float(r["iafv"]) for r in rows] == [float(again.iafv[n][s]) for s in range(3) for n in TABLE2_ORDER]
    assert main(["reproduce", "--horizon", "1", "--noise-levels", "", "--no-beyond", "--no-claims-map", "--seeds", "0", "--quiet",
                 "--out", str(out)]) == 0
    assert "over the seeds" not in capsys.readouterr().out
    assert "### Table 2 over" not in (out / "report.md").read_text()
    assert not (out / "table2_seeds.csv").exists()
