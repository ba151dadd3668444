"""Sensors, disturbance estimators and the baseline laws through an experiment file: every stored
run is the run ditsmc.simulate gives for the same settings and seed, bit for bit, and a run's
bits do not depend on the runs it shares a block with (a sweep mixing runs the batch engine takes
-- with or without a sensor -- with runs it does not)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import ditsmc
from ditsmc.cli import main
from ditsmc.experiments import Store, StoreError, load, make_plan, run_sweep
from ditsmc.experiments.execute import execute_block
from ditsmc.experiments.sweep import make_blocks

BASE = """\
[arm]
name = "paper"
[controller]
law = "ADITSMC"
{controller}
[disturbance]
torque_noise_std = 0.039
{sections}
[run]
duration = 1.0
transient = 0.2
seed = 5
keep_trajectories = true
"""
ARM = ditsmc.TwoLinkArm()
MODEL = ditsmc.discretize(ARM, 0.01)
DIST = ditsmc.Disturbance(torque_noise_std=0.039)


def _write(folder: Path, text: str) -> Path:
    path = folder / "exp.toml"
    path.write_text(text)
    return path


def _check_run(store: Path, rec: dict, controller, sensor, *, batched: bool) -> None:
    """The stored run against ditsmc.simulate of the same controller, sensor and seed: the
    trajectory bit for bit; the scores bit for bit those of ditsmc.evaluate (a run off the batch
    engine) or of simulate_batch alone (a batched one), which agree with evaluate to 1e-13
    relative (the kernel sums in another order)."""
    res = ditsmc.simulate(controller, ditsmc.PaperReference(), duration=1.0, seed=rec["seed"], disturbance=DIST,
                          sensor=sensor)
    kept = ditsmc.SimulationResult.load(store / rec["trajectory"])
    for name in ("x", "u", "d", "xr"):
        assert np.array_equal(getattr(kept, name), getattr(res, name)), name
    if sensor is not None:
        assert np.array_equal(kept.internals["measured"], res.internals["measured"])
    m = ditsmc.evaluate(res, transient=0.2)
    got = [rec["metrics"][k] for k in ("mse", "iafv", "max_abs_e1", "max_abs_e2", "rms_e1", "rms_e2")]
    want = [m.mse, m.iafv, *m.max_abs_error, *m.rms_error]
    if batched:
        one = ditsmc.simulate_batch([ditsmc.Scenario(controller, disturbance=DIST, seed=rec["seed"], sensor=sensor)],
                                    ditsmc.PaperReference(), duration=1.0, transient=0.2)
        assert got == [one.mse[0], one.iafv[0], *one.max_abs_error[0], *one.rms_error[0]]
        np.testing.assert_allclose(got, want, rtol=1e-13)
    else:
        assert got == want


def test_a_sweep_over_estimators_and_sensor_noise_is_simulate(tmp_path: Path) -> None:
    text = BASE.format(controller="", sections="[sensor]\nvelocity = \"measured\"\n") + (
        '[sweep]\ngrid = { "controller.estimator" = ["tde", "eso", "momentum"], '
        '"sensor.angle_noise_std" = [0.0, 1e-4] }\nseeds = 2\n')
    path = _write(tmp_path, text)
    exp, builder = load(path)
    assert run_sweep(exp, builder, tmp_path / "s").ran == 12
    recs = Store.read(tmp_path / "s").records()
    assert {(r["point"]["controller.estimator"], r["point"]["sensor.angle_noise_std"]) for r in recs.values()} == {
        (e, a) for e in ("tde", "eso", "momentum") for a in (0.0, 1e-4)}
    for rec in recs.values():
        est, noise = rec["point"]["controller.estimator"], rec["point"]["sensor.angle_noise_std"]
        sensor = ditsmc.Sensor(angle_noise_std=noise) if noise else None
        _check_run(tmp_path / "s", rec, ditsmc.ADITSMC(MODEL, estimator=est), sensor,
                   batched=est == "tde")  # the batch engine models the sensor
    # the angle noise reaches the controller: the tde runs with noise differ from those without
    by = {(r["point"]["controller.estimator"], r["point"]["sensor.angle_noise_std"], r["replica"]): r["metrics"]["iafv"]
          for r in recs.values()}
    assert by["tde", 1e-4, 0] > 2 * by["tde", 0.0, 0]

    # the same records whatever the blocks: runs of every kind in one block, one by one, reversed
    for size in (12, 1):
        got = {}
        for block in make_blocks(builder, make_plan(exp)[::-1], block_size=size, executor="local", workers=2):
            got.update({r["run_key"]: json.dumps(r, sort_keys=True) for r in execute_block(block, 2).records})
        assert got == {k: json.dumps(v, sort_keys=True) for k, v in recs.items()}


def test_an_encoder_with_a_differenced_filtered_velocity(tmp_path: Path, capsys) -> None:
    text = BASE.format(controller='estimator = "filtered-tde"\nestimator_bandwidth = 50.0',
                       sections='[sensor]\ncounts_per_rev = 65536\nvelocity = "difference"\n'
                                "velocity_filter_bandwidth = 200.0\nangle_noise_std = [1e-5, 2e-5]\n")
    path = _write(tmp_path, text)
    assert main(["run", str(path), "--out", str(tmp_path / "one")]) == 0
    assert "ok; MSE" in capsys.readouterr().out
    rec = next(iter(Store.read(tmp_path / "one").records().values()))
    sensor = ditsmc.Sensor(counts_per_rev=65536, velocity="difference", velocity_filter_bandwidth=200.0,
                           angle_noise_std=(1e-5, 2e-5))
    _check_run(tmp_path / "one", rec, ditsmc.ADITSMC(MODEL, estimator="filtered-tde", estimator_bandwidth=50.0),
               sensor, batched=False)
    manifest = json.loads((tmp_path / "one" / "manifest.json").read_text())
    assert manifest["resolved"]["sensor"] == {"angle_noise_std": [1e-5, 2e-5], "counts_per_rev": 65536,
                                              "velocity": "difference", "velocity_noise_std": 0.0,
                                              "velocity_filter_bandwidth": 200.0}
    assert manifest["resolved"]["controller"]["estimator"] == "filtered-tde"
    assert manifest["resolved"]["controller"]["estimator_bandwidth"] == 50.0


def test_the_baselines_beside_a_sliding_mode_law(tmp_path: Path) -> None:
    """A law grid with ADITSMC and computed torque (kp swept with it), and PID from a bandwidth."""
    text = BASE.format(controller="", sections="") + '[sweep]\ngrid = { "controller.law" = ["ADITSMC", "ComputedTorque"] }\n'
    exp, builder = load(_write(tmp_path, text))
    run_sweep(exp, builder, tmp_path / "s")
    for rec in Store.read(tmp_path / "s").records().values():
        law = rec["point"]["controller.law"]
        ctrl = ditsmc.ADITSMC(MODEL) if law == "ADITSMC" else ditsmc.ComputedTorque(MODEL)
        _check_run(tmp_path / "s", rec, ctrl, None, batched=law == "ADITSMC")

    text = BASE.format(controller="", sections="").replace('law = "ADITSMC"', 'law = "PID"\nbandwidth = 8.0\nsaturate = false')
    (tmp_path / "pid").mkdir()
    exp, builder = load(_write(tmp_path / "pid", text))
    run_sweep(exp, builder, tmp_path / "p")
    rec = next(iter(Store.read(tmp_path / "p").records().values()))
    _check_run(tmp_path / "p", rec, ditsmc.PID.from_bandwidth(MODEL, 8.0, saturate=False), None, batched=False)
    resolved = json.loads((tmp_path / "p" / "manifest.json").read_text())["resolved"]["controller"]
    pid = ditsmc.PID.from_bandwidth(MODEL, 8.0)
    assert resolved["law"] == "PID" and resolved["bandwidth"] == 8.0
    assert resolved["kp"] == pid.kp.tolist() and resolved["ki"] == pid.ki.tolist()


def test_a_store_written_before_the_sensor_section_resumes(tmp_path: Path) -> None:
    """Stores whose manifest has no [sensor] (the ideal sensor) are the same experiment."""
    text = BASE.format(controller="", sections="").replace("keep_trajectories = true", "") + "[sweep]\nseeds = 3\n"
    path = _write(tmp_path, text)
    exp, builder = load(path)
    first = run_sweep(exp, builder, tmp_path / "s")
    manifest = tmp_path / "s" / "manifest.json"
    data = json.loads(manifest.read_text())
    del data["resolved"]["sensor"]
    manifest.write_text(json.dumps(data))
    lines = (tmp_path / "s" / "runs.jsonl").read_text().splitlines(keepends=True)
    (tmp_path / "s" / "runs.jsonl").write_text(lines[0])  # as if interrupted after one run
    again = run_sweep(exp, builder, tmp_path / "s")
    assert (first.ran, again.already, again.ran) == (3, 1, 2)
    # with angle noise the experiment differs: refused, naming the key
    noisy = text.replace("[run]", "[sensor]\nangle_noise_std = 1e-4\n[run]")
    exp, builder = load(_write(tmp_path, noisy))
    with pytest.raises(StoreError, match="keys that differ: sensor.angle_noise_std"):
        run_sweep(exp, builder, tmp_path / "s")
