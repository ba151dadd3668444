"""The sensor model in the compiled engines (engine/_sensor.py): the Python engine's run to
1e-12 rad, batch equal to single bit for bit, a hand-computed quantizer and difference, and the
sensor's pre-drawn noise equal to SensorStream.measure's draws."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ditsmc
from ditsmc import Disturbance, PaperReference, Scenario, Sensor, simulate, simulate_batch
from ditsmc.engine import _sensor as SK
from ditsmc.paper import make_controller

TORQUE = Disturbance(torque_noise_std=0.039)
NOISY = Disturbance(torque_noise_std=0.039, position_noise_std=2e-5, velocity_noise_std=1e-4)
# every option: noise alone, an encoder alone, both, a raw and a filtered difference, a
# measured velocity with its own noise
SENSORS = {
    "angle-noise": (Sensor(angle_noise_std=1e-4), NOISY),
    "encoder": (Sensor(counts_per_rev=4096), TORQUE),
    "encoder+noise": (Sensor(angle_noise_std=5e-5, counts_per_rev=2**14), NOISY),
    "difference": (Sensor(velocity="difference"), TORQUE),
    "difference+filter": (Sensor(velocity="difference", velocity_filter_bandwidth=200.0, angle_noise_std=2e-5),
                          Disturbance(torque_noise_std=0.039, position_noise_std=1e-5)),
    "velocity-noise": (Sensor(angle_noise_std=(1e-4, 2e-4), velocity_noise_std=(3e-3, 1e-3)), TORQUE),
}
# An encoder with a differenced velocity quantizes every measurement: no feedback corrects the
# engines' 1e-14 torque roundings (the measured state is the same until a count flips), so their
# runs drift apart as the open-loop arm does (3.5e-6 rad after 553 samples of the paper's arm,
# then a count flips), and are compared through their sensor instead (test_the_kernels_sensor_is_
# the_python_sensor_on_the_same_states) and up to the first count that differs.
QUANTIZED = {"encoder+difference": (Sensor(velocity="difference", velocity_filter_bandwidth=200.0,
                                           angle_noise_std=2e-5, counts_per_rev=2**16),
                                    Disturbance(torque_noise_std=0.039, position_noise_std=1e-5))}
EVERY = {**SENSORS, **QUANTIZED}


def _close(a, b, what: str) -> None:
    """Compiled against Python: states (rad, rad/s) and what the law saw to 1e-12, torques to
    1e-9 N*m (the law's gain of about 1e3 per rad of measurement)."""
    assert a.config["engine"] == "compiled" and b.config["engine"] == "python", what
    assert a.x.shape == b.x.shape and a.status == b.status == "ok", what
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12, err_msg=what)
    np.testing.assert_allclose(a.internals["measured"], b.internals["measured"], rtol=0, atol=1e-12, err_msg=what)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-9, err_msg=what)
    np.testing.assert_array_equal(a.d, b.d, err_msg=what)


@pytest.mark.parametrize("name", list(SENSORS))
def test_paper_arm_compiled_is_the_python_engine(name: str) -> None:
    """60 s (6,000 samples) of the paper's arm (corrected formulation)."""
    sensor, dist = SENSORS[name]
    ctrl = make_controller("ADITSMC")
    kw = dict(duration=60.0, disturbance=dist, sensor=sensor, seed=11)
    a = simulate(ctrl, PaperReference(), engine="compiled", **kw)
    b = simulate(ctrl, PaperReference(), engine="python", **kw)
    _close(a, b, name)
    assert a.config["sensor"] == b.config["sensor"] == sensor.describe()


def _python_sensor_on(res, sensor: Sensor, dist: Disturbance, seed: int) -> np.ndarray:
    """What ``SensorStream.measure`` makes of the run's own states plus the disturbance's
    measurement noise, sample by sample (the Python engine's sensor, on the same states)."""
    n = res.x.shape[1] // 2
    noise = dist.stream(n_joints=n, Ts=0.01, seed=seed).draw(0, len(res.x)).noise
    stream = sensor.stream(n_joints=n, Ts=0.01, seed=seed)
    return np.array([stream.measure(x + z) for x, z in zip(res.x, noise)])


@pytest.mark.parametrize("robot", ["paper", "planar3"])
def test_the_kernels_sensor_is_the_python_sensor_on_the_same_states(robot: str) -> None:
    """Every option: the compiled run's recorded measurements are, bit for bit, what the Python
    engine's sensor makes of that run's states (60 s of the paper's arm, 20 s of planar3)."""
    if robot == "paper":
        ctrl, ref, duration = make_controller("ADITSMC"), PaperReference(), 60.0
    else:
        ctrl, ref, duration = (ditsmc.ADITSMC(ditsmc.discretize(ditsmc.robots.load("planar3"), 0.01)),
                               _sines(HOMES["planar3"]), 20.0)
    for name, (sensor, dist) in EVERY.items():
        if robot != "paper" and np.ndim(sensor.angle_noise_std):
            sensor = Sensor(angle_noise_std=1e-4, velocity_noise_std=2e-3)
        res = simulate(ctrl, ref, duration=duration, disturbance=dist, sensor=sensor, seed=13, engine="compiled")
        assert res.status == "ok", name
        assert np.array_equal(res.internals["measured"], _python_sensor_on(res, sensor, dist, 13)), (robot, name)


def test_quantized_measurements_agree_up_to_the_first_count_that_differs() -> None:
    sensor, dist = QUANTIZED["encoder+difference"]
    kw = dict(duration=20.0, disturbance=dist, sensor=sensor, seed=11)
    a = simulate(make_controller("ADITSMC"), PaperReference(), engine="compiled", **kw)
    b = simulate(make_controller("ADITSMC"), PaperReference(), engine="python", **kw)
    same = np.all(a.internals["measured"] == b.internals["measured"], axis=1)
    first = int(np.argmin(same)) if not same.all() else len(same)
    assert first > 100  # the engines' roundings need a few hundred samples to flip a count
    np.testing.assert_allclose(a.x[:100], b.x[:100], rtol=0, atol=1e-12)
    # and until then within a count (Delta = 9.6e-5 rad; the drift reaches about 1e-6)
    np.testing.assert_allclose(a.x[:first], b.x[:first], rtol=0, atol=2 * math.pi / 2**16)


def test_paper_arm_literal_formulation_diverges_alike() -> None:
    """The literal formulation (which diverges under the paper's torque noise, sensor or not):
    the same step and cause in both engines, each kept state within 1e-12 relative."""
    sensor, dist = SENSORS["encoder+noise"]
    for law in ("ADITSMC", "DSMC"):
        kw = dict(duration=60.0, disturbance=dist, sensor=sensor, seed=11, on_divergence="return")
        a = simulate(make_controller(law, formulation="literal"), PaperReference(), engine="compiled", **kw)
        b = simulate(make_controller(law, formulation="literal"), PaperReference(), engine="python", **kw)
        assert a.status == b.status == "diverged" and a.diverged_at == b.diverged_at and a.cause == b.cause, law
        np.testing.assert_allclose(a.x, b.x, rtol=1e-12, atol=1e-12, err_msg=law)
        np.testing.assert_allclose(a.internals["measured"], b.internals["measured"], rtol=1e-12, atol=1e-12)


def _sines(home: np.ndarray, amp: float = 0.3) -> ditsmc.FunctionReference:
    w = np.linspace(0.2, 0.6, home.size)
    return ditsmc.FunctionReference(lambda t: (home + amp * np.sin(w * t[:, None]), amp * w * np.cos(w * t[:, None])),
                                    n_joints=home.size)


HOMES = {"planar3": np.array([0.3, -0.5, 0.4]),
         "panda": np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])}


@pytest.mark.parametrize("robot,names,duration", [("planar3", list(SENSORS), 20.0),
                                                  ("panda", ["encoder+noise", "difference+filter"], 3.0)])
def test_loaded_arm_compiled_is_the_python_engine(robot: str, names: list[str], duration: float) -> None:
    arm = ditsmc.robots.load(robot)
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(arm, 0.01))
    ref = _sines(HOMES[robot])
    for name in names:
        sensor, dist = SENSORS[name]
        if np.ndim(sensor.angle_noise_std):  # per-joint values for the paper's two joints
            sensor = Sensor(angle_noise_std=1e-4, velocity_noise_std=2e-3)
        kw = dict(duration=duration, disturbance=dist, sensor=sensor, seed=5)
        _close(simulate(ctrl, ref, engine="compiled", **kw), simulate(ctrl, ref, engine="python", **kw),
               f"{robot} {name}")


def _same(a, b, what: str) -> None:
    for key in ("x", "u", "d", "xr", "t"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), (what, key)
    assert a.internals.keys() == b.internals.keys(), what
    for key in a.internals:
        assert np.array_equal(a.internals[key], b.internals[key]), (what, key)


def test_paper_arm_batch_is_single_bit_for_bit_at_any_column() -> None:
    """Sensor runs at several columns of blocks of 3 and 7, beside runs without a sensor and runs
    that diverge (the literal DITSMC), each equal to simulate() of the same scenario; the runs
    without one keep the bits they have in a batch without sensors."""
    ref = PaperReference()
    ctrl, lit = make_controller("ADITSMC"), make_controller("DITSMC", formulation="literal")
    scen = []
    for i, (name, (sensor, dist)) in enumerate(EVERY.items()):
        scen.append(Scenario(ctrl if i % 2 else lit, disturbance=dist, seed=20 + i, sensor=sensor, label=name))
        if i % 3 == 0:
            scen.append(Scenario(ctrl, disturbance=NOISY, seed=40 + i, label="no sensor"))
    for block in (3, 7):
        res = simulate_batch(scen, ref, duration=5.0, transient=1.0, keep_trajectories=True, block_size=block,
                             workers=2)
        for i, sc in enumerate(scen):
            one = simulate(sc.controller, ref, duration=5.0, disturbance=sc.disturbance, seed=sc.seed,
                           sensor=sc.sensor, on_divergence="return")  # the literal DITSMC diverges
            _same(res.results[i], one, f"{sc.label} at {i}, blocks of {block}")
            assert (res.status[i], res.results[i].diverged_at) == (one.status, one.diverged_at)
            assert res.results[i].config.get("sensor") == one.config.get("sensor")
    plain = [sc for sc in scen if sc.sensor is None]
    alone = simulate_batch(plain, ref, duration=5.0, transient=1.0)
    mixed = [i for i, sc in enumerate(scen) if sc.sensor is None]
    for field in ("mse", "iafv", "max_abs_error", "rms_error"):
        assert np.array_equal(getattr(res, field)[mixed], getattr(alone, field)), field


def test_lane_kernel_batch_is_single_bit_for_bit() -> None:
    """planar3 blocks of 4 and 6 runs of one tree (the lane kernel), sensor runs at several
    lanes, each equal to simulate() (the scalar kernel, a block of one)."""
    from ditsmc.engine import _arm_kernel as AK

    arm = ditsmc.robots.load("planar3")
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(arm, 0.01))
    ref = _sines(HOMES["planar3"])
    names = ["encoder+noise", "encoder+difference", "difference+filter", "angle-noise", "difference"]
    scen = [Scenario(ctrl, disturbance=EVERY[nm][1], seed=3 + i, sensor=EVERY[nm][0], label=nm)
            for i, nm in enumerate(names)]
    scen.insert(1, Scenario(ctrl, disturbance=NOISY, seed=9, label="no sensor"))
    scen.append(Scenario(ctrl, disturbance=TORQUE, seed=10, sensor=SENSORS["encoder"][0], label="encoder"))
    for size in (6, 4):
        res = simulate_batch(scen, ref, duration=2.0, transient=0.5, keep_trajectories=True, block_size=size,
                             workers=1)
        for i, sc in enumerate(scen):
            one = simulate(ctrl, ref, duration=2.0, disturbance=sc.disturbance, seed=sc.seed, sensor=sc.sensor)
            _same(res.results[i], one, f"{sc.label} at {i}, blocks of {size}")
    # the blocks ran on the lane kernel's sensor specialization (its last argument a tuple)
    assert any(str(sig[-1]).startswith("Tuple") for sig in AK.advance_lanes.signatures)


def _sense_steps(row: np.ndarray, states: list[np.ndarray], Ts: float, noise: np.ndarray | None = None):
    """The compiled sensor (``_sensor.sense``) over successive states of one run."""
    n = states[0].size // 2
    SP = row[None, :].astype(float)
    SS = np.zeros((1, SK.n_ss(n)))
    SN = np.zeros((1, len(states), 2 * n)) if noise is None else noise[None]
    out = []
    for j, x in enumerate(states):
        m = np.array(x, dtype=float)
        SK.sense(m, 0, j, SP, SS, SN, Ts)
        out.append(m)
    return np.array(out)


def test_compiled_quantizer_and_difference_hand_cases() -> None:
    """Delta = pi/4 (8 counts): pi/8 is exactly half a count (ties go up, not to even), -pi/8
    goes up to 0; then the difference (q_m(k) - q_m(k-1)) / Ts and its filter with a = 1/4:
    v(1) = 3/4 raw(1), v(2) = v(1)/4 + 3/4 raw(2)."""
    Ts, d = 0.01, math.pi / 4
    states = [np.array([math.pi / 8, -math.pi / 8, 1.0, 2.0]),      # -> [d, 0]
              np.array([0.9, -0.5, 1.0, 2.0]),                      # -> [d, -d]   (0.9 / d = 1.15)
              np.array([2.0, -0.2, 1.0, 2.0])]                      # -> [3d, 0]   (2.0 / d = 2.55)
    q_m = np.array([[d, 0.0], [d, -d], [3 * d, 0.0]])
    got = _sense_steps(np.array([0.0, d, 0.0, 0.0]), states, Ts)  # encoder, velocity measured
    np.testing.assert_array_equal(got[:, :2], q_m)
    np.testing.assert_array_equal(got[:, 2:], [[1.0, 2.0]] * 3)
    raw = _sense_steps(np.array([0.0, d, 1.0, 0.0]), states, Ts)  # differenced, no filter
    np.testing.assert_allclose(raw[:, 2:], [[0.0, 0.0], [0.0, -d / Ts], [2 * d / Ts, d / Ts]], rtol=1e-15)
    filt = _sense_steps(np.array([0.0, d, 1.0, 0.25]), states, Ts)  # a = 1/4
    v1 = 0.75 * np.array([0.0, -d / Ts])
    v2 = 0.25 * v1 + 0.75 * np.array([2 * d / Ts, d / Ts])
    np.testing.assert_allclose(filt[:, 2:], [[0.0, 0.0], v1, v2], rtol=1e-15)
    # the Python model gives the same numbers (a = exp(-omega_f Ts) = 1/4)
    py = Sensor(counts_per_rev=8, velocity="difference", velocity_filter_bandwidth=math.log(4) / Ts).stream(
        n_joints=2, Ts=Ts, seed=0)
    np.testing.assert_allclose([py.measure(x) for x in states], filt, rtol=1e-14, atol=1e-12)
    # noise is added before the encoder: pi/8 - 1e-9 reads 0, pi/8 reads d
    noise = np.array([[-1e-9, 0.0, 0.5, 0.0]])
    got = _sense_steps(np.array([1.0, d, 0.0, 0.0]), states[:1], Ts, noise)
    np.testing.assert_array_equal(got[0], [0.0, 0.0, 1.5, 2.0])


def test_pre_drawn_noise_is_measures_draws_and_siblings_are_fresh_streams() -> None:
    sensor = Sensor(angle_noise_std=(1e-3, 2e-3), velocity_noise_std=(3e-3, 4e-3))
    seeds = [0, 7, 2**64 + 5]  # beyond 64 bits: NumPy's own SeedSequence path
    for seed, sib in zip(seeds, sensor.stream(n_joints=2, Ts=0.01, seed=1).siblings(seeds)):
        py = sensor.stream(n_joints=2, Ts=0.01, seed=seed)
        want = np.array([py.measure(np.zeros(4)) for _ in range(2500)])  # the noise alone
        got = np.empty((2500, 4))
        sib.draw_into(0, got[:1000])  # the compiled draw (>= 1,024 numbers) and NumPy's, in chunks
        sib.draw_into(1000, got[1000:1100])
        sib.draw_into(1100, got[1100:])
        np.testing.assert_array_equal(got, want)
        with pytest.raises(ValueError, match="in order"):
            sib.draw_into(0, got[:1])
    with pytest.raises(ValueError, match="draws no noise"):
        Sensor(counts_per_rev=64).stream(n_joints=2, Ts=0.01, seed=0).draw_into(0, np.empty((1, 4)))
    row = Sensor(counts_per_rev=4096, velocity="difference", velocity_filter_bandwidth=50.0).stream(
        n_joints=2, Ts=0.01, seed=0).kernel_row()
    assert list(row) == [0.0, 2 * math.pi / 4096, 1.0, math.exp(-50.0 * 0.01)]


def test_batch_sensor_errors_name_the_scenario() -> None:
    ctrl = make_controller("DSMC")
    with pytest.raises(ValueError, match=r"scenarios\[1\]\.sensor must be a ditsmc.Sensor"):
        simulate_batch([Scenario(ctrl), Scenario(ctrl, sensor="encoder")], PaperReference(), duration=1.0)
    with pytest.raises(ValueError, match=r"scenarios\[0\]: disturbance.velocity_noise_std does not apply"):
        simulate_batch([Scenario(ctrl, sensor=Sensor(velocity="difference"),
                                 disturbance=Disturbance(velocity_noise_std=0.1))], PaperReference(), duration=1.0)
    with pytest.raises(ValueError, match=r"scenarios\[0\]\.sensor\.angle_noise_std must be a scalar or have shape \(2,\)"):
        simulate_batch([Scenario(ctrl, sensor=Sensor(angle_noise_std=(1e-4, 1e-4, 1e-4)))], PaperReference(),
                       duration=1.0)
    # all zeros is an ideal sensor, dropped before its streams are built: the length is still checked
    with pytest.raises(ValueError, match=r"scenarios\[1\]\.sensor\.velocity_noise_std must be a scalar or have shape \(2,\)"):
        simulate_batch([Scenario(ctrl), Scenario(ctrl, sensor=Sensor(velocity_noise_std=(0.0, 0.0, 0.0, 0.0)))],
                       PaperReference(), duration=1.0)


@pytest.mark.parametrize("sensor", [Sensor(angle_noise_std=(0.0, 0.0, 0.0)), Sensor(angle_noise_std=(1e-4, 1e-4, 1e-4))],
                         ids=["ideal", "noisy"])
def test_simulate_names_the_sensors_field_of_the_wrong_length(sensor) -> None:
    with pytest.raises(ValueError, match=r"^sensor\.angle_noise_std must be a scalar or have shape \(2,\), got shape \(3,\)$"):
        simulate(make_controller("DSMC"), PaperReference(), duration=1.0, sensor=sensor)
