"""The arm (eq. 1, 57-60) against invariants and against MuJoCo as an independent implementation."""

import numpy as np
import pytest

import ditsmc
from ditsmc.mjcf import two_link_mjcf
from ditsmc.plant import _two_link_rhs, make_sample_map


def random_states(rng, n=50):
    q = rng.uniform(-np.pi, np.pi, size=(n, 2))
    qd = rng.uniform(-3, 3, size=(n, 2))
    return q, qd


def test_defaults_are_the_papers(arm):
    assert (arm.v, arm.q01, arm.q02, arm.g) == (13.33, 8.98, 8.75, 9.8)
    assert (arm.g1, arm.g2) == (15.0, 8.75)


def test_from_links_gives_the_papers_lumped_parameters(arm):
    # The physical arm of the analysis note; exact up to float rounding (1e-12).
    phys = ditsmc.TwoLinkArm.from_links()
    for name in ("v", "q01", "q02", "g1", "g2", "g"):
        assert getattr(phys, name) == pytest.approx(getattr(arm, name), abs=1e-12)


def test_mass_matrix_is_the_inverse_dynamics_one(arm, rng, tmp_path):
    """M(q) column by column from pinocchio's inverse dynamics (RNEA) on the physical arm of the
    MJCF: M e_j = ID(q, 0, e_j) - ID(q, 0, 0).  The oracle fills M12 and M21 from different
    columns, so this checks the symmetry our code writes from one variable, and every entry.
    Tolerance 1e-12 absolute on entries up to 40 kg m^2 (measured 1.4e-14); M positive definite
    (Cholesky) at every q."""
    pin = pytest.importorskip("pinocchio")
    path = tmp_path / "arm.xml"
    path.write_text(two_link_mjcf())
    pm = pin.buildModelFromMJCF(str(path))
    data = pm.createData()
    zero = np.zeros(2)
    for q in rng.uniform(-10, 10, size=(200, 2)):
        bias = pin.rnea(pm, data, q, zero, zero).copy()  # gravity only: cancels below
        oracle = np.column_stack([pin.rnea(pm, data, q, zero, e) - bias for e in np.eye(2)])
        M = arm.mass_matrix(q)
        np.testing.assert_allclose(M, oracle, rtol=0, atol=1e-12)
        np.linalg.cholesky(M)  # raises unless symmetric positive definite


@pytest.mark.parametrize("form, skew", [("consistent", True), ("printed", False)])
def test_mdot_minus_2c_skew_symmetric_only_with_the_2(rng, form, skew):
    # dM/dt = (dM/dq2) qd2; N = dM/dt - 2C must satisfy N + N^T = 0 (to rounding, 1e-12).
    arm = ditsmc.TwoLinkArm(m11=form)
    worst = 0.0
    for q, qd in zip(*random_states(rng)):
        N = arm._mass_matrix_dq2(q) * qd[1] - 2 * arm.coriolis_matrix(q, qd)
        worst = max(worst, np.abs(N + N.T).max())
    assert (worst < 1e-12) == skew


def test_energy_conserved_without_torque(arm):
    # RK4 with h = 1 ms over 5 s of free swinging: the energy drifts by the integrator's O(h^4)
    # truncation, measured 2.4e-10 relative (rounding over 5000 steps is ~1e-13); asserted
    # 1e-9.  A wrong term of eq. 57-60 (a missing 2 in M11, a sign in C or G) breaks energy
    # conservation at order 1.
    step = make_sample_map(arm, 0.01, substeps=10)
    x = np.array([0.3, -0.7, 1.0, -0.5])
    e0 = arm.energy(x)
    for _ in range(500):
        x = step(x, np.zeros(2))
    assert abs(arm.energy(x) - e0) <= 1e-9 * abs(e0)


def test_printed_m11_is_indefinite_near_q2_zero():
    # det M = v q01 - q01 q02 cos q2 - q02^2 cos^2 q2 for the printed M11: -35.4 at q2 = 0,
    # zero at cos q2 = 0.838 (q2 = 0.576 rad); hand-computed from the paper's values.
    arm = ditsmc.TwoLinkArm(m11="printed")
    assert np.linalg.det(arm.mass_matrix([0.0, 0.0])) == pytest.approx(-35.44, abs=0.01)
    assert np.linalg.det(arm.mass_matrix([0.0, 0.7])) > 0
    assert np.linalg.det(arm.mass_matrix([0.0, 0.5])) < 0


def test_scalar_rhs_matches_forward_dynamics(arm, rng):
    f = _two_link_rhs(arm)
    for q, qd in zip(*random_states(rng)):
        tau = rng.normal(size=2) * 50
        x = np.concatenate([q, qd])
        np.testing.assert_allclose(f(*x, *tau), arm.forward_dynamics(x, tau), rtol=1e-12, atol=1e-12)


def test_payload_adds_a_point_mass():
    # A point mass m at r on link 2 equals from_links with m2' = m2 + m, lc2' = (m2 lc2 + m r)/m2',
    # I2' = I2 + m2 (lc2 - lc2')^2 + m (r - lc2')^2 (parallel axes): the same arm.
    m, r = 2.0, 1.0
    a = ditsmc.TwoLinkArm.from_links().with_payload(m, distance=r)
    m2 = 10 + m
    lc2 = (10 * 0.875 + m * r) / m2
    I2 = 1.32375 + 10 * (0.875 - lc2) ** 2 + m * (r - lc2) ** 2
    b = ditsmc.TwoLinkArm.from_links(m2=m2, lc2=lc2, I2=I2)
    for name in ("v", "q01", "q02", "g1", "g2"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-12)


def test_a_payload_that_overflows_the_inertia_is_refused_by_name():
    """1e308 kg: v q01 - q02^2 raised OverflowError from inside the arm's check."""
    with pytest.raises(ValueError, match=r"^mass=1e\+308 kg at distance=0\.875 m overflows the arm's inertia"):
        ditsmc.TwoLinkArm().with_payload(1e308)


def test_bad_parameters_name_the_argument():
    with pytest.raises(ValueError, match=r"^v must be > 0"):
        ditsmc.TwoLinkArm(v=-1)
    with pytest.raises(ValueError, match=r"^m11 must be one of 'consistent', 'printed'"):
        ditsmc.TwoLinkArm(m11="other")
    with pytest.raises(ValueError, match=r"^v=13\.33, q01=8\.98, q02=20\.0 give a mass matrix that is not positive definite"):
        ditsmc.TwoLinkArm(q02=20.0)
    with pytest.raises(ValueError, match=r"^m1 must be finite"):
        ditsmc.TwoLinkArm.from_links(m1=float("nan"))




@pytest.mark.parametrize("call, message", [
    (lambda a: a.mass_matrix(np.zeros(3)), r"^q must have shape \(2,\) or \(\.\.\., 2\), got shape \(3,\)"),
    (lambda a: a.mass_matrix(np.zeros((5, 3))), r"^q must have shape \(2,\) or \(\.\.\., 2\)"),
    (lambda a: a.mass_matrix(0.0), r"^q must have shape \(2,\) or \(\.\.\., 2\), got shape \(\)"),
    (lambda a: a.mass_matrix([np.nan, 0.0]), r"^q must be finite"),
    (lambda a: a.coriolis_matrix(np.zeros(3), np.zeros(2)), r"^q must have shape \(2,\)"),
    (lambda a: a.coriolis_matrix(np.zeros(2), np.zeros(4)), r"^qd must have shape \(2,\)"),
    (lambda a: a.gravity(np.zeros(3)), r"^q must have shape \(2,\)"),
    (lambda a: a.energy(np.zeros(5)), r"^x must have shape \(4,\)"),
    (lambda a: a.forward_dynamics(np.zeros(3), np.zeros(2)), r"^x must have shape \(4,\)"),
    (lambda a: a.forward_dynamics(np.zeros(4), np.zeros(3)), r"^tau must have shape \(2,\)"),
    (lambda a: a.forward_dynamics(np.zeros(4), [np.inf, 0.0]), r"^tau must be finite"),
    (lambda a: a.dynamics_jacobian(np.zeros(5), np.zeros(2)), r"^x must have shape \(4,\)"),
])
def test_wrong_shapes_are_refused_not_read_in_part(arm, call, message):
    """Before, mass_matrix(np.zeros(3)) returned a 2x2 matrix (it read q[1], ignored the rest)."""
    with pytest.raises(ValueError, match=message):
        call(arm)


@pytest.mark.parametrize("x, tau, name", [
    ([0.0, 1.0, 1e200, 1e200], [0.0, 0.0], "x"),  # qd^2 = 1e400 in C(q, qd) qd
    ([0.0, 0.0, 0.0, 0.0], [1e308, -1e308], "tau"),  # M^-1 tau: 9e308
])
def test_forward_dynamics_refuses_input_that_overflows(arm, x, tau, name):
    """Finite arguments whose derivative is not finite: a ValueError naming the larger one,
    not the NaN returned before."""
    with pytest.raises(ValueError, match=rf"^{name} = \[.*\] makes the dynamics overflow"):
        arm.forward_dynamics(np.array(x), np.array(tau))
    if name == "x":  # (the Jacobian of the tau case is finite: 2e307 at most)
        with pytest.raises(ValueError, match=r"^x = \[.*\] makes the dynamics' Jacobian overflow"):
            arm.dynamics_jacobian(np.array(x), np.array(tau))


def test_an_overflowing_plant_is_a_diverged_run_not_an_error(arm):
    """Between samples an overflow means the run diverged: the plant map of an arm that goes
    through forward_dynamics (a subclass, so not the scalar fast path) returns a NaN state,
    which the simulator reports with its step, as it does for the stock arm."""
    from ditsmc.plant import make_sample_map

    class Heavier(ditsmc.TwoLinkArm):
        def gravity(self, q):
            return 2.0 * super().gravity(q)

    for plant in (arm, Heavier()):
        for integrator in ("rk4", "dop853"):
            step = make_sample_map(plant, 0.01, integrator=integrator)
            assert np.isnan(step(np.array([0.0, 1.0, 1e200, 1e200]), np.zeros(2))).all()
            assert np.isnan(step(np.zeros(4), np.array([np.inf, 0.0]))).all()
            assert np.isfinite(step(np.zeros(4), np.zeros(2))).all()


def _full_inertia(mujoco, m, d, out):
    """mj_fullM's signature changed in MuJoCo 4 (m, d, dst); 3.x took (m, dst, qM)."""
    try:
        mujoco.mj_fullM(m, d, out)
    except TypeError:
        mujoco.mj_fullM(m, out, d.qM)


def test_against_mujoco(arm, rng):
    """M, C qd + G against MuJoCo's own Lagrangian (mj_fullM, qfrc_bias) at random states.

    Tolerance 1e-10 (relative to entries of order 1-300): both are exact rigid-body algorithms
    in double precision; the paper's rounded inertias are exact for this physical arm.
    """
    mujoco = pytest.importorskip("mujoco")
    m = mujoco.MjModel.from_xml_string(two_link_mjcf())
    d = mujoco.MjData(m)
    for q, qd in zip(*random_states(rng)):
        d.qpos[:] = q
        d.qvel[:] = qd
        mujoco.mj_forward(m, d)
        M = np.zeros((2, 2))
        _full_inertia(mujoco, m, d, M)
        np.testing.assert_allclose(M, arm.mass_matrix(q), rtol=1e-10, atol=1e-10)
        bias = arm.coriolis_matrix(q, qd) @ qd + arm.gravity(q)
        np.testing.assert_allclose(d.qfrc_bias, bias, rtol=1e-10, atol=1e-10)
        tau = rng.normal(size=2) * 30
        d.qfrc_applied[:] = tau
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qacc, arm.forward_dynamics(np.concatenate([q, qd]), tau)[2:], rtol=1e-9, atol=1e-9)
        d.qfrc_applied[:] = 0


def test_mass_matrix_of_a_stack_equals_one_at_a_time(arm, rng):
    q = rng.uniform(-4, 4, size=(7, 3, 2))
    stack = arm.mass_matrix(q)
    assert stack.shape == (7, 3, 2, 2)
    for idx in np.ndindex(7, 3):
        np.testing.assert_array_equal(stack[idx], arm.mass_matrix(q[idx]))
