"""Part (c): the quasi-sliding band eps = kappa + beta (eq. 22, 51) and the reaching-step bound
of eq. 23/43 (eq. 42 corrected to s_i(0)^2), kappa estimated from the disturbance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plant import make_sample_map
from .output import _num
from .sampling import _controller_models, _feedforward, _one_or_per_joint


@dataclass(frozen=True)
class QuasiSlidingReport:
    """Quasi-sliding band and reaching steps of Theorem 1 (eq. 22-23, 42-43), part (c).

    kappa bounds |F_i(k)| = |(S [D(k) - D_hat(k)])_i| (eq. 26, 29), estimated as

        kappa = kappa_noise + kappa_model + kappa_load + kappa_friction,

    kappa_noise = z_q * max_i,k std(F_i) for the white torque noise d (F = S B_p (d(k) - d(k-1)))
    and the measurement noise n (F = -S (A_c + (1 - G) I) n(k) + S A_c n(k-1)), z_q the two-sided
    Gaussian quantile ``quantile``; kappa_model = max_k |S (D_nom(k) - D_nom(k-1))| for the
    deterministic model error along the reference, D_nom(k) = x_plant(k+1) - A_c x_r(k) - B_c
    u_ff(k + 1/2) (u_ff = M q_r'' + C q_r' + G + b q_r' + f sign(q_r') of the plant, its damping
    and dry friction included; x_plant(k+1) the plant's RK4 step from x_r(k)).

    kappa_load and kappa_friction are steps of the disturbance.  D(k) = x(k+1) - A x(k) - B u(k)
    (eq. 16, one sample on) takes a torque tau_d acting over the sample as about B_p tau_d (the
    plant's ZOH input matrix, as d in kappa_noise); the law uses the delay estimate D_hat(k) =
    D(k-1) (eq. 16-17), so F(k) = S [D(k) - D(k-1)] (eq. 26) sees a step Delta tau_d at sample
    k0 once: F(k0) = S B_p Delta tau_d, and nothing of it after.  So

        kappa_load     = max_i,k |(S B_p(k) L)_i|,           L the step load (N*m, per joint),
        kappa_friction = max_i,k |(S B_p(k) (2 f o r))_i|,   r_j = 1 where joint j reverses,

    f the plant's dry friction (``plant.friction``, the Coulomb law f sign(qd), sign(0) = 0, of
    :class:`~ditsmc.arms.RigidBodyArm`'s forward dynamics) and o the element-wise product:
    where joint j's velocity changes sign its friction torque jumps by 2 f_j (f_j where it
    leaves or reaches rest), a step kappa_model sees only if a checked sample straddles it.
    r_j = 1 if sign(qd) takes more than one value over the plant's start velocity x0[n:] and
    the reference velocity q_r'(k Ts) at every sample k = 0..N of the checked horizon (not only
    the checked points); all r_j = 0 (or f = 0) gives kappa_friction = 0 exactly, kappa's bits
    unchanged.  The plant's velocity crosses 0 near the reference's crossing, maybe more than
    once (each crossing a step of at most 2 f_j, seen once), so |F| stays under kappa at each.
    Measured (tests/test_check.py::test_kappa_friction_bounds_the_reversal): DITSMC (Table 1),
    the paper's arm as a RigidBodyArm with f = 2 N*m, the §4.2 reference, no noise, 70 s:
    max |F| = 5.7e-3 rad/s (the start from rest, 0.08 s; 4.8e-3 at q_r1's reversal at 62.5 s)
    against kappa 6.9e-4 without the term (exceeded on 31 samples) and 2.32e-2 with it
    (kappa_friction 2.25e-2, both joints flagged: the sum bounds simultaneous steps).

    All values are in sliding-error units (rad literal, rad/s corrected); the reaching bound uses
    s = lambda1 sigma + lambda2 E(k-1), for which the corrected eq. 25 reads s(k+1) = s(k) -
    lambda1 beta sgn(s(k)) + lambda1 F(k), so s-units are lambda1 times sigma-units.

    Attributes
    ----------
    kappa, kappa_noise, kappa_model, kappa_load, kappa_friction : float
    quantile : float
    beta : float, ndarray (n,) or None
        The switching gain in sigma-units (``beta_eff``); None for ADITSMC (beta_hat = (Ts/zeta)|s|).
        Per joint (as ``band``) with per-joint gains; kappa is the largest over the joints.
    band : float or ndarray (n,)
        eps = kappa + beta (eq. 22), sigma-units; ADITSMC: zeta kappa / (lambda1 Ts) -- the |sigma|
        below which beta_hat = (Ts/zeta)|s| no longer exceeds kappa.
    s0 : ndarray, shape (n,)
        s(0) = lambda1 sigma(0) (E(-1) = 0), s-units.
    r_hat : ndarray, shape (n,)
        Corrected eq. 42: (s_i(0)^2 - (kappa_s + beta_s)^2) / (beta_s^2 - kappa_s^2); NaN if void.
    steps : int or None
        Eq. 43: max_i floor(r_hat_i) + 1, at least 0; None if void.
    void : bool
        beta <= kappa (on any joint): eq. 32's kappa - beta < 0 fails and the bound says nothing.
    note : str
    """

    kappa: float
    kappa_noise: float
    kappa_model: float
    kappa_load: float
    kappa_friction: float
    quantile: float
    beta: float | None
    band: float
    s0: np.ndarray
    r_hat: np.ndarray
    steps: int | None
    void: bool
    note: str



def _quasi_sliding(
    controller, law, plant, disturbance, S, A_c, B_p, G, reference, Ts, ks, N, x0, qr, qdr, quantile,
) -> QuasiSlidingReport:
    n = S.shape[0]
    from scipy.special import ndtri  # the standard normal quantile

    z = float(ndtri(0.5 + quantile / 2))

    def per_joint(name: str) -> np.ndarray:
        v = np.asarray(getattr(disturbance, name), dtype=float)
        return np.full(n, float(v)) if v.ndim == 0 else v

    sd_d = per_joint("torque_noise_std")
    sd_n = np.concatenate([per_joint("position_noise_std"), per_joint("velocity_noise_std")])
    SBp = S @ B_p  # (N, n, n)
    # std(F) in units of the largest noise std, so that a huge std does not overflow its square
    scale = max(float(sd_d.max()), float(sd_n.max()), 0.0) or 1.0
    sd_d, sd_n = sd_d / scale, sd_n / scale
    var = 2.0 * np.einsum("kij,j->ki", SBp**2, sd_d**2)
    if sd_n.any():
        SA = S @ A_c
        M1 = SA + (1.0 - G) * S  # S (A_c + (1 - G) I)
        var = var + np.einsum("kij,j->ki", M1**2, sd_n**2) + np.einsum("kij,j->ki", SA**2, sd_n**2)
    kappa_noise = z * scale * float(np.sqrt(var).max())

    # deterministic model error along the reference
    kappa_model = _kappa_model(controller, plant, S, reference, Ts, ks, N)

    load = np.asarray(disturbance.load, dtype=float)
    load = np.full(n, float(load)) if load.ndim == 0 else load
    kappa_load = float(np.abs(SBp @ load).max()) if load.any() else 0.0
    kappa_friction = _kappa_friction(plant, SBp, reference, Ts, N, x0[n:])
    kappa = kappa_noise + kappa_model + kappa_load + kappa_friction

    lam1 = getattr(controller, "lambda1", 1.0)
    sigma0 = S @ (x0 - np.concatenate([qr[0], qdr[0]]))
    s0 = lam1 * sigma0
    if law == "ADITSMC":
        # per joint with per-joint lambda1 or zeta: each joint's s_i contracts at its own rate
        rate = np.broadcast_to(np.asarray(lam1 * Ts / controller.zeta, float), (n,))
        contraction = np.abs(1.0 - rate)  # s(k+1) = (1 - lambda1 Ts/zeta) s(k) + lambda1 F(k)
        band_j = np.broadcast_to(np.asarray(controller.zeta * kappa / (lam1 * Ts), float), (n,))
        band_s = np.asarray(lam1, float) * band_j
        band = _one_or_per_joint(band_j, n)
        c_txt = _num(_one_or_per_joint(contraction, n), ".6g")
        if np.all(contraction < 1.0):
            above = np.abs(s0) > band_s
            ratio = np.where(above, np.abs(s0) / np.maximum(band_s, 1e-300), 1.0)
            with np.errstate(divide="ignore"):
                r_hat = np.where(contraction > 0, np.log(ratio) / -np.log(np.where(contraction > 0, contraction, 0.5)),
                                 np.where(above, 1.0, 0.0))
            steps = int(np.ceil(r_hat.max()))
            how = f"the reaching is geometric, |s| shrinking by |1 - lambda1 Ts/zeta| = {c_txt} per step, not eq. 43"
        else:
            r_hat = np.full(n, np.nan)
            steps = None
            how = (f"|1 - lambda1 Ts/zeta| = {_num(_one_or_per_joint(contraction, n), '.4g')} >= 1"
                   f"{_on_joints(contraction >= 1.0)}: the J term overshoots and s grows; there is no reaching")
        note = (
            f"ADITSMC's beta_hat = (Ts/zeta)|s| exceeds kappa only while |sigma| > zeta kappa/(lambda1 Ts) "
            f"= {_num(band, '.3g')}; Theorem 1's beta > kappa (eq. 56) cannot hold down to a band of O(Ts^2), "
            f"and {how}."
        )
        return QuasiSlidingReport(
            kappa=kappa, kappa_noise=kappa_noise, kappa_model=kappa_model, kappa_load=kappa_load, kappa_friction=kappa_friction,
            quantile=quantile, beta=None, band=band, s0=s0, r_hat=r_hat, steps=steps, void=steps is None,
            note=note,
        )
    beta_j = np.broadcast_to(np.asarray(controller.beta_eff, float), (n,))
    beta = _one_or_per_joint(beta_j, n)
    band = _one_or_per_joint(kappa + beta_j, n)
    void_j = beta_j <= kappa
    void = bool(void_j.any())
    if void:
        r_hat = np.full(n, np.nan)
        steps = None
        note = (
            f"beta = {_num(beta, '.3g')} <= kappa = {kappa:.3g}{_on_joints(void_j)}: eq. 32 (kappa - beta < 0) "
            "fails, so Theorem 1 gives neither the band nor the step count; the switching term is weaker "
            "than the disturbance it is meant to dominate."
        )
    else:
        ks_, bs_ = np.asarray(lam1, float) * kappa, np.asarray(lam1, float) * beta_j
        # (s0^2 - (k + b)^2) / (b^2 - k^2), written so that a huge beta does not overflow
        r_hat = ((s0 / (ks_ + bs_)) ** 2 - 1.0) * ((ks_ + bs_) / (bs_ - ks_))
        steps = max(int(np.floor(r_hat.max())) + 1, 0)
        note = "s(0) already lies in the band." if steps == 0 else (
            "Eq. 42 as corrected: (s_i(0)^2 - (kappa+beta)^2)/(beta^2 - kappa^2)."
        )
    return QuasiSlidingReport(
        kappa=kappa, kappa_noise=kappa_noise, kappa_model=kappa_model, kappa_load=kappa_load, kappa_friction=kappa_friction,
        quantile=quantile, beta=beta, band=band, s0=s0, r_hat=r_hat, steps=steps, void=void,
        note=note,
    )


def _on_joints(mask: np.ndarray) -> str:
    """' on joint 2' / ' on joints 1, 3' for a per-joint mask that is not all True (1-based)."""
    mask = np.asarray(mask, bool)
    if mask.all() or not mask.any():
        return ""
    idx = [str(i + 1) for i in np.nonzero(mask)[0]]
    return f" on joint{'s' if len(idx) > 1 else ''} {', '.join(idx)}"


def _kappa_model(controller, plant, S, reference, Ts, ks, N) -> float:
    """max_k |S (D_nom(k) - D_nom(k-1))| along the reference (see :class:`QuasiSlidingReport`)."""
    n = S.shape[0]
    kk = np.clip(ks, 1, N - 1) if N >= 2 else np.zeros_like(ks)
    if N < 2:
        return 0.0
    step = make_sample_map(plant, Ts)
    idx = np.unique(np.concatenate([kk - 1, kk, kk + 1]))
    q, qd = (np.asarray(a, float) for a in reference(idx * Ts))
    pos = {k: i for i, k in enumerate(idx)}

    def d_nom(k: int) -> np.ndarray:
        i, i1 = pos[k], pos[k + 1]
        xr, xr1 = np.concatenate([q[i], qd[i]]), np.concatenate([q[i1], qd[i1]])
        qm, qdm = 0.5 * (q[i] + q[i1]), 0.5 * (qd[i] + qd[i1])
        u = _feedforward(plant, qm, qdm, (qd[i1] - qd[i]) / Ts)
        A, B = _controller_models(controller, q[i][None, :])
        return step(xr, u) - A[0] @ xr - B[0] @ u

    worst = 0.0
    for k in np.unique(kk):
        F = S @ (d_nom(int(k)) - d_nom(int(k) - 1))
        worst = max(worst, float(np.abs(F).max()))
    return worst


def _kappa_friction(plant, SBp: np.ndarray, reference, Ts: float, N: int, qd0: np.ndarray) -> float:
    """max_i,k |(S B_p(k) (2 f o r))_i|, the dry friction's step where a joint reverses (eq. 16:
    seen once by the delay estimate), rad/s corrected; see :class:`QuasiSlidingReport`.

    ``SBp`` is S B_p at the checked points, shape (K, n, n); ``qd0`` the plant's start velocity
    (n,), rad/s; r_j = 1 where sign(qd_j) takes more than one value over qd0 and the reference
    velocity at every sample 0..N."""
    n = SBp.shape[-1]
    f = np.asarray(getattr(plant, "friction", 0.0), dtype=float)
    f = np.full(n, float(f)) if f.ndim == 0 else f
    if not f.any():
        return 0.0
    seen_pos, seen_neg, seen_zero = qd0 > 0, qd0 < 0, qd0 == 0
    # every sample, in chunks so that a long horizon does not hold all of q_r' at once
    for start in range(0, N + 1, 65536):
        _, qd = reference(np.arange(start, min(start + 65536, N + 1)) * Ts)
        qd = np.asarray(qd, dtype=float)
        seen_pos |= (qd > 0).any(axis=0)
        seen_neg |= (qd < 0).any(axis=0)
        seen_zero |= (qd == 0).any(axis=0)
    reverses = (seen_pos.astype(int) + seen_neg + seen_zero) > 1
    step = 2.0 * f * reverses  # N*m
    return float(np.abs(SBp @ step).max()) if step.any() else 0.0
