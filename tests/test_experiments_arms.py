"""Arms by name and from files, and the MuJoCo plant, through an experiment file: the runs a
sweep stores are the runs ditsmc.simulate gives for the same objects and seed."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import ditsmc
from ditsmc.cli import main
from ditsmc.experiments import Store, load, run_sweep

PLANAR3 = """\
[arm]
{arm}
[controller]
law = "ADITSMC"
[reference]
kind = "sinusoid"
amplitude = [0.3, 0.2, 0.1]
omega = 0.5
offset = [0.0, 0.5, 0.0]
[disturbance]
torque_noise_std = 0.01
[run]
duration = 0.5
transient = 0.1
keep_trajectories = true
[sweep]
seeds = 2
"""


def _check_equal_to_simulate(store: Path, controller, reference, plant=None, dist=None, *, batched: bool) -> None:
    """Every stored trajectory is ditsmc.simulate's, bit for bit.  A run off the batch engine is
    scored by ditsmc.evaluate: the same bits.  A batched run (``batched``) is scored by the
    kernel's accumulators: the same bits as simulate_batch's metrics of the same scenario alone,
    and evaluate's to 1e-13 relative (another summation order)."""
    for rec in Store.read(store).records().values():
        disturbance = dist or ditsmc.Disturbance(torque_noise_std=0.01)
        res = ditsmc.simulate(controller, reference, duration=0.5, seed=rec["seed"], plant=plant,
                              disturbance=disturbance)
        kept = ditsmc.SimulationResult.load(store / rec["trajectory"])
        assert rec["status"] == "ok"
        for name in ("x", "u", "d"):
            assert np.array_equal(getattr(kept, name), getattr(res, name)), name
        m = ditsmc.evaluate(res, transient=0.1)
        n = len(m.max_abs_error)
        got = [rec["metrics"][k] for k in ("mse", "iafv")] + [rec["metrics"][f"max_abs_e{j + 1}"] for j in range(n)]
        if batched:
            one = ditsmc.simulate_batch([ditsmc.Scenario(controller, plant=plant, disturbance=disturbance,
                                                         seed=rec["seed"])], reference, duration=0.5, transient=0.1)
            assert got == [one.mse[0], one.iafv[0], *one.max_abs_error[0]]
            np.testing.assert_allclose(got, [m.mse, m.iafv, *m.max_abs_error], rtol=1e-13)
        else:
            assert got == [m.mse, m.iafv, *m.max_abs_error]  # the same summation


@pytest.mark.parametrize("how", ["name", "path"])
def test_a_three_joint_arm_by_name_or_path(tmp_path: Path, how: str) -> None:
    if how == "name":
        arm_line = 'name = "planar3"'
    else:
        shutil.copy(ditsmc.robots.path("planar3", "urdf"), tmp_path / "my_arm.urdf")
        arm_line = 'path = "my_arm.urdf"'
    path = tmp_path / "exp.toml"
    path.write_text(PLANAR3.format(arm=arm_line))
    exp, builder = load(path)
    assert run_sweep(exp, builder, tmp_path / "s").ran == 2
    arm = ditsmc.robots.load("planar3") if how == "name" else ditsmc.load_arm(tmp_path / "my_arm.urdf")
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(arm, 0.01))
    from ditsmc.experiments.build import SinusoidReference

    ref = SinusoidReference(amplitude=(0.3, 0.2, 0.1), omega=(0.5,) * 3, offset=(0.0, 0.5, 0.0), phase=(0.0,) * 3)
    _check_equal_to_simulate(tmp_path / "s", ctrl, ref, batched=True)
    header = (tmp_path / "s" / "metrics.csv").read_text().splitlines()[0]
    assert header.endswith("max_abs_e3,rms_e3,diverged_at,cause")
    if how == "path":  # the file's hash is in the manifest; a store from before the hashes resumes
        import hashlib
        import json

        manifest = tmp_path / "s" / "manifest.json"
        data = json.loads(manifest.read_text())
        assert data["resolved"]["arm"]["sha256"] == hashlib.sha256((tmp_path / "my_arm.urdf").read_bytes()).hexdigest()
        del data["resolved"]["arm"]["sha256"]
        manifest.write_text(json.dumps(data))
        exp, builder = load(path)
        assert run_sweep(exp, builder, tmp_path / "s").already == 2


def test_the_mujoco_plant(tmp_path: Path) -> None:
    xml = tmp_path / "paper.xml"
    shutil.copy(ditsmc.robots.path("paper", "mjcf"), xml)
    text = PLANAR3.format(arm='name = "paper"').split("[reference]")[0]
    text = text.replace("[controller]", '[plant]\nkind = "mujoco"\npath = "paper.xml"\n[controller]')
    text += "[disturbance]\ntorque_noise_std = 0.01\n[run]\nduration = 0.5\ntransient = 0.1\nkeep_trajectories = true\n"
    path = tmp_path / "exp.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "s")]) == 0
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01))
    _check_equal_to_simulate(tmp_path / "s", ctrl, ditsmc.PaperReference(), plant=ditsmc.MujocoPlant(xml), batched=False)


def test_n_joint_arm_with_the_paper_reference_is_refused(tmp_path: Path, capsys) -> None:
    path = tmp_path / "exp.toml"
    path.write_text(PLANAR3.format(arm='name = "panda"').split("[reference]")[0] + "[reference]\nkind = \"paper\"\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert "reference.kind = 'paper' is the paper's two-joint reference; the arm has 7 joints" in err
    assert not (tmp_path / "s").exists()


def test_payload_on_an_arm_without_one(tmp_path: Path, capsys) -> None:
    path = tmp_path / "exp.toml"
    path.write_text(PLANAR3.format(arm='name = "planar3"').replace("[controller]", "[plant]\npayload = 1.0\n[controller]"))
    assert main(["sweep", str(path), "--out", str(tmp_path / "s")]) == 2
    assert "plant.payload: RigidBodyArm cannot carry a payload" in capsys.readouterr().err


def test_a_diverged_run_of_a_loaded_arm(tmp_path: Path) -> None:
    """The printed scheme on planar3 (on the batch engine's n-joint kernel) passes the state
    bound: recorded as diverged with the step and cause simulate gives, and scores as evaluate
    gives to 1e-13 relative (the kernel's accumulators sum in another order)."""
    text = PLANAR3.format(arm='name = "planar3"').replace('law = "ADITSMC"', 'law = "ADITSMC"\nformulation = "literal"')
    text = text.replace("keep_trajectories = true", "keep_trajectories = false\nstate_bound = 50.0")
    path = tmp_path / "exp.toml"
    path.write_text(text)
    exp, builder = load(path)
    assert run_sweep(exp, builder, tmp_path / "s").diverged == 2
    arm = ditsmc.robots.load("planar3")
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(arm, 0.01), formulation="literal")
    from ditsmc.experiments.build import SinusoidReference

    ref = SinusoidReference(amplitude=(0.3, 0.2, 0.1), omega=(0.5,) * 3, offset=(0.0, 0.5, 0.0), phase=(0.0,) * 3)
    for rec in Store.read(tmp_path / "s").records().values():
        res = ditsmc.simulate(ctrl, ref, duration=0.5, seed=rec["seed"], state_bound=50.0, on_divergence="return",
                              disturbance=ditsmc.Disturbance(torque_noise_std=0.01))
        assert (rec["status"], rec["diverged_at"], rec["cause"]) == ("diverged", res.diverged_at, res.cause)
        assert 0 < res.diverged_at < 50 and "passed the state bound 50" in rec["cause"]
        m = ditsmc.evaluate(res, transient=0.1)
        np.testing.assert_allclose([rec["metrics"]["mse"], rec["metrics"]["max_abs_e3"]], [m.mse, m.max_abs_error[2]],
                                   rtol=1e-13)


def test_loaded_arm_sweep_same_bits_in_any_blocks_and_after_an_interruption(tmp_path: Path) -> None:
    """planar3 runs on the batch engine, with and without the sensor's angle noise, in the same
    blocks: the records do not depend on the blocks, and a sweep interrupted after its
    first block resumes to the uninterrupted store, each run key once."""
    import json

    from ditsmc.experiments import make_plan
    from ditsmc.experiments.execute import execute_block
    from ditsmc.experiments.sweep import make_blocks

    text = PLANAR3.format(arm='name = "planar3"').replace("keep_trajectories = true", "keep_trajectories = false")
    text = text.replace("seeds = 2", 'grid = { "sensor.angle_noise_std" = [0.0, 1e-4], "controller.lambda1" = [0.95, 0.975] }\nseeds = 2')
    path = tmp_path / "exp.toml"
    path.write_text(text)
    exp, builder = load(path)
    assert run_sweep(exp, builder, tmp_path / "whole").ran == 8
    stored = {k: json.dumps(v, sort_keys=True) for k, v in Store.read(tmp_path / "whole").records().items()}
    for size in (3, 1):
        got = {}
        for block in make_blocks(builder, make_plan(exp)[::-1], block_size=size, executor="local", workers=2):
            got.update({r["run_key"]: json.dumps(r, sort_keys=True) for r in execute_block(block, 1).records})
        assert got == stored

    class Stop(Exception):
        pass

    def stop(done, recorded) -> None:
        raise Stop

    with pytest.raises(Stop):
        run_sweep(exp, builder, tmp_path / "resumed", block_size=3, on_block=stop)
    assert len(Store.read(tmp_path / "resumed").records()) == 3
    again = run_sweep(exp, builder, tmp_path / "resumed", block_size=3)
    assert (again.already, again.ran) == (3, 5)
    assert (tmp_path / "resumed" / "metrics.csv").read_bytes() == (tmp_path / "whole" / "metrics.csv").read_bytes()
    lines = (tmp_path / "resumed" / "runs.jsonl").read_text().splitlines()
    assert len(lines) == len({json.loads(x)["run_key"] for x in lines}) == 8
