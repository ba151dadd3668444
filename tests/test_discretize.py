"""The discrete model (eq. 2-8): closed forms, scipy as an independent ZOH, finite differences."""

import numpy as np
import pytest
from scipy.signal import cont2discrete

import ditsmc
from ditsmc.discretize import zoh


def test_zoh_of_a_double_integrator_is_the_closed_form():
    # x'' = u: A = [[1, T], [0, 1]], B = [T^2/2, T] (exact; tolerance 1e-15 for rounding).
    T = 0.01
    A, B = zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), T)
    np.testing.assert_allclose(A, [[1, T], [0, 1]], atol=1e-15)
    np.testing.assert_allclose(B, [[T**2 / 2], [T]], atol=1e-15)


@pytest.mark.parametrize("include_gravity", [False, True])
def test_zoh_agrees_with_scipy_cont2discrete(arm, rng, include_gravity):
    for _ in range(10):
        x = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)])
        u = rng.normal(size=2) * 20
        m = ditsmc.discretize(arm, 0.01, q_op=x[:2], qd_op=x[2:], u_op=u, include_gravity=include_gravity)
        Ad, Bd, *_ = cont2discrete((m.A_l, m.B_l, np.eye(4), np.zeros((4, 2))), 0.01, method="zoh")
        np.testing.assert_allclose(m.A, Ad, atol=1e-12, rtol=0)
        np.testing.assert_allclose(m.B, Bd, atol=1e-12, rtol=0)


def test_closed_form_at_rest_equals_the_matrix_exponential(arm, rng):
    # discretize() takes a closed form at qd = 0, u = 0 without gravity; it must equal expm.
    for q in rng.uniform(-3, 3, size=(10, 2)):
        m = ditsmc.discretize(arm, 0.01, q_op=q)
        A, B = zoh(m.A_l, m.B_l, 0.01)
        np.testing.assert_allclose(m.A, A, atol=1e-15)
        np.testing.assert_allclose(m.B, B, atol=1e-15)


@pytest.mark.parametrize("include_gravity", [False, True])
def test_analytic_jacobian_matches_central_differences(arm, rng, include_gravity):
    # Central differences with h = 1e-6 have truncation O(h^2 f''') ~ 1e-11 and rounding
    # ~ eps |f| / h ~ 1e-8 for |f| ~ 50: tolerance 1e-6 absolute.
    def f(x, u):
        q, qd = x[:2], x[2:]
        g = arm.gravity(q) if include_gravity else 0.0
        rhs = u - arm.coriolis_matrix(q, qd) @ qd - g
        return np.concatenate([qd, np.linalg.solve(arm.mass_matrix(q), rhs)])

    h = 1e-6
    for _ in range(20):
        x = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)])
        u = rng.normal(size=2) * 30
        A_l, B_l = arm.dynamics_jacobian(x, u, include_gravity=include_gravity)
        A_fd = np.column_stack([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(4)])
        B_fd = np.column_stack([(f(x, u + h * e) - f(x, u - h * e)) / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(A_l, A_fd, atol=1e-6)
        np.testing.assert_allclose(B_l, B_fd, atol=1e-6)


def test_at_rest_the_jacobian_is_the_finite_difference_one(arm, rng):
    """At q_op with qd = 0, u = 0 and gravity left out (eq. 2), discretize() takes a closed form;
    its A_l and B_l must be the central-difference Jacobian of f(x, u) = [qd, M^-1 (u - C qd)]
    built from the arm's dynamics alone (C qd is quadratic in qd, so d/dqd vanishes at rest),
    and its A, B scipy's ZOH of them.  Tolerance 1e-8: central differences with h = 1e-6 on
    |f| < 1 (rounding eps/h ~ 1e-10, truncation h^2 times the third derivative ~ 1e-11)."""
    def f(x, u):
        q, qd = x[:2], x[2:]
        return np.concatenate([qd, np.linalg.solve(arm.mass_matrix(q), u - arm.coriolis_matrix(q, qd) @ qd)])

    h = 1e-6
    for q in np.r_[[[0.4, 1.2]], rng.uniform(-3, 3, (5, 2))]:
        m = ditsmc.discretize(arm, 0.01, q_op=q)
        x0, u0 = np.r_[q, 0.0, 0.0], np.zeros(2)
        A_fd = np.column_stack([(f(x0 + h * e, u0) - f(x0 - h * e, u0)) / (2 * h) for e in np.eye(4)])
        B_fd = np.column_stack([(f(x0, u0 + h * e) - f(x0, u0 - h * e)) / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(m.A_l, A_fd, rtol=0, atol=1e-8)
        np.testing.assert_allclose(m.B_l, B_fd, rtol=0, atol=1e-8)
        Ad, Bd, *_ = cont2discrete((A_fd, B_fd, np.eye(4), np.zeros((4, 2))), 0.01, method="zoh")
        np.testing.assert_allclose(m.A, Ad, rtol=0, atol=1e-10)
        np.testing.assert_allclose(m.B, Bd, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(m.C, [[1, 0, 0, 0], [0, 1, 0, 0]])


def test_at_relinearizes(arm):
    m = ditsmc.discretize(arm, 0.01).at(np.array([0.0, 2.0]))
    np.testing.assert_allclose(m.B_l[2:], np.linalg.inv(arm.mass_matrix([0.0, 2.0])), rtol=1e-14)


@pytest.mark.parametrize("Ts", [0.0, -0.01, float("nan"), float("inf"), "x"])
def test_bad_sampling_period_names_Ts(arm, Ts):
    with pytest.raises(ValueError, match=r"^Ts must be (> 0|finite|a real number)"):
        ditsmc.discretize(arm, Ts)


def test_bad_operating_point_names_it(arm):
    with pytest.raises(ValueError, match=r"^q_op must have shape \(2,\)"):
        ditsmc.discretize(arm, 0.01, q_op=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"^u_op must be finite"):
        ditsmc.discretize(arm, 0.01, u_op=[np.nan, 0.0])


def test_zoh_of_a_stack_equals_one_at_a_time(arm, rng):
    mats = [arm.dynamics_jacobian(np.r_[rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 2)], rng.normal(size=2))
            for _ in range(5)]
    A, B = zoh(np.stack([a for a, _ in mats]), np.stack([b for _, b in mats]), 0.01)
    for j, (a, b) in enumerate(mats):
        Aj, Bj = zoh(a, b, 0.01)
        np.testing.assert_allclose(A[j], Aj, rtol=0, atol=1e-15)
        np.testing.assert_allclose(B[j], Bj, rtol=0, atol=1e-15)


@pytest.mark.parametrize("Ts", [True, False, 1 + 0j])
def test_Ts_refuses_bools_and_complex_numbers(arm, Ts):
    # before: discretize(arm, Ts=True) was a 1 s period
    with pytest.raises(ValueError, match=r"^Ts must be a real number"):
        ditsmc.discretize(arm, Ts)


@pytest.mark.parametrize("A_l, B_l, Ts, name", [
    ([[800.0]], [[1.0]], 1.0, "A_l"),  # e^800 > 1.8e308
    ([[1.0]], [[1.0]], 1e300, "Ts"),
    ([[0.0]], [[1e308]], 10.0, "B_l"),  # B = 1e308 * 10
])
def test_zoh_refuses_input_whose_exponential_overflows(A_l, B_l, Ts, name):
    """Oracle: e^{a Ts} and int_0^Ts e^{a t} b dt in closed form exceed the largest double.
    Before: a NaN/inf A and B returned silently."""
    with pytest.raises(ValueError, match=rf"^{name} = .* makes the zero-order hold overflow"):
        zoh(np.array(A_l), np.array(B_l), Ts)
    A, B = zoh(np.array([[700.0]]), np.array([[1.0]]), 1.0)  # e^700 = 1.0e304 still fits
    np.testing.assert_allclose(A, [[np.exp(700.0)]], rtol=1e-12)
    np.testing.assert_allclose(B, [[np.expm1(700.0) / 700.0]], rtol=1e-12)


@pytest.mark.parametrize("kw, name", [({"q_op": [0.0, 1.0], "u_op": [0.0, 1e308], "include_gravity": True}, "u_op")])
def test_discretize_names_the_operating_point_that_overflows(arm, kw, name):
    with pytest.raises(ValueError, match=rf"^{name} = .* makes the linearization overflow"):
        ditsmc.discretize(arm, 0.01, **kw)


@pytest.mark.parametrize("kw, says", [
    ({"q_op": [1e300, 0.0]}, r"q_op\[0\] = 1e\+300 rad is beyond \+-100000 rad"),
    ({"q_op": [0.0, -100000.5]}, r"q_op\[1\] = -100000 rad is beyond \+-100000 rad"),  # printed by %g
    ({"qd_op": [1e200, 0.0]}, r"qd_op\[0\] = 1e\+200 rad/s is beyond \+-100000 rad/s"),  # overflowed the Jacobian
])
def test_an_operating_point_beyond_the_angle_bound_is_refused_by_name(arm, kw, says):
    """1e300 rad was accepted (cos(1e300) of an angle whose ulp is 1e284 rad); the bound is the
    compiled engines' largest state bound, 1e5, and the edge itself is accepted."""
    from ditsmc._validation import MAX_ANGLE
    from ditsmc.engine.pack import MAX_STATE_BOUND

    assert MAX_ANGLE == MAX_STATE_BOUND == 1e5
    with pytest.raises(ValueError, match="^" + says + ", where sin and cos of the angles lose accuracy"):
        ditsmc.discretize(arm, 0.01, **kw)
    edge = ditsmc.discretize(arm, 0.01, q_op=[1e5, -1e5], qd_op=[0.0, -1e5])
    assert np.all(np.isfinite(edge.A)) and np.all(np.isfinite(edge.B))


def test_discretize_refuses_a_period_whose_hold_overflows(arm):
    # closed form: Ts^2 / 2 M^-1 overflows (Python's float ** raised OverflowError before)
    with pytest.raises(ValueError, match=r"^Ts = 1e\+300 makes the linearization overflow"):
        ditsmc.discretize(arm, 1e300)


def test_at_refuses_a_wrong_shape(model):
    with pytest.raises(ValueError, match=r"^q must have shape \(2,\)"):
        model.at(np.zeros(3))
