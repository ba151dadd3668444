"""Part (f): the tracking offset the reaching law leaves, and the delay estimate's margin there.

Parts (a)-(b) linearize along the reference, x = x_r.  A law whose restoring term is weak does
not keep the arm there.  The delay estimate (eq. 16) measures D(k-1) and applies it at k, so the
sliding variable telescopes (k >= 1; F(k) = S [D(k) - D_hat(k)], D_hat(k) = D(k-1)):

    sigma(k+1) = sigma(0) - S D_hat(0) + S D(k) - sum_{j<=k} r(sigma(j)),              (eq. 16, 24-26)

r the law's restoring term (DSMC: beta sgn(sigma), eq. 62; DITSMC: g sig(sigma)^alpha +
beta sgn(sigma), eq. 17-18; ADITSMC: g sig(sigma)^alpha + (lambda1 Ts/zeta) sigma, eq. 19-21,
its lambda2 E share of J left out).  S D(k) is the one-sample disturbance -- for the double
integrator model about -(c Ts^2/2 + Ts) M^-1 G(q): 0.14 rad/s at q = (0, 1) for the paper's arm --
and with D_hat(0) = 0 (the paper's start, ``d_hat0="zero"``) nothing removes it but r.  The
relay of DSMC removes beta_eff = 5e-6 rad/s per sample (Table 1's beta, Ts^2-scaled): 0.14 rad/s
takes 280 s.  Meanwhile the zero dynamics of sigma = c e + e_dot turn the held sigma into a
position offset e -> sigma / c: 7e-3 rad at c = 20, 0.46 rad at c = 0.3.  The controller
re-linearizes at q_r, the arm is at q_r + e, and the delay estimate's loop of part (b) is
really rho(I - M_model(q_r) M_plant(q_r + e)^-1): for DSMC with c = 0.3 it reaches 1 at 36 s
in simulation, and the run diverges at 48 s (a (-1)^k torque burst of 5e4 N*m).

The check computes that offset trajectory: at each checked point the recursion above, with
S D(k) evaluated at the offset state q_r + e (x_next by a Taylor step along the reference's
acceleration, u = M_p(q) qdd_r + C_p(q, qd_r) qd_r + G_p(q) + b qd_r + f sign(qd_r), the torque
that keeps the arm on the reference's shape there, with the plant's viscous damping b and dry
friction f in the law its forward dynamics integrate -- the ideal Coulomb sign, sign(0) = 0 --
so that S D(k) holds the one-sample disturbance they cause too), r applied over the samples between points (the relay and the
terminal term never carry sigma past 0), and e from sigma through the zero dynamics
(e' = -c e + sigma, exact over each interval; literal S = [I 0]: e = sigma); then the offset is
fed back into S D and the whole trajectory recomputed until it settles (at most
``_ITERATIONS``).  It then evaluates part (b)'s inertia form along q_r + e.

Calibration (``tests/test_check.py``, ``OFFSET_SWEEP_C``): DSMC, corrected, Table 1's other
gains, the §4.2 reference, 0.039 N*m torque noise, 100 s simulated, c in {0.2, 0.3, 0.4, 0.45,
0.6, 1, 5, 20} /s.  The predicted max offset is the simulated max |q_i - q_r,i| within 1 % for
c >= 0.45 (1.34 against 1.33 rad at 0.45, 0.0103 against 0.0103 rad at 20); along the run the
margin here is the one evaluated at the simulated states within 0.05.  The margin along the
offset crosses 1 between c = 0.4 (1.37) and 0.45 (0.77): c = 0.2 and 0.3 diverge (at 37.7 and
48.0 s), c = 0.35 and 0.4 stay inside the state bound but the delay loop bursts (torques of
2.6e4-5.8e4 N*m), c >= 0.45 track with at most 212 N*m.  The verdict rules are part (b)'s
(:mod:`.verdict`): the margin along the offset >= 1 with a frozen-time growth above
``growth_limit`` -- unstable; >= 1 more briefly, or within 10 tol of 1 -- marginal; an offset
above ``OFFSET_NOTE`` (0.05 rad) is remarked on.

Damping and friction (``tests/test_check.py``, ``test_offset_holds_the_plants_damping_and_friction``):
the same DSMC with c = 5 on the paper's arm as a RigidBodyArm with b = 100 N*m*s/rad (2.5 N*m at
the reference's 0.025 rad/s) or f = 2 N*m on both joints, the model without them: the predicted
max offset is the simulated within 0.06 % (0.0293 / 0.0432 rad); left out of u, the prediction
was 2.3 % / 8.1 % (damping) and 3.4 % / 8.5 % (friction) short.  The friction's sign is qd_r's:
where the arm's qd = qd_r + e' differs in sign from qd_r (a few samples about a reversal of
qd_r) S D(k) switches late or early, which the max offset did not show (0.03 %).

What it leaves out (the report says which of these the check's settings set, :func:`left_out`):
the torque noise (it enters S D(k) white, not summed), measurement noise, a load, the start-up
fade and torque limits of other arms, estimators other than eq. 16's, and what happens between checked
points -- a fast reaching law's start transient is not resolved (DITSMC with c = 0.3: 0.061 rad
at 1.3 s in simulation, 0.025 rad predicted at 1 s; after 20 s 0.015 rad): for the terminal laws
the prediction is the order of magnitude, for DSMC's slow relay the offset itself (1 %).

Per-joint gains: the recursion and the zero dynamics are per joint (r_i, c_i; S = [diag(c), I]
keeps sigma_i = c_i e_i + e_dot_i), while S D(k) and the margin are the coupled arm's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .closed_loop import _growth
from .delay_margin import delay_loop_radius
from .sampling import _feedforward

#: Fixed-point passes over the offset trajectory (S D depends on the offset it causes).
_ITERATIONS = 12
#: An offset above this (rad) in any joint is reported as running away: the arm is not tracking.
RUNAWAY = np.pi


@dataclass(frozen=True)
class OffsetReport:
    """The offset the reaching law leaves and part (b)'s margin along it (part (f)).

    Attributes
    ----------
    t : ndarray, shape (N,)
        s.
    sigma : ndarray, shape (N, n)
        Predicted sliding-variable offset, sigma-units (rad/s corrected, rad literal).
    offset : ndarray, shape (N, n)
        Predicted position offset e = q - q_r, rad.
    max_offset : ndarray, shape (n,)
        max_k |e_i(k)|, rad.
    margin : ndarray, shape (N,)
        rho(I - M_model(q_bar) M_plant(q_r + e)^-1) along the offset.
    max_margin : float
    t_worst : float
        s, where ``margin`` is largest.
    growth : float
        Natural log of the largest frozen-time amplification of that loop over a stretch.
    first_outside : float or None
        First time ``margin`` >= 1, s.
    converged : bool
        Whether the fixed-point passes settled (to 1e-6 rad); False also when the offset runs away.
    runaway : bool
        The offset exceeds ``RUNAWAY`` rad.
    restoring : str
        The restoring term, in words.
    left_out : tuple of str
        What of the check's settings the prediction leaves out, in words (:func:`left_out`):
        empty when nothing that was set is left out.
    """

    t: np.ndarray
    sigma: np.ndarray
    offset: np.ndarray
    max_offset: np.ndarray
    margin: np.ndarray
    max_margin: float
    t_worst: float
    growth: float
    first_outside: float | None
    converged: bool
    runaway: bool
    restoring: str
    left_out: tuple[str, ...] = ()


def left_out(disturbance) -> tuple[str, ...]:
    """What part (f) leaves out of a check's ``disturbance``, where it sets it: the torque noise
    (white in S D(k), not summed), measurement noise and a load (a step in S D(k) after
    ``load_time``).  Said beside the prediction so that no setting is silently ignored.  The
    plant's damping and dry friction are not among them: the feed-forward u of S D(k) holds
    them (module docstring).  (The plant's torque limits no part of the check models: the
    settings line says so.)"""
    d = disturbance.describe()
    out = []
    for key, label, unit in (("torque_noise_std", "torque noise std", "N*m"),
                             ("position_noise_std", "position noise std", "rad"),
                             ("velocity_noise_std", "velocity noise std", "rad/s"),
                             ("load", "load", "N*m")):
        v = np.asarray(d[key], float)
        if v.any():
            text = f"{label} {_values(v)} {unit}"
            out.append(text + (f" from t = {d['load_time']:g} s" if key == "load" else ""))
    return tuple(out)


def _values(v: np.ndarray) -> str:
    """One value when every joint's is the same, else all of them: ``87`` or ``(87, 12)``."""
    v = np.atleast_1d(v)
    return f"{float(v[0]):g}" if np.all(v == v[0]) else "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _restore(law: str, controller, sigma: np.ndarray, steps: float) -> np.ndarray:
    """sigma after ``steps`` samples of sigma(k+1) = sigma(k) - r(sigma(k)) (r as in the module
    docstring), never past 0: the relay and the terminal term stop at the 2-cycle about 0."""
    Ts = controller.Ts
    mag, sgn = np.abs(sigma), np.sign(sigma)
    if law == "ADITSMC":
        kz = np.asarray(controller.lambda1 * Ts / controller.zeta, float)
        mag = mag * np.abs(1.0 - np.minimum(kz, 1.0)) ** steps
    if law in ("DITSMC", "ADITSMC"):
        alpha = float(controller.alpha)
        g = np.asarray(controller.lambda2 * controller.integral_weight / controller.lambda1, float)
        # d|sigma|/dk = -g |sigma|^alpha  =>  |sigma|^(1-alpha) falls by (1 - alpha) g per sample
        mag = np.maximum(mag ** (1.0 - alpha) - (1.0 - alpha) * g * steps, 0.0) ** (1.0 / (1.0 - alpha))
    if law in ("DSMC", "DITSMC"):
        mag = np.maximum(mag - np.asarray(controller.beta_eff, float) * steps, 0.0)
    return sgn * mag


def _restoring_text(law: str) -> str:
    return {
        "DSMC": "relay beta sgn(sigma)",
        "DITSMC": "terminal term g sig(sigma)^alpha and relay beta sgn(sigma)",
        "ADITSMC": "terminal term g sig(sigma)^alpha and J = (Ts/zeta) lambda1 sigma",
    }[law]


def _offset_report(controller, law, plant, S, A_c, B_c, ks, t, qr, qdr, qddr, x0, weights) -> OffsetReport:
    n = S.shape[0]
    Ts = controller.Ts
    literal = controller.formulation == "literal"
    c = None if literal else np.broadcast_to(np.asarray(controller.c, float), (n,))
    # D_hat(0): eq. 16 has no x(-1); "zero" as the paper, "gravity" the model's G over one sample
    if controller.d_hat0 == "gravity":
        d_hat0 = -B_c[0] @ controller.model.arm.gravity(x0[:n])
    else:
        d_hat0 = np.zeros(2 * n)
    sigma0 = S @ (x0 - np.concatenate([qr[0], qdr[0]]))
    base = sigma0 - S @ d_hat0
    steps = np.diff(ks).astype(float)

    def sd_at(e: np.ndarray) -> np.ndarray:
        """S D(k) at the offset state [q_r + e, qd_r] for every checked point, (N, n)."""
        out = np.empty((len(ks), n))
        for j in range(len(ks)):
            q = qr[j] + e[j]
            x = np.concatenate([q, qdr[j]])
            x_next = np.concatenate([q + Ts * qdr[j] + 0.5 * Ts**2 * qddr[j], qdr[j] + Ts * qddr[j]])
            u = _feedforward(plant, q, qdr[j], qddr[j])  # damping and friction at qd_r included
            out[j] = S @ (x_next - A_c[j] @ x - B_c[j] @ u)
        return out

    e = np.zeros((len(ks), n))
    sig = np.zeros((len(ks), n))
    converged, runaway = False, False
    for _ in range(_ITERATIONS):
        sd = sd_at(e)
        raw = base + sd
        sig = np.empty_like(raw)
        sig[0] = _restore(law, controller, raw[0], 1.0) if ks[0] == 0 else raw[0]
        for j in range(1, len(ks)):
            sig[j] = _restore(law, controller, sig[j - 1] + (raw[j] - raw[j - 1]), steps[j - 1])
        e_new = np.zeros_like(sig)
        if literal:
            e_new = sig.copy()
        else:
            for j in range(1, len(ks)):
                decay = np.exp(-c * steps[j - 1] * Ts)
                e_new[j] = decay * e_new[j - 1] + (1.0 - decay) * sig[j] / c
        if not np.all(np.isfinite(e_new)) or np.abs(e_new).max() > RUNAWAY:
            runaway = True
            e = np.clip(np.nan_to_num(e_new, nan=RUNAWAY), -RUNAWAY, RUNAWAY)
            break
        change = float(np.abs(e_new - e).max())
        e = e_new
        if change < 1e-6:
            converged = True
            break
    model_arm = controller.model.arm
    if controller.linearization == "fixed":
        q_bar = np.broadcast_to(controller.model.x_op[:n], qr.shape)
    else:
        q_bar = qr
    try:
        margin = delay_loop_radius(model_arm, q_bar, plant, qr + e)
    except ValueError:  # the plant refuses the offset state: the arm is not tracking
        margin = np.full(len(ks), np.inf)
        runaway = True
    j = int(np.argmax(margin))
    growth, _ = _growth(np.minimum(margin, 1e300), weights, t)
    outside = np.nonzero(margin >= 1.0)[0]
    return OffsetReport(
        t=t, sigma=sig, offset=e, max_offset=np.abs(e).max(axis=0), margin=margin,
        max_margin=float(margin.max()), t_worst=float(t[j]), growth=float(growth),
        first_outside=None if len(outside) == 0 else float(t[outside[0]]),
        converged=converged, runaway=runaway, restoring=_restoring_text(law),
    )
