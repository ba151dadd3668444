"""``ditsmc reproduce``: end to end on a short horizon, the literal variant, the report's
statement of the paper's claims at the default settings (pinned), and the pieces."""

import contextlib
import csv
import dataclasses
import errno
import hashlib
import io
import itertools
import math
import os
import re
import shutil
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import ditsmc
from ditsmc import figures, report, reproduce
from ditsmc.cli import main
from ditsmc.metrics import Metrics
from ditsmc.paper import PAPER_TABLE2, PAPER_TORQUE_NOISE_STD
from ditsmc.reproduce import (
    HEADLINE_BOUND,
    TABLE2_COLUMNS,
    Run,
    RunSpec,
    check_claims,
    claims_statement,
    run_study,
    simulate_runs,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FIGURE_FILES = sorted(name for name, _ in figures.FIGURES.values())
MAP_FIGURES = [f"claims_map_{key}.png" for key in ("mse_aditsmc_best", "iafv_aditsmc_best", "mse_dsmc_worst",
                                                   "iafv_dsmc_worst", "headline_paper", "aditsmc_vs_ditsmc")]
REPORT_SECTIONS = [
    "# Reproduction of the ADITSMC paper's simulation study",
    "## 1. Do the paper's claims hold?",
    "## 2. Table 2, the paper beside ours",
    "## 3. Figures",
    "## 4. Choices the paper leaves open",
    "## 5. Typos in the printed equations, and what the code does",
    "## 6. The literal formulation beside the corrected one",
    "## 7. The scaling of β decides DSMC's and DITSMC's numbers",
    "## 8. How Table 2 changes with the (unstated) noise level",
    "## 10. Where the paper's claims hold: a claims map",
    "## 11. Files",
]


def _read_csv(path):
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return reader.fieldnames, list(reader)


def _check_png(path):
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    assert len(data) > 20_000, (path, len(data))  # a drawn figure, not an empty canvas
    import matplotlib.image

    img = matplotlib.image.imread(path)
    assert img.shape[0] >= 500 and img.shape[1] >= 700, img.shape
    assert np.ptp(img[..., :3]) > 0.5  # not one flat colour


# ---------------------------------------------------------------------- end to end
@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """``ditsmc reproduce --horizon 30`` once: (output directory, exit status, stdout, stderr)."""
    out = tmp_path_factory.mktemp("reproduce") / "paper"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        rc = main(["reproduce", "--horizon", "30", "--out", str(out)])
    return out, rc, stdout.getvalue(), stderr.getvalue()


def test_reproduce_end_to_end_on_a_short_horizon(short_run):
    short_run, rc, out, err = short_run
    captured = types.SimpleNamespace(out=out, err=err)
    assert rc == 0, captured.err

    # Terminal: Table 2, the claims, progress with times, the total time.
    assert "Table 2" in captured.out and "Total time" in captured.out
    for name in ("ADITSMC", "DITSMC", "DSMC"):
        assert name in captured.out
    assert "run  1/" in captured.err and "simulations done" in captured.err and "figures:" in captured.err

    # Table 2 CSV: the right columns, one row per controller, values consistent.
    cols, rows = _read_csv(short_run / "table2.csv")
    assert tuple(cols) == TABLE2_COLUMNS
    assert [r["controller"] for r in rows] == ["ADITSMC", "DITSMC", "DSMC"]
    for r in rows:
        assert r["status"] == "ok" and r["diverged_at_step"] == "" and int(r["samples"]) == 3000
        assert r["formulation"] == "corrected" and r["reference"] == "paper"
        mse, iafv = float(r["mse"]), float(r["iafv"])
        assert 0 < mse < 1e-3 and 0 < iafv < 1e5
        assert (float(r["paper_mse"]), float(r["paper_iafv"])) == PAPER_TABLE2[r["controller"]]
        assert float(r["mse_ratio"]) == pytest.approx(mse / float(r["paper_mse"]), rel=1e-12)
        assert float(r["iafv_ratio"]) == pytest.approx(iafv / float(r["paper_iafv"]), rel=1e-12)
        assert 0 < float(r["max_abs_e1"]) < 0.05 and 0 < float(r["max_abs_e2"]) < 0.05

    # The CSV agrees with the saved run it came from.
    res = ditsmc.SimulationResult.load(
        short_run / "runs" / f"paper_ADITSMC_corrected_noise{PAPER_TORQUE_NOISE_STD:g}_30s_seed0.npz")
    assert res.ok and len(res.t) == 3000
    assert float(rows[0]["mse"]) == ditsmc.mse(res.e)
    assert float(rows[0]["iafv"]) == ditsmc.iafv(res.u)

    # Noise sweep: four levels (the default among them) x three controllers.
    cols, sweep = _read_csv(short_run / "noise_sweep.csv")
    assert cols == ["noise_std", "controller", "status", "mse", "iafv", "max_abs_e1", "max_abs_e2"]
    assert sorted({float(r["noise_std"]) for r in sweep}) == [0.0, 0.02, PAPER_TORQUE_NOISE_STD, 0.08]
    assert len(sweep) == 12
    at_default = {r["controller"]: r for r in sweep if float(r["noise_std"]) == PAPER_TORQUE_NOISE_STD}
    assert at_default["ADITSMC"]["iafv"] == rows[0]["iafv"]
    iafv_by_level = [float(r["iafv"]) for r in sweep if r["controller"] == "ADITSMC"]
    assert iafv_by_level == sorted(iafv_by_level)  # more noise, more torque variation

    # Figures: every one, real PNGs with content (and the claims map's, one per claim).
    assert sorted(p.name for p in (short_run / "figures").glob("*.png")) == sorted(FIGURE_FILES + MAP_FIGURES)
    for p in (short_run / "figures").glob("*.png"):
        _check_png(p)

    # The claims map: its experiment files and stores, readable by ditsmc summarize; its
    # runs follow the short horizon (30 s, transient 15 s).
    from ditsmc import claims_map

    names = claims_map.experiment_texts(claims_map.settings_for(types.SimpleNamespace(horizon=30.0, transient=15.0,
                                                                                      seed=0)))
    assert sorted(p.name for p in (short_run / "claims_map").iterdir()) == sorted(
        [*names, *(f"{n}.toml" for n in names)])
    store = claims_map.read_map(short_run / "claims_map", claims_map.settings_for(
        types.SimpleNamespace(horizon=30.0, transient=15.0, seed=0)))
    assert store.runs == sum(len(a.coords) * len(a.varied) + 3 - len(a.varied) for a in claims_map.AXES) * 20 + 6
    assert "claims map: 5 axes, 27 points" in captured.err
    assert not [p for p in short_run.parent.iterdir() if "claims-map" in p.name]  # its sweep dir is gone

    # Report: every section, the table's numbers, the figures it links exist, no leftovers.
    text = (short_run / "report.md").read_text()
    for heading in REPORT_SECTIONS:
        assert heading in text, heading
    assert f"| ADITSMC | {float(rows[0]['mse']):.2e} |" in text
    for name in FIGURE_FILES + MAP_FIGURES:
        assert f"(figures/{name})" in text
    assert "Machine:" in text and "horizon 30 s" in text and "--horizon 30" in text
    assert "z = -1, -1" in text  # the sampling zero, computed
    # The literal scheme's explanation quotes the design checker (issue 5): its verdicts and
    # its full output for the literal ADITSMC, which agree with what the runs did.
    assert "What the design checker predicts" in text
    assert "| ADITSMC | literal | **unstable** |" in text and "| ADITSMC | corrected | **stable** |" in text
    assert "Verdict: UNSTABLE" in text and "zero dynamics of sigma" in text
    assert not list(short_run.rglob(".*.tmp"))

    # Issue 8 §7: the whole run's peak beside the headline, from the run itself (the 30 s run
    # starts like the 500 s one: 6.1e-3 rad at t = 0.15 s; u(0) = 15.8 N·m against G = 193 N·m).
    e = np.abs(res.e)
    k, j = np.unravel_index(np.argmax(e), e.shape)
    assert 5e-3 < e[k, j] < 7e-3 and res.t[k] == pytest.approx(0.15)
    gravity = ditsmc.TwoLinkArm().gravity(res.q[0])
    assert 150 < gravity[0] < 250 and 0 < res.u[0, 0] < 0.2 * gravity[0]
    assert (f"Over the whole run ADITSMC's peak |e| on §4.2's reference is {e[k, j]:.3g} rad "
            f"(joint {j + 1}, t = {res.t[k]:.2f} s), above the paper's 0.004 rad") in text
    assert f"u(0) = ({res.u[0, 0]:.3g}, {res.u[0, 1]:.3g}) N·m where gravity alone needs" in text
    assert f"G(q(0)) = ({gravity[0]:.3g}, {gravity[1]:.3g}) N·m" in text
    i_head, i_peak = text.index("its headline (|e| <= 0.004 rad"), text.index("The headline excludes the start-up")
    assert 0 < i_peak - i_head < 2000  # beside the headline, in section 1
    # The terminal 2-cycle of 0.00585 rad is literal ADITSMC's, not DITSMC's, and exceeds ±0.004 rad.
    assert "is the size of the DITSMC error band" not in text
    assert "That is literal ADITSMC's cycle" in text
    assert "already exceeds the paper's own ±0.004 rad claim for ADITSMC (1.5 times the bound)" in text
    assert "a = 0.0975 rad (the checker's table below)" in text
    # "stable" beside max |λ| = 1.000 is explained where it is printed.
    assert "**\"Stable\" beside max |λ| = 1.000**: that |λ| is the 2 sliding-variable modes" in text
    assert "| DITSMC | corrected | **stable** | 1.000e+00 | 8.226e-01 |" in text


def test_literal_variant_exits_non_zero_and_keeps_what_ran(tmp_path, capsys):
    out = tmp_path / "literal"
    rc = main(["reproduce", "--variant", "literal", "--horizon", "5", "--out", str(out),
               "--noise-levels", "", "--no-claims-map"])
    captured = capsys.readouterr()
    assert rc == 1
    assert "diverged at step" in captured.err and "exit code 1" in captured.err
    cols, rows = _read_csv(out / "table2.csv")
    assert tuple(cols) == TABLE2_COLUMNS
    for r in rows:
        step = int(r["diverged_at_step"])
        assert r["status"] == "diverged" and r["formulation"] == "literal"
        assert 1 <= step < 100 and int(r["samples"]) == step
        assert math.isfinite(float(r["mse"])) and float(r["iafv"]) > 1e5  # the (-1)^k torque
        assert r["max_abs_e1"] == "" and r["mse_ratio"] == ""
        res = ditsmc.SimulationResult.load(
            out / "runs" / f"paper_{r['controller']}_literal_noise{PAPER_TORQUE_NOISE_STD:g}_5s_seed0.npz")
        assert res.status == "diverged" and res.diverged_at == step and len(res.t) == step
    assert sorted(p.name for p in (out / "figures").glob("*.png")) == FIGURE_FILES
    text = (out / "report.md").read_text()
    assert "## 6. The literal formulation beside the corrected one" in text
    assert "cannot be checked" in text and "diverged at step" in text
    assert not (out / "noise_sweep.csv").exists()


@pytest.mark.parametrize("argv, name", [(["--horizon", "-1"], "--horizon"), (["--noise", "-0.1"], "--noise"),
                                        (["--jobs", "0"], "--jobs"), (["--noise-levels", "0,-1"], "--noise-levels"),
                                        # 3e8 runs: refused by their memory estimate, before any is built
                                        (["--seeds", "100000000"], "--seeds 100,000,000 (300,000,000 runs"),
                                        (["--seeds", "1"], "--seeds")])
def test_bad_options_exit_2_naming_the_option(tmp_path, capsys, argv, name):
    rc = main(["reproduce", "--out", str(tmp_path / "x"), *argv])
    assert rc == 2
    err = capsys.readouterr().err
    assert name in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------------- one run, whole
def _snapshot(directory):
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def previous_output(short_run):
    """A complete output (the end-to-end run's: seed 0, 30 s), to rerun over."""
    out, rc, _, _ = short_run
    assert rc == 0
    return out


def test_a_rerun_replaces_the_whole_output(previous_output, tmp_path, capsys):
    out = tmp_path / "paper"
    shutil.copytree(previous_output, out)
    abandoned = tmp_path / ".paper.999999999.x1y2.partial"  # staged by a process killed long ago
    abandoned.mkdir()
    (abandoned / "table2.csv").write_text("half")
    rc = main(["reproduce", "--horizon", "2", "--seed", "1", "--noise-levels", "0", "--quiet", "--no-claims-map", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert runs and all(name.endswith("_2s_seed1.npz") for name in runs), runs  # no run of the previous output left
    assert (out / "noise_sweep.csv").exists()
    assert "seed 1" in (out / "report.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]  # no staging sibling, the abandoned one gone


def test_an_interrupted_rerun_leaves_the_previous_output_whole(previous_output, tmp_path, capsys, monkeypatch):
    out = tmp_path / "paper"
    shutil.copytree(previous_output, out)
    before = _snapshot(out)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C after the data files were staged

    monkeypatch.setattr(figures, "write_figures", interrupted)
    rc = main(["reproduce", "--horizon", "2", "--seed", "1", "--noise-levels", "", "--quiet", "--no-claims-map", "--out", str(out)])
    assert rc == 130
    assert capsys.readouterr().err.strip() == "ditsmc reproduce: interrupted"
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]


def test_a_failed_write_exits_4_and_keeps_the_previous_output(previous_output, tmp_path, capsys, monkeypatch):
    out = tmp_path / "paper"
    shutil.copytree(previous_output, out)
    before = _snapshot(out)

    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(reproduce, "atomic_write", disk_full)
    rc = main(["reproduce", "--horizon", "2", "--seed", "1", "--noise-levels", "", "--quiet", "--no-claims-map", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 4 and len(err.splitlines()) == 1
    assert err.startswith(f"ditsmc reproduce: error: could not write --out {out}: ") and "No space left" in err
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]


def test_a_value_error_in_the_claims_map_is_an_internal_error_not_a_failed_write(previous_output, tmp_path,
                                                                                  capsys, monkeypatch):
    """The options are checked before anything runs, so a ValueError from computing the claims
    map is a bug: exit 70 with its message (cli.main's internal error), not "could not write
    --out" with exit 4 (which said the disk had failed).  The previous output is kept, and the
    map's sweep directory is gone."""
    from ditsmc import claims_map

    out = tmp_path / "paper"
    shutil.copytree(previous_output, out)
    before = _snapshot(out)

    def broken(*args, **kwargs):
        raise ValueError("point 'x' lacks replicas [3]")

    monkeypatch.setattr(claims_map, "read_map", broken)  # what raises it (reproduce sweeps, then reads)
    rc = main(["reproduce", "--horizon", "2", "--seed", "1", "--noise-levels", "", "--seeds", "0", "--no-beyond",
               "--quiet", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 70 and len(err.splitlines()) == 1, err
    assert err.startswith("ditsmc reproduce: internal error: ValueError: point 'x' lacks replicas [3]")
    assert "could not write" not in err
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]


def test_an_output_directory_spoilt_after_the_check_is_a_failed_write(tmp_path, capsys, monkeypatch):
    """--out checked fine before the runs, refused when writing (a file put in it meanwhile):
    that is the directory's problem, exit 4 "could not write --out", and the stranger is kept."""
    out = tmp_path / "paper"
    real = reproduce.simulate_plan

    def and_meanwhile(*args, **kwargs):
        out.mkdir()
        (out / "notes.txt").write_text("mine")
        return real(*args, **kwargs)

    monkeypatch.setattr(reproduce, "simulate_plan", and_meanwhile)
    rc = main(["reproduce", "--horizon", "2", "--noise-levels", "", "--seeds", "0", "--no-beyond", "--quiet",
               "--no-claims-map", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 4 and err.startswith(f"ditsmc reproduce: error: could not write --out {out}: "), err
    assert "notes.txt" in err and (out / "notes.txt").read_text() == "mine"


def test_a_directory_swap_is_one_step(tmp_path):
    """The swap itself: afterwards the directory is the new one and the stage holds the old."""
    from ditsmc import _outdir

    out, stage = tmp_path / "out", tmp_path / "stage"
    out.mkdir()
    (out / "old").write_text("old")
    stage.mkdir()
    (stage / "new").write_text("new")
    _outdir._swap_in(stage, out)
    assert [p.name for p in out.iterdir()] == ["new"] and [p.name for p in stage.iterdir()] == ["old"]


# ---------------------------------------------------------------------- the pinned statement
PINNED_STATEMENT = """\
For our implementation (variant corrected, horizon 500 s, seed 0, torque noise 0.039 N·m, transient 20 s, Ts 0.01 s): the paper's MSE ordering (ADITSMC best, DSMC worst) holds; its IAFV ordering (ADITSMC best, DSMC worst) does not hold; its headline (|e| <= 0.004 rad per joint after the start-up, on both references) holds.

- ADITSMC has the lowest MSE: **holds** -- ADITSMC 3.78e-08 < DITSMC 3.81e-08 < DSMC 1.88e-05 rad².
- ADITSMC has the lowest IAFV: **does not hold** -- DSMC 5.7403e+03 < ADITSMC 5.8555e+03 < DITSMC 5.8558e+03 N·m.
- DSMC has the highest MSE: **holds** -- ADITSMC 3.78e-08 < DITSMC 3.81e-08 < DSMC 1.88e-05 rad².
- DSMC has the highest IAFV: **does not hold** -- DSMC 5.7403e+03 < ADITSMC 5.8555e+03 < DITSMC 5.8558e+03 N·m.
- ADITSMC keeps |e| <= 0.004 rad per joint after the start-up on §4.2's reference: **holds** -- max |e| after 20 s = (0.000105, 0.000269) rad.
- ADITSMC keeps |e| <= 0.004 rad per joint after the start-up on the complex reference: **holds** -- max |e| after 20 s = (0.00146, 0.0015) rad."""

#: The default study's metrics as computed on the project machine (NumPy 2.4.6, x86-64):
#: (MSE rad², IAFV N·m, max |e1|, max |e2| after 20 s, rad); "complex" is ADITSMC on §4.3's reference.
PINNED_METRICS = {
    "ADITSMC": (3.777089222530461e-08, 5855.506580526184, 0.00010488869154767766, 0.00026885695087113665),
    "DITSMC": (3.8142114800455395e-08, 5855.76912751332, 0.00010844343243543442, 0.0002847054342140845),
    "DSMC": (1.881573938923413e-05, 5740.3249547056475, 0.007443543401633224, 0.010298684726061325),
    "complex": (2.443251032712126e-07, 14730.993932359186, 0.001455210861517342, 0.001501730010244895),
}
#: How far another platform may move them: NumPy's SIMD sin/cos (the references are sampled
#: with np.sin/np.cos) and the libm log in the tail of NumPy's normal sampler may differ by an
#: ulp between CPUs and C libraries.  These loops contract, so an ulp moves the metrics little:
#: measured by perturbing every reference sample by +-1 ulp, at most 6e-12 relative (max |e|,
#: a single sample's 1e-16 rad over 1e-4 rad).  150x that:
PLATFORM_RTOL = 1e-9
#: The first torque-noise draws of seed 0 (ziggurat core, no libm): the bit stream the numbers
#: above were computed from.  NumPy does not promise Generator streams across versions (NEP 19);
#: if this changes, re-pin PINNED_METRICS and the statement -- the code is not at fault.
SEED0_FIRST_DRAWS = [1.4436909546981256, -0.8959459763857414, 0.735955670177038, 0.005877040405094311]


def _stable_under(value, rtol):
    """Every way the statement prints ``value`` is the same for value * (1 +- rtol): ``.3g``
    and 3 to 5 significant digits (``study._distinct`` tries 3, 4, ... and stops at the first
    that keeps the ranked values apart: 3 for the MSEs, 5 for the IAFVs, whose two closest are
    4.5e-5 apart; a perturbation could change its choice only by changing one of these)."""
    lo, hi = value * (1 - rtol), value * (1 + rtol)
    return all(f"{lo:.{d}e}" == f"{hi:.{d}e}" for d in range(2, 5)) and f"{lo:.3g}" == f"{hi:.3g}"


def test_the_pinned_numbers_print_the_same_anywhere_within_the_platform_tolerance():
    """What is exact: the statement as a function of the numbers.  Every pinned number sits
    farther than PLATFORM_RTOL from a rounding boundary of every format the statement uses, and
    the numbers it compares differ by far more (the closest pair: ADITSMC's and DITSMC's IAFV,
    4.5e-5 apart), so any metrics within PLATFORM_RTOL of them print PINNED_STATEMENT."""
    for values in PINNED_METRICS.values():
        assert all(_stable_under(v, PLATFORM_RTOL) for v in values), values
    for i in range(2):  # MSE, IAFV of the three controllers
        col = sorted(PINNED_METRICS[name][i] for name in ("ADITSMC", "DITSMC", "DSMC"))
        assert min(b / a - 1 for a, b in itertools.pairwise(col)) > 1e3 * PLATFORM_RTOL


@pytest.fixture(scope="module")
def default_study():
    """Table 2's runs and the complex reference at the default settings, full length."""
    return run_study(noise_levels=(), compare_beta=False, compare_formulations=False)


def test_the_reports_statement_of_the_papers_claims_at_the_default_settings(default_study):
    """Default settings, full length: the MSE ordering holds (barely: ADITSMC 1 % below DITSMC),
    the IAFV ordering does not (DSMC has the lowest IAFV, 2 % below), the headline holds on both
    references.  The verdicts and the statement are pinned exactly, the numbers to
    PLATFORM_RTOL (see above); the previous test shows the two are consistent."""
    from ditsmc import Disturbance

    first = Disturbance(torque_noise_std=1.0).sample(n_steps=2, n_joints=2, Ts=0.01, seed=0).d.ravel()
    assert first.tolist() == SEED0_FIRST_DRAWS, "NumPy's Generator stream changed: re-pin (see SEED0_FIRST_DRAWS)"
    study = default_study
    assert study.settings.is_default and study.ok
    runs = {**study.table2, "complex": study.complex}
    for name, pinned in PINNED_METRICS.items():
        m = runs[name].metrics
        np.testing.assert_allclose([m.mse, m.iafv, *m.max_abs_error], pinned, rtol=PLATFORM_RTOL, atol=0, err_msg=name)
    claims = {c.key: c.holds for c in check_claims(study.table2, study.complex)}
    assert claims == {
        "mse_aditsmc_best": True, "iafv_aditsmc_best": False, "mse_dsmc_worst": True,
        "iafv_dsmc_worst": False, "headline_paper": True, "headline_complex": True,
    }
    statement = claims_statement(check_claims(study.table2, study.complex), study.settings)
    assert statement == PINNED_STATEMENT


# ---------------------------------------------------------------------- the README's sample
README = Path(__file__).resolve().parents[1] / "README.md"


def _readme_sample():
    found = re.search(r"```text\n\$ ditsmc reproduce\n(.*?)```", README.read_text(), flags=re.S)
    assert found, "the README shows what `ditsmc reproduce` printed"
    return found.group(1).rstrip("\n").split("\n")


def _machine_pattern():
    """A regular expression for ``Machine.describe()``, built from the code (any machine)."""
    sentinels = {"PLATFORM": ".+", "PROCESSOR": ".+", "987654321": r"\d+", "PYTHON": r"\S+", "NUMPY": r"\S+",
                 "SCIPY": r"\S+", "VERSION": re.escape(ditsmc.__version__), "GITREV": r"git [0-9a-f]{7,40}"}
    m = reproduce.Machine(platform="PLATFORM", processor="PROCESSOR", cpu_count=987654321, python="PYTHON",
                          numpy="NUMPY", scipy="SCIPY", ditsmc="VERSION", git="GITREV")
    pattern = re.escape(m.describe())
    for sentinel, rx in sentinels.items():
        pattern = pattern.replace(sentinel, rx)
    return pattern


def _skeleton(line):
    return " ".join(re.sub(r"\d+(\.\d+)?", "#", line).split())


def test_the_readmes_sample_output_is_what_the_code_prints_now(default_study):
    """The README's sample, line for line, is what ``ditsmc reproduce`` prints at the default
    settings today: the same format (it fails when the output changes shape) and the same
    numbers (it fails when they move); only the machine, the timings and the file count are
    free.  The quoted commit is a clean one of this repository."""
    sample = _readme_sample()
    # ``ditsmc reproduce`` adds Table 2 over the default number of seeds (one batch, about 3 s)
    study = reproduce.with_seeds(default_study, reproduce.DEFAULT_SEEDS)
    # ... and the claims map, whose sweeps' time the closing line gives (only its time is printed)
    study = dataclasses.replace(study, claims_map=types.SimpleNamespace(elapsed=1.0))
    expected = reproduce.summary_text(study, n_files=98, out="results/paper", total=1.0,
                                      times={"figures": 1.0, "report": 1.0, "data": 1.0}).split("\n")
    assert expected[0] == ""  # the blank line between the progress on stderr and the summary
    expected = expected[1:]
    assert len(sample) == len(expected), "\n".join(sample)
    for got, want in zip(sample, expected):
        if want.startswith("Machine: "):
            assert re.fullmatch(_machine_pattern(), got), got
        elif want.startswith(("Wrote ", "Total time ", "Table 2 over ")):  # these carry timings
            assert _skeleton(got) == _skeleton(want), got
        else:
            assert got == want
    machine = next(line for line in sample if line.startswith("Machine: "))
    commit = re.search(r"\(git ([0-9a-f]+)\)$", machine).group(1)
    known = subprocess.run(["git", "-C", str(README.parent), "cat-file", "-e", f"{commit}^{{commit}}"],
                           capture_output=True)
    if (README.parent / ".git").exists():
        assert known.returncode == 0, f"the README quotes git {commit}, which this repository does not hold"


# ---------------------------------------------------------------------- the commit, installed
def _copy_project(dest):
    root = Path(__file__).resolve().parents[1]
    shutil.copytree(root / "src", dest / "src",
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "_build_info.py"))
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(root / name, dest / name)


def _git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t", *args],
                          capture_output=True, text=True, check=True).stdout.strip()


def _revision_in(path_entry, cwd):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(path_entry)
    done = subprocess.run([sys.executable, "-c", "from ditsmc.study import git_revision; import ditsmc; "
                           "print(ditsmc.__file__); print(git_revision())"],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    where, revision = done.stdout.strip().splitlines()
    assert where.startswith(str(path_entry))
    return revision


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_a_non_editable_install_reports_the_commit_it_was_built_from(tmp_path):
    """The README's ``pip install .``, for real (into a target directory): the built package
    carries its commit, so the report no longer says "not a git checkout"."""
    repo = tmp_path / "repo"
    _copy_project(repo)
    _git(repo, "init", "-q")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-qm", "snapshot")
    commit = _git(repo, "rev-parse", "--short", "HEAD")
    site = tmp_path / "site"
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site),
                           str(repo)], capture_output=True, text=True, timeout=600)
    if done.returncode != 0 and re.search(r"No matching distribution|Could not find a version", done.stderr):
        pytest.skip(f"pip cannot fetch the build requirements here: {done.stderr.strip()[-200:]}")
    assert done.returncode == 0, done.stderr
    assert (site / "ditsmc" / "_build_info.py").exists()
    assert _revision_in(site, tmp_path) == f"git {commit}"
    # An sdist carries the commit too, for a wheel built from it where there is no .git.
    done = subprocess.run([sys.executable, "setup.py", "-q", "sdist", "-d", str(tmp_path / "dist")], cwd=repo,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    import tarfile

    (sdist,) = (tmp_path / "dist").glob("ditsmc-*.tar.gz")
    with tarfile.open(sdist) as tar:
        member = next(m for m in tar.getmembers() if m.name.endswith("src/ditsmc/_build_info.py"))
        assert f"GIT_REVISION = 'git {commit}'" in tar.extractfile(member).read().decode()


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_a_copy_inside_another_repository_does_not_report_that_repositorys_commit(tmp_path):
    """A package without build info, inside some other git repository (a virtualenv in a
    project, say) that does not track it: not that repository's commit."""
    other = tmp_path / "project"
    other.mkdir()
    _git(other, "init", "-q")
    (other / "notes.txt").write_text("someone else's project")
    _git(other, "add", "notes.txt")
    _git(other, "commit", "-qm", "theirs")
    shutil.copytree(Path(ditsmc.__file__).parent, other / "site" / "ditsmc",
                    ignore=shutil.ignore_patterns("__pycache__", "_build_info.py"))
    assert _revision_in(other / "site", other) == "not a git checkout"


# ---------------------------------------------------------------------- pieces
def _fake_run(name, mse, iafv, max_e=(1e-4, 1e-4), status="ok"):
    n = 10
    res = ditsmc.SimulationResult(
        t=np.arange(n) * 0.01, x=np.zeros((n, 4)), xr=np.zeros((n, 4)), u=np.zeros((n, 2)),
        d=np.zeros((n, 2)), status=status, diverged_at=None if status == "ok" else n,
        cause=None if status == "ok" else "test")
    m = Metrics(mse=mse, iafv=iafv, max_abs_error=np.array(max_e), rms_error=np.array(max_e), transient=20.0)
    return Run(spec=RunSpec(controller=name, horizon=0.1), result=res, metrics=m, elapsed=0.0)


def test_claims_follow_the_numbers():
    paper_like = {n: _fake_run(n, *PAPER_TABLE2[n]) for n in PAPER_TABLE2}
    cl = {c.key: c for c in check_claims(paper_like, _fake_run("ADITSMC", 1e-7, 1e3, (5e-3, 1e-3)))}
    assert all(cl[k].holds for k in ("mse_aditsmc_best", "iafv_aditsmc_best", "mse_dsmc_worst",
                                     "iafv_dsmc_worst", "headline_paper"))
    assert cl["headline_complex"].holds is False  # 5e-3 > 0.004 on joint 1
    assert cl["mse_aditsmc_best"].evidence == "ADITSMC 2.19e-06 < DITSMC 4.37e-05 < DSMC 7.12e-04 rad²"
    # A tie is not "best"; the ranking then shows "=".
    tied = dict(paper_like, DITSMC=_fake_run("DITSMC", 2.19e-6, 1.37e4))
    c = {c.key: c for c in check_claims(tied)}["mse_aditsmc_best"]
    assert c.holds is False and " = " in c.evidence
    assert {c.key: c for c in check_claims(tied)}["headline_complex"].holds is None
    diverged = dict(paper_like, DSMC=_fake_run("DSMC", 1.0, 1e7, status="diverged"))
    c = {c.key: c for c in check_claims(diverged)}
    assert c["mse_dsmc_worst"].holds is None and "DSMC diverged at step 10" in c["mse_dsmc_worst"].evidence
    with pytest.raises(ValueError, match="table2"):
        check_claims({"ADITSMC": paper_like["ADITSMC"]})


def test_rankings_show_enough_digits_to_see_the_order():
    runs = {"ADITSMC": _fake_run("ADITSMC", 1.0, 5855.5066), "DITSMC": _fake_run("DITSMC", 2.0, 5855.7691),
            "DSMC": _fake_run("DSMC", 3.0, 5740.3)}
    c = {c.key: c for c in check_claims(runs)}["iafv_aditsmc_best"]
    assert c.evidence == "DSMC 5.7403e+03 < ADITSMC 5.8555e+03 < DITSMC 5.8558e+03 N·m"


def test_simulate_runs_is_the_one_seam_and_dedupes():
    a = RunSpec(controller="ADITSMC", horizon=1.0)
    b = RunSpec(controller="DSMC", horizon=1.0, beta_scaling="none")
    seen = []
    runs = simulate_runs([a, b, a], progress=lambda done, total, r: seen.append((done, total, r.spec)))
    assert [r.spec for r in runs] == [a, b, a] and runs[0] is runs[2]
    assert seen == [(1, 2, a), (2, 2, b)]
    assert runs[1].result.config["controller"]["beta_scaling"] == "none"
    direct = ditsmc.simulate(ditsmc.paper.make_controller("ADITSMC"), ditsmc.PaperReference(), duration=1.0,
                             disturbance=ditsmc.Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD), seed=0)
    np.testing.assert_array_equal(runs[0].result.u, direct.u)


@pytest.mark.parametrize("kw, name", [
    ({"controller": "PID"}, "controller"), ({"controller": "DSMC", "reference": "circle"}, "reference"),
    ({"controller": "DSMC", "noise": -1}, "noise"), ({"controller": "DSMC", "horizon": 0}, "horizon"),
    ({"controller": "DSMC", "seed": -1}, "seed"), ({"controller": "ADITSMC", "beta_scaling": "none"}, "beta_scaling"),
    ({"controller": "DSMC", "formulation": "printed"}, "formulation"),
])
def test_bad_run_specs_name_themselves(kw, name):
    with pytest.raises(ValueError, match=name):
        RunSpec(**kw)


def test_run_study_validates_its_arguments():
    with pytest.raises(ValueError, match="variant"):
        run_study(variant="printed")
    with pytest.raises(ValueError, match="horizon"):
        run_study(horizon=0.005)
    for option in ("compare_beta", "compare_formulations", "beyond"):  # "no" is not False
        with pytest.raises(ValueError, match=f"^{option} must be True or False, got 'no'"):
            run_study(horizon=0.05, noise_levels=(), **{option: "no"})


def test_envelope_keeps_every_bins_extremes():
    rng = np.random.default_rng(0)
    t = np.arange(50_000) * 0.01
    y = np.sin(t / 10) + 1e-3 * (-1.0) ** np.arange(t.size) + 1e-4 * rng.standard_normal(t.size)
    te, ye = figures.envelope(t, y, max_points=2000)
    assert te.size == 2000 and np.all(np.diff(te) >= 0)
    assert ye.max() == y.max() and ye.min() == y.min()
    edges = np.linspace(0, t.size, 1001).astype(int)
    for i in (0, 123, 999):
        seg = y[edges[i]:edges[i + 1]]
        assert set(ye[2 * i: 2 * i + 2]) == {seg.min(), seg.max()}
    short_t, short_y = figures.envelope(t[:100], y[:100])
    np.testing.assert_array_equal(short_y, y[:100])
    with pytest.raises(ValueError, match="max_points"):
        figures.envelope(t, y, max_points=2)
    with pytest.raises(ValueError, match="shape"):
        figures.envelope(t, y[:10])


def test_startup_peak_hand_computed():
    """A three-sample run: |e| = 0.001, 0.009 (joint 2, t = 0.01 s), 0.002; within 0.004 from t = 0.02 s."""
    n = 3
    x = np.zeros((n, 4))
    x[:, 0] = [0.001, 0.0, 0.002]
    x[:, 1] = [0.0, -0.009, 0.0]
    res = ditsmc.SimulationResult(t=np.arange(n) * 0.01, x=x, xr=np.zeros((n, 4)),
                                  u=np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]), d=np.zeros((n, 2)))
    m = Metrics(mse=0.0, iafv=0.0, max_abs_error=np.zeros(2), rms_error=np.zeros(2), transient=0.0)
    p = report.startup_peak(Run(spec=RunSpec(controller="ADITSMC", horizon=0.03), result=res, metrics=m,
                                elapsed=0.0), 0.004)
    assert (p.peak, p.joint, p.t, p.settled) == (0.009, 1, 0.01, 0.02)
    np.testing.assert_array_equal(p.u0, [1.0, 2.0])
    np.testing.assert_array_equal(p.u1, [3.0, 4.0])
    np.testing.assert_allclose(p.gravity0, ditsmc.TwoLinkArm().gravity(x[0, :2]), rtol=0)


# ---------------------------------------------------------------------- the figures (issue 8 §7)
@pytest.fixture(scope="module")
def study500():
    """The default study without its sweeps (2-3 s): the figures' layouts depend on the full run."""
    return run_study(noise_levels=(), compare_beta=False)


def _draw(study, key):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    sheet = figures._Sheet()
    figures._drawers(study)[key](sheet)
    FigureCanvasAgg(sheet.fig).draw()  # lays the figure out as savefig does
    return sheet.fig


def _legend_hits(fig):
    """Data points (of every line of every axes) inside a legend's box, in display pixels."""
    renderer = fig.canvas.get_renderer()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    hits = []
    for leg in legends:
        box = leg.get_window_extent(renderer)
        for ax in fig.axes:
            for line in ax.lines:
                xy = line.get_transform().transform(np.asarray(line.get_xydata(), float))
                if len(xy) > 1:  # the drawn segments, not only their ends: 20 points each
                    f = np.linspace(0, 1, 20)[None, :, None]
                    xy = (xy[:-1, None, :] * (1 - f) + xy[1:, None, :] * f).reshape(-1, 2)
                inside = ((xy[:, 0] > box.x0) & (xy[:, 0] < box.x1) & (xy[:, 1] > box.y0) & (xy[:, 1] < box.y1))
                if inside.any():
                    hits.append((leg.get_texts()[0].get_text() if leg.get_texts() else "?", line.get_label()))
    return hits


@pytest.mark.parametrize("key", ["fig05", "fig06", "fig07", "fig11", "fig12", "literal"])
def test_no_legend_covers_data(study500, key):
    """Figure 11(b) and the literal figure put their legends over the curves on main (the
    default 500 s runs: the layout depends on the data)."""
    fig = _draw(study500, key)
    assert _legend_hits(fig) == []


@pytest.mark.parametrize("key, controller", [("fig05", "ADITSMC"), ("fig06", "DITSMC")])
def test_error_figures_give_the_steady_state_its_own_axis(study500, key, controller):
    """The start-up (6e-3 rad) sets the whole-run axis, where the steady state (1e-4) is a flat
    line: a second axis per joint shows t >= transient on its own scale."""
    run = study500.table2[controller]
    fig = _draw(study500, key)
    main, side = fig.axes[:2], fig.axes[2:]
    assert len(side) == 2
    after = run.result.t >= run.metrics.transient
    for j, ax in enumerate(side):
        (line,) = ax.lines
        t, y = line.get_xydata().T
        assert t.min() >= run.metrics.transient and y.max() == run.result.e[after, j].max()
        lo, hi = ax.get_ylim()
        steady = np.abs(run.result.e[after, j]).max()
        assert hi - lo < 3 * steady  # its own scale
        assert f"max |e{j + 1}| = {run.metrics.max_abs_error[j]:.3g} rad" in ax.get_title(loc="left")
        m_lo, m_hi = main[j].get_ylim()
        assert m_hi - m_lo > 10 * steady  # what the whole-run axis could not show
    # the reused sheet gives the next figure its layout back
    sheet = figures._Sheet()
    drawers = figures._drawers(study500)
    drawers[key](sheet)
    sheet.clear()
    drawers["fig08"](sheet)
    assert len(sheet.fig.axes) == 2 and sheet.axes[0].get_position().x1 == pytest.approx(0.97)


def test_titles_of_literal_runs_state_their_real_duration():
    """Main titled a 0.12 s run "5 s" (the horizon asked for)."""
    study = run_study(variant="literal", horizon=5.0, noise_levels=(), compare_beta=False)
    run = study.table2["ADITSMC"]
    assert not run.ok
    ran = len(run.result.t) * 0.01
    title = _draw(study, "fig05")._suptitle.get_text()
    assert f"ran {ran:.3g} s of 5 s (diverged)" in title.replace("\n", " ")
    lengths = sorted(len(r.result.t) * 0.01 for r in study.literal.values())
    title = _draw(study, "literal")._suptitle.get_text().replace("\n", " ")
    assert f"literal runs: ran {lengths[0]:.3g}-{lengths[-1]:.3g} s of 5 s (diverged)" in title
    # a finished run keeps the horizon
    assert ", 5 s" in _draw(run_study(horizon=5.0, noise_levels=(), compare_beta=False,
                                      compare_formulations=False), "fig05")._suptitle.get_text()


def test_zoom_windows():
    assert figures.zoom_window((308.0, 320.0), 499.99) == (308.0, 320.0)
    assert figures.zoom_window((308.0, 320.0), 29.99) == pytest.approx((0.6 * 29.99, 29.99))  # 40 % of the run
    assert figures.zoom_window((240.0, 260.0), 10.0) == pytest.approx((6.0, 10.0))
    assert figures.HEADLINE_BOUND == HEADLINE_BOUND


def test_figures_do_not_depend_on_the_number_of_drawing_processes(tmp_path):
    study = run_study(horizon=3.0, noise_levels=(), compare_beta=False)
    one = figures.write_figures(study, tmp_path / "one", jobs=1)
    two = figures.write_figures(study, tmp_path / "two", jobs=2)
    assert list(one) == list(two) == list(figures.FIGURES)
    for key in one:
        assert hashlib.sha256(one[key].read_bytes()).digest() == hashlib.sha256(two[key].read_bytes()).digest()


_AHEAD_PROBE = """
import sys
from dataclasses import replace
from pathlib import Path
from ditsmc import figures
from ditsmc.reproduce import run_study
tmp = Path(sys.argv[1])
study = run_study(horizon=3.0, noise_levels=(), compare_beta=False)
direct = figures.write_figures(study, tmp / "direct", jobs=1)
with figures.draw_ahead(study, jobs=2) as ahead:
    assert ahead is not None and ahead.jobs == 2 and ahead.tmp.is_dir()
    later = replace(study, seeds="a seed table", beyond="a comparison")  # what the figures do not show
    assert ahead.matches(later) and not ahead.matches(replace(study, table2=dict(study.table2)))
    got = figures.write_figures(later, tmp / "ahead", jobs=2, ahead=ahead)
assert not ahead.tmp.exists()
assert list(got) == list(direct) and all(p.parent == tmp / "ahead" for p in got.values())
for key in direct:
    assert got[key].read_bytes() == direct[key].read_bytes(), key
assert figures.draw_ahead(study, jobs=1) is None  # one process: drawn later, in this one
print("ok", len(got))
"""


def test_figures_drawn_ahead_are_the_figures_drawn_after(tmp_path):
    """draw_ahead's PNGs, collected into the output later, equal write_figures' byte for byte;
    a study with other runs is drawn anew, and closing leaves no temporary directory.  In a
    fresh process: draw_ahead forks only where no other thread runs, and a test session has
    threads left by other tests."""
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", _AHEAD_PROBE, str(tmp_path)], env=env, capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["ok", str(len(figures.FIGURES))]  # the literal figure too


def test_formulation_facts():
    """The numbers the report's "why" quotes, against the closed forms of the analysis note."""
    f = report.formulation_facts()
    np.testing.assert_allclose(f.zeros_literal.real, [-1, -1], atol=1e-9)
    np.testing.assert_allclose(f.zeros_corrected.real, [(1 - 0.1) / (1 + 0.1)] * 2, atol=1e-9)
    assert f.cycle_literal == pytest.approx((1.135 / (2 * 0.975)) ** 9.5) and 5.8e-3 < f.cycle_literal < 5.9e-3
    assert f.cycle_literal_iterated == pytest.approx(f.cycle_literal, rel=1e-6)
    assert f.cycle_corrected == pytest.approx(f.cycle_corrected_iterated, rel=1e-6) and f.cycle_corrected < 1e-20
    # the note's "about 8 at q2 = pi", exactly: the largest eigenvalue of M(0, 0) M(0, pi)^-1 less
    # one.  det M = v q01 - q02^2 cos^2 q2 is the same at 0 and pi, so the eigenvalues solve
    # lambda^2 - 2 b lambda + 1 = 0 with b = (v q01 + q02^2)/(v q01 - q02^2): rho = b + sqrt(b^2 - 1) - 1
    # = 7.98755.  The report samples q2 on a grid through pi, where rho is flat (rel 1e-12).
    vq, q2sq = 13.33 * 8.98, 8.75**2
    b = (vq + q2sq) / (vq - q2sq)
    assert f.rho_fixed_max_q2 == pytest.approx(b + math.sqrt(b * b - 1) - 1, rel=1e-12)
    assert f.printed_det_q2_0 == pytest.approx(13.33 * 8.98 - 8.98 * 8.75 - 8.75**2)
    assert f.printed_indefinite_below == pytest.approx(0.5764, abs=1e-4)
    assert f.skew_residual_consistent < 1e-6 < 1 < f.skew_residual_printed
    assert math.isnan(f.numpy_power_negative)
    assert f.ts_over_zeta == pytest.approx(1e-4) and f.beta_ts2 == pytest.approx(5e-6)
    assert 1e-6 < f.implied_switch_amplitude < 1e-4


def test_markdown_cells_escape_pipes():
    assert report.md_cell("|qd2| = 3") == "\\|qd2\\| = 3"


def _untimed(text: str) -> str:
    """Output text with its timings masked (wall times, the µs/step column, the stores' start)."""
    text = re.sub(r'"started": "[^"]*"', '"started": T', text)
    text = re.sub(r"\d+(\.\d+)? s( of wall time| wall time|;|,|\)| \(|$)", r"T s\2", text, flags=re.M)
    text = re.sub(r"in \d+(\.\d+)? s", "in T s", text)
    return "\n".join("|".join([*line.split("|")[:-2], " T ", ""]) if line.startswith("| ") and line.count("|") == 8
                     else line for line in text.splitlines())


def test_the_forked_work_writes_the_output_computed_in_one_process(tmp_path):
    """``ditsmc reproduce`` in a process of its own forks a share of "Beyond the paper" and draws
    the claims map's figures in its drawing processes; in this process (where earlier tests leave
    threads, or with --jobs 1) it computes and draws everything itself.  The two outputs are the
    same file for file, byte for byte (the PNGs too), but for the timings."""
    args = ["reproduce", "--horizon", "2", "--seeds", "3", "--noise-levels", ""]
    done = subprocess.run([sys.executable, "-m", "ditsmc", *args, "--jobs", "2", "--out", str(tmp_path / "forked")],
                          capture_output=True, text=True, timeout=600,
                          env=dict(os.environ, PYTHONPATH=f"{Path(ditsmc.__file__).parents[1]}{os.pathsep}"
                                                          f"{os.environ.get('PYTHONPATH', '')}"))
    assert done.returncode == 0, done.stderr
    assert "a share of its runs in a forked process" in done.stderr and "figures in 2 processes" in done.stderr
    with contextlib.redirect_stdout(io.StringIO()):
        assert main([*args, "--quiet", "--jobs", "1", "--out", str(tmp_path / "here")]) == 0
    files = {p.relative_to(tmp_path / "here") for p in (tmp_path / "here").rglob("*") if p.is_file()}
    assert files == {p.relative_to(tmp_path / "forked") for p in (tmp_path / "forked").rglob("*") if p.is_file()}
    assert any(f.name.startswith("claims_map_") and f.suffix == ".png" for f in files)
    for rel in sorted(files):
        a, b = (tmp_path / "here" / rel).read_bytes(), (tmp_path / "forked" / rel).read_bytes()
        if a != b:
            assert rel.suffix in (".md", ".json"), rel
            assert _untimed(a.decode()) == _untimed(b.decode()), rel
