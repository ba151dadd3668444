"""MujocoPlant: MuJoCo as independent physics under the closed loop (issue 9 §4)."""

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DSMC, Disturbance, MujocoPlant, simulate
from ditsmc.controllers import Controller
from ditsmc.mjcf import two_link_mjcf

mujoco = pytest.importorskip("mujoco")

DIST = Disturbance(torque_noise_std=0.05, load=(2.0, -1.0), load_time=3.0)


@pytest.fixture(scope="module")
def paper_model():
    return ditsmc.discretize(ditsmc.TwoLinkArm.from_links(), 0.01)


class Constant(Controller):
    """Open loop: the same torque every sample (to look at the plant alone)."""

    def __init__(self, u, Ts=0.01):
        self.u = np.asarray(u, float)
        self.n_joints = self.u.size
        self.Ts = Ts

    def reset(self):
        pass

    def step(self, x, xr, xr_next):
        return self.u.copy()


@pytest.mark.parametrize("law", [ADITSMC, DSMC])
def test_paper_arm_on_mujoco_matches_the_builtin_plant(paper_model, law):
    """The paper's arm in MuJoCo (RK4, timestep Ts/2) beside the compiled engine's RK4 x 2 of
    eq. 57-60, 10 s closed loop with torque noise and a step load.  The same integrator with
    the same step on the same dynamics: only rounding differs (measured 1.3e-15 rad ADITSMC,
    5e-15 DSMC); asserted at 1e-10, far inside the issue's 1e-6."""
    ref = ditsmc.PaperReference()
    builtin = simulate(law(paper_model), ref, duration=10.0, disturbance=DIST, seed=3)
    assert builtin.config["engine"] == "compiled"
    mj = simulate(law(paper_model), ref, duration=10.0, disturbance=DIST, seed=3,
                  plant=MujocoPlant(two_link_mjcf(timestep=0.005)))
    assert mj.ok and mj.config["engine"] == "python" and mj.config["substeps"] == 2
    assert mj.config["integrator"] == "mujoco RK4"
    np.testing.assert_array_equal(mj.d, builtin.d)  # same disturbance draws
    assert np.abs(mj.q - builtin.q).max() < 1e-10
    assert np.abs(mj.qd - builtin.qd).max() < 1e-9


def test_mujoco_against_a_tight_integration(paper_model):
    """A different integration: MuJoCo RK4 at 1 ms (10 steps per sample) against DOP853 at
    1e-12 on the built-in plant, 10 s closed loop: within the issue's 1e-6 rad (RK4's local
    error at 1 ms is ~1e-14 per step; the loop does not amplify it)."""
    ref = ditsmc.PaperReference()
    tight = simulate(ADITSMC(paper_model), ref, duration=10.0, disturbance=DIST, seed=3, integrator="dop853")
    plant = MujocoPlant(two_link_mjcf(timestep=0.001))
    assert plant.substeps(0.01) == 10
    mj = simulate(ADITSMC(paper_model), ref, duration=10.0, disturbance=DIST, seed=3, plant=plant)
    assert np.abs(mj.q - tight.q).max() < 1e-6


def test_timestep_must_divide_the_sampling_period(paper_model):
    plant = MujocoPlant(two_link_mjcf(timestep=0.003))
    with pytest.raises(ValueError, match=r"^the sampling period Ts = 0.01 s is not an integer multiple of MuJoCo's timestep 0.003"):
        simulate(ADITSMC(paper_model), ditsmc.PaperReference(), duration=1.0, plant=plant)
    with pytest.raises(ValueError, match=r"^substeps and integrator do not apply to a MujocoPlant"):
        simulate(ADITSMC(paper_model), ditsmc.PaperReference(), duration=1.0,
                 plant=MujocoPlant(two_link_mjcf()), substeps=2)


def test_integrator_rk4_unless_the_file_says_otherwise(tmp_path):
    stated = two_link_mjcf(integrator="Euler")
    unstated = stated.replace(' integrator="Euler"', "")
    assert MujocoPlant(stated).integrator == "Euler"
    assert MujocoPlant(unstated).integrator == "RK4"  # MuJoCo's own default would be Euler
    f = tmp_path / "arm.xml"
    f.write_text(unstated)
    assert MujocoPlant(f).integrator == "RK4"
    assert MujocoPlant(str(f), integrator="implicitfast").integrator == "implicitfast"
    m = mujoco.MjModel.from_xml_string(unstated)
    assert MujocoPlant(m).integrator == "Euler"  # a compiled model is taken as it is
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER  # ... and never modified
    MujocoPlant(m, integrator="RK4", timestep=0.002)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER and m.opt.timestep == 0.005


def test_actuators_clip_as_mujoco_does():
    """With a direct motor per joint (gear 2, ctrlrange +-3: at most 6 N*m), a commanded 8 N*m
    on joint 1 arrives as 6 N*m: the run equals one with 6 N*m applied as a generalized force,
    bit for bit (MuJoCo computes gear * ctrl = 6 exactly)."""
    xml = two_link_mjcf().replace("</mujoco>", """  <actuator>
    <motor joint="j1" gear="2" ctrlrange="-3 3" ctrllimited="true"/>
    <motor joint="j2" gear="2" ctrlrange="-3 3" ctrllimited="true"/>
  </actuator>
</mujoco>""")
    ref = ditsmc.PaperReference()
    act = MujocoPlant(xml)
    assert act.use_actuators
    a = simulate(Constant([8.0, 1.0]), ref, duration=0.5, plant=act)
    b = simulate(Constant([6.0, 1.0]), ref, duration=0.5, plant=MujocoPlant(xml, use_actuators=False))
    np.testing.assert_array_equal(a.x, b.x)
    assert np.abs(a.x[-1] - a.x[0]).max() > 1e-3  # it moved


def test_bad_models(tmp_path):
    with pytest.raises(ValueError, match=r"^path_or_model: no such file"):
        MujocoPlant(tmp_path / "missing.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody>")
    with pytest.raises(ValueError, match=r"bad.xml is not XML"):
        MujocoPlant(bad)
    ball = two_link_mjcf().replace('name="j2" type="hinge" axis="0 0 1"', 'name="j2" type="ball"')
    with pytest.raises(ValueError, match=r"^path_or_model: joint 'j2' is ball; only hinge and slide"):
        MujocoPlant(ball)
    with pytest.raises(ValueError, match=r"^path_or_model must be a MJCF/URDF path"):
        MujocoPlant(3)
    with pytest.raises(ValueError, match=r"^integrator must be one of"):
        MujocoPlant(two_link_mjcf(), integrator="rk4")
    one = two_link_mjcf().replace("</mujoco>", '<actuator><motor joint="j1"/></actuator></mujoco>')
    with pytest.raises(ValueError, match=r"^use_actuators needs one actuator per joint: the model has 1"):
        MujocoPlant(one)


def test_unstable_acceleration_stops_the_run_instead_of_a_silent_reset(tmp_path, monkeypatch):
    """MuJoCo resets its state when qacc is not finite or huge (mjWARN_BADQACC); the run must
    stop as diverged at that step rather than carry on from the reset.  (MuJoCo also appends the
    warning to MUJOCO_LOG.TXT in the working directory: run in a temporary one.)"""
    monkeypatch.chdir(tmp_path)
    res = simulate(Constant([1e12, 0.0]), ditsmc.PaperReference(), duration=1.0,
                   plant=MujocoPlant(two_link_mjcf()), on_divergence="return")
    assert not res.ok and res.diverged_at == 1 and "not finite" in res.cause
