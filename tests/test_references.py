"""References (§4.2, §4.3): the velocities are the derivatives of the angles, checked by finite
differences of the angles alone; values at hand-picked times against the printed formulas."""

import numpy as np
import pytest

from ditsmc import ComplexReference, FunctionReference, PaperReference, SampledReference

H = 2.0**-10  # s; the times are multiples of H, so t +- H and t +- 2H are exact in binary
T = np.r_[0.0, np.round(np.random.default_rng(0).uniform(0, 600, 200) / H) * H]


def fd_derivative(ref, t, h=H):
    """Fourth-order central difference of the angles, (-q(t+2h) + 8q(t+h) - 8q(t-h) + q(t-2h))/(12h).

    Truncation h^4 |q^(5)| / 30 <= 3e-13 (|q^(5)| <= 7.1 rad/s^5 for the fastest reference below).
    Rounding: the argument w t is rounded to ulp(w t) <= 2.3e-13 rad for t <= 600 s (w <= 1.7),
    so each q carries up to |a| 2.3e-13 and the quotient 18/(12 h) of that, 3.5e-10 at worst.
    Tolerance 1e-9 rad/s (measured 3e-11); a wrong sign or factor in qd is off by > 1e-2."""
    def q(s):
        return ref(s)[0]
    return (-q(t + 2 * h) + 8 * q(t + h) - 8 * q(t - h) + q(t - 2 * h)) / (12 * h)


@pytest.mark.parametrize("ref", [PaperReference(), ComplexReference(), PaperReference(omega=0.3),
                                 ComplexReference(a=1.0, w1=0.5, b=-0.5, w2=1.7)])
def test_velocities_are_the_derivatives_of_the_angles(ref):
    q, qd = ref(T)
    assert q.shape == qd.shape == (T.size, 2)
    np.testing.assert_allclose(qd, fd_derivative(ref, T), rtol=0, atol=1e-9)
    assert np.abs(qd).max() > 1e-2  # not trivially zero


def test_paper_reference_is_the_printed_formula():
    """q1r = sin(w t), q2r = cos(w t), w = 0.008 pi (§4.2): (0, 1) at t = 0, (1, 0) a quarter
    period (62.5 s) later, a period of 250 s."""
    ref = PaperReference()
    q, qd = ref(np.array([0.0, 62.5, 125.0, 250.0]))
    np.testing.assert_allclose(q, [[0, 1], [1, 0], [0, -1], [0, 1]], atol=1e-15)
    w = 0.008 * np.pi
    np.testing.assert_allclose(qd, [[w, 0], [0, -w], [-w, 0], [w, 0]], atol=1e-17)


def test_complex_reference_is_the_printed_formula():
    """q_ir = 3 sin(0.035 t) + 2 cos(0.087 t) on both joints (§4.3): 2 rad at t = 0 with
    velocity 3 x 0.035 = 0.105 rad/s."""
    q, qd = ComplexReference()(np.array([0.0, 10.0]))
    np.testing.assert_allclose(q[0], [2.0, 2.0], rtol=1e-15)
    np.testing.assert_allclose(qd[0], [0.105, 0.105], rtol=1e-15)
    np.testing.assert_allclose(q[1], 3 * np.sin(0.35) + 2 * np.cos(0.87), rtol=1e-15)


def test_function_reference_differentiates_angles_only_functions():
    """fn(t) -> q only: qd by central differences of step h = 1e-6 s; against the closed-form
    derivative, error h^2 |q'''|/6 (5e-12, |q'''| <= 27) plus rounding: t +- h is rounded to
    ulp(5) = 9e-16, which changes the step by 9e-10 of itself (measured 1.3e-9 on |qd| <= 3).
    Tolerance 5e-9 rad/s."""
    ref = FunctionReference(lambda t: np.stack([np.sin(2 * t), np.cos(3 * t)], axis=-1))
    t = np.linspace(-5, 5, 101)
    q, qd = ref(t)
    np.testing.assert_allclose(q[:, 0], np.sin(2 * t), rtol=0, atol=0)
    np.testing.assert_allclose(qd, np.stack([2 * np.cos(2 * t), -3 * np.sin(3 * t)], axis=-1), rtol=0, atol=5e-9)


def test_sampled_reference_default_velocity_is_the_derivative():
    """np.gradient on 1 ms samples of sin(t): second order inside (error h^2/6 = 2e-7),
    first order at the two ends (h/2 = 5e-4); linear interpolation between samples adds h^2/8 to
    q.  Checked between the ends against the closed form."""
    ts = np.arange(0, 10.0001, 1e-3)
    ref = SampledReference(ts, np.stack([np.sin(ts), np.cos(ts)], axis=-1))
    t = np.linspace(0.01, 9.99, 777)
    q, qd = ref(t)
    np.testing.assert_allclose(q, np.stack([np.sin(t), np.cos(t)], axis=-1), rtol=0, atol=2e-7)
    np.testing.assert_allclose(qd, np.stack([np.cos(t), -np.sin(t)], axis=-1), rtol=0, atol=3e-7)
