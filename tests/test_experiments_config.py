"""Experiment files: every malformed file is refused before anything runs -- exit 2, one line on
stderr naming the file, the dotted key and what was expected, no traceback, nothing written."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from ditsmc.cli import main
from ditsmc.experiments import ConfigError, load, parse_text, run_sweep
from ditsmc.experiments.config import law_keys, laws

GOOD = """\
[arm]
name = "paper"
[controller]
law = "ADITSMC"
[run]
duration = 2.0
transient = 0.5
"""


def _with(text: str, **sections: str) -> str:
    """GOOD with extra lines appended (TOML allows the sections in any order only once each)."""
    return text + "".join(sections.values())


# (file text, a fragment the one-line message must contain)
MALFORMED = [
    # TOML syntax: file, line and column
    ("[arm\nname = 'paper'\n", "exp.toml:1:5: TOML syntax error"),
    ("[arm]\nname = \n", "exp.toml:2:8: TOML syntax error"),
    ('[arm]\nname = "paper"\nname = "paper"\n', "exp.toml:3:"),
    ('[arm]\nname = "paper\n', "exp.toml:2:"),
    # unknown sections and keys: dotted path and the nearest valid key
    (GOOD + "[contoller]\nlaw = 'DSMC'\n", "unknown section contoller (did you mean controller?)"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nlamda1 = 0.9'), "unknown key controller.lamda1 (did you mean controller.lambda1?)"),
    (GOOD.replace("duration", "duraton"), "unknown key run.duraton (did you mean run.duration?)"),
    (GOOD + "[disturbance]\ntorque_noise = 0.1\n", "unknown key disturbance.torque_noise (did you mean disturbance.torque_noise_std?)"),
    (GOOD + "[plant]\npayloud = 1.0\n", "unknown key plant.payloud (did you mean plant.payload?)"),
    (GOOD + '[sweep]\ngrid = { "controller.lamda1" = [0.9] }\n', "unknown key sweep.grid.controller.lamda1 (did you mean controller.lambda1?)"),
    (GOOD + '[sweep]\ngrid = { "lambda1" = [0.9] }\n', "unknown key sweep.grid.lambda1"),
    (GOOD + "[sweep]\nseed = 3\n", "unknown key sweep.seed (did you mean sweep.seeds?)"),
    (GOOD.replace('law = "ADITSMC"', 'law = "DSMC"\nlambda1 = 0.9'), "unknown key controller.lambda1"),
    # the arm
    (GOOD.replace('[arm]\nname = "paper"\n', ""), "missing section [arm]"),
    (GOOD.replace('name = "paper"', 'name = "paper"\npath = "a.urdf"'), "exactly one of arm.name"),
    (GOOD.replace('name = "paper"', 'name = "no_such_arm"'), "arm.name = 'no_such_arm'"),
    (GOOD.replace('name = "paper"', "name = 3"), "arm.name must be a string, got 3"),
    ('arm = "paper"\n[controller]\nlaw = "DSMC"\n', "arm must be a table"),
    # the controller
    (GOOD.replace('law = "ADITSMC"\n', ""), "controller.law is required"),
    (GOOD.replace('"ADITSMC"', '"ADITSM"'), "controller.law must be one of 'ADITSMC', 'DITSMC', 'DSMC', 'ComputedTorque', 'PID'; got 'ADITSM' (did you mean 'ADITSMC'?)"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nlambda1 = "0.975"'), "controller.lambda1 must be a number or an array of numbers (one per joint), got a string '0.975'"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nlambda1 = -1'), "controller.lambda1 must be > 0, got -1.0"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nzeta = true'), "controller.zeta must be a number or an array of numbers (one per joint), got a boolean True"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nalpha = "2/3"'), "controller.alpha must be a ratio of odd integers"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nformulation = "litral"'), "controller.formulation must be one of"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nformulation = "literal"\nc = 5.0'), "controller.c applies only to formulation='corrected'"),
    # the reference
    (GOOD + '[reference]\nkind = "sine"\n', "reference.kind must be one of 'paper', 'complex', 'sinusoid', 'csv'; got 'sine' (did you mean 'sinusoid'?)"),
    (GOOD + '[reference]\nkind = "sinusoid"\nomega = 0.1\n', "reference.amplitude is required"),
    (GOOD + '[reference]\nkind = "sinusoid"\namplitude = [1, 2, 3]\nomega = 0.1\n', "reference.amplitude has 3 values; the arm has 2 joints"),
    (GOOD + '[reference]\nkind = "sinusoid"\namplitude = 1\nomega = -0.1\n', "reference.omega must be >= 0, got -0.1"),
    (GOOD + '[reference]\nkind = "paper"\na = 3.0\n', "unknown key reference.a"),
    (GOOD + '[reference]\nkind = "csv"\npath = "missing.csv"\n', "reference.path: no such file"),
    (GOOD + '[reference]\nkind = "csv"\npath = "three.csv"\n', "reference.path: "),
    (GOOD + '[reference]\nkind = "csv"\npath = "short.csv"\n', "reference: reference sampled on [0.0, 1.0] s is asked for t in [0.0, 2.0] s"),
    (GOOD + '[reference]\nkind = "csv"\npath = "text.csv"\n', "row 2 is not numbers"),
    # the disturbance
    (GOOD + "[disturbance]\ntorque_noise_std = -0.1\n", "disturbance.torque_noise_std must be >= 0, got -0.1"),
    (GOOD + "[disturbance]\ntorque_noise_std = [0.1, 0.1, 0.1]\n", "disturbance.torque_noise_std must be a scalar or have shape (2,)"),
    (GOOD + "[disturbance]\nload = 'heavy'\n", "disturbance.load must be a number or an array of numbers"),
    (GOOD + "[disturbance]\nload_time = inf\n", "disturbance.load_time must be finite, got inf"),
    # the run
    (GOOD.replace("duration = 2.0", "duration = 0"), "run.duration must be > 0, got 0.0"),
    (GOOD.replace("duration = 2.0", "duration = nan"), "run.duration must be finite, got nan"),
    (GOOD.replace("transient = 0.5", "transient = 5.0"), "run.transient (5 s) must be shorter than run.duration (2 s)"),
    (GOOD + "seed = -1\n", "run.seed must be an integer >= 0, got -1"),
    (GOOD + "seed = 1.5\n", "run.seed must be an integer, got 1.5"),
    (GOOD + "keep_trajectories = 'yes'\n", "run.keep_trajectories must be true or false, got a string 'yes'"),
    (GOOD + "x0 = [0.0, 1.0, 0.0]\n", "run.x0 has 3 values; the arm has 2 joints, so give 2 x 2 = 4"),
    # samples that cannot fit: NumPy's "Maximum allowed size exceeded" (1e300 s), a MemoryError (1e9 s, exit 70)
    (GOOD.replace("duration = 2.0", "duration = 1e300"),
     "run.duration = 1e+300 s (1e+302 samples of run.Ts = 0.01 s) needs about 7.2e+303 B of memory"),
    (GOOD + "substeps = 0\n", "run.substeps must be an integer >= 1, got 0"),
    (GOOD + "substeps = 1000000000\n", "run.substeps must be an integer <= 10,000, got 1,000,000,000: past that RK4"),
    (GOOD + "Ts = 0.001\nduration = 0.0005\n", "exp.toml:"),
    # the plant
    (GOOD + "[plant]\npayload = -1.0\n", "plant.payload must be >= 0, got -1.0"),
    (GOOD + "[plant]\npayload = 1e308\n",  # v q01 - q02^2 overflowed: an internal error (exit 70)
     "plant.payload = 1e+308 kg, plant.payload_distance = 0.875 m: mass=1e+308 kg at distance=0.875 m overflows"),
    (GOOD.replace('name = "paper"', 'path = "folder.urdf"'), "folder.urdf is a directory, not a file"),  # not "no such file"
    (GOOD + '[reference]\nkind = "csv"\npath = "folder.urdf"\n', "folder.urdf is a directory, not a file"),
    (GOOD + '[plant]\nkind = "mujoco"\n', 'plant.path is required with plant.kind = "mujoco"'),
    (GOOD + '[plant]\nkind = "mujoco"\npath = "missing.xml"\n', "plant"),
    (GOOD + '[plant]\npath = "arm.xml"\n', 'plant.path applies only to plant.kind = "mujoco"'),
    (GOOD + "[plant]\ntimestep = 0.001\n", "plant.timestep applies only to plant.kind = \"mujoco\""),
    (GOOD + "substeps = 4\n[plant]\nkind = \"mujoco\"\npath = \"a.xml\"\n", "run.substeps does not apply to plant.kind = \"mujoco\""),
    # the sweep
    (GOOD + "[sweep]\nseeds = 0\n", "sweep.seeds must be an integer >= 1, got 0"),
    # a plan that cannot fit: refused by its estimate before planning (it stalled there)
    (GOOD + "[sweep]\nseeds = 1000000000000\n", ("sweep.seeds = 1,000,000,000,000 x 1 grid point(s) = "
                                                 "1,000,000,000,000 runs: their plan alone needs about 512 TB of memory")),
    (GOOD + '[sweep]\nseed_scope = "global"\n', "sweep.seed_scope must be one of 'replica', 'run'"),
    (GOOD + '[sweep]\ngrid = [1, 2]\n', "sweep.grid must be a table of dotted keys to arrays"),
    (GOOD + '[sweep]\ngrid = { "controller.lambda1" = 0.9 }\n', "sweep.grid.controller.lambda1 must be a non-empty array of values, got 0.9"),
    (GOOD + '[sweep]\ngrid = { "controller.lambda1" = [] }\n', "sweep.grid.controller.lambda1 must be a non-empty array"),
    (GOOD + '[sweep]\ngrid = { "controller.lambda1" = [0.9, 0.9] }\n', "sweep.grid.controller.lambda1[1] repeats 0.9"),
    (GOOD + '[sweep]\ngrid = { "controller.lambda1" = [1, 1.0] }\n', "sweep.grid.controller.lambda1[1] repeats 1.0"),
    (GOOD + '[sweep]\ngrid = { "controller.c" = [[20, 5], [20.0, 5.0]] }\n', "sweep.grid.controller.c[1] repeats [20.0, 5.0]"),
    (GOOD + '[sweep]\ngrid = { "controller.lambda1" = [0.9, -1.0] }\n', "sweep point controller.lambda1 = -1.0: controller.lambda1 must be > 0, got -1.0"),
    (GOOD + '[sweep]\ngrid = { "run.seed" = [1, 2] }\n', "sweep.grid.run.seed: run.seed cannot be swept"),
    (GOOD + '[sweep]\ngrid = { "controller.alpha" = ["17/19", "1/2"] }\n', "sweep point controller.alpha = '1/2': controller.alpha must be a ratio of odd integers"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nzeta = 50.0') + '[sweep]\ngrid = { "controller.law" = ["ADITSMC", "DSMC"] }\n',
     "sweep.grid.controller.law[1]: unknown key controller.zeta"),
    # the sensor
    (GOOD + "[sensors]\nangle_noise_std = 1e-4\n", "unknown section sensors (did you mean sensor?)"),
    (GOOD + "[sensor]\nangle_noise = 1e-4\n", "unknown key sensor.angle_noise (did you mean sensor.angle_noise_std?)"),
    (GOOD + "[sensor]\nangle_noise_std = -1e-4\n", "sensor.angle_noise_std must be >= 0, got -0.0001"),
    (GOOD + "[sensor]\nangle_noise_std = [1e-4, 1e-4, 1e-4]\n", "sensor.angle_noise_std must be a scalar or have shape (2,)"),
    (GOOD + '[sensor]\nvelocity = "differenced"\n', "sensor.velocity must be one of 'measured', 'difference'; got 'differenced' (did you mean 'difference'?)"),
    (GOOD + "[sensor]\ncounts_per_rev = 0\n", "sensor.counts_per_rev must be an integer >= 1, got 0"),
    (GOOD + "[sensor]\ncounts_per_rev = 4096.0\n", "sensor.counts_per_rev must be an integer, got 4096.0"),
    (GOOD + "[sensor]\nvelocity_filter_bandwidth = 100.0\n", 'sensor.velocity_filter_bandwidth applies only to sensor.velocity = "difference"'),
    (GOOD + '[sensor]\nvelocity = "difference"\nvelocity_filter_bandwidth = 0.0\n', "sensor.velocity_filter_bandwidth must be > 0, got 0.0"),
    (GOOD + '[sensor]\nvelocity = "difference"\nvelocity_noise_std = 0.1\n', 'sensor.velocity_noise_std does not apply with sensor.velocity = "difference"'),
    (GOOD + '[disturbance]\nvelocity_noise_std = 0.1\n[sensor]\nvelocity = "difference"\n', 'disturbance.velocity_noise_std does not apply with sensor.velocity = "difference"'),
    (GOOD + "[sensor]\nvelocity = true\n", "sensor.velocity must be a string, got a boolean True"),
    (GOOD + '[sweep]\ngrid = { "sensor.angle_nois_std" = [0.0] }\n', "unknown key sweep.grid.sensor.angle_nois_std (did you mean sensor.angle_noise_std?)"),
    (GOOD + '[sweep]\ngrid = { "sensor.angle_noise_std" = [0.0, -1e-4] }\n', "sweep.grid.sensor.angle_noise_std[1]: sensor.angle_noise_std must be >= 0"),
    (GOOD + '[sweep]\ngrid = { "sensor.counts_per_rev" = [4096, 0] }\n', "sweep.grid.sensor.counts_per_rev[1]: sensor.counts_per_rev must be an integer >= 1, got 0"),
    # the estimator
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nestimator = "esso"'), "controller.estimator must be one of 'tde', 'filtered-tde', 'momentum', 'eso', 'none'; got 'esso' (did you mean 'eso'?)"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nestimator = 3'), "controller.estimator must be a string, got 3"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nestimator_bandwith = 30.0'), "unknown key controller.estimator_bandwith (did you mean controller.estimator_bandwidth?)"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nestimator_bandwidth = 30.0'), "controller.estimator_bandwidth applies only to controller.estimator = 'filtered-tde', 'momentum', 'eso'; 'tde' has no bandwidth"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nestimator = "eso"\nestimator_bandwidth = -1'), "controller.estimator_bandwidth must be > 0, got -1.0"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nestimator = "eso"\nestimator_bandwidth = [30.0, 30.0]'), "controller.estimator_bandwidth must be a number, got an array"),
    (GOOD + '[sweep]\ngrid = { "controller.estimator" = ["tde", "ESO"] }\n', "sweep.grid.controller.estimator[1]: controller.estimator must be one of"),
    (GOOD.replace('law = "ADITSMC"', 'law = "ADITSMC"\nestimator = "eso"\nestimator_bandwidth = 30.0') + '[sweep]\ngrid = { "controller.estimator" = ["momentum", "tde"] }\n',
     "sweep.grid.controller.estimator[1]: controller.estimator_bandwidth applies only to"),
    # the baselines
    (GOOD.replace('"ADITSMC"', '"PID"'), "controller.kp is required by PID (or controller.bandwidth, rad/s, for all three gains)"),
    (GOOD.replace('"ADITSMC"', '"PID"\nkp = 100.0'), "controller.kd is required by PID"),
    (GOOD.replace('"ADITSMC"', '"PID"\nbandwidth = 10.0\nki = 1.0'), "controller.ki and controller.bandwidth exclude each other"),
    (GOOD.replace('"ADITSMC"', '"PID"\nbandwidth = 0'), "controller.bandwidth must be > 0, got 0.0"),
    # w**3 overflows (1e200) or underflows (1e-300) to gains that are not finite positive numbers
    (GOOD.replace('"ADITSMC"', '"PID"\nbandwidth = 1e200'), "controller.bandwidth = 1e+200 rad/s gives PID gains that are not finite"),
    (GOOD.replace('"ADITSMC"', '"PID"\nbandwidth = 1e-300'), "controller.bandwidth = 1e-300 rad/s gives PID gains that are not finite"),
    (GOOD.replace('"ADITSMC"', '"PID"\nkp = 100.0\nkd = -1.0'), "controller.kd must be > 0, got -1.0"),
    (GOOD.replace('"ADITSMC"', '"ComputedTorque"\nlambda1 = 0.9'), "unknown key controller.lambda1"),
    (GOOD.replace('"ADITSMC"', '"ComputedTorque"\nestimator = "eso"'), "unknown key controller.estimator"),
    (GOOD.replace('"ADITSMC"', '"ComputedTorque"\nkp = 0.0'), "controller.kp must be"),
    (GOOD.replace('"ADITSMC"', '"Computed"'), "got 'Computed' (did you mean 'ComputedTorque'?)"),
    (GOOD.replace('"ADITSMC"', '"PID"\nbandwidth = 10.0') + '[sweep]\ngrid = { "controller.law" = ["PID", "ComputedTorque"] }\n',
     "sweep.grid.controller.law[1]: unknown key controller.bandwidth"),
    # angles beyond +-1e5 rad (accepted before: sin of an angle whose ulp is ~1e284 rad), and an
    # initial state outside the state bound (it ran and stopped at its first step)
    (GOOD + '[reference]\nkind = "sinusoid"\namplitude = 0.5\nomega = 0.3\noffset = [0.1, 1e300]\n',
     "reference.offset[1] = 1e+300 rad is beyond +-100000 rad, where sin and cos of the angles lose accuracy"),
    (GOOD + '[reference]\nkind = "sinusoid"\namplitude = 0.5\nomega = 0.3\nphase = -1e6\n',
     "reference.phase = -1e+06 rad is beyond +-100000 rad"),
    (GOOD + '[reference]\nkind = "complex"\na = 2e5\n', "reference.a = 200000 rad is beyond +-100000 rad"),
    (GOOD + '[reference]\nkind = "sinusoid"\namplitude = 0.5\nomega = 1e6\n',
     "reference: reference qd1 = 500000 rad/s at t = 0 s (sample 0) is beyond +-100000 rad/s"),
    (GOOD.replace("transient = 0.5", "transient = 0.5\nx0 = [0, 0, 0, 1e300]"),
     "run.x0 has qd2 = 1e+300 rad/s, outside run.state_bound 1000 (the run would stop as diverged at its first step)"),
    (GOOD.replace("transient = 0.5", "transient = 0.5\nx0 = [0, 0, 0, " + "9" * 400 + "]"),
     "run.x0[3] must be finite, got an integer of 400 digits"),
    # a duration that is not a whole number of samples (it was rounded without a word)
    (GOOD.replace("duration = 2.0", "duration = 2.005"),
     "run.duration = 2.005 s is 200.5 samples of run.Ts = 0.01 s, not a whole number; give 2 s (200 samples) or 2.01 s (201 samples)"),
    (GOOD.replace("duration = 2.0", "duration = 2.0\nTs = 0.003"), "run.duration = 2 s is 666.666666667 samples of run.Ts = 0.003 s"),
    (GOOD + '[sweep]\ngrid = { "run.duration" = [2.0, 2.015] }\n', "run.duration = 2.015 s is 201.5 samples"),
    (GOOD + '[sweep]\ngrid = { "run.Ts" = [0.01, 0.03] }\n', "run.duration = 2 s is 66.6666666667 samples of run.Ts = 0.03 s"),
    (GOOD.replace("duration = 2.0", "duration = 0.004").replace("transient = 0.5", "transient = 0.0"),
     "run.duration=0.004 s is shorter than one sample (run.Ts=0.01 s)"),
    # found by fuzzing the loader: "internal error: OverflowError: cannot convert float infinity to integer"
    (GOOD.replace("duration = 2.0", "duration = 1e308"), "run.duration = 1e+308 s (10^309 samples of run.Ts = 0.01 s) needs about"),
]


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "three.csv").write_text("t,q1,q2,q3\n0,0,0,0\n100,1,1,1\n")  # 3 joints for a 2-joint arm
    (tmp_path / "short.csv").write_text("0,0,1\n1,0.1,1\n")
    (tmp_path / "text.csv").write_text("t,q1,q2\n0,0,1\n1,zero,1\n")
    (tmp_path / "folder.urdf").mkdir()
    return tmp_path


def test_enough_malformed_files() -> None:
    assert len(MALFORMED) >= 30


@pytest.mark.parametrize(("text", "fragment"), MALFORMED, ids=[f"case{i:02d}" for i in range(len(MALFORMED))])
def test_malformed_file_is_refused_in_one_line(folder: Path, capsys, text: str, fragment: str) -> None:
    exp = folder / "exp.toml"
    exp.write_text(text)
    store = folder / "store"
    code = main(["sweep", str(exp), "--out", str(store), "--quiet"])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and err.startswith(f"ditsmc sweep: {exp}"), err
    assert "Traceback" not in err
    assert fragment in err, err
    assert not store.exists()  # nothing written


def test_not_utf8_and_missing_file(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"[arm]\nname = '\xff'\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "s")]) == 2
    assert "not UTF-8 text (byte 14)" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "none.toml")]) == 2
    assert capsys.readouterr().err == f"ditsmc run: {tmp_path / 'none.toml'}: no such file\n"


def test_a_mujoco_timestep_that_does_not_divide_ts_is_refused_before_the_runs(tmp_path: Path, capsys) -> None:
    """It was found only when the first run started (exit 1, "finished runs are kept")."""
    pytest.importorskip("mujoco")
    from ditsmc import robots

    exp = tmp_path / "exp.toml"
    exp.write_text(GOOD + f'[plant]\nkind = "mujoco"\npath = "{robots.path("paper", "mjcf")}"\ntimestep = 0.003\n')
    assert main(["sweep", str(exp), "--out", str(tmp_path / "s"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ditsmc sweep: {exp}: run.Ts = 0.01 s and plant.timestep: the sampling period Ts = 0.01 s "
                          "is not an integer multiple of MuJoCo's timestep 0.003 s") and err.count("\n") == 1, err
    assert not (tmp_path / "s").exists()


def test_run_refuses_a_sweep_file(tmp_path: Path, capsys) -> None:
    exp = tmp_path / "exp.toml"
    exp.write_text(GOOD + "[sweep]\nseeds = 3\n")
    assert main(["run", str(exp)]) == 2
    assert "has a [sweep] of 3 runs; run it with ditsmc sweep" in capsys.readouterr().err


def test_bad_options_exit_2(tmp_path: Path, capsys) -> None:
    exp = tmp_path / "exp.toml"
    exp.write_text(GOOD)
    assert main(["sweep", str(exp), "--out", str(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "--scheduler applies only to --executor dask" in capsys.readouterr().err
    assert main(["sweep", str(exp), "--out", str(tmp_path / "s"), "--workers", "0"]) == 2
    assert "--workers must be >= 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_defaults_are_filled_in_and_resolved(tmp_path: Path) -> None:
    exp_path = tmp_path / "exp.toml"
    exp_path.write_text(GOOD)
    exp, _ = load(exp_path)
    assert exp.base["run"] == {"duration": 2.0, "transient": 0.5, "seed": 0, "Ts": 0.01, "substeps": 2,
                               "state_bound": 1e3, "keep_trajectories": False}
    assert exp.base["reference"] == {"kind": "paper", "omega": 0.008 * math.pi}
    assert exp.base["sensor"] == {"angle_noise_std": 0.0, "velocity": "measured", "velocity_noise_std": 0.0}
    # resolved from the built controller: Table 1 and the corrected formulation's defaults
    assert exp.resolved["controller"] == {"law": "ADITSMC", "lambda1": 0.975, "lambda2": 1.135, "alpha": "17/19",
                                          "zeta": 100.0, "formulation": "corrected", "c": 20.0,
                                          "linearization": "reference", "saturate": True, "d_hat0": "zero",
                                          "startup_time": 0.0}
    assert exp.resolved["arm"]["resolved"]["v"] == 13.33
    assert not exp.is_sweep


def test_grid_in_both_spellings_and_order() -> None:
    a = parse_text(GOOD + '[sweep]\ngrid = { "controller.lambda1" = [0.95, 0.975], "plant.payload" = [0, 1.5] }\n')
    b = parse_text(GOOD + "[sweep.grid.controller]\nlambda1 = [0.95, 0.975]\n[sweep.grid.plant]\npayload = [0, 1.5]\n")
    assert a.grid == b.grid == {"controller.lambda1": [0.95, 0.975], "plant.payload": [0, 1.5]}
    assert a.is_sweep and a.seeds == 1 and a.seed_scope == "replica"


def test_a_grid_may_switch_the_law_or_the_reference_kind() -> None:
    text = GOOD + '[sweep]\ngrid = { "controller.law" = ["ADITSMC", "DITSMC", "DSMC"], "reference.kind" = ["paper", "complex"] }\n'
    exp = parse_text(text)
    assert exp.point_config({"controller.law": "DSMC", "reference.kind": "complex"})["reference"] == {
        "kind": "complex", "a": 3.0, "w1": 0.035, "b": 2.0, "w2": 0.087}


def test_sensor_keys_are_the_fields_of_sensor() -> None:
    import dataclasses

    import ditsmc
    from ditsmc.experiments.config import SENSOR_KEYS

    assert list(SENSOR_KEYS) == [f.name for f in dataclasses.fields(ditsmc.Sensor)]
    exp = parse_text(GOOD)  # default: every field at Sensor's default (the ideal sensor)
    assert ditsmc.Sensor(**exp.base["sensor"]) == ditsmc.Sensor()


def test_baseline_keys_and_estimators() -> None:
    from ditsmc.controllers.estimators import ESTIMATORS

    assert set(law_keys(laws()["ComputedTorque"])) == {"kp", "kd", "saturate"}
    keys = law_keys(laws()["PID"])
    assert set(keys) == {"kp", "kd", "ki", "gravity_compensation", "saturate", "bandwidth"}
    assert keys["kp"].required and keys["kd"].required and not keys["ki"].required
    assert parse_text(GOOD.replace('"ADITSMC"', '"PID"\nbandwidth = 10.0')).base["controller"] == {
        "law": "PID", "bandwidth": 10.0}
    exp = parse_text(GOOD + '[sweep]\ngrid = { "controller.estimator" = ' + str(list(ESTIMATORS)).replace("'", '"') + " }\n")
    assert exp.grid["controller.estimator"] == ["tde", "filtered-tde", "momentum", "eso", "none"]


def test_law_keys_follow_the_constructors() -> None:
    # the keys a file may give are the constructor's keywords: a new keyword needs no schema change
    shared = {"formulation", "c", "linearization", "saturate", "d_hat0", "startup_time", "estimator",
              "estimator_bandwidth"}
    assert set(law_keys(laws()["ADITSMC"])) == {"lambda1", "lambda2", "alpha", "zeta"} | shared
    assert set(law_keys(laws()["DSMC"])) == {"beta", "beta_scaling"} | shared


def test_config_error_is_a_value_error() -> None:
    with pytest.raises(ConfigError, match=r"^<experiment>: unknown section arms \(did you mean arm\?\)$"):
        parse_text("[arms]\nname = 'paper'\n")


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["sweep", "--help"], ["summarize", "--help"],
                                  ["plot", "--help"]])
def test_help_texts(argv: list[str], capsys) -> None:
    """argparse %-formats help strings: a bare '%' in one crashed `ditsmc --help`."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: ditsmc")
    if argv == ["--help"]:
        for name in ("run", "sweep", "summarize", "plot"):
            assert f"    {name} " in out or f"    {name}\n" in out


def test_the_readme_experiment_file_is_valid() -> None:
    """The README's annotated experiment file (section "Experiments and sweeps") is one that
    parses, every key it shows included."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("## Experiments and sweeps", 1)[1]
    block = section.split("```toml\n", 1)[1].split("```", 1)[0]
    exp = parse_text(block)
    assert exp.base["controller"]["estimator"] == "tde" and exp.base["sensor"]["angle_noise_std"] == 0.0
    assert exp.grid == {"controller.lambda1": [0.95, 0.975], "disturbance.torque_noise_std": [0.02, 0.05]}
    assert exp.seeds == 20


@pytest.mark.parametrize("address, why", [
    ("notaurl", "is not a scheduler address SCHEME://HOST:PORT"),
    ("tcp://host", "is not a scheduler address SCHEME://HOST:PORT"),
    ("tcp://h:0", "with a port 1-65535"),
    ("tcp://h:65536", "with a port 1-65535"),
    ("http://h:8786", "unknown scheme 'http', expected one of tcp, tls, ws, wss"),
    ("tcp://:8786", "has no usable host before :8786"),
    ("tcp://::1:8786", "has no usable host before :8786"),
    ("tcp://a b:8786", "has no usable host before :8786"),
])
def test_a_scheduler_that_is_not_an_address_is_refused_before_the_store(tmp_path: Path, capsys, address, why) -> None:
    """It was refused by dask's Client once the sweep had made its store ("finished runs are kept")."""
    exp = tmp_path / "exp.toml"
    exp.write_text(GOOD)
    out = tmp_path / "s"
    assert main(["sweep", str(exp), "--out", str(out), "--executor", "dask", "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ditsmc sweep: --scheduler {address!r}") and why in err and err.count("\n") == 1, err
    exp_, builder = load(exp)
    with pytest.raises(ValueError, match=f"^scheduler {re.escape(repr(address))}"):
        run_sweep(exp_, builder, out, executor="dask", scheduler=address)
    with pytest.raises(ValueError, match="^scheduler applies only to executor='dask'"):
        run_sweep(exp_, builder, out, scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(ValueError, match="^executor must be 'local' or 'dask', got 'threads'"):
        run_sweep(exp_, builder, out, executor="threads")
    assert not out.exists()


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "127.0.0.1:8786", "tls://sched.example.org:8786",
                                     "ws://[::1]:1", "wss://h-1.b:65535"])
def test_scheduler_addresses_dask_reads_are_accepted(address) -> None:
    from distributed.comm import parse_address, parse_host_port

    from ditsmc.experiments.sweep import scheduler_address

    assert scheduler_address("scheduler", address) == address
    host, port = parse_host_port(parse_address(address)[1])  # dask's own reading: the oracle
    assert 1 <= port <= 65535 and host


def test_fuzzed_values_the_loader_now_takes(tmp_path: Path, capsys) -> None:
    """Found by fuzzing the loader: disturbance.load_time = 1e308 (past the end of any run) was
    "internal error: OverflowError"; a transient of -0.0 printed "after -0 s"; a built-in
    reference whose samples overflow printed a RuntimeWarning above its one-line refusal."""
    exp = tmp_path / "exp.toml"
    exp.write_text(GOOD.replace("transient = 0.5", "transient = -0.0") + "[disturbance]\nload = 5.0\nload_time = 1e308\n")
    assert main(["run", str(exp)]) == 0
    out = capsys.readouterr().out
    assert ": ok; " in out and "after 0 s:" in out, out
    plain = tmp_path / "plain.toml"
    plain.write_text(GOOD.replace("transient = 0.5", "transient = 0.0"))
    assert main(["run", str(plain)]) == 0
    assert capsys.readouterr().out.split(": ", 1)[1] == out.split(": ", 1)[1]  # the load never starts
    exp.write_text(GOOD + '[reference]\nkind = "complex"\nw2 = 1e308\n')
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert main(["run", str(exp)]) == 2
    assert capsys.readouterr().err == f"ditsmc run: {exp}: reference: reference is not finite at t = 0.0 s (sample 0)\n"


def test_a_scheduler_where_nothing_listens_is_refused_before_the_store(tmp_path: Path, capsys) -> None:
    """A well-formed address with no scheduler behind it was found by dask's Client after 30 s,
    once the store was made (exit 1, "finished runs are kept").  The oracle: a port this test
    has just bound and closed, so nothing listens on it."""
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    exp = tmp_path / "exp.toml"
    exp.write_text(GOOD)
    out = tmp_path / "s"
    assert main(["sweep", str(exp), "--out", str(out), "--executor", "dask", "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ditsmc sweep: --scheduler {address!r}: nothing accepts a connection at {address} (") \
        and err.endswith("is a `dask scheduler` running there? (nothing written)\n"), err
    exp_, builder = load(exp)
    with pytest.raises(ValueError, match=f"^scheduler {re.escape(repr(address))}: nothing accepts a connection"):
        run_sweep(exp_, builder, out, executor="dask", scheduler=address)
    assert not out.exists()
