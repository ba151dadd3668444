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


# ---------------------------------------------------------------- batch seeding
SEEDS = [0, 1, 2, 7, 41, 1000, 2**31 - 1, 2**31, 2**32 - 1, 2**32, 2**32 + 1, 2**53 + 3, 2**63, 2**64 - 1]


@pytest.mark.parametrize("child", [0, 1])
def test_spawned_states_equal_numpys_seedsequence_bit_for_bit(child):
    """The vectorized hash against NumPy's own ``SeedSequence(seed).spawn(2)[child]``: the
    PCG64 seed words are equal for every word boundary of the seed (0, 2^32, 2^64 - 1) and
    for 3,000 consecutive and 3,000 random 64-bit seeds."""
    from ditsmc.disturbances import spawned_states

    rng = np.random.default_rng(12)
    seeds = SEEDS + list(range(3, 3003)) + [int(x) for x in rng.integers(0, 2**64, 3000, dtype=np.uint64)]
    want = np.array([np.random.SeedSequence(s).spawn(2)[child].generate_state(4, np.uint64) for s in seeds])
    np.testing.assert_array_equal(spawned_states(seeds, child), want)


def test_sibling_streams_draw_what_their_own_streams_draw():
    """Streams seeded together (the batch's way) against ``Disturbance.stream`` per seed:
    the same torque and measurement draws over two chunks, seeds past 64 bits included (those
    take NumPy's path); a stream without noise gets no generator."""
    dist = Disturbance(torque_noise_std=[0.1, 0.2], velocity_noise_std=1e-3, load=0.5, load_time=0.02)
    seeds = SEEDS + [2**64, 2**100 + 5]
    template = dist.stream(n_joints=2, Ts=0.01, seed=99)
    for seed, sib in zip(seeds, template.siblings(seeds)):
        own = dist.stream(n_joints=2, Ts=0.01, seed=seed)
        for k0, count in ((0, 5), (5, 7)):
            a, b = sib.draw(k0, count), own.draw(k0, count)
            np.testing.assert_array_equal(a.d, b.d)
            np.testing.assert_array_equal(a.noise, b.noise)
    quiet = Disturbance(load=1.0).stream(n_joints=2, Ts=0.01, seed=0).siblings([3, 4])
    assert all(s._torque is None and s._meas is None for s in quiet)
    np.testing.assert_array_equal(quiet[0].draw(0, 3).d, np.ones((3, 2)))


def test_the_compiled_draws_equal_numpys_and_leave_the_generator_where_numpy_would():
    """``_scaled_normals`` (numba on the generator's state) against ``standard_normal(out=)``
    then ``*= sd``: equal bit for bit over 200,000 draws in shapes (K, 2) and (K, 4) with a
    zero level, and both generators' next draw equal afterwards (the state advanced alike)."""
    from ditsmc.disturbances import _scaled_normals

    for shape, sd in (((50_000, 2), np.array([0.039, 0.5])), ((25_000, 4), np.array([1e-3, 0.0, 2.0, 7.0]))):
        a, b = np.random.default_rng(3), np.random.default_rng(3)
        got, want = np.empty(shape), np.empty(shape)
        _scaled_normals(a, sd, got)
        b.standard_normal(out=want)
        want *= sd
        np.testing.assert_array_equal(got, want)
        assert np.signbit(got).tolist() == np.signbit(want).tolist()  # -0.0 where sd is 0
        assert a.standard_normal() == b.standard_normal()
    # short chunks go NumPy's way, long ones compiled: one stream through both, in turns
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    sd = np.array([0.039, 0.039])
    for rows in (3, 2048, 1, 600, 511, 512, 4096):
        got, want = np.empty((rows, 2)), np.empty((rows, 2))
        _scaled_normals(a, sd, got)
        b.standard_normal(out=want)
        want *= sd
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("load_time", [1e300, 1e308])
def test_a_load_that_starts_after_any_run_never_applies(load_time):
    """load_time / Ts past a float (1e308 s) was an OverflowError, and past an int64 (1e300 s) one
    in the compiled single-run kernel: such a load starts at sample 2**62, and the run equals the
    run without it, bit for bit."""
    import ditsmc

    ctrl = ditsmc.ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01))
    late = ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=0.5,
                           disturbance=ditsmc.Disturbance(load=5.0, load_time=load_time))
    none = ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=0.5)
    assert np.array_equal(late.x, none.x) and not late.d.any()
    assert ditsmc.Disturbance(load=5.0, load_time=load_time).stream(n_joints=2, Ts=0.01, seed=0).load_start == 2**62
