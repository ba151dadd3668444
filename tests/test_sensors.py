"""The sensor model (ditsmc.sensors): exact quantization, differenced velocity, seeding, wiring."""

import math

import numpy as np
import pytest

import ditsmc
from ditsmc.paper import make_controller, setup
from ditsmc.sensors import Sensor, quantize


def test_quantization_hand_cases_exact():
    # 8 counts per revolution: Delta = pi / 4 = 0.785398...
    d = math.pi / 4
    q = np.array([0.0, 0.39, 0.4, -0.39, -0.4, 1.2, 2 * math.pi + 0.1])
    expected = np.array([0.0, 0.0, d, 0.0, -d, 2 * d, 8 * d])
    np.testing.assert_array_equal(quantize(q, 8), expected)


def test_quantization_is_the_nearest_count_ties_upwards():
    counts = 4096
    delta = 2 * math.pi / counts
    q = np.random.default_rng(0).uniform(-7, 7, 10_000)
    m = quantize(q, counts)
    k = np.round(m / delta)
    np.testing.assert_array_equal(m, delta * k)  # every reading is exactly a whole number of counts
    assert np.max(np.abs(m - q)) <= delta / 2 * (1 + 1e-12)
    # and the nearest one: the neighbouring counts are farther from q
    assert np.all(np.abs(delta * (k + 1) - q) >= np.abs(m - q))
    assert np.all(np.abs(delta * (k - 1) - q) >= np.abs(m - q))
    # a tie: with 4 counts per revolution (Delta = pi / 2), +-pi/4 is exactly half a count
    np.testing.assert_array_equal(quantize(np.array([math.pi / 4, -math.pi / 4]), 4), [math.pi / 2, 0.0])


def test_differenced_velocity_and_its_filter():
    Ts = 0.01
    x = [np.array([0.0, 0.0, 5.0, 5.0]), np.array([0.01, 0.02, 5.0, 5.0]), np.array([0.03, 0.02, 5.0, 5.0])]
    raw = Sensor(velocity="difference").stream(n_joints=2, Ts=Ts, seed=0)
    got = [raw.measure(xi) for xi in x]
    np.testing.assert_allclose(got[0], [0.0, 0.0, 0.0, 0.0])  # no earlier angle: v(0) = 0
    np.testing.assert_allclose(got[1], [0.01, 0.02, 1.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(got[2], [0.03, 0.02, 2.0, 0.0], atol=1e-12)
    bw = math.log(2) / Ts  # a = 1/2
    filt = Sensor(velocity="difference", velocity_filter_bandwidth=bw).stream(n_joints=2, Ts=Ts, seed=0)
    got = [filt.measure(xi) for xi in x]
    np.testing.assert_allclose(got[1][2:], [0.5, 1.0], atol=1e-12)
    np.testing.assert_allclose(got[2][2:], [0.5 * 0.5 + 0.5 * 2.0, 0.5 * 1.0 + 0.0], atol=1e-12)


def test_noise_level_and_its_own_seed_stream():
    s = Sensor(angle_noise_std=1e-3).stream(n_joints=2, Ts=0.01, seed=7)
    z = np.array([s.measure(np.zeros(4)) for _ in range(20_000)])
    assert abs(z[:, :2].std() / 1e-3 - 1) < 0.02  # 20,000 x 2 draws: the std's own spread is 0.5 %
    np.testing.assert_array_equal(z[:, 2:], 0.0)
    # the third child of SeedSequence(seed), independent of the disturbance's two streams
    expect = np.random.default_rng(np.random.SeedSequence(7).spawn(3)[2]).standard_normal(4)
    np.testing.assert_array_equal(z[0], [1e-3 * expect[0], 1e-3 * expect[1], 0.0, 0.0])


def test_simulate_records_what_the_controller_saw_and_keeps_the_torque_noise():
    ref = setup("paper").reference
    dist = ditsmc.Disturbance(torque_noise_std=0.039)
    sensor = Sensor(angle_noise_std=1e-4, counts_per_rev=2**16)
    r = ditsmc.simulate(make_controller("ADITSMC"), ref, duration=1.0, disturbance=dist, sensor=sensor, seed=4)
    plain = ditsmc.simulate(make_controller("ADITSMC"), ref, duration=1.0, disturbance=dist, seed=4)
    assert r.config["engine"] == "compiled" and r.config["sensor"]["counts_per_rev"] == 2**16
    np.testing.assert_array_equal(r.d, plain.d)  # switching the sensor on changes no torque draw
    seen = r.internals["measured"]
    assert seen.shape == (100, 4)
    delta = 2 * math.pi / 2**16
    np.testing.assert_array_equal(seen[:, :2], delta * np.round(seen[:, :2] / delta))
    assert np.max(np.abs(seen[:, :2] - r.x[:, :2])) < delta / 2 + 6e-4  # quantum + 6 sigma
    np.testing.assert_array_equal(seen[:, 2:], r.x[:, 2:])  # velocity measured exactly
    again = ditsmc.simulate(make_controller("ADITSMC"), ref, duration=1.0, disturbance=dist, sensor=sensor, seed=4)
    np.testing.assert_array_equal(again.x, r.x)


def test_ideal_sensor_changes_nothing_and_a_sensor_runs_compiled():
    ref = setup("paper").reference
    a = ditsmc.simulate(make_controller("DSMC"), ref, duration=1.0, sensor=Sensor())
    b = ditsmc.simulate(make_controller("DSMC"), ref, duration=1.0)
    np.testing.assert_array_equal(a.x, b.x)
    # a sensor runs where the run without it runs: compiled (tests/test_sensor_engine.py)
    r = ditsmc.simulate(make_controller("DSMC"), ref, duration=1.0, sensor=Sensor(angle_noise_std=1e-4))
    assert r.config["engine"] == "compiled" and r.config["sensor"]["angle_noise_std"] == 1e-4


def test_bad_sensor_options_are_named():
    with pytest.raises(ValueError, match="angle_noise_std"):
        Sensor(angle_noise_std=-1.0)
    with pytest.raises(ValueError, match="counts_per_rev"):
        Sensor(counts_per_rev=0)
    with pytest.raises(ValueError, match="velocity"):
        Sensor(velocity="tacho")
    with pytest.raises(ValueError, match="velocity_filter_bandwidth applies only"):
        Sensor(velocity_filter_bandwidth=50.0)
    with pytest.raises(ValueError, match="velocity_noise_std applies only"):
        Sensor(velocity="difference", velocity_noise_std=0.1)
    with pytest.raises(ValueError, match="sensor must be"):
        ditsmc.simulate(make_controller("DSMC"), setup("paper").reference, duration=1.0, sensor="encoder")
    with pytest.raises(ValueError, match="velocity_noise_std does not apply"):
        ditsmc.simulate(make_controller("DSMC"), setup("paper").reference, duration=1.0,
                        sensor=Sensor(velocity="difference"),
                        disturbance=ditsmc.Disturbance(velocity_noise_std=0.1))
