"""The plant between samples (eq. 1 with the torque held): the fixed-step integrator is RK4,
shown by its order of convergence against a tight DOP853 solution and, on a linear plant, by
one step against RK4's closed form."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import ditsmc
from ditsmc.plant import make_sample_map

X0 = np.array([0.3, -0.7, 2.0, -3.0])  # rad, rad/s: a fast swing, so the errors are well above rounding
TAU = np.array([40.0, -25.0])  # N*m


class OverriddenArm(ditsmc.TwoLinkArm):
    """The same dynamics through the generic path (a subclass that overrides forward_dynamics
    is not the stock arm, so make_sample_map integrates it with its array RK4)."""

    def forward_dynamics(self, x, tau):
        return super().forward_dynamics(x, tau)


@pytest.mark.parametrize("arm", [ditsmc.TwoLinkArm(), OverriddenArm()], ids=["stock", "generic"])
def test_rk4_converges_at_fourth_order(arm):
    """One sample of Ts = 0.1 s with 4, 8, 16 substeps against DOP853 at rtol 1e-13 (its own
    error is ~1e-13, 2e-5 of the smallest RK4 error here, 2.5e-9): each halving of h divides
    the error by 2^p with p = 4.00 +- 0.01 measured; asserted |p - 4| < 0.1.  A third-order
    method (e.g. k4 built from k2) gives p = 3, a second-order one p = 2."""
    exact = solve_ivp(lambda t, y: arm.forward_dynamics(y, TAU), (0.0, 0.1), X0, method="DOP853",
                      rtol=1e-13, atol=1e-14).y[:, -1]
    errors = [np.abs(make_sample_map(arm, 0.1, substeps=n)(X0, TAU) - exact).max() for n in (4, 8, 16)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 4.0) < 0.1), orders
    assert errors[-1] > 1e4 * 1e-13  # far above the reference's own error


class LinearArm:
    """qdd = -K q - C qd + tau: x' = A x + B tau with constant A, B (an Arm by protocol)."""

    n_joints = 2
    joint_names = ("j1", "j2")
    torque_limits = position_limits = None
    damping = friction = armature = np.zeros(2)
    K = np.diag([100.0, 40.0])
    C = np.array([[2.0, 0.5], [0.5, 1.0]])

    @property
    def A(self):
        return np.block([[np.zeros((2, 2)), np.eye(2)], [-self.K, -self.C]])

    B = np.vstack([np.zeros((2, 2)), np.eye(2)])

    def mass_matrix(self, q):
        return np.eye(2)

    def coriolis_matrix(self, q, qd):
        return self.C

    def gravity(self, q):
        return self.K @ q

    def forward_dynamics(self, x, tau):
        return self.A @ x + self.B @ tau

    def dynamics_jacobian(self, x, tau, *, include_gravity=True):
        return self.A, self.B


@pytest.mark.parametrize("substeps", [1, 3])
def test_rk4_on_a_linear_plant_is_its_closed_form(substeps):
    """For x' = A x + B tau, one RK4 step of size h is exactly
    x+ = P(hA) x + h Q(hA) B tau with P(Z) = I + Z + Z^2/2 + Z^3/6 + Z^4/24 and
    Q(Z) = I + Z/2 + Z^2/6 + Z^3/24 (the Taylor series of e^Z and (e^Z - I)/Z cut after the
    terms RK4 matches).  Here |hA| ~ 1, so every term matters; tolerance 1e-13 of |x|
    (rounding of a few matrix products)."""
    arm = LinearArm()
    Ts = 0.1
    h = Ts / substeps
    Z = h * arm.A
    eye = np.eye(4)
    P = eye + Z + Z @ Z / 2 + Z @ Z @ Z / 6 + Z @ Z @ Z @ Z / 24
    Q = eye + Z / 2 + Z @ Z / 6 + Z @ Z @ Z / 24
    x = X0.copy()
    for _ in range(substeps):
        x = P @ x + h * Q @ arm.B @ TAU
    got = make_sample_map(arm, Ts, substeps=substeps)(X0, TAU)
    np.testing.assert_allclose(got, x, rtol=0, atol=1e-13 * np.abs(x).max())
    # and it is RK4, not the exact flow: the gap to expm is the O(h^5) truncation
    from scipy.linalg import expm

    flow = expm(np.block([[arm.A, arm.B], [np.zeros((2, 6))]]) * Ts) @ np.r_[X0, TAU]
    assert np.abs(got - flow[:4]).max() > 1e-6
