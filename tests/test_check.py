"""The design checker (issue 5): its linear algebra against the controllers themselves, its
verdict against simulation, the terminal 2-cycle, the band, the JSON and the command line.

Divergence in the simulations below means: the simulator stops the run because |q| or |qd|
passed ``state_bound = 20`` (rad, rad/s).  That is 4x the largest reference angle (5 rad, the
complex reference) and 70x the largest reference velocity (0.28 rad/s); every design the checker
calls stable keeps |qd - qd_r| below 2 rad/s, while a locally unstable reference trajectory
breaks into a (-1)^k torque chatter of 10^4-10^6 N*m with joint velocities of 40-400 rad/s.  With
the simulator's default bound (1000) some of those runs are not stopped, because the chatter
moves q into a region where the loop is stable again -- bounded, but not tracking.
"""

from __future__ import annotations

import json
from dataclasses import FrozenInstanceError, replace
from fractions import Fraction

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DITSMC, DSMC, ComplexReference, Disturbance, PaperReference, TwoLinkArm
from ditsmc.check import (
    DesignCheck,
    check_design,
    closed_loop_matrix,
    linear_part_gain,
    two_cycle_amplitude,
)
from ditsmc.cli import main
from ditsmc.discretize import discretize, zoh
from ditsmc.paper import PAPER_TORQUE_NOISE_STD
from ditsmc.references import FunctionReference

ARM = TwoLinkArm()
TS = 0.01
BOUND = 20.0  # rad, rad/s: see the module docstring
NOISE = Disturbance(torque_noise_std=PAPER_TORQUE_NOISE_STD)
LAWS = {"DSMC": DSMC, "DITSMC": DITSMC, "ADITSMC": ADITSMC}


def scaled(s: float) -> TwoLinkArm:
    """The arm with its whole inertia scaled, M_plant(q) = s M(q) (gravity unchanged).  Scaling
    only v and q01 by 0.5 is not an arm: v q01 < q02^2 makes M indefinite (TwoLinkArm refuses it),
    so the 0.5-ish mismatch is taken on all three inertia parameters."""
    return replace(ARM, v=s * ARM.v, q01=s * ARM.q01, q02=s * ARM.q02)


def rest_reference(q) -> FunctionReference:
    q = np.asarray(q, float)
    return FunctionReference(lambda t: (np.tile(q, (t.size, 1)), np.zeros((t.size, 2))))


# ====================================================================== (a) the linear algebra
def _linear_plant_run(ctrl, plant, q_star, steps, dx0):
    """Drive ``ctrl`` with the plant's ZOH model at rest at q* (gravity, Jacobian at u = G(q*))
    as an affine plant, x(k+1) = x_r + A_p (x - x_r) + B_p (u - G(q*))."""
    xr = np.r_[q_star, 0.0, 0.0]
    u_ff = plant.gravity(q_star)
    A_l, B_l = plant.dynamics_jacobian(xr, u_ff, include_gravity=True)
    A_p, B_p = zoh(A_l, B_l, TS)
    ctrl.reset()
    x, xs, us = xr + dx0, [xr + dx0], []
    for _ in range(steps):
        u = ctrl.step(x, xr, xr)
        us.append(u)
        x = xr + A_p @ (x - xr) + B_p @ (u - u_ff)
        xs.append(x)
    xs, us = np.array(xs), np.array(us)
    # z(k) = [dx(k), dx(k-1), du(k-1)] for k = 1..steps-1 (k = 0 has D_hat(0) = 0, no memory)
    z = np.hstack([xs[1:steps] - xr, xs[: steps - 1] - xr, us[: steps - 1] - u_ff])
    return A_p, B_p, z


@pytest.mark.parametrize(
    "law, formulation, linearization, plant, gains",
    [
        (ADITSMC, "corrected", "reference", scaled(1.3), {"lambda2": 1e-12}),
        (ADITSMC, "literal", "fixed", scaled(1.2), {"lambda2": 1e-12}),  # gamma < 1: decays
        (ADITSMC, "literal", "fixed", scaled(0.8), {"lambda2": 1e-12}),  # gamma > 1: grows 1e16x
        (DSMC, "corrected", "fixed", scaled(0.5), {"beta": 1e-14, "beta_scaling": "none"}),
        (DITSMC, "corrected", "reference", ARM.with_payload(3.0),
         {"beta": 1e-14, "beta_scaling": "none", "lambda2": 1e-12}),
    ],
)
def test_closed_loop_matrix_predicts_the_controllers_on_the_discrete_linear_plant(
    law, formulation, linearization, plant, gains
):
    """z(k+1) = Phi z(k) reproduces the controllers' own step() on a linear plant that differs from
    their model, for 60 steps, to 1e-7 of |z(k)|.  The lambda2 and beta terms the linear part
    leaves out are set to 1e-12 and 1e-14 (they must be > 0), which bounds their share at ~1e-9;
    the rest is rounding.  This checks the eigenvalue construction of part (a)."""
    q_star = np.array([0.3, 1.2])
    model = discretize(ARM, TS, q_op=q_star if linearization == "fixed" else None)
    ctrl = law(model, formulation=formulation, linearization=linearization, **gains)
    A_p, B_p, z = _linear_plant_run(ctrl, plant, q_star, 60, np.array([1e-3, -2e-3, 0.01, 0.02]))
    m = ctrl.model if linearization == "fixed" else ctrl.model.at(q_star)
    phi = closed_loop_matrix(ctrl.S, A_p, B_p, m.A, m.B, linear_part_gain(ctrl))
    pred = [z[0]]
    for _ in range(len(z) - 1):
        pred.append(phi @ pred[-1])
    rel = np.abs(np.array(pred) - z).max(axis=1) / np.abs(z).max(axis=1)
    assert rel.max() < 1e-7
    # and the spectral radius is the growth rate the run shows
    growth = (np.abs(z[-1]).max() / np.abs(z[len(z) // 2]).max()) ** (1 / (len(z) - 1 - len(z) // 2))
    rho = np.abs(np.linalg.eigvals(phi)).max()
    if rho > 1.01:
        assert growth == pytest.approx(rho, rel=0.02)
    else:
        assert growth < 1.0


@pytest.mark.parametrize("formulation", ["corrected", "literal"])
def test_matched_spectrum_is_sliding_modes_zeros_and_delay_memory(formulation):
    """Model = plant (the ZOH double integrator of eq. 7 at q*): n modes at G, the n zeros of
    S (zI - A)^-1 B ((1 - c Ts/2)/(1 + c Ts/2), or the sampling zero -1), and 3n at 0.  The 3n
    zeros form a Jordan block, whose eigenvalues rounding spreads by ~1e-8; tolerance 1e-6."""
    model = discretize(ARM, TS, q_op=[0.0, 0.7])
    ctrl = ADITSMC(model, formulation=formulation, linearization="fixed")
    G = linear_part_gain(ctrl)
    assert G == pytest.approx(1 - 0.975 * 0.01 / 100, rel=1e-15)
    zero = -1.0 if formulation == "literal" else (1 - 20 * TS / 2) / (1 + 20 * TS / 2)
    ev = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(ctrl.S, model.A, model.B, model.A, model.B, G)))
    expected = np.sort_complex(np.array([G, G, zero, zero] + [0.0] * 6, dtype=complex))
    np.testing.assert_allclose(ev, expected, atol=1e-6)
    assert linear_part_gain(DSMC(model)) == 1.0 and linear_part_gain(DITSMC(model)) == 1.0


def test_literal_loop_against_the_inertia_ratio():
    """gamma = plant input gain / model's = 1/s for M_plant = s M.  With the laws' target gain
    G ~ 1 the literal loop is unstable for gamma > 1, on the unit circle at gamma = 1 (the sampling
    zero) and inside for gamma < 1 down to 0.1 at least.  The analysis note's "stable only for
    about 0.65 < gamma < 1" is the deadbeat target G = 0: its boundary lies between 0.6 and 0.7."""
    q = [0.0, 1.0]
    model = discretize(ARM, TS, q_op=q)
    ctrl = ADITSMC(model, formulation="literal", linearization="fixed")
    G = linear_part_gain(ctrl)

    def rho(gamma, gain, exclude_sliding):
        p = discretize(scaled(1 / gamma), TS, q_op=q)
        ev = np.linalg.eigvals(closed_loop_matrix(ctrl.S, p.A, p.B, model.A, model.B, gain))
        if exclude_sliding:
            ev = ev[np.argsort(np.abs(ev - gain))][2:]
        return np.abs(ev).max()

    assert rho(1.0, G, True) == pytest.approx(1.0, abs=1e-9)
    for gamma in (1.05, 1.25, 2.0):
        assert rho(gamma, G, True) > 1.15
    for gamma in (0.1, 0.5, 0.9, 0.99):
        assert rho(gamma, G, True) < 0.97
    assert rho(0.7, 0.0, False) < 1 < rho(0.6, 0.0, False)


def test_zero_dynamics_of_the_sliding_variable():
    """Corrected S = [c I, I]: zero at (1 - c Ts/2)/(1 + c Ts/2), to 1e-3 (the plant's gravity
    stiffness and Coriolis terms move it by ~1e-4); literal: at -1 and flagged."""
    for c in (5.0, 20.0, 150.0):
        chk = check_design(ADITSMC(discretize(ARM, TS), c=c), PaperReference(), duration=50, n_points=51)
        expected = (1 - c * TS / 2) / (1 + c * TS / 2)
        assert chk.zero_dynamics.expected == pytest.approx(expected, rel=1e-15)
        np.testing.assert_allclose(chk.zero_dynamics.zeros_start, expected, atol=1e-3)
        assert not chk.zero_dynamics.on_or_outside
    lit = check_design(ADITSMC(discretize(ARM, TS), formulation="literal"), PaperReference(), duration=50, n_points=51)
    assert lit.zero_dynamics.expected == -1.0
    np.testing.assert_allclose(lit.zero_dynamics.zeros_start, -1.0, atol=1e-3)
    assert lit.zero_dynamics.on_or_outside
    assert any("sampling zero" in r for r in lit.reasons)


def test_delay_margin_reaches_8_on_the_complex_reference_with_a_fixed_model():
    """The analysis note: with Mbar = M(0, 0), rho(I - Mbar M(q)^-1) reaches about 8 at q2 = pi.
    Exact value 7.9876; the 201 points over 100 s pass q2 = pi within 0.02 rad, where the margin
    is flat (cos' = 0), so the sampled maximum is within 0.2 % of it."""
    exact = np.abs(np.linalg.eigvals(
        np.eye(2) - ARM.mass_matrix([0, 0]) @ np.linalg.inv(ARM.mass_matrix([0, np.pi]))
    )).max()
    chk = check_design(ADITSMC(discretize(ARM, TS), linearization="fixed"), ComplexReference(),
                       duration=100, n_points=201)
    assert chk.delay_margin.max_inertia == pytest.approx(exact, rel=2e-3)
    assert chk.delay_margin.max_discrete == pytest.approx(chk.delay_margin.max_inertia, rel=1e-3)
    assert abs(abs(chk.delay_margin.q_worst[1]) - np.pi) < 0.05
    assert chk.verdict == "unstable"
    # re-linearized at q_r(k) the same arm's margin stays near 0 (Coriolis terms only)
    ok = check_design(ADITSMC(discretize(ARM, TS)), ComplexReference(), duration=100, n_points=201)
    assert ok.delay_margin.max_inertia < 1e-12 and ok.delay_margin.max_discrete < 0.01


# ====================================================================== (i) verdict vs simulation
# (id, law, formulation, linearization, q_op, gains, reference, plant, horizon s, expected verdict)
# Horizons: stable designs 100 s (the complex reference passes q2 = pi at 56 s, the paper's covers
# q2 from 1 to -0.7), 60 s for a design whose instability the checker places at 40.5 s, 70 s for
# one at 52.5 s, 20 s for designs unstable from the start (they diverge within 3 s).
GRID = [
    ("C1", "ADITSMC", "corrected", "reference", None, {}, "paper", "nominal", 100, "stable"),
    ("C2", "ADITSMC", "corrected", "reference", None, {}, "complex", "nominal", 100, "stable"),
    ("C3", "DITSMC", "corrected", "reference", None, {}, "complex", "payload 2 kg", 100, "stable"),
    ("C4", "DSMC", "corrected", "reference", None, {}, "paper", "inertia x1.5", 100, "stable"),
    ("C5", "ADITSMC", "corrected", "reference", None, {}, "paper", "inertia x0.55", 100, "stable"),
    ("C6", "ADITSMC", "corrected", "reference", None, {}, "paper", "inertia x0.53", 20, "unstable"),
    ("C7", "DSMC", "corrected", "reference", None, {}, "complex", "inertia x0.45", 20, "unstable"),
    ("C8", "DITSMC", "corrected", "reference", None, {}, "paper", "v, q01 x1.5", 100, "stable"),
    ("C9", "DSMC", "corrected", "reference", None, {}, "complex", "v, q01 x0.85", 70, "unstable"),
    ("C10", "ADITSMC", "corrected", "fixed", (0.0, 0.0), {}, "complex", "nominal", 20, "unstable"),
    ("C11", "ADITSMC", "corrected", "fixed", (0.0, 1.5), {}, "complex", "nominal", 20, "unstable"),
    ("C12", "DITSMC", "corrected", "fixed", (0.0, 1.0), {}, "paper", "nominal", 60, "unstable"),
    ("C13", "ADITSMC", "corrected", "fixed", (0.0, 0.0), {}, "paper", "nominal", 100, "stable"),
    ("C14", "DSMC", "corrected", "fixed", (0.0, 0.0), {}, "paper", "payload 2 kg", 100, "stable"),
    ("G1", "ADITSMC", "corrected", "reference", None, {"c": 5.0, "lambda1": 2.0, "lambda2": 0.5, "zeta": 10.0},
     "paper", "nominal", 100, "stable"),
    ("G2", "DITSMC", "corrected", "reference", None, {"c": 100.0, "alpha": "3/5", "beta_scaling": "none"},
     "complex", "nominal", 100, "stable"),
    ("G3", "DSMC", "corrected", "reference", None, {"c": 250.0}, "paper", "nominal", 100, "stable"),
    ("G4", "DITSMC", "corrected", "reference", None, {"lambda2": 200.0}, "paper", "nominal", 100, "stable"),
    ("G5", "ADITSMC", "corrected", "reference", None, {"zeta": 0.006}, "paper", "nominal", 60, "stable"),
    ("G6", "ADITSMC", "corrected", "reference", None, {"zeta": 0.004}, "paper", "nominal", 20, "unstable"),
    ("L1", "ADITSMC", "literal", "fixed", (0.0, 0.0), {}, "paper", "nominal", 20, "unstable"),
    ("L2", "DITSMC", "literal", "fixed", (0.0, 0.0), {}, "complex", "nominal", 20, "unstable"),
    ("L3", "DSMC", "literal", "fixed", (0.0, 0.0), {}, "paper", "nominal", 20, "unstable"),
    ("L4", "DITSMC", "literal", "reference", None, {}, "paper", "inertia x1.5", 20, "unstable"),
    ("L5", "ADITSMC", "literal", "reference", None, {}, "paper", "payload 2 kg", 20, "unstable"),
    ("L6", "ADITSMC", "literal", "reference", None, {}, "complex", "inertia x1.2", 20, "unstable"),
    ("L7", "DSMC", "literal", "reference", None, {}, "paper", "inertia x1.2", 20, "marginal"),
    ("L8", "DSMC", "literal", "reference", None, {"beta": 1e-4}, "paper", "nominal", 20, "marginal"),
    ("L9", "DSMC", "literal", "fixed", (0.0, 0.0), {}, "paper", "inertia x1.5", 20, "marginal"),
]
PLANTS = {
    "nominal": ARM,
    "payload 2 kg": ARM.with_payload(2.0),
    "inertia x0.45": scaled(0.45),
    "inertia x0.53": scaled(0.53),
    "inertia x0.55": scaled(0.55),
    "inertia x1.2": scaled(1.2),
    "inertia x1.5": scaled(1.5),
    "v, q01 x1.5": replace(ARM, v=1.5 * ARM.v, q01=1.5 * ARM.q01),
    "v, q01 x0.85": replace(ARM, v=0.85 * ARM.v, q01=0.85 * ARM.q01),
}
REFERENCES = {"paper": PaperReference(), "complex": ComplexReference()}


def _design(law, formulation, linearization, q_op, gains):
    return LAWS[law](discretize(ARM, TS, q_op=q_op), formulation=formulation,
                     linearization=linearization, **gains)


def test_grid_covers_what_the_issue_asks():
    ids = {g[0][0] for g in GRID}
    verdicts = [g[-1] for g in GRID]
    assert ids == {"C", "G", "L"}  # corrected, gain sets, literal
    assert verdicts.count("stable") >= 10 and verdicts.count("unstable") >= 10
    assert {g[3] for g in GRID} == {"reference", "fixed"} and len({g[4] for g in GRID}) == 4
    assert len({g[7] for g in GRID}) == len(PLANTS)


@pytest.mark.parametrize("case", GRID, ids=[g[0] for g in GRID])
def test_verdict_agrees_with_simulation(case):
    """Every design called unstable diverges within its horizon, no earlier than the first time
    the checker sees a mode outside the unit circle (less one checked interval); every design
    called stable runs its horizon.  The verdicts are pinned, so a checker that called everything
    marginal would fail here.  Marginal designs make no promise and are not simulated; the
    checker is run over the same horizon as the simulation, 2 points per second."""
    cid, law, form, lin, q_op, gains, ref, plant, horizon, expected = case
    ctrl = _design(law, form, lin, q_op, gains)
    chk = check_design(ctrl, REFERENCES[ref], plant=PLANTS[plant], disturbance=NOISE,
                       duration=horizon, n_points=2 * horizon + 1)
    assert chk.verdict == expected, chk.format()
    if expected == "marginal":
        return
    res = ditsmc.simulate(ctrl, REFERENCES[ref], duration=horizon, plant=PLANTS[plant],
                          disturbance=NOISE, on_divergence="return", state_bound=BOUND)
    if expected == "stable":
        assert res.status == "ok", res.cause
        assert np.abs(res.qd - res.qd_ref).max() < 2.0
    else:
        assert res.status == "diverged"
        starts = [x.first_outside for x in (chk.closed_loop, chk.cycle.loop) if x is not None]
        starts = [s for s in starts if s is not None] or [0.0]
        assert res.diverged_at * TS >= min(starts) - 0.5


def test_a_brief_excursion_is_marginal_a_sustained_one_unstable():
    """Frozen-time eigenvalues predict divergence only where they stay outside long enough.
    Corrected DITSMC fixed at (0, 1) on a plant 1.5x heavier: a mode leaves the unit circle at
    58 s; a 60 s horizon sees a growth of only ~800 (marginal, "horizon ends"), 70 s sees 6e18
    (unstable).  The run diverges at 59.8 s, inside both: the growth limit errs on the side of
    marginal.  Literal DSMC re-linearized, 2 kg payload: the loop's -1 mode leaves by 1e-3 for
    ~3 s near q = (-1, 0) (gravity stiffness), a growth of ~2 -- marginal, "returns inside"."""
    ctrl = DITSMC(discretize(ARM, TS, q_op=(0.0, 1.0)), linearization="fixed")
    kw = dict(plant=scaled(1.5), disturbance=NOISE)
    short = check_design(ctrl, PaperReference(), duration=60, n_points=121, **kw)
    long = check_design(ctrl, PaperReference(), duration=70, n_points=141, **kw)
    assert short.verdict == "marginal" and long.verdict == "unstable"
    assert short.closed_loop.first_outside == long.closed_loop.first_outside == 58.0
    assert np.log(1e2) < short.closed_loop.growth < np.log(1e6) < long.closed_loop.growth
    assert "horizon ends" in short.reasons[0]
    res = ditsmc.simulate(ctrl, PaperReference(), duration=70, on_divergence="return", state_bound=BOUND, **kw)
    assert res.status == "diverged" and 58.0 <= res.diverged_at * TS <= 60.0
    lit = DSMC(discretize(ARM, TS), formulation="literal", linearization="reference")
    brief = check_design(lit, PaperReference(), plant=ARM.with_payload(2.0), duration=500)
    assert brief.verdict == "marginal"
    assert 1.0 + 1e-3 < brief.closed_loop.max_radius < 1.01 and 0 < brief.closed_loop.growth < np.log(10)
    assert "returns inside" in brief.reasons[0]


# (law, gains, verdict, held): c = 0.01/s puts the zero of sigma at 0.9999 (issue 8 §7).  With
# the terminal term left out, sigma integrates the gravity residual and the linear part leaves the
# unit circle (|lambda| = 1.004, a growth of e^23 = 1e10 over 100 s in every case below); the
# terminal term holds sigma when strong enough, a relay of beta_eff = 5e-6 does not.
SLOW_C = [
    ("DITSMC", {"c": 0.01}, "marginal", True),
    ("ADITSMC", {"c": 0.01}, "marginal", True),
    ("DITSMC", {"c": 0.01, "lambda2": 0.1}, "unstable", False),
    ("DSMC", {"c": 0.01}, "unstable", False),
    ("DSMC", {"c": 0.1}, "unstable", False),
]


@pytest.mark.parametrize("law, gains, verdict, held", SLOW_C, ids=[f"{s[0]}-{s[1]}" for s in SLOW_C])
def test_slow_c_verdict_against_simulation(law, gains, verdict, held):
    """A 100 s horizon: long enough for the linear part's prediction (x1e10) to be wrong by ten
    orders of magnitude where the reaching law holds sigma, short enough for the suite.  Held:
    the run stays bounded and its error over the last 10 s is below that of the first 10 s
    (0.085 -> 0.037 rad for DITSMC), and no reason blames the chatter.  Not held: the run
    diverges (|q| or |qd| > 20), no earlier than the loop first leaves the unit circle.  The
    verdict is marginal, not stable, where held: the zero at 0.9999 (time constant 100 s)."""
    ctrl = LAWS[law](discretize(ARM, TS), **gains)
    chk = check_design(ctrl, PaperReference(), disturbance=NOISE, duration=100, n_points=101)
    assert chk.closed_loop.growth > np.log(1e6)  # what the linear part alone would say
    assert chk.verdict == verdict, chk.format()
    assert chk.sliding_hold is not None and chk.sliding_hold.holds is held
    res = ditsmc.simulate(ctrl, PaperReference(), duration=100, disturbance=NOISE,
                          on_divergence="return", state_bound=BOUND)
    err = np.abs(res.q - res.q_ref).max(axis=1)
    if held:
        assert res.status == "ok", res.cause
        assert err[-1000:].max() < err[:1000].max() < 0.1
        assert chk.chatter.robust is True
        assert not any("chatter" in r and "destabilize" in r for r in chk.reasons)
        assert any("the reaching law holds sigma" in r for r in chk.reasons)
        assert any("time constant of 1e+04 samples" in r for r in chk.reasons)
    else:
        assert res.status == "diverged"
        assert res.diverged_at * TS >= chk.closed_loop.first_outside - 1.0


def test_sliding_hold_gain_is_the_edge_of_the_unit_circle():
    """gamma_crit against the eigenvalues themselves: at target gain G - gamma_crit the loop is
    inside (max |lambda| <= 1 + tol at every point), at G - 0.99 gamma_crit it is not (the
    bisection's rtol is 1e-3).  The law's secant gain and the noise spread from their closed
    forms: g a^(alpha-1) with g = lambda2 Ts / lambda1 (corrected w = Ts), a_noise =
    (kappa^2 / (2 g))^(1/(1+alpha)); for DSMC beta / a and kappa^2 / (2 beta)."""
    from ditsmc.check.sampling import _controller_models, _feedforward, _plant_zoh, _reference_derivatives

    tol = 1e-3
    for law in ("DITSMC", "DSMC"):
        ctrl = LAWS[law](discretize(ARM, TS), c=0.01)
        chk = check_design(ctrl, PaperReference(), disturbance=NOISE, duration=100, n_points=101, tol=tol)
        ho, qs = chk.sliding_hold, chk.quasi_sliding
        ks = np.round(chk.closed_loop.t / TS).astype(int)
        qr, qdr, qddr = _reference_derivatives(PaperReference(), TS, ks, ks[-1])
        u_ff = np.stack([_feedforward(ARM, *z) for z in zip(qr, qdr, qddr)])
        A_p, B_p = _plant_zoh(ARM, qr, qdr, u_ff, TS)
        A_c, B_c = _controller_models(ctrl, qr)

        def radius(gain):
            phi = closed_loop_matrix(ctrl.S, A_p, B_p, A_c, B_c, gain)
            return np.abs(np.linalg.eigvals(phi)).max()

        assert radius(1.0 - ho.gamma_crit) <= 1 + tol < radius(1.0 - 0.99 * ho.gamma_crit)
        assert ho.radius_held == pytest.approx(radius(ho.gain_held), rel=1e-12)
        if law == "DITSMC":
            g, alpha = ctrl.lambda2 * TS / ctrl.lambda1, float(ctrl.alpha)
            assert ho.a_noise == pytest.approx((qs.kappa**2 / (2 * g)) ** (1 / (1 + alpha)), rel=1e-12)
            assert ho.gamma_law == pytest.approx(g * ho.a_span ** (alpha - 1), rel=1e-12)
        else:
            beta = ctrl.beta_eff
            assert ho.a_noise == pytest.approx(qs.kappa**2 / (2 * beta), rel=1e-12)
            assert ho.gamma_law == pytest.approx(beta / ho.a_span, rel=1e-12)
        assert ho.margin == pytest.approx(ho.gamma_law / ho.gamma_crit, rel=1e-12)
        assert ho.a_span == max(ho.a_noise, chk.cycle.amplitude, ho.sigma0)


def test_cli_slow_c_is_not_a_false_positive(capsys):
    """The issue's command: UNSTABLE ("grows by x1.14e+22 over 0-500 s") on main, while a 3000 s
    run stays bounded.  Now marginal (exit 3), with the held mode explained and shown in JSON."""
    assert main(["check", "--controller", "DITSMC", "--c", "0.01"]) == 3
    out = capsys.readouterr().out
    assert "Verdict: MARGINAL" in out and "UNSTABLE" not in out
    assert "held by the reaching law? yes" in out and "(0, 0) rad/s" not in out
    assert main(["check", "--controller", "DITSMC", "--c", "0.01", "--json", "--duration", "100",
                 "--n-points", "101"]) == 3
    (c,) = json.loads(capsys.readouterr().out)["checks"]
    assert c["sliding_hold"]["holds"] is True and c["sliding_hold"]["margin"] > 2
    # where the linear part is inside the unit circle there is nothing to hold
    assert main(["check", "--controller", "DITSMC", "--json", "--duration", "20", "--n-points", "21"]) == 0
    (c,) = json.loads(capsys.readouterr().out)["checks"]
    assert c["sliding_hold"] is None


# ====================================================================== (ii) the 2-cycle
def _cycle_on_linear_plant(ctrl, steps=3000, last=200):
    """Constant reference at the model's q*, no noise, plant = the controller's own discrete
    model x(k+1) = A x + B u (eq. 7): then D_hat(k) = D(k-1) = 0 and sigma(k+1) equals the law's
    target exactly, so the measured cycle is the law's, not the plant's."""
    A, B = ctrl.model.A, ctrl.model.B
    xr = np.r_[ctrl.model.x_op[:2], 0.0, 0.0]
    x = xr + np.array([0.02, -0.013, 0.0, 0.0])
    ctrl.reset()
    e = []
    for _ in range(steps):
        u = ctrl.step(x, xr, xr)
        x = A @ x + B @ u
        e.append(x[:2] - xr[:2])
    return np.array(e[-last:])


def test_terminal_two_cycle_predicted_matches_measured_literal():
    """Literal laws (w = 1), Table 1 gains, on the discrete linear plant.

    The pure terminal cycle is a0 = (lambda2/(2 lambda1))^(1/(1-alpha)) = 5.85e-3 rad (the
    analysis note's 5.8e-3).  DITSMC as printed also switches with beta = 0.05 rad, 8.5x a0: its
    s then runs the 2-cycle {p, p - lambda1 beta} and sigma settles at +-a with 2a - g a^alpha =
    beta (module docstring of :mod:`ditsmc.check`), a = 0.0975 rad -- the checker predicts that,
    and the pure a0 would be 17x off.  With beta -> 0 (1e-9) the same law shows a0: the setting
    the issue means.  ADITSMC has no constant beta; its J = (Ts/zeta) s decays s, leaving a0.
    Tolerances from the measured gaps (mean |e| over the last 200 of 3000 steps), each ~10x:
    beta = 0.05: 5e-12 of the prediction (the cycle is reached; rounding) -> 1e-10.  beta = 1e-9:
    the measured cycle is a0 to 2e-11 -> 1e-9; the checker's prediction adds the beta correction
    beta/(2(1 - alpha)) = 4.8e-9 rad (8.1e-7 relative), which assumes s in its own 2-cycle, but
    s moves by lambda1 beta = 1e-9 per step from 0.0195 and never gets there (its sign stays
    fixed) -> prediction within 1e-6.  ADITSMC: each |e| is off by up to 1.4e-4 while s decays
    at 1e-4 per step, their mean by 2e-9 -> 2e-8."""
    a0 = (1.135 / (2 * 0.975)) ** (1 / (1 - 17 / 19))
    # (controller, rough prediction, what the measured cycle is, rtol of measured vs that)
    cases = [
        (DITSMC(discretize(ARM, TS, q_op=[0, 1.0]), formulation="literal"), 0.0975, "predicted", 1e-10),
        (DITSMC(discretize(ARM, TS, q_op=[0, 1.0]), formulation="literal", beta=1e-9), 5.85e-3, "a0", 1e-9),
        (ADITSMC(discretize(ARM, TS, q_op=[0, 1.0]), formulation="literal"), 5.85e-3, "predicted", 2e-8),
    ]
    predictions = []
    for ctrl, rough, truth, rtol in cases:
        chk = check_design(ctrl, rest_reference([0, 1.0]), duration=5, n_points=6)
        predicted = chk.cycle.amplitude
        predictions.append(predicted)
        assert chk.cycle.amplitude_pure == pytest.approx(a0, rel=1e-12)
        assert predicted == pytest.approx(rough, rel=0.01)
        e = _cycle_on_linear_plant(ctrl)
        measured = np.abs(e).mean(axis=0)
        np.testing.assert_allclose(measured, predicted if truth == "predicted" else a0, rtol=rtol)
        np.testing.assert_allclose(measured, predicted, rtol=1e-6)
        np.testing.assert_array_less(np.sign(e[1:] * e[:-1]), 0)  # a 2-cycle: the sign alternates
    assert a0 == pytest.approx(5.85e-3, rel=1e-3)
    assert predictions[0] > 10 * a0  # with beta = 0.05 the pure formula would not do


def test_dsmc_switching_cycle_and_two_cycle_formula():
    """DSMC: sigma alternates between p and p - beta, so half its peak-to-peak is beta/2 (the
    checker's amplitude), to rounding.  The formula: beta = 0 gives a0; large beta tends to
    beta/2 (the terminal term's share shrinks)."""
    ctrl = DSMC(discretize(ARM, TS, q_op=[0, 1.0]), formulation="literal")
    chk = check_design(ctrl, rest_reference([0, 1.0]), duration=5, n_points=6)
    e = _cycle_on_linear_plant(ctrl)
    np.testing.assert_allclose((e.max(axis=0) - e.min(axis=0)) / 2, chk.cycle.amplitude, rtol=1e-9)
    assert chk.cycle.amplitude == 0.025
    assert two_cycle_amplitude(0.975, 1.135, 17 / 19, 1.0) == pytest.approx(5.8497e-3, rel=1e-4)
    assert two_cycle_amplitude(0.975, 1.135, 17 / 19, 0.01) < 1e-21  # corrected: w = Ts
    big = two_cycle_amplitude(1.0, 1e-6, 17 / 19, 1.0, beta=1.0)
    assert big == pytest.approx(0.5, rel=1e-4)


# ====================================================================== (c) the band
@pytest.mark.parametrize("velocity_noise", [0.0, 1e-3])
def test_kappa_is_the_spread_of_F(velocity_noise):
    """F(k) = sigma(k+1) - target(k) measured on the discrete linear plant with white torque
    noise (and velocity noise the controller sees): its per-joint standard deviation, times the
    0.999 quantile's z = 3.29, matches kappa_noise within 3 % (20000 samples: the standard error
    of a standard deviation is 0.5 %; the checker's B_p, linearized with gravity, differs from the
    model's by ~1e-4)."""
    q = np.array([0.2, 0.8])
    model = discretize(ARM, TS, q_op=q)
    ctrl = DSMC(model, linearization="fixed")
    dist = Disturbance(torque_noise_std=0.05, velocity_noise_std=velocity_noise)
    chk = check_design(ctrl, rest_reference(q), disturbance=dist, duration=10, n_points=11)
    rng = np.random.default_rng(7)
    n_steps = 20000
    d = rng.standard_normal((n_steps, 2)) * 0.05
    nv = rng.standard_normal((n_steps, 2)) * velocity_noise
    xr = np.r_[q, 0.0, 0.0]
    x = xr.copy()
    ctrl.reset()
    sig_true, target = [], []
    for k in range(n_steps):
        u = ctrl.step(x + np.r_[0.0, 0.0, nv[k]], xr, xr)
        last = ctrl.last
        sig_true.append(ctrl.S @ (x - xr))
        target.append(ctrl.S @ (x - xr) - last.switching)  # G sigma - beta sgn(s), G = 1
        x = model.A @ x + model.B @ (u + d[k])
    sig_true, target = np.array(sig_true), np.array(target)
    F = sig_true[2:] - target[1:-1]
    z = 3.2905267314919255
    assert z * F.std(axis=0).max() == pytest.approx(chk.quasi_sliding.kappa_noise, rel=0.03)
    assert chk.quasi_sliding.kappa_model < 1e-9  # at rest D_nom is constant
    assert chk.quasi_sliding.void  # beta Ts^2 = 5e-6 << kappa
    assert any("beta" in r and "kappa" in r for r in chk.reasons)


def test_reaching_steps_bound_the_literal_dsmc():
    """Literal DSMC, beta = 0.05 rad >> kappa (no noise): s(0) = e(0); eq. 43 with the corrected
    eq. 42 bounds the steps to enter |s| <= eps = kappa + beta, and the band is never left again
    (eq. 51-55).  On the discrete linear plant F = 0, so these are exact statements."""
    q = np.array([0.0, 1.0])
    ctrl = DSMC(discretize(ARM, TS, q_op=q), formulation="literal")
    x0 = np.r_[q + [0.31, -0.2], 0.0, 0.0]
    chk = check_design(ctrl, rest_reference(q), duration=5, n_points=6, x0=x0)
    qs = chk.quasi_sliding
    np.testing.assert_allclose(qs.s0, [0.31, -0.2], rtol=1e-14)
    assert not qs.void and qs.beta == 0.05
    r_hat = (qs.s0**2 - qs.band**2) / (qs.beta**2 - qs.kappa**2)
    np.testing.assert_allclose(qs.r_hat, r_hat, rtol=1e-12)
    assert qs.steps == int(np.floor(r_hat.max())) + 1 == 38  # (0.31^2 - 0.05^2)/0.05^2 = 37.4
    A, B = ctrl.model.A, ctrl.model.B
    xr = np.r_[q, 0.0, 0.0]
    x = x0.copy()
    ctrl.reset()
    s = []
    for _ in range(200):
        u = ctrl.step(x, xr, xr)
        s.append(ctrl.last.s)
        x = A @ x + B @ u
    inside = np.all(np.abs(np.array(s)) <= qs.band + 1e-12, axis=1)
    first = int(np.argmax(inside))
    assert 0 < first <= qs.steps and inside[first:].all()


# ====================================================================== output, CLI, errors
def test_design_check_is_frozen_and_serialises():
    chk = check_design(ADITSMC(discretize(ARM, TS)), PaperReference(), disturbance=NOISE,
                       duration=20, n_points=41)
    assert isinstance(chk, DesignCheck)
    with pytest.raises(FrozenInstanceError):
        chk.verdict = "unstable"
    for profile in (False, True):
        out = json.loads(json.dumps(chk.as_dict(profile=profile), allow_nan=False))
        assert out["verdict"] == "stable" and out["reasons"]
        for key in ("closed_loop", "zero_dynamics", "delay_margin", "quasi_sliding", "two_cycle", "chatter"):
            assert key in out
        assert out["design"]["controller"] == "ADITSMC" and out["design"]["formulation"] == "corrected"
        assert len(out["closed_loop"]["eigenvalues_worst"]) == 10
        assert ("spectral_radius" in out["closed_loop"]) is profile
    assert len(chk.as_dict(profile=True)["closed_loop"]["t"]) == 41
    text = chk.format()
    for part in ("Verdict: STABLE", "(a)", "(b)", "(c)", "(d)", "zero dynamics", "kappa"):
        assert part in text


def test_resonant_chatter_serialises_as_null():
    """Literal ADITSMC re-linearized at q_r: model = plant, so the sampling zero -1 is a loop mode
    and the 2-cycle's (-1)^k input meets it: infinite predicted chatter, JSON null."""
    chk = check_design(ADITSMC(discretize(ARM, TS), formulation="literal", linearization="reference"),
                       PaperReference(), duration=20, n_points=21)
    out = json.loads(json.dumps(chk.as_dict(), allow_nan=False))
    assert out["verdict"] == "marginal"
    assert out["chatter"]["resonant"] is True and out["chatter"]["velocity"] == [None, None]
    assert out["two_cycle"]["amplitude_pure"] == pytest.approx(5.85e-3, rel=1e-3)


def test_cli_exit_codes_and_json(capsys):
    assert main(["check", "--controller", "ADITSMC", "--duration", "20", "--n-points", "21"]) == 0
    out = capsys.readouterr().out
    assert "Verdict: STABLE" in out and "exit 0" in out
    assert main(["check", "--controller", "ADITSMC", "--formulation", "literal", "--json",
                 "--duration", "20", "--n-points", "21"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["exit_status"] == 1 and data["setup"] == "paper"
    (check,) = data["checks"]
    assert check["verdict"] == "unstable" and check["design"]["formulation"] == "literal"
    assert main(["check", "--controller", "DSMC", "--formulation", "literal", "--linearization",
                 "reference", "--payload", "2", "--duration", "60", "--n-points", "121"]) == 3
    assert "Verdict: MARGINAL" in capsys.readouterr().out
    # all three by default; a gain only some laws take is applied to those and reported
    assert main(["check", "--setup", "complex", "--beta", "0.1", "--json", "--duration", "20",
                 "--n-points", "21"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [c["design"]["controller"] for c in data["checks"]] == ["ADITSMC", "DITSMC", "DSMC"]
    assert data["checks"][0]["options_not_applied"] == ["--beta"]
    assert data["checks"][2]["design"]["beta"] == 0.1


def test_cli_help_states_the_exit_status(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["check", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "exit status" in text and "1  at least one design is unstable" in text


@pytest.mark.parametrize(
    "argv, option",
    [
        (["--lambda1", "-1"], "--lambda1"),
        (["--alpha", "0.5"], "--alpha"),
        (["--zeta", "0", "--controller", "ADITSMC"], "--zeta"),
        (["--zeta", "5", "--controller", "DSMC"], "--zeta"),
        (["--c", "3", "--formulation", "literal"], "--c"),
        (["--q-op", "0", "1"], "--q-op"),
        (["--payload", "-2"], "--payload"),
        (["--noise", "nan"], "--noise"),
        (["--duration", "0"], "--duration"),
        (["--n-points", "1"], "--n-points"),
        (["--controller", "PID"], "--controller"),
        (["--setup", "moon"], "--setup"),
    ],
)
def test_cli_bad_input_names_the_argument(capsys, argv, option):
    with pytest.raises(SystemExit) as exc:
        main(["check", *argv])
    assert exc.value.code == 2
    assert f"argument {option}" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, option",
    [
        (["--payload", "1e300"], "--payload"),  # OverflowError traceback on main
        (["--duration", "1e300"], "--duration"),  # numpy casting traceback on main
        (["--duration", "1e17"], "--duration"),  # OverflowError: int too large for C long
        (["--lambda2", "1e300"], "--lambda2"),  # the 2-cycle amplitude overflowed
        (["--lambda1", "1e-300"], "--lambda1"),
        (["--linearization", "fixed", "--q-op", "1e300", "0"], "--q-op"),  # accepted: cos(1e300) of a meaningless angle
        (["--linearization", "fixed", "--q-op", "0", "-2e5"], "--q-op"),
    ],
)
def test_cli_huge_values_give_one_line(capsys, argv, option):
    """Issue 8 §3: one line naming the option, exit 2, no traceback."""
    with pytest.raises(SystemExit) as exc:
        main(["check", "--controller", "DITSMC", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"ditsmc check: error: argument {option}: "), last


@pytest.mark.parametrize(
    "argv", [["--beta", "1e300"], ["--n-points", "100000000000"], ["--noise", "1e300"]]
)
def test_cli_extreme_values_still_check(capsys, argv):
    """Values the check can still analyse run it: a switching gain of 1e300 (its reaching bound
    overflowed; its chatter overflows the plant's Jacobian, which now says the linear prediction
    does not hold), more points than samples (every sample once; main tried to allocate 745 GiB),
    a huge noise (its variance overflowed)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # an overflow is a failure, not a warning
        status = main(["check", "--controller", "DITSMC", "--duration", "2", *argv])
    captured = capsys.readouterr()
    assert status in (0, 1, 3) and "Traceback" not in captured.err
    assert f"exit {status}" in captured.out


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_points": 1}, "n_points"),
        ({"duration": -1.0}, "duration"),
        ({"tol": 0.0}, "tol"),
        ({"growth_limit": 1.0}, "growth_limit"),
        ({"kappa_quantile": 1.5}, "kappa_quantile"),
        ({"x0": [0.0, 1.0]}, "x0"),
        ({"plant": "arm"}, "plant"),
        ({"disturbance": 0.05}, "disturbance"),
    ],
)
def test_check_design_bad_input_names_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        check_design(ADITSMC(discretize(ARM, TS)), PaperReference(), **kwargs)


def test_check_design_refuses_what_it_cannot_analyse():
    with pytest.raises(ValueError, match="controller"):
        check_design("ADITSMC", PaperReference())
    three = FunctionReference(lambda t: (np.zeros((t.size, 3)), np.zeros((t.size, 3))), n_joints=3)
    with pytest.raises(ValueError, match="reference"):
        check_design(ADITSMC(discretize(ARM, TS)), three)
    with pytest.raises(ValueError, match="alpha"):
        two_cycle_amplitude(1.0, 1.0, Fraction(3, 1), 1.0)


# ====================================================================== (f) the tracking offset
# DSMC, corrected, Table 1's other gains, the §4.2 reference, 0.039 N*m torque noise, 100 s, the
# position weight c swept (issue: `ditsmc check --controller DSMC --c 0.3` said "marginal", the
# run diverges at 48 s).  Measured on this code (run, max |u| over the run, max |q - q_r|):
#   c = 0.2   diverged at 37.7 s          c = 0.45  ok, 212 N*m, 1.33 rad
#   c = 0.3   diverged at 48.0 s          c = 0.6   ok, 211 N*m, 0.638 rad
#   c = 0.35  ok, bursts of 5.8e4 N*m     c = 1     ok, 209 N*m, 0.259 rad
#   c = 0.4   ok, bursts of 2.6e4 N*m     c = 5, 20 ok, 207-240 N*m, 0.040 / 0.0103 rad
# The bursts at 0.35-0.4 are the delay estimate's loop going unstable along the offset and
# recovering (its rho along the simulated trajectory reaches 1.19 and 1.09); the checker's
# threshold is the unstable loop itself (rho >= 1 long enough for a growth of 1e6), so those two
# are "unstable" although the 20 rad state bound is not passed within 100 s.
OFFSET_SWEEP_C = [0.2, 0.3, 0.4, 0.45, 0.6, 1.0, 5.0, 20.0]
BURST = 1e4  # N*m: 50x the torque tracking the §4.2 reference needs (~210 N*m)


@pytest.mark.parametrize("c", OFFSET_SWEEP_C)
def test_offset_verdict_against_simulation_over_c(c):
    """Unstable (c <= 0.4): the run diverges (state bound 20) or the delay estimate's loop
    bursts (max |u| > BURST), and the loop first reaches rho = 1 along the predicted offset no
    later than the divergence.  Otherwise (c >= 0.45): the run is ok with max |u| < 300 N*m, and
    the predicted offset is the simulated max |q_i - q_r,i| within 3 % per joint (measured:
    within 1 %; the prediction leaves out the torque noise and the sigma transient inside the
    1 s between checked points)."""
    ctrl = DSMC(discretize(ARM, TS), c=c)
    chk = check_design(ctrl, PaperReference(), disturbance=NOISE, duration=100, n_points=101)
    res = ditsmc.simulate(ctrl, PaperReference(), duration=100, disturbance=NOISE,
                          on_divergence="return", state_bound=BOUND)
    off = chk.offset
    u_max = np.abs(res.u).max()
    if c <= 0.4:
        assert chk.verdict == "unstable", chk.format()
        assert any("Along the tracking offset" in r for r in chk.reasons[:1])
        assert res.status == "diverged" or u_max > BURST
        if res.status == "diverged":
            assert off.first_outside <= res.diverged_at * TS
    else:
        assert chk.verdict != "unstable", chk.format()
        assert off.max_margin < 1.0
        assert res.status == "ok" and u_max < 300.0
        e_sim = np.abs(res.q - res.q_ref).max(axis=0)
        np.testing.assert_allclose(off.max_offset, e_sim, rtol=0.03)


def test_offset_trajectory_follows_the_simulated_error():
    """The predicted e(t) against the simulated q - q_r at the checked points (1 s apart), and the
    margin along the prediction against rho(I - M(q_r) M(q)^-1) at the *simulated* q (an
    independent evaluation).  c = 0.3 over the first 30 s, before the delay loop bursts at 36 s
    (|e| up to 0.95 rad): measured 0.031 rad and 0.048 -> atol 0.04 rad, 0.06.  c = 1 over the
    whole 100 s (|e| up to 0.26 rad): 0.012 rad, 0.0077 -> 0.02, 0.01.  c = 5 (0.04 rad):
    4.9e-4 rad, 2.8e-4 -> 1e-3, 5e-4.  The gaps are the 1 s between checked points (sigma's
    first-sample transient) and the torque noise, which the prediction leaves out."""
    from ditsmc.check.delay_margin import delay_loop_radius

    for c, t_end, atol_e, atol_rho in ((0.3, 30.0, 0.04, 0.06), (1.0, 100.0, 0.02, 0.01), (5.0, 100.0, 1e-3, 5e-4)):
        ctrl = DSMC(discretize(ARM, TS), c=c)
        chk = check_design(ctrl, PaperReference(), disturbance=NOISE, duration=100, n_points=101)
        res = ditsmc.simulate(ctrl, PaperReference(), duration=100, disturbance=NOISE,
                              on_divergence="return", state_bound=BOUND)
        off = chk.offset
        ks = np.round(off.t / TS).astype(int)
        sel = (off.t <= t_end) & (ks < len(res.q))
        e_sim = (res.q - res.q_ref)[ks[sel]]
        np.testing.assert_allclose(off.offset[sel], e_sim, atol=atol_e)
        rho_sim = delay_loop_radius(ARM, res.q_ref[ks[sel]], ARM, res.q[ks[sel]])
        np.testing.assert_allclose(off.margin[sel], rho_sim, atol=atol_rho)


def test_offset_follows_the_simulated_error_where_the_reference_acceleration_matters():
    """Oracle: simulation, on a case where S D(k) is the reference's acceleration, not gravity:
    the weightless arm (g = 0) along q_r = 0.5 (1 - cos 2t) + (0, 1) (at rest at t = 0, so sigma(0)
    = 0; qdd_r up to 2 rad/s^2), DSMC with c = 20, 10 s checked at 201 points.  The predicted e(t)
    is the simulated q - q_r at the checked points within 2.5e-4 rad (measured 8.0e-5, 1.3e-4
    rad against offsets of 1.4e-3, 2.2e-3 rad; the gap is sigma's transient inside the 0.05 s
    between points).  Left out, the feed-forward's M(q) qdd_r term of S D(k) moves the prediction
    by 1.2e-3 rad per joint -- the offset's own size."""
    arm = replace(ARM, g=0.0)

    def q_ref(t):
        s = 0.5 * (1.0 - np.cos(2.0 * t))
        return np.stack([s, 1.0 + s], axis=-1), np.stack([np.sin(2.0 * t)] * 2, axis=-1)

    ref = FunctionReference(q_ref)
    ctrl = DSMC(discretize(arm, TS), c=20.0)
    off = check_design(ctrl, ref, duration=10, n_points=201).offset
    res = ditsmc.simulate(ctrl, ref, duration=10)
    ks = np.round(off.t / TS).astype(int)
    sel = ks < len(res.q)
    e_sim = (res.q - res.q_ref)[ks[sel]]
    assert np.abs(e_sim).max(axis=0).min() > 1e-3  # the offset is there to be predicted
    np.testing.assert_allclose(off.offset[sel], e_sim, rtol=0, atol=2.5e-4)


def _paper_rigid_body(tmp_path, **dynamics):
    """The paper's arm as a RigidBodyArm (``robots``' paper spec: M, C and G those of
    TwoLinkArm()) with joint ``damping`` (N*m*s/rad) and/or dry ``friction`` (N*m) on both
    joints, through its URDF ``<dynamics>`` as a user's arm would come."""
    from ditsmc.arms.loader import load_arm
    from ditsmc.arms.writer import write_urdf
    from ditsmc.robots.specs import paper_spec

    spec = paper_spec()
    spec = replace(spec, bodies=tuple(replace(b, joint=replace(b.joint, **dynamics)) for b in spec.bodies))
    path = tmp_path / f"paper_{'_'.join(f'{k}{v:g}' for k, v in dynamics.items()) or 'bare'}.urdf"
    path.write_text(write_urdf(spec))
    return load_arm(path, gravity=spec.gravity)


def test_feedforward_is_the_plants_inverse_dynamics_with_damping_and_friction(tmp_path):
    """Oracle: the plant's own forward dynamics (the law the simulator integrates: viscous
    b qd and the ideal Coulomb f sign(qd), sign(0) = 0).  At u_ff of the check, qdd is the one
    asked for, to 1e-12 rad/s^2 (measured 3e-15), at states with a joint at rest too; without the
    damping and friction torque (the feed-forward before) it is off by M^-1 (b qd + f sign(qd)),
    > 0.1 rad/s^2 here."""
    from ditsmc.check.sampling import _feedforward

    plant = _paper_rigid_body(tmp_path, damping=3.0, friction=2.0)
    rng = np.random.default_rng(5)
    for qd in ([0.7, -0.4], [0.0, 0.3], [-0.2, 0.0]):
        q, qd, qdd = rng.uniform(-2, 2, 2), np.array(qd), rng.uniform(-1, 1, 2)
        x = np.concatenate([q, qd])
        got = plant.forward_dynamics(x, _feedforward(plant, q, qd, qdd))
        np.testing.assert_allclose(got, np.concatenate([qd, qdd]), rtol=0, atol=1e-12)
        rigid = plant.mass_matrix(q) @ qdd + plant.coriolis_matrix(q, qd) @ qd + plant.gravity(q)
        assert np.abs(plant.forward_dynamics(x, rigid)[2:] - qdd).max() > 0.1


# DSMC with c = 5 on the §4.2 reference (as OFFSET_SWEEP_C, 100 s, the paper's noise), the plant
# the paper's arm with b = 100 N*m*s/rad of viscous damping (2.5 N*m at the reference's 0.025
# rad/s) or f = 2 N*m of dry friction on both joints, the controller's model without them.
# Measured (max |q_i - q_r,i| over the run, joint 1 / joint 2, rad):
#   damping   simulated 0.029296 / 0.043164, predicted 0.029312 / 0.043153 (+0.06 %, -0.02 %);
#             the prediction without the damping term 0.028628 / 0.039683 (-2.3 %, -8.1 %)
#   friction  simulated 0.029636 / 0.043376, predicted 0.029631 / 0.043362 (-0.02 %, -0.03 %);
#             without the friction term (-3.4 %, -8.5 %)
# (and, not tested: b = 400 -> +0.2 %, 0.04 %, without -14 %, -28 %; f = 10 -> 0.04 %, without
# -20 %, -34 %; c = 20 with either: within 0.05 %; c = 1 with b = 400: +3.3 %, +3.9 %, the fixed
# point not settled in 12 passes.)
OFFSET_DYNAMICS_RTOL = 0.005


@pytest.mark.parametrize("dynamics", [{"damping": 100.0}, {"friction": 2.0}], ids=["damping", "friction"])
def test_offset_holds_the_plants_damping_and_friction(tmp_path, dynamics):
    """Oracle: simulation of the damped (frictional) plant.  The predicted max offset is the
    simulated one within OFFSET_DYNAMICS_RTOL = 0.5 % per joint (measured 0.06 %); the same
    check with the term left out of u (the plant without it: the check's prediction before) is
    more than 10 x that tolerance off on some joint (measured 8 %), so dropping it fails here.
    Nothing of the plant is said to be left out; the plant line says the term is taken."""
    ctrl = DSMC(discretize(ARM, TS), c=5.0)
    plant = _paper_rigid_body(tmp_path, **dynamics)
    kw = dict(disturbance=NOISE, duration=100, n_points=101)
    chk = check_design(ctrl, PaperReference(), plant=plant, **kw)
    off = chk.offset
    bare = check_design(ctrl, PaperReference(), plant=_paper_rigid_body(tmp_path), **kw).offset
    res = ditsmc.simulate(ctrl, PaperReference(), plant=plant, duration=100, disturbance=NOISE,
                          on_divergence="return", state_bound=BOUND)
    assert res.status == "ok"
    e_sim = np.abs(res.q - res.q_ref).max(axis=0)
    assert off.converged and off.left_out == ("torque noise std 0.039 N*m",)
    (name, value), = dynamics.items()
    said = {"damping": f"damping {value:g} N*m*s/rad", "friction": f"dry friction {value:g} N*m"}[name]
    assert f", {said} (in the feed-forward)" in chk.format()  # the plant line says it was taken
    np.testing.assert_allclose(off.max_offset, e_sim, rtol=OFFSET_DYNAMICS_RTOL)
    assert np.abs(bare.max_offset / e_sim - 1).max() > 10 * OFFSET_DYNAMICS_RTOL


# DITSMC (Table 1) on the paper's arm as a RigidBodyArm with f = 2 N*m of dry friction on both
# joints, the §4.2 reference, no noise, 70 s (past q_r1's reversal at 62.5 s).  Measured
# F(k) = S (D_hat(k+1) - D_hat(k)) (eq. 26 with D_hat(k) = D(k-1), eq. 16), k >= 1:
#   max |F| 5.72e-3 rad/s at 0.08 s (the start from rest), 4.76e-3 at 62.5 s (the reversal);
#   kappa without kappa_friction 6.90e-4 (exceeded 8.3 x, on 31 samples), kappa_friction 2.25e-2,
#   kappa 2.32e-2 (max |F| = 0.25 kappa).
FRICTION_EXCEEDS = 4.0  # the old kappa is exceeded by more than this factor (measured 8.3, 6.9)


def test_kappa_friction_bounds_the_reversal(tmp_path):
    """Oracle: simulation of the frictional plant, F(k) read off the controller's recorded delay
    estimate.  Bound, not an estimate: max |F| over k >= 1 (F(0) = S D(0) has no D(-1), eq. 16)
    must be <= kappa, and > FRICTION_EXCEEDS x the kappa without the friction term, both over the
    run and in the reversal's window 62-64 s, so dropping the term (or applying it nowhere) fails."""
    plant = _paper_rigid_body(tmp_path, friction=2.0)
    ctrl = DITSMC(discretize(ARM, TS))
    quiet = Disturbance(torque_noise_std=0.0)
    qs = check_design(ctrl, PaperReference(), plant=plant, disturbance=quiet, duration=70).quasi_sliding
    res = ditsmc.simulate(ctrl, PaperReference(), plant=plant, duration=70, disturbance=quiet)
    assert res.status == "ok"
    F = np.abs(np.diff(res.internals["D_hat"], axis=0) @ np.asarray(ctrl.S).T).max(axis=1)[1:]
    old = qs.kappa_noise + qs.kappa_model + qs.kappa_load
    assert F.max() <= qs.kappa
    assert qs.kappa == old + qs.kappa_friction
    assert F.max() > FRICTION_EXCEEDS * old
    k = np.arange(1, len(F) + 1)
    assert F[(k >= 6200) & (k < 6400)].max() > FRICTION_EXCEEDS * old


def test_kappa_friction_is_zero_without_friction_or_reversal(tmp_path):
    """Invariant: kappa_friction = 0 exactly (kappa's bits those of the sum before) for a plant
    without dry friction, and for a frictional plant on a reference whose velocity keeps its sign
    from the plant's start velocity on; a reference that reverses one joint gets the term, and
    the text and JSON name it; its value is kappa_load's for the step load 2 f on that joint
    (rtol 1e-12)."""
    from ditsmc.check.output import check_as_dict

    ctrl = DITSMC(discretize(ARM, TS))
    kw = dict(disturbance=NOISE, duration=20, n_points=21)
    for plant in (None, _paper_rigid_body(tmp_path)):
        chk = check_design(ctrl, PaperReference(), **({} if plant is None else {"plant": plant}), **kw)
        qs = chk.quasi_sliding
        assert qs.kappa_friction == 0.0 and qs.kappa == qs.kappa_noise + qs.kappa_model + qs.kappa_load

    def ramp(t):  # qd = (0.1, 0.2) rad/s throughout: no reversal
        t = np.asarray(t, float)[:, None]
        return np.array([0.3, 1.0]) + np.array([0.1, 0.2]) * t, np.broadcast_to(np.array([0.1, 0.2]), (len(t), 2))

    def turn(t):  # joint 2 reverses at 5 s
        t = np.asarray(t, float)[:, None]
        q, qd = ramp(t[:, 0])
        return q + np.hstack([0 * t, -0.02 * t**2]), qd + np.hstack([0 * t, -0.04 * t])

    fric = _paper_rigid_body(tmp_path, friction=2.0)
    x0 = [0.3, 1.0, 0.1, 0.2]
    flat = check_design(ctrl, FunctionReference(ramp), plant=fric, x0=x0, **kw)
    assert flat.quasi_sliding.kappa_friction == 0.0
    rest = check_design(ctrl, FunctionReference(ramp), plant=fric, x0=[0.3, 1.0, 0.0, 0.0], **kw)
    rev = check_design(ctrl, FunctionReference(turn), plant=fric, x0=x0, **kw)
    assert rev.quasi_sliding.kappa_friction > 0 and rest.quasi_sliding.kappa_friction > 0  # rest: the start from rest
    # the derivation's invariant: the reversal is the step load 2 f on the joint that reverses
    # (B_p does not depend on f: d sign(qd)/d qd = 0 off qd = 0), to rounding
    load = check_design(ctrl, FunctionReference(turn), plant=_paper_rigid_body(tmp_path), x0=x0,
                        **{**kw, "disturbance": Disturbance(torque_noise_std=0.039, load=[0.0, 4.0])})
    assert load.quasi_sliding.kappa_load > 0
    np.testing.assert_allclose(rev.quasi_sliding.kappa_friction, load.quasi_sliding.kappa_load, rtol=1e-12, atol=0)
    assert f"friction reversal {rev.quasi_sliding.kappa_friction:.3g})" in rev.format()
    assert check_as_dict(rev)["quasi_sliding"]["kappa_friction"] == rev.quasi_sliding.kappa_friction


def test_offset_says_what_it_leaves_out_of_the_settings(capsys):
    """Part (f) leaves out the torque noise, measurement noise and a load: the report says which
    of them were set (text and JSON), and says nothing where none was (--noise 0); the paper's
    arm has no torque limits, so the plant line names none.  (The plant's damping and friction
    are in the prediction: test_offset_holds_the_plants_damping_and_friction.)"""
    dist = Disturbance(torque_noise_std=0.039, position_noise_std=[1e-4, 0.0], load=2.0, load_time=5.0)
    chk = check_design(DSMC(discretize(ARM, TS)), PaperReference(), disturbance=dist, duration=5, n_points=6)
    assert chk.offset.left_out == ("torque noise std 0.039 N*m", "position noise std (0.0001, 0) rad",
                                   "load 2 N*m from t = 5 s")
    assert json.loads(json.dumps(chk.as_dict()))["offset"]["left_out"] == list(chk.offset.left_out)
    assert main(["check", "--controller", "DSMC", "--duration", "5", "--n-points", "6"]) == 0
    out = capsys.readouterr().out
    assert "\n    left out of (f)'s prediction, though set: torque noise std 0.039 N*m\n" in out
    assert "torque limits" not in out
    assert main(["check", "--controller", "DSMC", "--duration", "5", "--n-points", "6", "--noise", "0"]) == 0
    assert "left out of (f)" not in capsys.readouterr().out


def test_cli_dsmc_c_03_is_unstable(capsys):
    """The issue's command: MARGINAL before part (f), UNSTABLE now, part (f)'s reason first."""
    assert main(["check", "--controller", "DSMC", "--c", "0.3", "--duration", "100", "--n-points", "101"]) == 1
    out = capsys.readouterr().out
    assert "Verdict: UNSTABLE" in out
    first = out.split("Verdict: UNSTABLE\n")[1].splitlines()[0]
    assert "Along the tracking offset" in first and "first >= 1 at t = 35.00 s" in first
    assert "(f) tracking offset" in out


# ====================================================================== per-joint gains
def _weightless() -> TwoLinkArm:
    """The paper's arm without gravity: at rest its ZOH model is the double integrator with
    M(q*)^-1, the controller's own model, so the loop decouples into the joints' channels
    (sigma(k+1) = diag(G) sigma, e_i through its own zero)."""
    return replace(ARM, g=0.0)


@pytest.mark.parametrize("law, gains", [
    ("ADITSMC", {"c": [20.0, 5.0], "lambda1": [0.975, 2.0], "zeta": [100.0, 0.05]}),
    ("DITSMC", {"c": [3.0, 40.0], "lambda1": [0.975, 0.5], "lambda2": [1.135, 0.2], "beta": [0.05, 0.2]}),
    ("DSMC", {"c": [0.5, 20.0], "beta": [0.05, 1.0]}),
])
def test_per_joint_design_is_the_scalar_designs_where_the_channels_decouple(law, gains):
    """Oracle: the scalar checker run once per joint with that joint's gains.  Where the channels
    decouple (weightless arm at rest, model = plant, fixed at q*), the per-joint loop's spectrum is
    the union of joint i's modes from scalar run i (each scalar run has every mode twice, one per
    joint: G_i, z_i = (1 - c_i Ts/2)/(1 + c_i Ts/2) and 3 at 0), to 1e-6 (the zero modes form a
    Jordan block whose eigenvalues rounding spreads by ~1e-8).  Per-joint G, zeros, 2-cycles and
    chatter inputs are the scalar runs' to 1e-12; the switching band too where kappa is the same
    (no disturbance: kappa = kappa_model, 0 at rest); the verdict is the worst scalar run's."""
    arm = _weightless()
    q = [0.2, 0.9]
    model = discretize(arm, TS, q_op=q)
    kw = dict(plant=arm, duration=5, n_points=6)
    ctrl = LAWS[law](model, linearization="fixed", **gains)
    chk = check_design(ctrl, rest_reference(q), **kw)
    scalar = [check_design(LAWS[law](model, linearization="fixed", **{k: v[i] for k, v in gains.items()}),
                           rest_reference(q), **kw) for i in range(2)]
    ev = np.sort_complex(chk.closed_loop.eigenvalues_start)
    union = []
    for i, sc in enumerate(scalar):
        e = np.sort_complex(sc.closed_loop.eigenvalues_start)
        union += list(e[::2])  # each of joint i's modes appears twice in scalar run i
    np.testing.assert_allclose(ev, np.sort_complex(np.array(union)), atol=1e-6)
    for name in ("gain",):
        np.testing.assert_allclose(getattr(chk.closed_loop, name), [getattr(s.closed_loop, name) for s in scalar], rtol=1e-12)
    np.testing.assert_allclose(chk.zero_dynamics.expected, [s.zero_dynamics.expected for s in scalar], rtol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(chk.zero_dynamics.zeros_start)),
                               np.sort([abs(s.zero_dynamics.zeros_start[0]) for s in scalar]), atol=1e-9)
    np.testing.assert_allclose(chk.cycle.amplitude, [s.cycle.amplitude for s in scalar], rtol=1e-12)
    np.testing.assert_allclose(chk.chatter.input_amplitude, [s.chatter.input_amplitude for s in scalar], rtol=1e-12)
    if law != "ADITSMC":
        assert chk.quasi_sliding.kappa == scalar[0].quasi_sliding.kappa == 0.0
        np.testing.assert_allclose(chk.quasi_sliding.band, [s.quasi_sliding.band for s in scalar], rtol=1e-12)
    # decoupled: the design is as bad as its worst channel
    order = ("stable", "marginal", "unstable")
    assert chk.verdict == max((sc.verdict for sc in scalar), key=order.index)
    out = json.loads(json.dumps(chk.as_dict(profile=True), allow_nan=False))
    assert len(out["two_cycle"]["amplitude"]) == 2 and len(out["zero_dynamics"]["expected"]) == 2


# (gains, horizon s, faulty joint 1-based or None): §4.2 reference, nominal arm, the paper's noise.
# zeta = 0.004 puts G = 1 - lambda1 Ts/zeta = -1.44 outside the unit circle (the scalar G6 case
# diverges in 3 s); 0.006 leaves it at -0.625 (G5, stable).  c = 0.3 on joint 2 leaves the
# tracking offset of part (f) there, and M(q) depends on q2, so the delay loop breaks (diverges at
# 46.6 s); on joint 1 the same offset (0.46 rad) leaves M unchanged, margin 0.012 -- bounded.
# c = 0.01 with lambda2 = 0.1 (SLOW_C: the terminal term too weak to hold sigma, diverges) on joint
# 2 only: the coupled loop at each joint's own restoring gain is not held (margin 0.58), the run
# diverges at 8.4 s; on joint 1 only: held (margin 2.9), bounded.
PER_JOINT_SIM = [
    ("ADITSMC", {"zeta": [100.0, 0.004]}, 20, 2),
    ("ADITSMC", {"zeta": [0.004, 100.0]}, 20, 1),
    ("ADITSMC", {"zeta": [100.0, 0.006]}, 60, None),
    ("DSMC", {"c": [20.0, 0.3]}, 100, 2),
    ("DSMC", {"c": [0.3, 20.0]}, 100, None),
    ("DSMC", {"c": [20.0, 1.0]}, 100, None),
    ("DITSMC", {"c": 0.01, "lambda2": [1.135, 0.1]}, 20, 2),
    ("DITSMC", {"c": 0.01, "lambda2": [0.1, 1.135]}, 100, None),
]


@pytest.mark.parametrize("law, gains, horizon, faulty", PER_JOINT_SIM,
                         ids=[f"{p[0]}-{p[1]}" for p in PER_JOINT_SIM])
def test_per_joint_verdict_names_the_faulty_joint_against_simulation(law, gains, horizon, faulty):
    """One joint's gain unstable, the other fine: the verdict is unstable, its first reason names
    that joint, and the run diverges (|q| or |qd| > 20), no earlier than the checker's first time
    outside less one checked interval.  Both fine (or the offset where it does no harm): not
    unstable, and the run is ok with |qd - qd_r| < 2 rad/s; where part (f) predicts an offset,
    it is the simulated max |q_i - q_r,i| within 1 %."""
    ctrl = LAWS[law](discretize(ARM, TS), **gains)
    chk = check_design(ctrl, PaperReference(), disturbance=NOISE, duration=horizon, n_points=horizon + 1)
    res = ditsmc.simulate(ctrl, PaperReference(), duration=horizon, disturbance=NOISE,
                          on_divergence="return", state_bound=BOUND)
    if faulty is not None:
        assert chk.verdict == "unstable", chk.format()
        first = chk.reasons[0]
        assert f"joint {faulty}" in first and f"joint {3 - faulty}" not in first, first
        assert res.status == "diverged"
        starts = [x for x in (chk.closed_loop.first_outside, chk.offset.first_outside) if x is not None]
        assert res.diverged_at * TS >= min(starts) - 1.0
        if law == "ADITSMC":
            assert chk.closed_loop.joint_worst == faulty - 1
    else:
        assert chk.verdict != "unstable", chk.format()
        assert res.status == "ok", res.cause
        assert np.abs(res.qd - res.qd_ref).max() < 2.0
        if law == "DSMC":
            np.testing.assert_allclose(chk.offset.max_offset, np.abs(res.q - res.q_ref).max(axis=0), rtol=0.01)


def test_per_joint_gain_of_one_value_is_the_scalar_check():
    """A per-joint gain with the same value on every joint is the scalar design: same verdict,
    same reasons and the same numbers (the reports print floats, not arrays)."""
    one = check_design(DSMC(discretize(ARM, TS), c=0.3), PaperReference(), disturbance=NOISE, duration=20, n_points=21)
    per = check_design(DSMC(discretize(ARM, TS), c=[0.3, 0.3]), PaperReference(), disturbance=NOISE, duration=20, n_points=21)
    assert per.reasons == one.reasons
    assert isinstance(per.zero_dynamics.expected, float) and per.zero_dynamics.expected == one.zero_dynamics.expected
    np.testing.assert_array_equal(per.closed_loop.spectral_radius, one.closed_loop.spectral_radius)


def test_per_joint_sliding_hold_is_the_edge_of_the_coupled_loop():
    """Per-joint lambda2: each joint's terminal term restores its own sigma_i with its secant
    gain g_i a_i^(alpha-1) (g_i = lambda2_i Ts / lambda1, a_i = max(a_noise_i, 2-cycle_i,
    |sigma_i(0)|), a_noise_i = (kappa^2 / (2 g_i))^(1/(1+alpha)), all from their closed forms
    here); the coupled loop at G - s (gamma_1, gamma_2) is inside at s = 1/margin and not at
    0.99/margin (bisection rtol 1e-3)."""
    from ditsmc.check.sampling import _controller_models, _feedforward, _plant_zoh, _reference_derivatives

    tol = 1e-3
    ctrl = DITSMC(discretize(ARM, TS), c=0.01, lambda2=[0.1, 1.135])
    chk = check_design(ctrl, PaperReference(), disturbance=NOISE, duration=100, n_points=101, tol=tol)
    ho, qs = chk.sliding_hold, chk.quasi_sliding
    alpha = float(ctrl.alpha)
    g = np.array([0.1, 1.135]) * TS / 0.975
    a_noise = np.maximum((qs.kappa**2 / (2 * g)) ** (1 / (1 + alpha)), qs.kappa)
    a = np.maximum(np.maximum(a_noise, chk.cycle.amplitude), np.abs(qs.s0 / 0.975))
    gam = g * a ** (alpha - 1)
    assert ho.joint == int(np.argmin(gam)) == 0 and ho.gamma_law == pytest.approx(gam.min(), rel=1e-12)
    ks = np.round(chk.closed_loop.t / TS).astype(int)
    qr, qdr, qddr = _reference_derivatives(PaperReference(), TS, ks, ks[-1])
    u_ff = np.stack([_feedforward(ARM, *z) for z in zip(qr, qdr, qddr)])
    A_p, B_p = _plant_zoh(ARM, qr, qdr, u_ff, TS)
    A_c, B_c = _controller_models(ctrl, qr)

    def radius(s):
        phi = closed_loop_matrix(ctrl.S, A_p, B_p, A_c, B_c, 1.0 - s * gam)
        return np.abs(np.linalg.eigvals(phi)).max()

    s_crit = 1.0 / ho.margin
    assert radius(s_crit) <= 1 + tol < radius(0.99 * s_crit)
    assert ho.holds and ho.radius_held == pytest.approx(radius(1.0), rel=1e-12)


def test_cli_per_joint_gains(capsys):
    """``--c 20,0.3``: one gain per joint.  The faulty joint is named (the same design as in
    PER_JOINT_SIM, which diverges at 46.6 s); a wrong count or a bad entry names the option."""
    assert main(["check", "--controller", "DSMC", "--c", "20,0.3", "--duration", "60", "--n-points", "61"]) == 1
    out = capsys.readouterr().out
    assert "c = (20, 0.3)/s" in out and "most on joint 2" in out
    assert main(["check", "--controller", "DSMC", "--c", "20,20", "--json", "--duration", "20", "--n-points", "21"]) == 0
    (c,) = json.loads(capsys.readouterr().out)["checks"]
    assert c["design"]["c"] == [20.0, 20.0] and c["verdict"] == "stable"
    for bad in ("20,0.3,1", "20,x", "-1,2"):
        with pytest.raises(SystemExit) as exc:
            main(["check", "--controller", "DSMC", f"--c={bad}"])
        assert exc.value.code == 2
        assert "argument --c" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, option, says",
    [
        # eigvals refused a matrix of infs: "argument --setup: Array must not contain infs or NaNs"
        (["--lambda1", "1e308"], "--lambda1", "lambda1=1e+308, lambda2=1.135"),
        (["--controller", "ADITSMC", "--zeta", "1e-308"], "--zeta", "zeta=1e-308"),
        (["--c", "1e308"], "--c", "c=1e+308: the linear analysis overflows"),
        # the plant's ZOH along the offset overflowed: the message printed 48 numbers on 12 lines
        (["--controller", "DITSMC", "--lambda2", "1000"], "--lambda2",
         "lambda2=1000, alpha=0.894737, beta=0.05, c=20: the linear analysis overflows (A_l = <array of shape"),
        (["--alpha", "1e300"], "--alpha", "alpha must lie in (0, 1), got '1e300'"),  # not its 301 digits
        (["--duration", "1e308"], "--duration", "is more than 1e309 samples of Ts=0.01 s"),  # OverflowError, exit 70
    ],
)
def test_cli_overflowing_gains_name_their_option_in_one_line(capsys, argv, option, says):
    """One line naming the option, and no NumPy RuntimeWarning above it: --lambda1 1e308 and
    --zeta 1e-308 (ADITSMC's G = 1 - lambda1 Ts/zeta near -1e304) warned "overflow/invalid value
    encountered in matmul" twice each in the closed loop's products, --c 1e308 once in the
    sliding zeros' S A, before the refusal; the overflow is now detected by a finite check
    under np.errstate and refused by name."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(SystemExit) as exc:
            main(["check", "--duration", "1", "--n-points", "3", *argv])
    assert [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)] == []
    assert exc.value.code == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert "Traceback" not in err and err.count("\n") == err.count("\n", 0, err.index("ditsmc check: error")) + 1, err
    assert last.startswith(f"ditsmc check: error: argument {option}: ") and says in last, last


def test_a_noise_whose_square_overflows_still_checks(capsys):
    """kappa^2 of a 1e300 N*m torque noise raised Python's OverflowError in the sliding-hold
    analysis (exit 70; also `ditsmc reproduce --seeds 2 --noise 1e300`, in the report's design
    checks): the noise band is unbounded, and the literal loops it reaches are unstable."""
    status = main(["check", "--formulation", "literal", "--noise", "1e300", "--duration", "2", "--n-points", "5"])
    captured = capsys.readouterr()
    assert status == 1 and "Traceback" not in captured.err and captured.err == "", captured.err
    assert captured.out.rstrip().endswith("-> exit 1")
