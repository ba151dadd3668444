"""Sweeps and their store: runs equal to the library's, seeds from the run (not the queue),
resume after kill -9 at any point with the same bits, refusal of a store made from another file,
statistics against scipy, plots."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import ditsmc
from ditsmc.cli import main
from ditsmc.experiments import Store, StoreError, load, make_plan, run_sweep
from ditsmc.experiments.build import SinusoidReference
from ditsmc.experiments.execute import execute_block
from ditsmc.experiments.plan import run_seed
from ditsmc.experiments.summary import summarize
from ditsmc.experiments.sweep import make_blocks

SRC = str(Path(ditsmc.__file__).resolve().parents[1])

SWEEP = """\
[arm]
name = "paper"
[controller]
law = "ADITSMC"
[disturbance]
torque_noise_std = 0.039
[run]
duration = 3.0
transient = 1.0
seed = 7
[sweep]
grid = { "controller.lambda1" = [0.95, 0.975], "disturbance.torque_noise_std" = [0.02, 0.05] }
seeds = 3
"""


def write(folder: Path, text: str, name: str = "exp.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def sweep(path: Path, out: Path, **kw) -> object:
    exp, builder = load(path)
    return run_sweep(exp, builder, out, **kw)


def sorted_lines(store: Path) -> list[str]:
    return sorted((store / "runs.jsonl").read_text().splitlines())


def assert_same_store(a: Path, b: Path) -> None:
    assert (a / "metrics.csv").read_bytes() == (b / "metrics.csv").read_bytes()
    la, lb = sorted_lines(a), sorted_lines(b)
    assert la == lb
    keys = [json.loads(x)["run_key"] for x in la]
    assert len(keys) == len(set(keys))  # each run key once


@pytest.fixture(scope="module")
def reference_store(tmp_path_factory) -> tuple[Path, Path]:
    """An uninterrupted sweep, the oracle of every resume test."""
    folder = tmp_path_factory.mktemp("ref")
    path = write(folder, SWEEP)
    summary = sweep(path, folder / "store")
    assert summary.ran == summary.total == 12
    return path, folder / "store"


# --------------------------------------------------------------------------- runs and seeds
def test_a_run_that_diverged_before_the_transient_says_so_not_nan(tmp_path: Path, capsys) -> None:
    """The literal formulation diverges within a few samples (diverged_at is ditsmc.simulate's):
    the line gives the step and cause, and for the after-transient metrics that the run never
    reached "no sample", where it printed "max|e1| nan rad"."""
    import re

    text = SWEEP.split("[sweep]")[0].replace('law = "ADITSMC"', 'law = "ADITSMC"\nformulation = "literal"')
    assert main(["run", str(write(tmp_path, text))]) == 1  # a diverged run: exit 1, as reproduce
    out = capsys.readouterr().out
    step = int(re.search(r"diverged at step (\d+): ", out).group(1))
    assert 1 <= step < 100 and "nan" not in out, out
    assert f"no sample (the run stopped at t = {step * 0.01:g} s)" in out, out


def test_run_exits_1_for_a_diverged_run_and_saves_it_up_to_the_step(tmp_path: Path, capsys) -> None:
    """It exited 0 while reproduce exits 1 for a diverged run.  The store keeps the run: its
    record (status, step, cause) and its trajectory up to the step, equal to ditsmc.simulate's
    partial result bit for bit; stderr says the step, the cause and the exit code."""
    text = SWEEP.split("[sweep]")[0].replace('law = "ADITSMC"', 'law = "ADITSMC"\nformulation = "literal"')
    out = tmp_path / "one"
    assert main(["run", str(write(tmp_path, text)), "--out", str(out)]) == 1
    captured = capsys.readouterr()
    rec = next(iter(Store.read(out).records().values()))
    assert rec["status"] == "diverged" and rec["diverged_at"] >= 1
    assert captured.err == (f"ditsmc run: the run diverged at step {rec['diverged_at']} ({rec['cause']}); the run up "
                            f"to it is saved in {out}; exit code 1\n")
    assert f"diverged at step {rec['diverged_at']}: {rec['cause']}" in captured.out
    kept = ditsmc.SimulationResult.load(out / rec["trajectory"])
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01), formulation="literal")
    res = ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=3.0, seed=rec["seed"], on_divergence="return",
                          disturbance=ditsmc.Disturbance(torque_noise_std=0.039))
    assert kept.status == res.status == "diverged" and kept.diverged_at == res.diverged_at == rec["diverged_at"]
    for name in ("x", "u", "d"):
        assert np.array_equal(getattr(kept, name), getattr(res, name)), name


def test_one_run_equals_the_library(tmp_path: Path, capsys) -> None:
    """`ditsmc run --out` keeps the run ditsmc.simulate gives with the same seed, bit for bit;
    its metrics agree with ditsmc.evaluate (another summation order) to 1e-13 relative."""
    text = SWEEP.split("[sweep]")[0].replace("[run]", "[plant]\npayload = 1.5\n[run]")
    path = write(tmp_path, text)
    assert main(["run", str(path), "--out", str(tmp_path / "one")]) == 0
    assert "ok; MSE" in capsys.readouterr().out
    rec = next(iter(Store.read(tmp_path / "one").records().values()))
    assert rec["seed"] == run_seed(7, 0, rec["run_key"], "replica")
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01))
    res = ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=3.0, seed=rec["seed"],
                          plant=ditsmc.TwoLinkArm().with_payload(1.5),
                          disturbance=ditsmc.Disturbance(torque_noise_std=0.039))
    kept = ditsmc.SimulationResult.load(tmp_path / "one" / rec["trajectory"])
    for name in ("x", "u", "d", "xr"):
        assert np.array_equal(getattr(kept, name), getattr(res, name)), name
    m = ditsmc.evaluate(res, transient=1.0)
    np.testing.assert_allclose([rec["metrics"]["mse"], rec["metrics"]["iafv"]], [m.mse, m.iafv], rtol=1e-13)
    np.testing.assert_allclose([rec["metrics"]["max_abs_e1"], rec["metrics"]["max_abs_e2"]], m.max_abs_error, rtol=1e-15)
    np.testing.assert_allclose([rec["metrics"]["rms_e1"], rec["metrics"]["rms_e2"]], m.rms_error, rtol=1e-13)


def test_seed_derivation_by_hand() -> None:
    words = np.random.SeedSequence(7, spawn_key=(2,)).generate_state(4, dtype=np.uint32)
    expected = int(words[0]) + (int(words[1]) << 32) + (int(words[2]) << 64) + (int(words[3]) << 96)
    assert run_seed(7, 2, "0123456789abcdef", "replica") == expected
    spawn = (0x01234567, 0x89ABCDEF)
    words = np.random.SeedSequence(7, spawn_key=spawn).generate_state(4, dtype=np.uint32)
    assert run_seed(7, 2, "0123456789abcdef", "run") == sum(int(w) << (32 * i) for i, w in enumerate(words))


@pytest.mark.parametrize("scope", ["replica", "run"])
def test_seed_scope(tmp_path: Path, scope: str) -> None:
    """replica: replica r meets the same torque noise at every grid point; run: each run its own."""
    text = SWEEP.replace("seeds = 3", f'seeds = 2\nseed_scope = "{scope}"').replace(
        ', "disturbance.torque_noise_std" = [0.02, 0.05]', "").replace("seed = 7", "seed = 7\nkeep_trajectories = true")
    sweep(write(tmp_path, text), tmp_path / "s")
    recs = Store.read(tmp_path / "s").records().values()
    d = {(r["point"]["controller.lambda1"], r["replica"]): ditsmc.SimulationResult.load(tmp_path / "s" / r["trajectory"]).d
         for r in recs}
    assert not np.array_equal(d[0.95, 0], d[0.95, 1])
    assert np.array_equal(d[0.95, 0], d[0.975, 0]) == (scope == "replica")
    assert np.array_equal(d[0.95, 1], d[0.975, 1]) == (scope == "replica")


def test_same_bits_for_any_block_size_worker_count_and_order(tmp_path: Path, reference_store) -> None:
    path, ref = reference_store
    sweep(path, tmp_path / "serial", workers=1, block_size=1)
    assert_same_store(tmp_path / "serial", ref)
    exp, builder = load(path)
    plan = make_plan(exp)[::-1]  # reversed queue, blocks of 5
    got = {}
    for block in make_blocks(builder, plan, block_size=5, executor="local", workers=2):
        for rec in execute_block(block, 2).records:
            got[rec["run_key"]] = rec
    stored = Store.read(ref).records()
    assert {k: json.dumps(v, sort_keys=True) for k, v in got.items()} == {
        k: json.dumps(v, sort_keys=True) for k, v in stored.items()}


# --------------------------------------------------------------------------- resume
def test_resume_after_a_torn_last_line(tmp_path: Path, reference_store) -> None:
    path, ref = reference_store
    out = tmp_path / "s"
    sweep(path, out)
    lines = (out / "runs.jsonl").read_bytes().split(b"\n")
    (out / "runs.jsonl").write_bytes(b"\n".join(lines[:5]) + b"\n" + lines[5][:40])  # 5 runs, a torn 6th
    (out / "metrics.csv").unlink()
    assert len(Store.read(out).records()) == 5
    summary = sweep(path, out)
    assert (summary.already, summary.ran) == (5, 7)
    assert_same_store(out, ref)


def test_duplicate_deliveries_are_recorded_once(tmp_path: Path, reference_store, monkeypatch) -> None:
    """Dask delivers at least once: a block that comes back twice is recorded once."""
    import ditsmc.experiments.sweep as sw

    real = sw.run_local

    def twice(blocks, *, workers, on_done):
        real(blocks, workers=workers, on_done=lambda done: (on_done(done), on_done(done)))

    monkeypatch.setattr(sw, "run_local", twice)
    path, ref = reference_store
    summary = sweep(path, tmp_path / "s", block_size=4)
    assert (summary.ran, summary.duplicates) == (12, 12)
    assert_same_store(tmp_path / "s", ref)


KILLER = textwrap.dedent("""
    import os, signal, sys, time
    import ditsmc.experiments.store as st
    import ditsmc.results as results
    from ditsmc.cli import main
    mode, k = sys.argv[1], int(sys.argv[2])
    calls = [0]
    real_append, real_write, real_save = st.Store.append, os.write, results.SimulationResult.save
    def die():
        os.kill(os.getpid(), signal.SIGKILL)
    def append(self, records):
        calls[0] += 1
        if mode == "before_append" and calls[0] == k:
            die()
        if mode == "torn" and calls[0] == k:
            def half(fd, data):
                real_write(fd, bytes(data)[: len(data) // 2 + 3])
                die()
            os.write = half
        n = real_append(self, records)
        if mode == "slow":
            time.sleep(0.3)
        return n
    def save(self, path):
        calls[0] += 1
        if mode == "in_save" and calls[0] == k:
            tmp = path.parent / ("." + path.name + ".x.tmp")
            tmp.write_bytes(b"PK partial")
            die()
        return real_save(self, path)
    st.Store.append = append
    results.SimulationResult.save = save
    sys.exit(main(sys.argv[3:]))
""")


def _killed_sweep(tmp_path: Path, path: Path, out: Path, mode: str, k: int) -> subprocess.Popen:
    script = tmp_path / "killer.py"
    script.write_text(KILLER)
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen([sys.executable, str(script), mode, str(k), "sweep", str(path), "--out", str(out),
                             "--quiet", "--block-size", "3"], env=env, stderr=subprocess.PIPE)


@pytest.mark.parametrize(("mode", "k", "stored"), [("before_append", 1, 0), ("torn", 1, 1), ("torn", 3, 7),
                                                   ("before_append", 4, 9)])
def test_resume_after_kill_9_inside_the_sweep(tmp_path: Path, reference_store, mode: str, k: int, stored: int) -> None:
    """SIGKILL at chosen points (before any run is stored, in the middle of an append, after some
    blocks): the rerun runs only what is missing and the store equals the uninterrupted one."""
    path, ref = reference_store
    out = tmp_path / "s"
    proc = _killed_sweep(tmp_path, path, out, mode, k)
    proc.wait(timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    assert (out / "manifest.json").exists() and not (out / "metrics.csv").exists()
    assert len(Store.read(out).records()) == stored
    if mode == "torn":
        assert not (out / "runs.jsonl").read_bytes().endswith(b"\n")
    summary = sweep(path, out)
    assert (summary.already, summary.ran) == (stored, 12 - stored)
    assert_same_store(out, ref)


def test_resume_after_kill_9_from_outside(tmp_path: Path, reference_store) -> None:
    """The test kills the sweep's process by its PID while it runs (blocks slowed to 0.3 s so
    that the kill lands mid-way), then reruns the command."""
    path, ref = reference_store
    out = tmp_path / "s"
    proc = _killed_sweep(tmp_path, path, out, "slow", 0)
    runs = out / "runs.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not runs.exists() or runs.read_bytes().count(b"\n") < 3):
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    stored = len(Store.read(out).records())
    assert 3 <= stored < 12
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    assert_same_store(out, ref)


def test_resume_after_kill_9_while_saving_a_trajectory(tmp_path: Path) -> None:
    text = SWEEP.replace("seed = 7", "seed = 7\nkeep_trajectories = true").replace("seeds = 3", "seeds = 1")
    path = write(tmp_path, text)
    sweep(path, tmp_path / "ref")
    out = tmp_path / "s"
    proc = _killed_sweep(tmp_path, path, out, "in_save", 2)
    proc.wait(timeout=120)
    assert proc.returncode == -signal.SIGKILL
    assert len(Store.read(out).records()) == 0 and list((out / "runs").glob(".*.tmp"))
    sweep(path, out)
    assert_same_store(out, tmp_path / "ref")
    assert not list((out / "runs").glob(".*.tmp"))  # the killed run's temporary file is gone
    for rec in Store.read(out).records().values():
        a = ditsmc.SimulationResult.load(out / rec["trajectory"])
        b = ditsmc.SimulationResult.load(tmp_path / "ref" / rec["trajectory"])
        assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)


# --------------------------------------------------------------------------- the store
def test_a_store_from_another_file_is_refused_naming_the_keys(tmp_path: Path, reference_store, capsys) -> None:
    path, ref = reference_store
    out = tmp_path / "s"
    sweep(path, out, block_size=4)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    other = write(tmp_path, SWEEP.replace("[0.95, 0.975]", "[0.95, 0.97]").replace("0.039", "0.04"), "other.toml")
    assert main(["sweep", str(other), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "was made from a different experiment" in err
    assert "keys that differ: disturbance.torque_noise_std, sweep.grid.controller.lambda1." in err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    # comments and spacing do not make another experiment
    same = write(tmp_path, "# a comment\n" + SWEEP.replace(" = ", "  =  "), "same.toml")
    assert sweep(same, out).ran == 0


def test_a_directory_that_is_not_a_store_is_refused(tmp_path: Path, reference_store, capsys) -> None:
    path, _ = reference_store
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "notes.txt").write_text("mine")
    assert main(["sweep", str(path), "--out", str(tmp_path / "d")]) == 2
    assert "is not a ditsmc store" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == ["notes.txt"]
    with pytest.raises(StoreError, match="not a ditsmc store"):
        Store.read(tmp_path / "d")


def test_an_output_path_that_cannot_be_a_store_is_refused_by_name(tmp_path: Path, reference_store, capsys) -> None:
    """A store under a file (NotADirectoryError: exit 1 from run, 70 from summarize, plot --out
    onto a file FileExistsError: 70) and an empty --out (run: not saved; sweep: the current
    directory): exit 2, one line, nothing written."""
    path, ref = reference_store
    single = write(tmp_path, SWEEP.split("[sweep]")[0], "single.toml")
    afile = tmp_path / "afile"
    afile.write_text("mine")
    cases = [(["sweep", str(path), "--out", str(afile / "s")], f"{afile / 's'}: is under {afile}, which is not a directory"),
             (["run", str(single), "--out", str(afile / "s")], f"{afile / 's'}: is under {afile}, which is not a directory"),
             (["sweep", str(path), "--out", ""], "--out must name a store directory, got ''"),
             (["run", str(single), "--out", " "], "--out must name a store directory, got ' '"),
             (["summarize", str(afile)], f"{afile}: not a ditsmc store (a file, not a directory)"),
             (["plot", str(ref), "--out", str(afile)], f"--out {afile}: exists and is not a directory"),
             (["plot", str(ref), "--out", str(afile / "p")], f"--out {afile / 'p'}: is under {afile}, which is not a directory")]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, (argv, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "single.toml"]  # nothing written
    assert afile.read_text() == "mine"


def test_manifest_and_csv_columns(reference_store) -> None:
    path, ref = reference_store
    man = json.loads((ref / "manifest.json").read_text())
    assert man["file"]["text"] == path.read_text()
    assert man["runs_planned"] == 12 and man["swept_keys"] == ["controller.lambda1", "disturbance.torque_noise_std"]
    assert man["resolved"]["controller"]["lambda2"] == 1.135
    for key in ("ditsmc", "git", "python", "numpy", "numba", "scipy"):
        assert man["versions"][key]
    assert man["machine"]["cpus"] >= 1 and man["started"]
    header = (ref / "metrics.csv").read_text().splitlines()[0].split(",")
    assert header == ["run_key", "controller.lambda1", "disturbance.torque_noise_std", "replica", "seed", "status",
                      "mse", "iafv", "max_abs_e1", "rms_e1", "max_abs_e2", "rms_e2", "diverged_at", "cause"]


def test_a_diverged_run_is_recorded_with_its_step_and_cause(tmp_path: Path, capsys) -> None:
    """The printed ("literal") scheme's undamped (-1)^k velocity mode passes the state bound."""
    text = SWEEP.split("[sweep]")[0].replace("transient = 1.0", "transient = 1.0\nstate_bound = 100.0")
    text += '[sweep]\ngrid = { "controller.formulation" = ["corrected", "literal"] }\n'
    out = tmp_path / "s"
    summary = sweep(write(tmp_path, text), out)
    assert summary.diverged == 1
    recs = {r["point"]["controller.formulation"]: r for r in Store.read(out).records().values()}
    bad = recs["literal"]
    assert bad["status"] == "diverged" and 0 < bad["diverged_at"] < 50 and "passed the state bound 100" in bad["cause"]
    assert bad["metrics"]["max_abs_e1"] is None and bad["metrics"]["mse"] > 0  # no sample after the transient
    assert recs["corrected"]["status"] == "ok"
    assert main(["summarize", str(out), "--json"]) == 0
    groups = json.loads(capsys.readouterr().out)["groups"]
    assert [(g["ok"], g["diverged"]) for g in groups] == [(1, 0), (0, 1)]


# --------------------------------------------------------------------------- references
def test_sinusoid_and_csv_references(tmp_path: Path) -> None:
    ref = SinusoidReference(amplitude=(0.5, 0.2), omega=(0.3, 0.7), offset=(0.1, 1.0), phase=(0.0, 0.4))
    t = np.linspace(0, 10, 101)
    q, qd = ref(t)
    np.testing.assert_array_equal(q[:, 1], 1.0 + 0.2 * np.sin(0.7 * t + 0.4))
    h = 1e-6  # qd against a central difference of q: truncation ~h^2, rounding ~1e-16/h
    qp, _ = ref(t + h)
    qm, _ = ref(t - h)
    np.testing.assert_allclose(qd, (qp - qm) / (2 * h), atol=1e-9)
    # a CSV reference is the SampledReference of its columns
    tt = np.linspace(0, 4, 41)
    cols = np.column_stack([tt, np.sin(tt), np.cos(tt)])
    np.savetxt(tmp_path / "ref.csv", cols, delimiter=",", header="t,q1,q2", comments="")
    text = SWEEP.split("[sweep]")[0].replace("[run]", '[reference]\nkind = "csv"\npath = "ref.csv"\n[run]')
    text = text.replace("seed = 7", "seed = 7\nkeep_trajectories = true")
    sweep(write(tmp_path, text), tmp_path / "s")
    rec = next(iter(Store.read(tmp_path / "s").records().values()))
    kept = ditsmc.SimulationResult.load(tmp_path / "s" / rec["trajectory"])
    oracle = ditsmc.SampledReference(t=tt, q=cols[:, 1:])
    q_o, qd_o = oracle(kept.t)
    np.testing.assert_array_equal(kept.xr, np.hstack([q_o, qd_o]))
    man = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert len(man["resolved"]["reference"]["sha256"]) == 64  # the data file's hash is part of the experiment


# --------------------------------------------------------------------------- summary and plots
def test_a_point_whose_runs_all_diverged_is_said_so_in_the_table(tmp_path: Path, capsys) -> None:
    """Every run of the literal formulation diverges: the table says "no ok run" per metric where
    it printed "nan" (the JSON keeps null, with ok = 0 beside it)."""
    text = SWEEP.replace('law = "ADITSMC"', 'law = "ADITSMC"\nformulation = "literal"').replace(
        'grid = { "controller.lambda1" = [0.95, 0.975], "disturbance.torque_noise_std" = [0.02, 0.05] }\n', "")
    text = text.replace("seeds = 3", "seeds = 2")
    assert main(["sweep", str(write(tmp_path, text)), "--out", str(tmp_path / "s"), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["summarize", str(tmp_path / "s")]) == 0
    row = capsys.readouterr().out.splitlines()[-1].split()
    assert row[:2] == ["2", "2"] and "nan" not in row and " ".join(row[2:]) == " ".join(["no ok run"] * 6), row


def test_summary_against_scipy(reference_store, capsys) -> None:
    from scipy import stats

    _, ref = reference_store
    groups = summarize(Store.read(ref))
    assert len(groups) == 4 and [g.runs for g in groups] == [3, 3, 3, 3]
    recs = Store.read(ref).records().values()
    for g in groups:
        v = np.array([r["metrics"]["iafv"] for r in recs if r["point"] == g.point])
        lo, hi = stats.t.interval(0.95, len(v) - 1, loc=v.mean(), scale=stats.sem(v))
        s = g.metrics["iafv"]
        np.testing.assert_allclose([s.mean, s.std, *s.ci95], [v.mean(), v.std(ddof=1), lo, hi], rtol=1e-12)
    assert main(["summarize", str(ref)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].endswith("12 of 12 runs; mean ± 95 % CI half-width (Student t) and (std) over seeds")


def test_plots_and_lazy_matplotlib(tmp_path: Path, reference_store) -> None:
    _, ref = reference_store
    assert main(["plot", str(ref), "--out", str(tmp_path / "p2")]) == 0
    names = sorted(p.name for p in (tmp_path / "p2").iterdir())
    assert names == ["iafv_heatmap.png", "iafv_lines.png", "mse_heatmap.png", "mse_lines.png"]
    one = write(tmp_path, SWEEP.replace(', "disturbance.torque_noise_std" = [0.02, 0.05]', ""), "one.toml")
    sweep(one, tmp_path / "one")
    assert main(["plot", str(tmp_path / "one")]) == 0
    assert sorted(p.name for p in (tmp_path / "one" / "plots").iterdir()) == ["iafv_box.png", "mse_box.png"]
    for p in (tmp_path / "one" / "plots").iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code = ("import sys; from ditsmc.experiments import load, run_sweep; "
            f"e, b = load({str(one)!r}); run_sweep(e, b, {str(tmp_path / 'lazy')!r}); "
            "import ditsmc.experiments.summary; print('matplotlib' in sys.modules)")
    env = {**os.environ, "PYTHONPATH": SRC}
    assert subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True).stdout.strip() == "False"


def test_progress_on_stderr_summary_line_and_quiet(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, SWEEP)
    assert main(["sweep", str(path), "--out", str(tmp_path / "s"), "--block-size", "4"]) == 0
    out, err = capsys.readouterr()
    assert out == f"{tmp_path / 's'}: 12 runs -- 12 ran now, 0 already stored; 12 ok, 0 diverged; " + out.split("; ")[-1]
    assert out.count("\n") == 1 and out.endswith(" s\n")
    assert "sweep: 100%" in err and "12/12" in err and "failures=0" in err and "run/s" in err
    assert main(["sweep", str(path), "--out", str(tmp_path / "s"), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")
