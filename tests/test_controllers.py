"""Controllers (eq. 10-21, 61-62): hand-computed steps, the corrected eq. 25, option checks."""

import re
from fractions import Fraction

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DITSMC, DSMC, sig

LAWS = (DSMC, DITSMC, ADITSMC)


def test_sig_is_the_real_odd_root():
    # (-8)^(1/3) = -2 exactly as a real odd root; x ** (1/3) would give NaN for arrays.
    np.testing.assert_allclose(sig(np.array([-8.0, 8.0, 0.0]), 1 / 3), [-2.0, 2.0, 0.0], rtol=1e-15)
    e = np.linspace(-1, 1, 101)
    out = sig(e, 17 / 19)
    assert np.all(np.isfinite(out))
    np.testing.assert_array_equal(np.sign(out), np.sign(e))


@pytest.mark.parametrize("alpha", [Fraction(17, 19), (17, 19), "17/19", 17 / 19, (3, 5)])
def test_alpha_accepts_odd_ratios(model, alpha):
    c = ADITSMC(model, alpha=alpha)
    assert c.alpha_ratio.numerator % 2 == 1 and c.alpha_ratio.denominator % 2 == 1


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


def run_on_linear_plant(ctrl, D, steps):
    """Drive ``ctrl`` with the discrete model itself as the plant, x(k+1) = A x + B u + D (eq. 7),
    holding the reference at rest at q = (0, 1)."""
    A, B = ctrl.model.A, ctrl.model.B
    x = np.array([0.01, 0.99, 0.0, 0.0])
    xr = np.array([0.0, 1.0, 0.0, 0.0])
    out = []
    for _ in range(steps):
        u = ctrl.step(x, xr, xr)
        out.append((x.copy(), u.copy(), ctrl.last))
        x = A @ x + B @ u + D
    return out


@pytest.mark.parametrize("formulation", ["corrected", "literal"])
def test_delay_estimate_is_eq16(model, formulation):
    """D_hat(k) = x(k) - A x(k-1) - B u(k-1) (eq. 16); on the linear plant with a constant D it
    equals D from the second step on (to rounding, 1e-12)."""
    D = np.array([0.0, 0.0, 0.003, -0.002])
    ctrl = ADITSMC(model, formulation=formulation, linearization="fixed")
    hist = run_on_linear_plant(ctrl, D, 5)
    np.testing.assert_array_equal(hist[0][2].D_hat, np.zeros(4))
    for (x0, u0, _), (x1, _, last) in zip(hist, hist[1:]):
        np.testing.assert_allclose(last.D_hat, x1 - model.A @ x0 - model.B @ u0, atol=1e-15)
        np.testing.assert_allclose(last.D_hat, D, atol=1e-12)


@pytest.mark.parametrize("law", [DITSMC, ADITSMC])
def test_corrected_eq25_s_next_is_s_minus_lambda1_J(model, law):
    """With D_hat = D (F = 0), s(k+1) = s(k) - lambda1 J(k): eq. 25 as corrected (the print
    drops lambda1).  Exact to rounding (1e-12)."""
    D = np.array([0.0, 0.0, 0.003, -0.002])
    ctrl = law(model, linearization="fixed")
    hist = run_on_linear_plant(ctrl, D, 6)
    for (_, _, a), (_, _, b) in zip(hist[1:], hist[2:]):
        np.testing.assert_allclose(b.s, a.s - ctrl.lambda1 * a.switching, atol=1e-12)


def test_dsmc_reaching_law_eq61(model):
    """DSMC: s(k+1) = s(k) - beta sgn(s(k)) when F = 0 (eq. 61-62), beta scaled by Ts^2."""
    D = np.array([0.0, 0.0, 0.003, -0.002])
    ctrl = DSMC(model, linearization="fixed")
    hist = run_on_linear_plant(ctrl, D, 6)
    for (_, _, a), (_, _, b) in zip(hist[1:], hist[2:]):
        np.testing.assert_allclose(b.s, a.s - 0.05 * 0.01**2 * np.sign(a.s), atol=1e-12)


def test_corrected_sigma_and_integral(model):
    """sigma = c e + e_dot (departure 1) and E(k) = E(k-1) + Ts sig(sigma)^alpha (departure 2);
    s = lambda1 sigma + lambda2 E(k-1) (eq. 11) -- hand-computed for one step from rest."""
    ctrl = DITSMC(model, c=20.0)
    x = np.array([0.01, 1.0, -0.1, 0.0])
    ctrl.step(x, np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    sigma = np.array([20 * 0.01 - 0.1, 0.0])
    np.testing.assert_allclose(ctrl.last.sigma, sigma, rtol=1e-14)
    np.testing.assert_allclose(ctrl.last.s, 0.975 * sigma, rtol=1e-14)  # E(-1) = 0
    np.testing.assert_allclose(ctrl.last.E, 0.01 * sig(sigma, 17 / 19), rtol=1e-14)


def test_literal_integral_is_unscaled_and_uses_position(model):
    ctrl = DITSMC(model, formulation="literal")
    x = np.array([0.01, 1.0, -0.1, 0.0])
    ctrl.step(x, np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    np.testing.assert_allclose(ctrl.last.sigma, [0.01, 0.0], rtol=1e-14)
    np.testing.assert_allclose(ctrl.last.E, sig(np.array([0.01, 0.0]), 17 / 19), rtol=1e-14)
    assert ctrl.last.beta_hat[0] == 0.05  # beta as printed


def test_aditsmc_adaptive_gain_is_eq19(model):
    ctrl = ADITSMC(model)
    x = np.array([0.01, 1.0, -0.1, 0.0])
    ctrl.step(x, np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    np.testing.assert_allclose(ctrl.last.beta_hat, 0.01 / 100 * np.abs(ctrl.last.s), rtol=1e-14)
    np.testing.assert_allclose(ctrl.last.switching, 1e-4 * ctrl.last.s, rtol=1e-14)


def test_reference_linearization_uses_M_of_q_ref(model, arm):
    ctrl = ADITSMC(model)
    A, B = ctrl._model_at(np.array([0.3, 2.5, 0.0, 0.0]))
    np.testing.assert_allclose(B[2:], 0.01 * np.linalg.inv(arm.mass_matrix([0.3, 2.5])), rtol=1e-14)


def test_reset_forgets_history(model):
    ctrl = ADITSMC(model)
    x, xr = np.array([0.01, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0])
    u0 = ctrl.step(x, xr, xr)
    ctrl.step(x, xr, xr)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.step(x, xr, xr), u0)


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

    allowed = {"ditsmc._validation", "ditsmc._fastmath", "ditsmc.model", "ditsmc.discretize"}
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
