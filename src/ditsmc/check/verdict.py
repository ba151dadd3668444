"""Part (e): the verdict and its reasons in words (rules in :mod:`ditsmc.check`)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .output import _cap, _eigs, _exp, _num, _vec
from .sliding_hold import HOLD_MARGIN

#: A predicted tracking offset above this (rad) is remarked on (part (f)).
OFFSET_NOTE = 0.05

VERDICTS = ("stable", "marginal", "unstable")


def _verdict(loop, zd, dm, qs, cy, ch, tol, growth_limit, hold=None, off=None) -> tuple[str, list[str]]:
    """The rules of the module docstring, each finding as one sentence."""
    unstable: list[str] = []
    marginal: list[str] = []
    notes: list[str] = []
    lg = math.log(growth_limit)
    u = "rad" if _is(zd.expected, -1.0) else "rad/s"
    # (a) linear part
    if loop.max_radius > 1 + tol:
        txt = (
            f"the sampled closed loop (linear part) has a mode outside the unit circle{_joint_txt(loop, zd)}, "
            f"|lambda| = {loop.max_radius:.4g} at t = {loop.t_worst:.2f} s (q_r = {_vec(loop.q_worst)} rad), "
            f"first at t = {loop.first_outside:.2f} s"
        )
        grows = (f"a perturbation of the linear part would grow by x{_exp(loop.growth)} over "
                 f"{loop.growth_window[0]:.2f}-{loop.growth_window[1]:.2f} s")
        if hold is not None and hold.gamma_crit is not None:
            held = (
                f"that mode is the sliding variable integrating the model error, as the linear part lets "
                f"it (it leaves out the {hold.term}): a restoring gain of {hold.gamma_crit:.3g} per sample "
                f"on sigma brings the loop inside the unit circle, and the {hold.term} exerts at least "
                + ("" if hold.joint is None else f"(on joint {hold.joint + 1}, the weakest) ")
                + f"{hold.gamma_law:.3g} (x{hold.margin:.3g}) for |sigma| up to {hold.a_span:.3g} {u} (sigma(0), "
                f"the 2-cycle and the spread the disturbance keeps sigma at); with it the loop's max "
                f"|lambda| is {hold.radius_held:.6g}"
            )
        if hold is not None and hold.holds:
            notes.append(f"{_cap(txt)} ({grows}), but {held}: the reaching law holds sigma, so the mode does not count.")
            if hold.radius_held >= 1 - tol and not zd.on_or_outside:
                marginal.append(
                    f"With sigma held, a closed-loop mode sits on the unit circle (|lambda| = "
                    f"{hold.radius_held:.6g}, within tol = {tol:g})."
                )
        elif hold is not None and hold.holds_weakly:
            marginal.append(
                f"{_cap(txt)} ({grows}); {held}: held, but by less than x{HOLD_MARGIN:g}, too little to rely on."
            )
        elif loop.growth >= lg:
            why = ""
            if hold is not None and hold.gamma_crit is not None:
                why = (
                    f"; the {hold.term}" + ("" if hold.joint is None else f" of joint {hold.joint + 1} (the weakest)")
                    + f" cannot hold it: a restoring gain of {hold.gamma_crit:.3g} per "
                    f"sample on sigma would be needed, and it exerts only {hold.gamma_law:.3g} at the "
                    f"|sigma| = {hold.a_span:.3g} {u} that sigma(0), the 2-cycle and the disturbance "
                    f"give it (it reaches {hold.gamma_crit:.3g} only below {hold.a_hold:.3g} {u})"
                )
            unstable.append(f"{_cap(txt)}; {grows.replace('would grow', 'grows')}{why}.")
        else:
            marginal.append(f"{_cap(txt)}, but {_brief(loop.growth, loop.spectral_radius, tol, growth_limit)}.")
    elif loop.max_critical >= 1 - tol:
        marginal.append(
            f"A closed-loop mode sits on the unit circle (|lambda| = {loop.max_critical:.6g}, within tol = {tol:g}) "
            f"at t = {loop.t_worst:.2f} s: eigenvalues {_eigs(loop.eigenvalues_worst)}."
        )
    else:
        notes.append(
            f"The linear part is inside the unit circle along the whole reference (max |lambda| = "
            f"{loop.max_critical:.4g} with the sliding-variable modes at G = {_num(loop.gain, '.6g')} excepted)."
        )
    if np.all(np.abs(np.asarray(loop.gain) - 1.0) <= tol):
        notes.append(
            f"The {len(loop.sliding_modes_worst)} sliding-variable modes sit at z = {_num(loop.gain, '.6g')}: the "
            "equivalent control holds s (Delta s = 0, eq. 13), and s converges only through the "
            "reaching law (parts (c), (d))."
        )
    # zero dynamics
    if zd.on_or_outside:
        if _is(zd.expected, -1.0):
            marginal.append(
                f"The sliding variable e = q - q_r has the ZOH sampling zero at -1 (|z| up to "
                f"{zd.max_modulus:.6g}): the one-step-ahead law cancels it, which leaves an undamped "
                "(-1)^k mode in velocity and torque that sigma does not see; sigma -> 0 does not make "
                "x -> x_r, and any inertia mismatch moves that mode."
            )
        elif zd.max_modulus < 1.0:
            marginal.append(
                f"The sliding variable's zero dynamics has a zero with |z| = {zd.max_modulus:.6g}, within "
                f"tol = {tol:g} of the unit circle: sigma -> 0 brings x -> x_r only with a time constant of "
                f"{1.0 / (1.0 - zd.max_modulus):.3g} samples."
            )
        else:
            marginal.append(
                f"The sliding variable's zero dynamics has a zero with |z| = {zd.max_modulus:.6g}, on or "
                "outside the unit circle: sigma -> 0 does not make x -> x_r."
            )
    # (b) delay margin
    _margin_rule(
        dm.max_discrete, dm.growth, dm.discrete,
        lambda: f"The delay estimate's loop is unstable where rho(I - (S B_model)^-1 S B_plant) = "
        f"{dm.max_discrete:.4g} >= 1 (t = {dm.t_worst:.2f} s, q_r = {_vec(dm.q_worst)} rad; "
        f"inertia form {dm.max_inertia:.4g})",
        lambda: f"The delay-estimation margin is close to 1 (max {dm.max_discrete:.4g}).",
        tol=tol, lg=lg, growth_limit=growth_limit, unstable=unstable, marginal=marginal)
    # (f) the delay margin along the tracking offset the reaching law leaves (part (b) is along
    # the reference itself; a margin already >= 1 there is reported above)
    if off is not None and dm.max_discrete < 1.0:
        j = int(np.argmax(np.abs(off.offset).max(axis=1)))
        where = (f"the {off.restoring} removes sigma's offset (up to {_vec(np.abs(off.sigma).max(axis=0), '.3g')} "
                 f"{u}, the one-sample disturbance D the delay estimate applies a sample late, eq. 16) only "
                 f"slowly, so the arm runs off the reference by up to {_vec(off.max_offset, '.3g')} rad{_most(off.max_offset)} "
                 f"(at t = {off.t[j]:.2f} s), while the model is linearized at q_r")
        reported = _margin_rule(
            off.max_margin, off.growth, off.margin,
            lambda: f"Along the tracking offset the law leaves, the delay estimate's loop is unstable: {where}; "
            f"there rho(I - M_model M_plant(q_r + e)^-1) = {_fmt_rho(off.max_margin)} at t = "
            f"{off.t_worst:.2f} s, first >= 1 at t = {off.first_outside:.2f} s (part (f))",
            lambda: f"Along the tracking offset the law leaves, the delay-estimation margin is close to 1 "
            f"(max {off.max_margin:.4g}): {where} (part (f)).",
            tol=tol, lg=lg, growth_limit=growth_limit, unstable=unstable, marginal=marginal)
        if not reported and off.max_offset.max() > OFFSET_NOTE:
            notes.append(f"The {off.restoring} leaves a tracking offset of up to {_vec(off.max_offset, '.3g')} rad "
                         f"(part (f)); the delay-estimation margin along it stays at {off.max_margin:.3g} (stable below 1).")
    # (d) cycle
    if cy.loop is not None:
        cl = cy.loop
        if cl.max_radius > 1 + tol:
            txt = (f"about the terminal term's 2-cycle{_joint_txt(cl, zd)} (+-{_num(cy.amplitude, '.3g')}, incremental gain "
                   f"G_c = {_num(cy.gain_at_cycle, '.3g')}) the loop has |lambda| = {cl.max_radius:.4g} at "
                   f"t = {cl.t_worst:.2f} s: the cycle is not a stable operating point and the chatter grows")
            if cl.growth >= lg:
                unstable.append(_cap(txt) + ".")
            else:
                marginal.append(_cap(txt) + f", but {_brief(cl.growth, cl.spectral_radius, tol, growth_limit)}.")
        elif cl.max_radius >= 1 - tol:
            marginal.append(f"About the terminal 2-cycle a mode sits on the unit circle (|lambda| = {cl.max_radius:.6g}).")
    elif cy.law_has_terminal:
        notes.append(
            f"The terminal 2-cycle (+-{_num(cy.amplitude, '.3g')}) lies inside the disturbance band (kappa = "
            f"{qs.kappa:.3g}), so it is not reached."
        )
    # chatter
    if ch.resonant or not np.all(np.isfinite(ch.velocity)):
        marginal.append(
            f"The reaching law's (-1)^k chatter (input {_num(ch.input_amplitude, '.3g')}) meets a closed-loop mode "
            "at z = -1: the linear part's response to it is unbounded, so the chatter is limited only by "
            "effects the linear analysis leaves out."
        )
    elif ch.robust is False:
        marginal.append(
            f"The predicted chatter ({_vec(ch.velocity, '.3g', floor=0.0)} rad/s, {_vec(ch.torque, '.3g', floor=0.0)} N*m) moves "
            "the plant's linearization enough to destabilize the loop: the linear prediction does not "
            "hold at that amplitude."
        )
    if np.all(np.isfinite(ch.torque)) and ch.torque.max() > 1.0:
        notes.append(
            f"The reaching law keeps a (-1)^k chatter of about {_vec(ch.velocity, '.3g')} rad/s in velocity "
            f"and {_vec(ch.torque, '.3g')} N*m in torque (predicted, part (d))."
        )
    # (c) band
    if qs.void:
        notes.append(qs.note)
    if unstable:
        return "unstable", unstable + marginal + notes
    if marginal:
        return "marginal", marginal + notes
    return "stable", notes


def _margin_rule(margin: float, growth: float, series: np.ndarray, unstable_text: Callable[[], str],
                 close_text: Callable[[], str], *,
                 tol: float, lg: float, growth_limit: float, unstable: list[str], marginal: list[str]) -> bool:
    """The delay margin's rule, for part (b) along the reference and part (f) along the offset:
    a margin >= 1 is unstable if the loop grows by ``lg`` or more while it lasts, else marginal;
    within ``10 tol`` of 1 it is marginal.  Appends the words (made only when they apply: the worst
    point's fields are None otherwise); True if it reported anything."""
    if margin >= 1.0:
        if growth >= lg:
            unstable.append(unstable_text() + ".")
        else:
            marginal.append(unstable_text() + f", but {_brief(growth, series, 0.0, growth_limit)}.")
        return True
    if margin >= 1.0 - 10 * tol:
        marginal.append(close_text())
        return True
    return False


def _brief(growth: float, radius: np.ndarray, tol: float, limit: float) -> str:
    """Why a loop outside the unit circle is not called unstable."""
    amp = f"a perturbation grows only x{_exp(growth)} (< {limit:g})"
    if radius[-1] > 1 + tol:
        return amp + " before the horizon ends with the mode still outside (check a longer horizon)"
    return amp + " before the loop returns inside"


def _fmt_rho(r: float) -> str:
    return "inf (the plant refuses the offset state)" if not math.isfinite(r) else f"{r:.4g}"


def _is(value, x: float) -> bool:
    """Whether a float-or-per-joint value is ``x`` (on every joint)."""
    return value is not None and bool(np.all(np.asarray(value) == x))


def _joint_txt(loop, zd) -> str:
    """' (joint 2's channel)' naming the joint that carries the loop's worst mode (n > 1)."""
    n = len(loop.q_worst)
    return f" (joint {loop.joint_worst + 1}'s channel)" if n > 1 else ""


def _most(per_joint: np.ndarray) -> str:
    """' (most on joint 2)' for a per-joint quantity of more than one joint (1-based)."""
    v = np.asarray(per_joint, float)
    return f" (most on joint {int(np.argmax(v)) + 1})" if v.size > 1 else ""
