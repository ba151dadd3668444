"""Controllers (eq. 10-21, 61-62): hand-computed steps, the corrected eq. 25, option checks.

Every test that checks a value runs over both paths of a law, ``step`` (the compiled kernel)
and ``step_reference`` (NumPy, term by term): each is held to the hand derivation on its own,
so a bug in either fails here, not only where the two are compared (``test_engine.py``).
"""

import re
from fractions import Fraction

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DITSMC, DSMC, sig

LAWS = (DSMC, DITSMC, ADITSMC)
METHODS = ("step", "step_reference")  # compiled kernel, NumPy law


def test_sig_is_the_real_odd_root():
    # (-8)^(1/3) = -2 exactly as a real odd root; x ** (1/3) would give NaN for arrays.
    np.testing.assert_allclose(sig(np.array([-8.0, 8.0, 0.0]), 1 / 3), [-2.0, 2.0, 0.0], rtol=1e-15)
    e = np.linspace(-1, 1, 101)
    out = sig(e, 17 / 19)
    assert np.all(np.isfinite(out))
    np.testing.assert_array_equal(np.sign(out), np.sign(e))


@pytest.mark.parametrize("alpha, ratio", [(Fraction(17, 19), Fraction(17, 19)), ((17, 19), Fraction(17, 19)),
                                          ("17/19", Fraction(17, 19)), (17 / 19, Fraction(17, 19)),
                                          ((3, 5), Fraction(3, 5)), (0.6, Fraction(3, 5)), ("5/7", Fraction(5, 7))])
def test_alpha_accepts_odd_ratios(model, alpha, ratio):
    # the value, not only its parity: each spelling gives the same exact ratio and float
    c = ADITSMC(model, alpha=alpha)
    assert c.alpha_ratio == ratio and c.alpha == ratio.numerator / ratio.denominator


@pytest.mark.parametrize("alpha", [0.5, (2, 3), "4/5", 1.2, 0, 1, -1 / 3, float("nan"), 0.123456789])
def test_alpha_rejects_the_rest(model, alpha):
    # "alpha must be a ratio ...", "alpha must lie in (0, 1) ...", or "alpha=0.123456789 is not ..."
    with pytest.raises(ValueError, match=r"^alpha( must (be a ratio of odd integers|lie in \(0, 1\))|=\S+ is not a ratio)"):
        ADITSMC(model, alpha=alpha)


@pytest.mark.parametrize(
    "law, kw, what",
    [(DITSMC, {"lambda1": 0}, "be > 0"), (ADITSMC, {"lambda2": -1}, "be > 0"),
     (ADITSMC, {"zeta": 0}, "be > 0"), (DSMC, {"beta": 0}, "be > 0"),
     (DITSMC, {"beta": float("nan")}, "be finite"), (ADITSMC, {"c": -2}, "be > 0"),
     (DSMC, {"formulation": "other"}, "be one of 'corrected', 'literal'"),
     (DITSMC, {"linearization": "sometimes"}, "be one of 'reference', 'fixed'"),
     (DSMC, {"beta_scaling": "ts"}, "be one of 'ts2', 'none'")],
)
def test_bad_gains_name_the_argument(model, law, kw, what):
    # Anchored: one-letter names such as "c" would otherwise match almost any message.
    (name,) = kw
    with pytest.raises(ValueError, match="^" + re.escape(f"{name} must {what}")):
        law(model, **kw)


def test_options_a_law_does_not_use_are_refused(model):
    # No silently ignored option: DSMC has no integral, ADITSMC no constant beta (eq. 20).
    with pytest.raises(TypeError):
        DSMC(model, lambda1=1.0)
    with pytest.raises(TypeError):
        ADITSMC(model, beta=0.05)
    with pytest.raises(ValueError, match=r"^c applies only to formulation='corrected'"):
        DITSMC(model, formulation="literal", c=10.0)


def test_singular_input_matrix_is_refused(arm):
    m = ditsmc.discretize(arm, 0.01)
    singular = ditsmc.DiscreteModel(
        A=m.A, B=np.zeros_like(m.B), C=m.C, Ts=m.Ts, A_l=m.A_l, B_l=np.zeros_like(m.B_l),
        x_op=m.x_op, u_op=m.u_op, arm=arm,
    )
    with pytest.raises(ValueError, match=r"^model: S B \(.*\) is singular"):
        DSMC(singular, linearization="fixed")


def test_wrong_shapes_name_the_argument(model):
    c = ADITSMC(model)
    with pytest.raises(ValueError, match=r"^xr_next must have shape \(4,\)"):
        c.step(np.zeros(4), np.zeros(4), np.zeros(3))
    with pytest.raises(ValueError, match=r"^x must have shape \(4,\)"):
        c.step(np.zeros(2), np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError, match=r"^model must be a DiscreteModel"):
        ADITSMC("model")


def test_defaults_are_table_1(model):
    c = ADITSMC(model)
    assert (c.lambda1, c.lambda2, c.alpha_ratio, c.zeta, c.Ts) == (0.975, 1.135, Fraction(17, 19), 100.0, 0.01)
    assert DITSMC(model).beta == 0.05 and DSMC(model).beta == 0.05


def run_on_linear_plant(ctrl, D, steps, method="step"):
    """Drive ``ctrl`` with the discrete model itself as the plant, x(k+1) = A x + B u + D (eq. 7),
    holding the reference at rest at q = (0, 1)."""
    A, B = ctrl.model.A, ctrl.model.B
    x = np.array([0.01, 0.99, 0.0, 0.0])
    xr = np.array([0.0, 1.0, 0.0, 0.0])
    step = getattr(ctrl, method)
    out = []
    for _ in range(steps):
        u = step(x, xr, xr)
        out.append((x.copy(), u.copy(), ctrl.last))
        x = A @ x + B @ u + D
    return out


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("formulation", ["corrected", "literal"])
def test_delay_estimate_is_eq16(model, formulation, method):
    """D_hat(k) = x(k) - A x(k-1) - B u(k-1) (eq. 16); on the linear plant with a constant D it
    equals D from the second step on (to rounding, 1e-12)."""
    D = np.array([0.0, 0.0, 0.003, -0.002])
    ctrl = ADITSMC(model, formulation=formulation, linearization="fixed")
    hist = run_on_linear_plant(ctrl, D, 5, method)
    np.testing.assert_array_equal(hist[0][2].D_hat, np.zeros(4))
    for (x0, u0, _), (x1, _, last) in zip(hist, hist[1:]):
        np.testing.assert_allclose(last.D_hat, x1 - model.A @ x0 - model.B @ u0, atol=1e-15)
        np.testing.assert_allclose(last.D_hat, D, atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("law", [DITSMC, ADITSMC])
def test_corrected_eq25_s_next_is_s_minus_lambda1_J(model, law, method):
    """With D_hat = D (F = 0), s(k+1) = s(k) - lambda1 J(k): eq. 25 as corrected (the print
    drops lambda1).  Exact to rounding (1e-12)."""
    D = np.array([0.0, 0.0, 0.003, -0.002])
    ctrl = law(model, linearization="fixed")
    hist = run_on_linear_plant(ctrl, D, 6, method)
    for (_, _, a), (_, _, b) in zip(hist[1:], hist[2:]):
        np.testing.assert_allclose(b.s, a.s - ctrl.lambda1 * a.switching, atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_dsmc_reaching_law_eq61(model, method):
    """DSMC: s(k+1) = s(k) - beta sgn(s(k)) when F = 0 (eq. 61-62), beta scaled by Ts^2."""
    D = np.array([0.0, 0.0, 0.003, -0.002])
    ctrl = DSMC(model, linearization="fixed")
    hist = run_on_linear_plant(ctrl, D, 6, method)
    for (_, _, a), (_, _, b) in zip(hist[1:], hist[2:]):
        np.testing.assert_allclose(b.s, a.s - 0.05 * 0.01**2 * np.sign(a.s), atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_corrected_sigma_and_integral(model, method):
    """sigma = c e + e_dot (departure 1) and E(k) = E(k-1) + Ts sig(sigma)^alpha (departure 2);
    s = lambda1 sigma + lambda2 E(k-1) (eq. 11) -- hand-computed for one step from rest."""
    ctrl = DITSMC(model, c=20.0)
    x = np.array([0.01, 1.0, -0.1, 0.0])
    getattr(ctrl, method)(x, np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    sigma = np.array([20 * 0.01 - 0.1, 0.0])
    np.testing.assert_allclose(ctrl.last.sigma, sigma, rtol=1e-14)
    np.testing.assert_allclose(ctrl.last.s, 0.975 * sigma, rtol=1e-14)  # E(-1) = 0
    np.testing.assert_allclose(ctrl.last.E, 0.01 * sig(sigma, 17 / 19), rtol=1e-14)


@pytest.mark.parametrize("method", METHODS)
def test_literal_integral_is_unscaled_and_uses_position(model, method):
    ctrl = DITSMC(model, formulation="literal")
    x = np.array([0.01, 1.0, -0.1, 0.0])
    getattr(ctrl, method)(x, np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    np.testing.assert_allclose(ctrl.last.sigma, [0.01, 0.0], rtol=1e-14)
    np.testing.assert_allclose(ctrl.last.E, sig(np.array([0.01, 0.0]), 17 / 19), rtol=1e-14)
    assert ctrl.last.beta_hat[0] == 0.05  # beta as printed


@pytest.mark.parametrize("method", METHODS)
def test_aditsmc_adaptive_gain_is_eq19(model, method):
    ctrl = ADITSMC(model)
    x = np.array([0.01, 1.0, -0.1, 0.0])
    getattr(ctrl, method)(x, np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    np.testing.assert_allclose(ctrl.last.beta_hat, 0.01 / 100 * np.abs(ctrl.last.s), rtol=1e-14)
    np.testing.assert_allclose(ctrl.last.switching, 1e-4 * ctrl.last.s, rtol=1e-14)


def test_reference_linearization_uses_M_of_q_ref(model, arm):
    ctrl = ADITSMC(model)
    A, B = ctrl._model_at(np.array([0.3, 2.5, 0.0, 0.0]))
    np.testing.assert_allclose(B[2:], 0.01 * np.linalg.inv(arm.mass_matrix([0.3, 2.5])), rtol=1e-14)


@pytest.mark.parametrize("method", METHODS)
def test_reset_forgets_history(model, method):
    ctrl = ADITSMC(model)
    step = getattr(ctrl, method)
    x, xr = np.array([0.01, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0])
    u0 = step(x, xr, xr)
    step(x, xr, xr)
    ctrl.reset()
    np.testing.assert_array_equal(step(x, xr, xr), u0)


@pytest.mark.parametrize("law", LAWS)
def test_contract_drives_from_any_loop(model, law):
    """The contract alone (reset, step) closes the loop on a plant the controller never sees:
    here an explicit-Euler arm with 1 ms steps written in the test."""
    arm = ditsmc.TwoLinkArm()
    ctrl = law(model)
    ctrl.reset()
    ref = ditsmc.PaperReference()
    x = np.array([0.0, 1.0, 0.0, 0.0])
    for k in range(300):
        q, qd = ref(np.array([k * 0.01, (k + 1) * 0.01]))
        u = ctrl.step(x, np.r_[q[0], qd[0]], np.r_[q[1], qd[1]])
        assert u.shape == (2,)
        for _ in range(10):
            x = x + 1e-3 * arm.forward_dynamics(x, u)
    q, _ = ref(np.array([3.0]))
    assert np.abs(x[:2] - q[0]).max() < 0.01


def test_a_model_with_another_output_is_refused(model):
    """The laws are built for y = q (C = [I 0], §2.2); a model that says otherwise is not
    silently treated as if it did."""
    import dataclasses

    other = dataclasses.replace(model, C=np.hstack([np.zeros((2, 2)), np.eye(2)]))
    with pytest.raises(ValueError, match=r"^model.C must be \[I 0\]"):
        DITSMC(other)


# --------------------------------------------------------------------------- hand-derived laws
TS = 0.01


def hand_law(arm, law, formulation, xs, xrs, q_op=(0.0, 0.0)):
    """u(k), k = 0..len(xs)-1, of eq. 17-18 (DITSMC), 19-21 (ADITSMC) or 61-62 (DSMC) written out
    per joint, with Table 1's gains, the default c = 20 1/s, and the model in the closed form
    of the zero-order-held double integrator at rest (eq. 3-7):

        A = [[I, Ts I], [0, I]],  B = [Ts^2/2 M^-1; Ts M^-1],  M = M(q_r(k)) (corrected,
        re-linearized each sample) or M(q_op) (literal, fixed);

    so S B = (c Ts^2/2 + Ts) M^-1 and S A x = c q + (c Ts + 1) qd for S = [c I, I], and
    S B = Ts^2/2 M^-1, S A x = q + Ts qd for S = [I 0].  The delay estimate (eq. 16) is
    D_hat(k) = x(k) - A x(k-1) - B(k-1) u(k-1) with the model the law used at k - 1.
    Nothing here calls the controller classes or their model; M(q) is checked against MuJoCo
    and inverse dynamics in ``test_model.py``."""
    lit = formulation == "literal"
    c, l1, l2, alpha, zeta = 20.0, 0.975, 1.135, 17 / 19, 100.0
    beta = 0.05 if lit else 0.05 * TS**2  # beta_scaling "none" (literal) / "ts2" (corrected)
    w = 1.0 if lit else TS  # weight of the discrete integral (eq. 12 / departure 2)

    def S(z):  # the sliding error's weights on a state (or state difference)
        return z[:2] if lit else c * z[:2] + z[2:]

    E, prev, us = np.zeros(2), None, []
    for k, x in enumerate(xs):
        M = arm.mass_matrix(np.asarray(q_op, float) if lit else xrs[k][:2])
        sb = TS**2 / 2 if lit else c * TS**2 / 2 + TS  # S B = sb M^-1
        sax = x[:2] + TS * x[2:] if lit else c * x[:2] + (c * TS + 1) * x[2:]
        if prev is None:
            D_hat = np.zeros(4)  # nothing measured before k = 0
        else:
            xp, up, Mp = prev
            a = np.linalg.solve(Mp, up)
            D_hat = x - np.r_[xp[:2] + TS * xp[2:] + TS**2 / 2 * a, xp[2:] + TS * a]
        sigma = S(x - xrs[k])
        if law is DSMC:
            target = sigma - beta * np.sign(sigma)  # eq. 61-62, s = sigma
        else:
            s = l1 * sigma + l2 * E  # eq. 11, E(k-1)
            E = E + w * np.sign(sigma) * np.abs(sigma) ** alpha  # eq. 12, E(k)
            J = (TS / zeta) * np.abs(s) * np.sign(s) if law is ADITSMC else beta * np.sign(s)  # eq. 19-21 / 18
            target = s / l1 - l2 / l1 * E - J  # eq. 17 / 20
        u = M @ (target + S(xrs[k + 1]) - sax - S(D_hat)) / sb
        us.append(u)
        prev = (x, u, M)
    return np.array(us)


def _jumpy_inputs(seed, steps=5):
    """Measured states and a reference that jumps by up to 1.5 rad per sample: the controller
    sees only numbers, and large jumps make M(q_r(k)) differ from M(q_r(k-1)) by tens of %,
    so a delay estimate built with the wrong sample's model is visible."""
    rng = np.random.default_rng(seed)
    xrs = np.c_[rng.uniform(-3, 3, (steps + 1, 2)), rng.uniform(-0.5, 0.5, (steps + 1, 2))]
    xs = xrs[:steps] + rng.normal(size=(steps, 4)) * [1e-2, 1e-2, 5e-2, 5e-2]
    return xs, xrs


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("formulation", ["corrected", "literal"])
@pytest.mark.parametrize("law", LAWS)
def test_torque_is_the_hand_derived_law(arm, model, law, formulation, method):
    """Five steps from D_hat(0) = 0, E(-1) = 0, through both paths of the law, against
    :func:`hand_law`.  Tolerance 1e-12 of max |u|: measured 6e-15 (the bracket of eq. 17 is a
    difference of terms ~20 times larger, and (S B)^-1 ~ 3e3); a sign flip of the lambda2 E
    term, of S D_hat, or beta_hat halved moves u by more than 1e-5 of it."""
    xs, xrs = _jumpy_inputs(5)
    expected = hand_law(arm, law, formulation, xs, xrs)
    ctrl = law(model, formulation=formulation)
    step = getattr(ctrl, method)
    got = np.array([step(xs[k], xrs[k], xrs[k + 1]) for k in range(len(xs))])
    assert np.all(np.abs(got - expected) <= 1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("method", METHODS)
def test_reference_linearization_estimates_D_with_the_model_of_the_previous_sample(arm, model, method):
    """Eq. 16 with linearization="reference": D_hat(k) = x(k) - A x(k-1) - B(q_r(k-1)) u(k-1),
    the prediction the law made at k - 1.  Checked against the closed-form B (see
    :func:`hand_law`) to 1e-12 absolute (entries ~1e-2; rounding ~1e-16), on a reference
    that jumps, where the current sample's B(q_r(k)) would be off by more than 1e-4."""
    xs, xrs = _jumpy_inputs(11)
    ctrl = ADITSMC(model)
    step = getattr(ctrl, method)

    def B(q):
        minv = np.linalg.inv(arm.mass_matrix(q))
        return np.vstack([TS**2 / 2 * minv, TS * minv])

    A = np.block([[np.eye(2), TS * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])
    u_prev = step(xs[0], xrs[0], xrs[1])
    for k in range(1, len(xs)):
        u = step(xs[k], xrs[k], xrs[k + 1])
        expected = xs[k] - A @ xs[k - 1] - B(xrs[k - 1][:2]) @ u_prev
        wrong = xs[k] - A @ xs[k - 1] - B(xrs[k][:2]) @ u_prev
        np.testing.assert_allclose(ctrl.last.D_hat, expected, rtol=0, atol=1e-12)
        assert np.abs(wrong - expected).max() > 1e-4  # the test can tell the two apart
        u_prev = u


def test_default_c_is_20_per_second(model):
    """The corrected sliding error sigma = c e + e_dot with c = 20 1/s by default (the analysis
    note's setting): S = [20 I, I], and sigma of a hand-picked error is 20 e + e_dot."""
    ctrl = DITSMC(model)
    assert ctrl.c == 20.0 and ctrl.describe()["c"] == 20.0
    np.testing.assert_array_equal(ctrl.S, [[20, 0, 1, 0], [0, 20, 0, 1]])
    for method in METHODS:
        ctrl.reset()
        getattr(ctrl, method)(np.array([0.01, 1.0, -0.1, 0.3]), np.array([0.0, 1.02, 0.0, 0.0]), np.zeros(4))
        np.testing.assert_allclose(ctrl.last.sigma, [20 * 0.01 - 0.1, 20 * -0.02 + 0.3], rtol=1e-13)
    assert DITSMC(model, formulation="literal").c is None


# --------------------------------------------------------------------------- refused steps
# step() is the interface for a real arm: a bad measurement must be refused with the argument
# named, and must leave no trace (before: a NaN torque, and every later torque NaN until reset).

BAD_STATES = {
    "nan": np.array([np.nan, 1.0, 0.0, 0.0]),
    "inf": np.array([0.0, np.inf, 0.0, 0.0]),
    "-inf": np.array([0.0, 1.0, -np.inf, 0.0]),
    "1e308 angle": np.array([1e308, 1.0, 0.0, 0.0]),  # literal: survives the law, poisons D_hat
    "1e308 velocity": np.array([0.0, 1.0, 0.0, -1e308]),
    "complex": np.array([0.0, 1.0, 0.0, 0.0], dtype=complex),
    "bool array": np.array([False, True, False, False]),
    "bool in list": [0.0, True, 0.0, 0.0],
    "strings": np.array(["0", "1", "0", "0"]),
    "string list": ["0", "1", "0", "0"],
    "objects": np.array([0.0, 1.0, 0.0, 0.0], dtype=object),
    "None": None,
    "short": np.zeros(3),
    "column": np.zeros((4, 1)),
    "scalar": 0.0,
}
ARGS = ("x", "xr", "xr_next")


def _measurements(n=8, seed=3):
    q, qd = ditsmc.PaperReference()(np.arange(n + 1) * 0.01)
    xr = np.hstack([q, qd])
    x = xr[:-1] + np.random.default_rng(seed).normal(size=(n, 4)) * 1e-3
    return [(x[k], xr[k], xr[k + 1]) for k in range(n)]


def _assert_same_step(a, b, u_a, u_b):
    np.testing.assert_array_equal(u_a, u_b)
    for key in ("sigma", "s", "E", "beta_hat", "switching", "D_hat"):
        np.testing.assert_array_equal(getattr(a.last, key), getattr(b.last, key))


@pytest.mark.parametrize("method", ["step", "step_reference"])
@pytest.mark.parametrize("formulation", ["corrected", "literal"])
@pytest.mark.parametrize("law", LAWS)
def test_a_refused_step_leaves_the_controller_as_it_was(model, law, formulation, method):
    """Oracle: a twin controller that never saw the refused calls.  Every bad value in every
    argument is refused with a ValueError naming that argument, at the first call (empty
    memory) and mid-episode; the next good call returns, bit for bit, the twin's torque and
    internals."""
    probed, twin = law(model, formulation=formulation), law(model, formulation=formulation)
    for k, good in enumerate(_measurements()):
        if k in (0, 1, 4):
            for i, name in enumerate(ARGS):
                for bad in BAD_STATES.values():
                    args = list(good)
                    args[i] = bad
                    with pytest.raises(ValueError, match=rf"^{name} (must|=)"):
                        getattr(probed, method)(*args)
        _assert_same_step(probed, twin, getattr(probed, method)(*good), getattr(twin, method)(*good))
    if method == "step":
        assert probed._fast is not None  # the compiled path was the one probed


@pytest.mark.parametrize("method", ["step", "step_reference"])
@pytest.mark.parametrize("law", LAWS)
def test_a_step_whose_law_overflows_is_refused_and_rolled_back(arm, law, method):
    """Finite measurements within the limit that make the law's arithmetic overflow.  With
    Ts = 1e-157 s, (S B)^-1 = M / Ts ~ 1e158: x_r = -1e150, x_r(k+1) = +1e150 give a right-hand
    side of 4e151 and an infinite torque (at Ts = 1e-155 it is still a finite 5e307).  Refused naming xr (the largest entry), then the episode goes
    on exactly as the twin's."""
    tiny = ditsmc.discretize(arm, 1e-157)
    probed, twin = law(tiny), law(tiny)
    huge = np.full(4, 1e150)
    for k, good in enumerate(_measurements(4)):
        if k in (0, 2):
            with pytest.raises(ValueError, match=r"^xr = \[.*\] makes the control law overflow"):
                getattr(probed, method)(good[0], -huge, huge)
        _assert_same_step(probed, twin, getattr(probed, method)(*good), getattr(twin, method)(*good))


@pytest.mark.parametrize("method", ["step", "step_reference"])
def test_a_law_that_overflows_on_moderate_measurements_says_so(arm, method):
    """Literal DITSMC at Ts = 1e-150 s: (S B)^-1 = 2 M / Ts^2 ~ 1e301, so a 1e10 rad error
    (no entry near the overflow range, so no argument to blame) gives an infinite torque: the
    call is refused with the three arguments shown, not answered with a NaN, and nothing is kept."""
    ctrl = DITSMC(ditsmc.discretize(arm, 1e-150), formulation="literal")
    x, xr = np.array([1e10, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"^x, xr, xr_next give a non-finite torque or internal state \(x = "):
        getattr(ctrl, method)(x, xr, xr)
    assert ctrl.last is None


def test_a_huge_measurement_is_refused_before_it_reaches_the_memory(model):
    """1e308 in the literal law's angle gives a finite torque (e and S A x cancel) but a
    prediction of 1e308 that makes every later step overflow: refused at the limit instead."""
    from ditsmc.controllers._compiled import MEASUREMENT_LIMIT

    ctrl = DITSMC(model, formulation="literal")
    xr = np.array([0.0, 1.0, 0.0, 0.0])
    ctrl.step(np.array([MEASUREMENT_LIMIT, 1.0, 0.0, 0.0]), xr, xr)  # at the limit: accepted
    ctrl.reset()
    with pytest.raises(ValueError, match=r"^x must have entries of magnitude <= 1e\+150"):
        ctrl.step(np.array([1e308, 1.0, 0.0, 0.0]), xr, xr)
    assert ctrl.last is None


def test_step_accepts_integer_and_list_measurements(model):
    ctrl, twin = ADITSMC(model), ADITSMC(model)
    np.testing.assert_array_equal(ctrl.step([0, 1, 0, 0], (0, 1, 0, 0), np.array([0, 1, 0, 0])),
                                  twin.step(np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]),
                                            np.array([0.0, 1.0, 0.0, 0.0])))


def test_controllers_do_not_import_the_stages_above_them():
    """The data flows model -> discretize -> controllers -> engine/simulation: no module of
    ``ditsmc.controllers`` imports the engine or a later stage, not even inside a function
    (the circle controllers/base.py -> engine/pack.py -> controllers/__init__.py, issue 8)."""
    import ast
    import pathlib

    # ditsmc.arms._compiled: the model stage's compiled rigid-body algorithms (the n-joint law's M(q_r));
    # ditsmc._vectorize: LLVM settings for compiled code (imports nothing of ditsmc)
    allowed = {"ditsmc._validation", "ditsmc._fastmath", "ditsmc.model", "ditsmc.discretize", "ditsmc.arms._compiled",
               "ditsmc._compile_notice", "ditsmc._interrupt", "ditsmc._vectorize"}
    root = pathlib.Path(ditsmc.__file__).parent / "controllers"
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = "ditsmc.controllers" if node.level == 1 else "ditsmc"
                target = f"{base}.{node.module}" if node.module else base
                names = [target] if node.module else [f"{base}.{a.name}" for a in node.names]
                for t in names:
                    assert t in allowed or t.startswith("ditsmc.controllers"), f"{path.name} imports {t}"
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
                assert not any(m.startswith("ditsmc") for m in mods), f"{path.name} imports {mods}"


def test_read_only_measurements_do_not_compile_the_two_link_step_again():
    """As on n joints (tests/test_arm_step.py): a read-only x is copied, not passed to numba as
    a second array type, so ``contract_step`` keeps its signatures and the torque is the same."""
    from ditsmc.controllers import _compiled

    model = ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)
    x = np.array([0.3, -0.2, 0.1, 0.05])
    u = ditsmc.ADITSMC(model).step(x, x, x)
    signatures = list(_compiled.contract_step.signatures)
    frozen = x.copy()
    frozen.setflags(write=False)
    np.testing.assert_array_equal(ditsmc.ADITSMC(model).step(frozen, frozen, frozen), u)
    assert list(_compiled.contract_step.signatures) == signatures
