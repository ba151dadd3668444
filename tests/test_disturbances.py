"""Disturbances: the drawn noise has the distribution asked for (statistical tests with stated
confidence), seeds and chunks give the same draws.

The seeds are fixed, so each test is deterministic; the confidence says how rarely a correct
implementation would fail it with another seed.  With N = 400,000 draws a standard deviation is
estimated to 1/sqrt(2N) = 0.11 % (one standard error); the acceptance interval at confidence
1 - 1e-6 is +-0.55 %, so a level off by 1 % fails (checked below) and one off by 10 % is 90
standard errors away.
"""

import numpy as np
import pytest
from scipy import stats

from ditsmc import Disturbance

N = 400_000
ALPHA = 1e-6  # two-sided false-alarm probability per check: z = 4.89


def _chi2_interval(n):
    """Acceptance interval of sum(x^2)/sigma^2 ~ chi2(n) (zero mean known) at confidence 1 - ALPHA."""
    return stats.chi2.ppf(ALPHA / 2, n), stats.chi2.ppf(1 - ALPHA / 2, n)


def _check_white_gaussian(x, sd):
    """Columns of ``x`` are independent N(0, sd_i^2) sequences, at confidence 1 - ALPHA per check."""
    n = x.shape[0]
    lo, hi = _chi2_interval(n)
    z = stats.norm.isf(ALPHA / 2)
    for i, s in enumerate(sd):
        col = x[:, i]
        ss = np.sum(col**2) / s**2
        assert lo < ss < hi, (i, np.sqrt(ss / n))  # the level: sample std / sd within 0.55 %
        assert abs(col.mean()) < z * s / np.sqrt(n), i  # zero mean
        assert stats.kstest(col / s, "norm", method="asymp").pvalue > ALPHA, i  # Gaussian of that sd
        r1 = np.corrcoef(col[1:], col[:-1])[0, 1]  # white: lag-1 correlation ~ N(0, 1/n)
        assert abs(r1) < z / np.sqrt(n), i
    c = np.corrcoef(x.T)[np.triu_indices(x.shape[1], 1)]  # channels independent of each other
    assert np.all(np.abs(c) < z / np.sqrt(n))


def test_torque_noise_has_the_standard_deviation_asked_for():
    dist = Disturbance(torque_noise_std=(0.039, 0.5))
    s = dist.sample(n_steps=N, n_joints=2, Ts=0.01, seed=0)
    _check_white_gaussian(s.d, [0.039, 0.5])
    assert np.all(s.noise == 0)


def test_a_scalar_level_applies_to_every_joint():
    s = Disturbance(torque_noise_std=0.05).sample(n_steps=N, n_joints=3, Ts=0.01, seed=1)
    _check_white_gaussian(s.d, [0.05] * 3)


def test_measurement_noise_has_the_standard_deviations_asked_for():
    dist = Disturbance(position_noise_std=(1e-5, 2e-4), velocity_noise_std=(3e-3, 0.1))
    s = dist.sample(n_steps=N, n_joints=2, Ts=0.01, seed=2)
    _check_white_gaussian(s.noise, [1e-5, 2e-4, 3e-3, 0.1])
    assert np.all(s.d == 0)


def test_a_level_off_by_one_percent_would_be_seen():
    """The power of the level check: the same draws scaled by 1.01 fall outside the interval."""
    s = Disturbance(torque_noise_std=0.039).sample(n_steps=N, n_joints=2, Ts=0.01, seed=0)
    lo, hi = _chi2_interval(N)
    for col in s.d.T:
        assert lo < np.sum(col**2) / 0.039**2 < hi
        assert not lo < np.sum((1.01 * col) ** 2) / 0.039**2 < hi
        assert not lo < np.sum((0.99 * col) ** 2) / 0.039**2 < hi


def test_load_adds_a_step_on_top_of_the_noise():
    """From load_time on, d = noise + load: the mean moves by the load, the spread stays."""
    dist = Disturbance(torque_noise_std=0.1, load=(5.0, -1.0), load_time=10.0)
    s = dist.sample(n_steps=N, n_joints=2, Ts=0.01, seed=3)
    before, after = s.d[:1000], s.d[1000:] - np.array([5.0, -1.0])
    _check_white_gaussian(after, [0.1, 0.1])
    assert np.abs(before).max() < 6 * 0.1  # no load before 10 s (1000 samples; 6 sd: P < 2e-9 per draw)
    same = Disturbance(torque_noise_std=0.1).sample(n_steps=N, n_joints=2, Ts=0.01, seed=3)
    np.testing.assert_array_equal(s.d[:1000], same.d[:1000])
    np.testing.assert_allclose(s.d[1000:], same.d[1000:] + [5.0, -1.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("seed", [0, 7])
def test_the_same_seed_gives_the_same_draws(seed):
    dist = Disturbance(torque_noise_std=0.039, velocity_noise_std=1e-3)
    a = dist.sample(n_steps=1000, n_joints=2, Ts=0.01, seed=seed)
    b = dist.sample(n_steps=1000, n_joints=2, Ts=0.01, seed=seed)
    c = dist.sample(n_steps=1000, n_joints=2, Ts=0.01, seed=seed + 1)
    np.testing.assert_array_equal(a.d, b.d)
    np.testing.assert_array_equal(a.noise, b.noise)
    assert not np.any(a.d == c.d)
