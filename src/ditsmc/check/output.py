"""The check as text (``DesignCheck.format``) and as plain JSON values (``DesignCheck.as_dict``)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..disturbances import Disturbance
from ..model import Arm
from .offset import _values

if TYPE_CHECKING:
    from .closed_loop import LoopReport


def check_as_dict(check: Any, *, profile: bool = False) -> dict[str, Any]:
    """``DesignCheck.as_dict``: plain, JSON-serialisable values (complex numbers as ``[re, im]``).

    Parameters
    ----------
    profile : bool
        Also include the per-time arrays (t, spectral radii, margins).
    """
    cl = check.closed_loop
    out: dict[str, Any] = {
        "verdict": check.verdict,
        "reasons": list(check.reasons),
        "design": _plain(check.design),
        "settings": _plain(check.settings),
        "closed_loop": _loop_dict(cl, profile),
        "zero_dynamics": {
            "expected": _plain(check.zero_dynamics.expected),
            "zeros_start": _cplx(check.zero_dynamics.zeros_start),
            "zeros_worst": _cplx(check.zero_dynamics.zeros_worst),
            "max_modulus": check.zero_dynamics.max_modulus,
            "t_worst": check.zero_dynamics.t_worst,
            "on_or_outside": check.zero_dynamics.on_or_outside,
        },
        "delay_margin": {
            "max_discrete": check.delay_margin.max_discrete,
            "max_inertia": check.delay_margin.max_inertia,
            "t_worst": check.delay_margin.t_worst,
            "q_worst": check.delay_margin.q_worst.tolist(),
            "growth": check.delay_margin.growth,
        },
        "quasi_sliding": {
            "kappa": check.quasi_sliding.kappa,
            "kappa_noise": check.quasi_sliding.kappa_noise,
            "kappa_model": check.quasi_sliding.kappa_model,
            "kappa_load": check.quasi_sliding.kappa_load,
            "kappa_friction": check.quasi_sliding.kappa_friction,
            "quantile": check.quasi_sliding.quantile,
            "beta": _plain(check.quasi_sliding.beta),
            "band": _plain(check.quasi_sliding.band),
            "s0": check.quasi_sliding.s0.tolist(),
            "r_hat": [None if not np.isfinite(r) else float(r) for r in check.quasi_sliding.r_hat],
            "steps": check.quasi_sliding.steps,
            "void": check.quasi_sliding.void,
            "note": check.quasi_sliding.note,
        },
        "sliding_hold": None if check.sliding_hold is None else {
            k: _plain(getattr(check.sliding_hold, k))  # inf (a_hold when no gain is needed) -> null
            for k in ("term", "gamma_crit", "a_noise", "a_span", "sigma0", "gamma_law", "margin",
                      "a_hold", "gain_held", "radius_held", "holds", "holds_weakly", "joint")
        },
        "two_cycle": {
            "law_has_terminal": check.cycle.law_has_terminal,
            "amplitude_pure": _plain(check.cycle.amplitude_pure),
            "amplitude": _plain(check.cycle.amplitude),
            "weight": check.cycle.weight,
            "gain_at_cycle": _plain(check.cycle.gain_at_cycle),
            "above_band": check.cycle.above_band,
            "loop": None if check.cycle.loop is None else _loop_dict(check.cycle.loop, profile),
        },
        "chatter": {
            "input_amplitude": _plain(check.chatter.input_amplitude),
            "velocity": _floats(check.chatter.velocity),
            "torque": _floats(check.chatter.torque),
            "t_worst": check.chatter.t_worst,
            "resonant": check.chatter.resonant,
            "robust": check.chatter.robust,
        },
    }
    off = getattr(check, "offset", None)
    out["offset"] = None if off is None else {
        "max_offset": off.max_offset.tolist(),
        "max_sigma": np.abs(off.sigma).max(axis=0).tolist(),
        "max_margin": _plain(off.max_margin),
        "t_worst": off.t_worst,
        "growth": off.growth,
        "first_outside": off.first_outside,
        "converged": off.converged,
        "runaway": off.runaway,
        "restoring": off.restoring,
        "left_out": list(off.left_out),
    }
    if profile and off is not None:
        out["offset"]["offset"] = off.offset.tolist()
        out["offset"]["margin"] = _plain(off.margin)
    if profile:
        out["delay_margin"]["t"] = check.delay_margin.t.tolist()
        out["delay_margin"]["discrete"] = check.delay_margin.discrete.tolist()
        out["delay_margin"]["inertia"] = check.delay_margin.inertia.tolist()
    return out



def format_check(check: Any) -> str:
    """``DesignCheck.format``: the report as terminal text."""
    d, st = check.design, check.settings
    cl, zd, dm, qs, cy, ch = (
        check.closed_loop, check.zero_dynamics, check.delay_margin, check.quasi_sliding,
        check.cycle, check.chatter,
    )
    u = "rad" if d["formulation"] == "literal" else "rad/s"
    lin = d["linearization"]
    lin_txt = (
        f"fixed at q* = {_vec(d['q_op'])} rad" if lin == "fixed" else "re-linearized at q_r(k) each step"
    )
    lines = [
        f"{d['controller']} ({d['formulation']}; S = {d['S_text']}; model {lin_txt})",
        f"  plant: {st['plant_text']}; reference: {st['reference']} over 0-{st['duration']:g} s "
        f"({st['n_points']} points); disturbance: {st['disturbance_text']}",
        f"Verdict: {check.verdict.upper()}",
    ]
    lines += [f"  - {r}" for r in check.reasons]
    lines.append(f"(a) closed loop, linear part (lambda2 terms and switching removed, target gain G = {_num(cl.gain, '.6g')}):")
    lines.append(
        f"    max |lambda| = {cl.max_radius:.6g} (all modes), {cl.max_critical:.6g} with the sliding-variable "
        f"modes excepted; worst at t = {cl.t_worst:.2f} s, q_r = {_vec(cl.q_worst)} rad"
        + (f"; first > 1 + tol at t = {cl.first_outside:.2f} s" if cl.first_outside is not None else "")
    )
    lines.append(f"    eigenvalues there: {_eigs(cl.eigenvalues_worst)}")
    lines.append(f"    sliding-variable modes there (n nearest G): {_eigs(cl.sliding_modes_worst)}")
    if cl.growth > 0:
        lines.append(
            f"    frozen-time growth over {cl.growth_window[0]:.2f}-{cl.growth_window[1]:.2f} s: x{_exp(cl.growth)}"
        )
    ho = check.sliding_hold
    if ho is not None:
        if ho.gamma_crit is None:
            lines.append("    held by the reaching law? no: even a dead-beat sigma (G = 0) leaves a mode outside")
        else:
            lines.append(
                f"    held by the reaching law? {'yes' if ho.holds else 'weakly' if ho.holds_weakly else 'no'}: "
                f"restoring gain needed on sigma {ho.gamma_crit:.3g}/sample; the {ho.term} exerts "
                f"{ho.gamma_law:.3g} (x{ho.margin:.3g}) up to |sigma| = {ho.a_span:.3g} {u} (|sigma(0)| = "
                f"{ho.sigma0:.3g}, noise spread {ho.a_noise:.3g}); with it G = {_num(ho.gain_held, '.4g')}, "
                f"max |lambda| = {ho.radius_held:.6g}"
            )
    exp_txt = "" if zd.expected is None else f" (expected {_num(zd.expected, '.6g')})"
    lines.append(
        f"    zero dynamics of sigma: zeros at t = 0 {_eigs(zd.zeros_start)}{exp_txt}; max |z| = "
        f"{zd.max_modulus:.6g} at t = {zd.t_worst:.2f} s" + ("  <- on/outside the unit circle" if zd.on_or_outside else "")
    )
    lines.append(
        f"(b) delay-estimation margin rho(I - (S B_model)^-1 S B_plant): max {dm.max_discrete:.4g} at "
        f"t = {dm.t_worst:.2f} s, q_r = {_vec(dm.q_worst)} rad; inertia form rho(I - Mbar M(q)^-1): "
        f"max {dm.max_inertia:.4g} (stable below 1)"
    )
    beta_txt = "beta_hat = (Ts/zeta)|s|" if qs.beta is None else f"beta = {_num(qs.beta, '.3g')}"
    lines.append(
        f"(c) quasi-sliding band: kappa = {qs.kappa:.3g} {u} (noise {qs.kappa_noise:.3g} at the "
        f"{100 * qs.quantile:g}% quantile, model {qs.kappa_model:.3g}, load {qs.kappa_load:.3g}, "
        f"friction reversal {qs.kappa_friction:.3g}); "
        f"{beta_txt}; band = {_num(qs.band, '.3g')} {u}"
    )
    steps = "void (beta <= kappa)" if qs.void else f"{qs.steps} steps"
    lines.append(f"    reaching bound (eq. 42-43, s_i(0)^2): s(0) = {_vec(qs.s0, '.3g')}; {steps}. {qs.note}")
    if cy.law_has_terminal:
        lines.append(
            f"(d) terminal 2-cycle: a0 = (lambda2 w/(2 lambda1))^(1/(1-alpha)) = {_num(cy.amplitude_pure, '.4g')} {u} "
            f"(w = {cy.weight:g}); with the law's switching/adaptation the cycle is +-{_num(cy.amplitude, '.4g')} {u}; "
            f"incremental gain there G_c = {_num(cy.gain_at_cycle, '.4g')}"
        )
        if cy.loop is not None:
            lines.append(
                f"    loop about the cycle: max |lambda| = {cy.loop.max_radius:.6g} at t = {cy.loop.t_worst:.2f} s"
                + (f" (growth x{_exp(cy.loop.growth)})" if cy.loop.growth > 0 else "")
            )
        else:
            lines.append(f"    the cycle lies inside the disturbance band (kappa = {qs.kappa:.3g}): not reached")
    else:
        lines.append(f"(d) no terminal term; the switching 2-cycle has amplitude {_num(cy.amplitude, '.4g')} {u}")
    rob = {None: "", True: "; the loop stays stable at that velocity", False: "; the loop is NOT stable at that velocity"}[ch.robust]
    lines.append(
        f"    forced (-1)^k chatter (input {_num(ch.input_amplitude, '.3g')} {u}): velocity {_vec(ch.velocity, '.3g', floor=0.0)} rad/s, "
        f"torque {_vec(ch.torque, '.3g', floor=0.0)} N*m" + (" -- resonant (mode at z = -1)" if ch.resonant else "") + rob
    )
    off = getattr(check, "offset", None)
    if off is not None:
        lines.append(
            f"(f) tracking offset the reaching law leaves ({off.restoring}): sigma up to "
            f"{_vec(np.abs(off.sigma).max(axis=0), '.3g')} {u}, e = q - q_r up to {_vec(off.max_offset, '.3g')} rad"
            + (" (runs away)" if off.runaway else "")
            + f"; delay margin along it max {off.max_margin:.4g} at t = {off.t_worst:.2f} s (stable below 1)"
        )
        if off.left_out:
            lines.append(f"    left out of (f)'s prediction, though set: {'; '.join(off.left_out)}")
    return "\n".join(lines)




# ====================================================================== formatting helpers
def _cplx(ev: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in np.asarray(ev, dtype=complex)]


def _floats(a: np.ndarray) -> list[float | None]:
    return [float(v) if np.isfinite(v) else None for v in np.asarray(a, float)]


def _loop_dict(loop: LoopReport, profile: bool) -> dict[str, Any]:
    out = {
        "name": loop.name,
        "gain": _plain(loop.gain),
        "joint_worst": loop.joint_worst,
        "max_radius": loop.max_radius,
        "t_worst": loop.t_worst,
        "q_worst": loop.q_worst.tolist(),
        "eigenvalues_start": _cplx(loop.eigenvalues_start),
        "eigenvalues_worst": _cplx(loop.eigenvalues_worst),
        "sliding_modes_worst": _cplx(loop.sliding_modes_worst),
        "growth": loop.growth,
        "growth_window": list(loop.growth_window),
        "first_outside": loop.first_outside,
    }
    if profile:
        out["t"] = loop.t.tolist()
        out["spectral_radius"] = loop.spectral_radius.tolist()
        out["critical_radius"] = loop.critical_radius.tolist()
    return out


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


def _exp(log_growth: float) -> str:
    if log_growth > 700:
        return f"e^{log_growth:.0f}"
    return f"{math.exp(log_growth):.3g}"


def _num(v, fmt: str) -> str:
    """A float, or a per-joint array as (a, b, ...)."""
    if np.ndim(v) == 0:
        return format(float(v), fmt)
    return "(" + ", ".join(format(float(x), fmt) for x in np.ravel(v)) + ")"


def _cap(s: str) -> str:
    return s[:1].upper() + s[1:]


def _vec(v: Any, fmt: str = ".4g", *, floor: float = 1e-12) -> str:
    """``(a, b)``, entries below ``floor`` in magnitude printed as 0 (rounding noise of angles)."""
    vals = np.asarray(v, float).ravel()
    return "(" + ", ".join(format(0.0 if abs(x) < floor else float(x), fmt) for x in vals) + ")"


def _eigs(ev: np.ndarray) -> str:
    parts = []
    for z in np.asarray(ev, dtype=complex):
        if abs(z) < 1e-6:
            continue
        parts.append(f"{z.real:.4g}" if abs(z.imag) < 1e-9 else f"{z.real:.4g}{z.imag:+.4g}j")
    zeros = sum(abs(z) < 1e-6 for z in np.asarray(ev))
    if zeros:
        parts.append(f"{zeros} x ~0")
    return "[" + ", ".join(parts) + "]"


def _S_text(controller, S) -> str:
    if controller.formulation == "literal":
        return "[I 0]"
    if controller.c is None:
        return np.array2string(S)
    if np.ndim(controller.c) == 0:
        return f"[c I, I], c = {controller.c:g}/s"
    return f"[diag(c), I], c = {_num(controller.c, 'g')}/s"


def _arm_dict(arm: Arm) -> dict[str, Any]:
    from dataclasses import asdict, is_dataclass

    if is_dataclass(arm):
        return {"type": type(arm).__name__, **{k: v for k, v in asdict(arm).items()}}
    return {"type": type(arm).__name__}


def _plant_text(plant: Arm, model_arm: Arm) -> str:
    if plant == model_arm:
        text = f"{type(plant).__name__} (the model's own parameters)"
    else:
        d = _arm_dict(plant)
        keys = [k for k in ("v", "q01", "q02", "g1", "g2") if k in d]
        text = f"{type(plant).__name__}(" + ", ".join(f"{k}={d[k]:.4g}" for k in keys) + ") -- differs from the model"
    # damping and friction are in every part's feed-forward (check.sampling._feedforward): said,
    # so that a reader sees they were taken, as the torque limits below are said not to be
    for name, label, unit in (("damping", "damping", "N*m*s/rad"), ("friction", "dry friction", "N*m")):
        v = np.asarray(getattr(plant, name, 0.0), float)
        if v.any():
            text += f", {label} {_values(v)} {unit} (in the feed-forward)"
    limits = getattr(plant, "torque_limits", None)
    if limits is not None and np.isfinite(np.asarray(limits, float)).any():
        v = np.asarray(limits, float)
        text += f", torque limits {_values(v)} N*m not modelled (every part of the check is unsaturated)"
    return text


def _disturbance_text(dist: Disturbance) -> str:
    d = dist.describe()
    parts = []
    for key, label, unit in (
        ("torque_noise_std", "torque noise std", "N*m"),
        ("position_noise_std", "position noise std", "rad"),
        ("velocity_noise_std", "velocity noise std", "rad/s"),
        ("load", "load", "N*m"),
    ):
        v = np.asarray(d[key], float)
        if v.any():
            parts.append(f"{label} {np.array2string(v, precision=4) if v.ndim else f'{float(v):g}'} {unit}")
    return ", ".join(parts) if parts else "none"
