"""The paper's closed loop written by hand in one numba function, as a user of this field would.

    python benchmarks/hand_loop.py            # 50,000 steps, median of 5: prints the comparison
    python benchmarks/hand_loop.py --quick    # 5,000 steps, median of 3

Issue 10's target "the paper's arm: a single run <= 1.2x a hand-written compiled loop of the same
law and integrator" needs that loop.  :func:`hand_loop` is it: one ``@njit`` function with every
number of the paper written in, no package code called inside -- the two-link arm of eq. 57-60
(the lumped parameters v, q01, q02, g1, g2 with the consistent M11 = v + q01 + 2 q02 cos q2 of
:class:`ditsmc.TwoLinkArm`), RK4 with 2 substeps per Ts = 10 ms, the torque held over the sample,
and ADITSMC (eq. 11-21) with Table 1's gains in the package's default (corrected) formulation:

    sigma  = c (q - q_r) + (qd - qd_r)                       (S = [c I, I], c = 20; departure 1)
    s      = lambda1 sigma + lambda2 E(k-1)                  (eq. 11)
    E(k)   = E(k-1) + Ts sig(sigma)^alpha                    (eq. 12, scaled by Ts; departure 2)
    J      = beta_hat sgn(s) = (Ts / zeta) s                 (eq. 19, 21)
    u      = (S B)^-1 [(s - lambda2 E(k)) / lambda1 - J + S x_r(k+1) - S A x - S D_hat]   (eq. 20)

with the model re-linearized at the reference every step (departure 3): A the double integrator,
B = [Ts^2/2 M(q_r)^-1; Ts M(q_r)^-1], so S B = (c Ts^2/2 + Ts) M(q_r)^-1 and (S B)^-1 is M(q_r)
over a scalar -- which a hand writer uses; D_hat(k) = x(k) - A x(k-1) - B u(k-1) (eq. 16),
D_hat(0) = 0.  The §4.2 reference q_r = (sin w t, cos w t), w = 0.008 pi, is computed inside the
loop; the torque noise (0.039 N*m) is drawn beforehand with the package's generator (what
``ditsmc.Disturbance`` draws for the seed), so the trajectories can be compared.  Every step's x
and u are recorded, as ``ditsmc.simulate`` records them.  No divergence checks, no metrics, no
internals: that is what the package adds, and what the ratio prices.  :func:`hand_loop_as_engine`
is the same loop doing those too (the engine's fdlibm sin/cos, the internals recorded, the
metrics, the checks), to tell what the features cost from what the engine's layout costs.

``tests/test_hand_loop.py`` holds this loop and ``ditsmc.simulate`` to 1e-12 rad over 50 s.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np
from numba import njit

from ditsmc._fastmath import sincos  # only in hand_loop_as_engine, the engine's sin/cos

TS = 0.01
SUBSTEPS = 2
OMEGA = 0.008 * math.pi  # §4.2
NOISE_STD = 0.039  # N*m, ditsmc.paper.PAPER_TORQUE_NOISE_STD


@njit(cache=True, error_model="numpy")
def hand_loop(d, Ts, substeps, X, U):
    """The closed loop over ``d.shape[0]`` samples from [q_r(0), 0].

    Parameters
    ----------
    d : ndarray (N, 2)
        Torque noise per sample, N*m (held with u over the sample).
    Ts : float
        Sampling period, s.
    substeps : int
        RK4 steps per sample.
    X : ndarray (N, 4), written
        State [q1, q2, qd1, qd2] at the start of each sample, rad and rad/s.
    U : ndarray (N, 2), written
        Torque u(k) of the law (without the noise), N*m.
    """
    # the arm, eq. 57-60 (lumped parameters, kg m^2 and kg m)
    v, q01, q02, g, g1, g2 = 13.33, 8.98, 8.75, 9.8, 15.0, 8.75
    # ADITSMC, Table 1, corrected formulation
    c, lam1, lam2, alpha, zeta = 20.0, 0.975, 1.135, 17.0 / 19.0, 100.0
    kz = Ts / zeta
    sb = c * 0.5 * Ts * Ts + Ts  # S B = sb M(q_r)^-1
    w = 0.008 * math.pi
    h = Ts / substeps
    n = d.shape[0]
    q1, q2, w1, w2 = 0.0, 1.0, 0.0, 0.0  # [q_r(0), 0]
    E1 = E2 = 0.0
    p1 = p2 = p3 = p4 = 0.0  # prediction A x(k-1) + B u(k-1)
    for k in range(n):
        X[k, 0] = q1
        X[k, 1] = q2
        X[k, 2] = w1
        X[k, 3] = w2
        # reference at k and k+1
        t = k * Ts
        r1, r2 = math.sin(w * t), math.cos(w * t)
        rd1, rd2 = w * r2, -w * r1
        tn = (k + 1) * Ts
        n1, n2 = math.sin(w * tn), math.cos(w * tn)
        nd1, nd2 = w * n2, -w * n1
        # delay estimate (eq. 16)
        if k > 0:
            D1, D2, D3, D4 = q1 - p1, q2 - p2, w1 - p3, w2 - p4
        else:
            D1 = D2 = D3 = D4 = 0.0
        # sliding variable and integral (eq. 10-12)
        sg1 = c * (q1 - r1) + (w1 - rd1)
        sg2 = c * (q2 - r2) + (w2 - rd2)
        s1 = lam1 * sg1 + lam2 * E1
        s2 = lam1 * sg2 + lam2 * E2
        E1 += Ts * math.copysign(abs(sg1) ** alpha, sg1)
        E2 += Ts * math.copysign(abs(sg2) ** alpha, sg2)
        # eq. 20 with J = (Ts / zeta) s (eq. 19, 21); A x = [q + Ts qd, qd]
        a1, a2, a3, a4 = q1 + Ts * w1, q2 + Ts * w2, w1, w2
        e1 = (s1 - lam2 * E1) / lam1 - kz * s1 + (c * n1 + nd1) - (c * a1 + a3) - (c * D1 + D3)
        e2 = (s2 - lam2 * E2) / lam1 - kz * s2 + (c * n2 + nd2) - (c * a2 + a4) - (c * D2 + D4)
        # (S B)^-1 = M(q_r) / sb
        cr = math.cos(r2)
        m11 = v + q01 + 2.0 * q02 * cr
        m12 = q01 + q02 * cr
        u1 = (m11 * e1 + m12 * e2) / sb
        u2 = (m12 * e1 + q01 * e2) / sb
        U[k, 0] = u1
        U[k, 1] = u2
        # prediction for the next D_hat: A x + B u, B u = [Ts^2/2, Ts] M(q_r)^-1 u = [Ts^2/2, Ts] e / sb
        p1 = a1 + 0.5 * Ts * Ts * e1 / sb
        p2 = a2 + 0.5 * Ts * Ts * e2 / sb
        p3 = a3 + Ts * e1 / sb
        p4 = a4 + Ts * e2 / sb
        # the plant: eq. 57-60 by RK4, torque u + d held
        t1 = u1 + d[k, 0]
        t2 = u2 + d[k, 1]
        for _ in range(substeps):
            k1 = _rhs(q1, q2, w1, w2, t1, t2, v, q01, q02, g, g1, g2)
            k2 = _rhs(q1 + 0.5 * h * k1[0], q2 + 0.5 * h * k1[1], w1 + 0.5 * h * k1[2], w2 + 0.5 * h * k1[3],
                      t1, t2, v, q01, q02, g, g1, g2)
            k3 = _rhs(q1 + 0.5 * h * k2[0], q2 + 0.5 * h * k2[1], w1 + 0.5 * h * k2[2], w2 + 0.5 * h * k2[3],
                      t1, t2, v, q01, q02, g, g1, g2)
            k4 = _rhs(q1 + h * k3[0], q2 + h * k3[1], w1 + h * k3[2], w2 + h * k3[3],
                      t1, t2, v, q01, q02, g, g1, g2)
            q1 += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            q2 += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            w1 += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
            w2 += h / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])


@njit(inline="always", cache=True, error_model="numpy")
def _rhs(q1, q2, w1, w2, t1, t2, v, q01, q02, g, g1, g2):
    """Eq. 57-60: M(q) qdd + C(q, qd) qd + G(q) = tau, solved for qdd by Cramer's rule."""
    c2, s2 = math.cos(q2), math.sin(q2)
    c12 = math.cos(q1 + q2)
    m11 = v + q01 + 2.0 * q02 * c2
    m12 = q01 + q02 * c2
    m22 = q01
    hh = q02 * s2
    f1 = t1 + hh * (2.0 * w1 * w2 + w2 * w2) - g * (g1 * math.cos(q1) + g2 * c12)
    f2 = t2 - hh * w1 * w1 - g * g2 * c12
    det = m11 * m22 - m12 * m12
    return w1, w2, (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det


@njit(cache=True, error_model="numpy")
def hand_loop_as_engine(d, Ts, substeps, X, U, I, acc, bound):
    """:func:`hand_loop` doing what the package's engine does besides: fdlibm sin/cos
    (``ditsmc._fastmath.sincos``, as the engine), the internals recorded (sigma, s, E, beta_hat,
    J, D_hat: ``I`` (N, 14)), the metrics accumulated (``acc`` (8,): sum of squared errors, IAFV,
    maxima and late sums as ``ditsmc.engine``), the torque and the state checked every step
    (finite, within ``bound``).  Still one scalar loop.  Returns the step at which it stopped, or -1.
    """
    # the arm, eq. 57-60 (lumped parameters, kg m^2 and kg m)
    v, q01, q02, g, g1, g2 = 13.33, 8.98, 8.75, 9.8, 15.0, 8.75
    # ADITSMC, Table 1, corrected formulation
    c, lam1, lam2, alpha, zeta = 20.0, 0.975, 1.135, 17.0 / 19.0, 100.0
    kz = Ts / zeta
    sb = c * 0.5 * Ts * Ts + Ts  # S B = sb M(q_r)^-1
    w = 0.008 * math.pi
    h = Ts / substeps
    n = d.shape[0]
    q1, q2, w1, w2 = 0.0, 1.0, 0.0, 0.0  # [q_r(0), 0]
    E1 = E2 = 0.0
    up1 = up2 = 0.0
    p1 = p2 = p3 = p4 = 0.0  # prediction A x(k-1) + B u(k-1)
    for k in range(n):
        X[k, 0] = q1
        X[k, 1] = q2
        X[k, 2] = w1
        X[k, 3] = w2
        # reference at k and k+1
        t = k * Ts
        r1, r2 = sincos(w * t)
        rd1, rd2 = w * r2, -w * r1
        tn = (k + 1) * Ts
        n1, n2 = sincos(w * tn)
        nd1, nd2 = w * n2, -w * n1
        # delay estimate (eq. 16)
        if k > 0:
            D1, D2, D3, D4 = q1 - p1, q2 - p2, w1 - p3, w2 - p4
        else:
            D1 = D2 = D3 = D4 = 0.0
        # sliding variable and integral (eq. 10-12)
        sg1 = c * (q1 - r1) + (w1 - rd1)
        sg2 = c * (q2 - r2) + (w2 - rd2)
        s1 = lam1 * sg1 + lam2 * E1
        s2 = lam1 * sg2 + lam2 * E2
        E1 += Ts * math.copysign(abs(sg1) ** alpha, sg1)
        E2 += Ts * math.copysign(abs(sg2) ** alpha, sg2)
        # eq. 20 with J = (Ts / zeta) s (eq. 19, 21); A x = [q + Ts qd, qd]
        a1, a2, a3, a4 = q1 + Ts * w1, q2 + Ts * w2, w1, w2
        e1 = (s1 - lam2 * E1) / lam1 - kz * s1 + (c * n1 + nd1) - (c * a1 + a3) - (c * D1 + D3)
        e2 = (s2 - lam2 * E2) / lam1 - kz * s2 + (c * n2 + nd2) - (c * a2 + a4) - (c * D2 + D4)
        # (S B)^-1 = M(q_r) / sb
        cr = sincos(r2)[1]
        m11 = v + q01 + 2.0 * q02 * cr
        m12 = q01 + q02 * cr
        u1 = (m11 * e1 + m12 * e2) / sb
        u2 = (m12 * e1 + q01 * e2) / sb
        U[k, 0] = u1
        U[k, 1] = u2
        I[k, 0], I[k, 1], I[k, 2], I[k, 3], I[k, 4], I[k, 5] = sg1, sg2, s1, s2, E1, E2
        I[k, 6], I[k, 7], I[k, 8], I[k, 9] = kz * abs(s1), kz * abs(s2), kz * s1, kz * s2
        I[k, 10], I[k, 11], I[k, 12], I[k, 13] = D1, D2, D3, D4
        if not (math.isfinite(u1) and math.isfinite(u2)):
            return k
        ep1, ep2 = q1 - r1, q2 - r2
        acc[0] += ep1 * ep1 + ep2 * ep2
        acc[1] += 1.0
        if k > 0:
            acc[2] += abs(u1 - up1) + abs(u2 - up2)
        acc[3] = max(acc[3], abs(ep1))
        acc[4] = max(acc[4], abs(ep2))
        acc[5] += ep1 * ep1
        acc[6] += ep2 * ep2
        acc[7] += 1.0
        up1, up2 = u1, u2
        # prediction for the next D_hat: A x + B u, B u = [Ts^2/2, Ts] M(q_r)^-1 u = [Ts^2/2, Ts] e / sb
        p1 = a1 + 0.5 * Ts * Ts * e1 / sb
        p2 = a2 + 0.5 * Ts * Ts * e2 / sb
        p3 = a3 + Ts * e1 / sb
        p4 = a4 + Ts * e2 / sb
        # the plant: eq. 57-60 by RK4, torque u + d held
        t1 = u1 + d[k, 0]
        t2 = u2 + d[k, 1]
        for _ in range(substeps):
            k1 = _rhs_fd(q1, q2, w1, w2, t1, t2, v, q01, q02, g, g1, g2)
            k2 = _rhs_fd(q1 + 0.5 * h * k1[0], q2 + 0.5 * h * k1[1], w1 + 0.5 * h * k1[2], w2 + 0.5 * h * k1[3],
                         t1, t2, v, q01, q02, g, g1, g2)
            k3 = _rhs_fd(q1 + 0.5 * h * k2[0], q2 + 0.5 * h * k2[1], w1 + 0.5 * h * k2[2], w2 + 0.5 * h * k2[3],
                         t1, t2, v, q01, q02, g, g1, g2)
            k4 = _rhs_fd(q1 + h * k3[0], q2 + h * k3[1], w1 + h * k3[2], w2 + h * k3[3],
                         t1, t2, v, q01, q02, g, g1, g2)
            q1 += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            q2 += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            w1 += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
            w2 += h / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(w1) and math.isfinite(w2)):
            return k + 1
        if max(abs(q1), abs(q2), abs(w1), abs(w2)) > bound:
            return k + 1
    return -1


@njit(inline="always", cache=True, error_model="numpy")
def _rhs_fd(q1, q2, w1, w2, t1, t2, v, q01, q02, g, g1, g2):
    """:func:`_rhs` with the engine's fdlibm sin/cos."""
    s2, c2 = sincos(q2)
    c12 = sincos(q1 + q2)[1]
    m11 = v + q01 + 2.0 * q02 * c2
    m12 = q01 + q02 * c2
    m22 = q01
    hh = q02 * s2
    f1 = t1 + hh * (2.0 * w1 * w2 + w2 * w2) - g * (g1 * sincos(q1)[1] + g2 * c12)
    f2 = t2 - hh * w1 * w1 - g * g2 * c12
    det = m11 * m22 - m12 * m12
    return w1, w2, (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det


def torque_noise(n_steps: int, seed: int = 0) -> np.ndarray:
    """The torque noise ``ditsmc.Disturbance(torque_noise_std=0.039)`` draws for ``seed``: the first
    child of ``SeedSequence(seed).spawn(2)`` through ``default_rng``, standard normals times the
    deviation (``ditsmc.disturbances``), shape (n_steps, 2)."""
    gen = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])
    return gen.standard_normal((n_steps, 2)) * NOISE_STD


def run_hand(n_steps: int, seed: int = 0, *, substeps: int = SUBSTEPS) -> tuple[np.ndarray, np.ndarray]:
    """One hand-written run: draw the noise, allocate the record, run the loop; returns (x, u)."""
    d = torque_noise(n_steps, seed)
    X = np.empty((n_steps, 4))
    U = np.empty((n_steps, 2))
    hand_loop(d, TS, substeps, X, U)
    return X, U


def run_package(n_steps: int, seed: int = 0):
    """The same run through ``ditsmc.simulate`` (compiled engine, every step recorded)."""
    import ditsmc
    from ditsmc.paper import make_controller

    return ditsmc.simulate(make_controller("ADITSMC"), ditsmc.PaperReference(), duration=n_steps * TS,
                           disturbance=ditsmc.Disturbance(torque_noise_std=NOISE_STD), seed=seed,
                           substeps=SUBSTEPS, engine="compiled")


def _times(fn, repeats: int) -> tuple[float, float]:
    """Median wall and CPU time (s) of ``fn()`` over ``repeats`` calls."""
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(wall), statistics.median(cpu)


def compare(n_steps: int = 50_000, repeats: int = 5) -> dict[str, object]:
    """Time the package's single run against the hand loop, interleaved, after a warm-up.

    Returns per-step wall and CPU seconds for ``simulate``, the hand run (noise drawn, record
    allocated, loop), the hand loop alone, and ``simulate``'s engine alone
    (``ditsmc.engine.run_single`` on packed parameters, as ``simulate`` calls it: the reference
    sampled and the noise drawn inside the kernel, the record of 20 floats per step, metrics,
    divergence checks; the same without the record; and the batch kernel with a block of one,
    ``run_block``, with the reference sampled and the noise drawn by NumPy-side passes and
    chunk by chunk, as ``simulate`` ran before), with the load average before and after.
    """
    import ditsmc
    from ditsmc.engine import pack_params, run_block, run_single
    from ditsmc.paper import make_controller
    from ditsmc.references import sample

    ctrl = make_controller("ADITSMC")
    dist = ditsmc.Disturbance(torque_noise_std=NOISE_STD)
    ref = ditsmc.PaperReference()
    d = torque_noise(n_steps)
    X = np.empty((n_steps, 4))
    U = np.empty((n_steps, 2))
    I = np.empty((n_steps, 14))
    acc = np.zeros(8)

    def kernel_only(record: bool, batch: bool = False):
        params = pack_params(ctrl, ctrl.model.arm, state_bound=1e3, late_step=n_steps)
        stream = dist.stream(n_joints=2, Ts=TS, seed=0)
        if batch:  # the reference sampled by NumPy first, as simulate_batch does
            _, xr = sample(ref, TS, n_steps, n_joints=2)
            x0 = np.array([xr[0, 0], xr[0, 1], 0.0, 0.0])
            run_block(params[:, None], x0[None], [stream], xr, n_steps=n_steps, Ts=TS, substeps=SUBSTEPS, record=record)
        else:  # as simulate: x_r(0) here, the kernel samples the rest
            xr = np.empty((n_steps + 1, 4))
            xr[0] = sample(ref, TS, 0, n_joints=2)[1][0]
            x0 = np.array([xr[0, 0], xr[0, 1], 0.0, 0.0])
            run_single(params, x0, stream, xr, n_steps=n_steps, Ts=TS, substeps=SUBSTEPS, record=record,
                       paper_omega=ref.omega)

    ways = {
        "simulate": lambda: run_package(n_steps),
        "engine": lambda: kernel_only(True),
        "engine_norec": lambda: kernel_only(False),
        "batch_engine": lambda: kernel_only(True, batch=True),
        "hand": lambda: run_hand(n_steps),
        "hand_loop": lambda: hand_loop(d, TS, SUBSTEPS, X, U),
        "hand_as_engine": lambda: hand_loop_as_engine(d, TS, SUBSTEPS, X, U, I, acc, 1e3),
    }
    for fn in ways.values():  # warm-up: compile caches loaded, pages touched
        fn()
    load0 = os.getloadavg()
    samples = {name: ([], []) for name in ways}
    for _ in range(repeats):  # interleaved, so that a change in the host's speed hits every way
        for name, fn in ways.items():
            wl, cp = _times(fn, 1)
            samples[name][0].append(wl)
            samples[name][1].append(cp)
    load1 = os.getloadavg()
    out: dict[str, object] = {"n_steps": n_steps, "repeats": repeats, "load_before": load0, "load_after": load1}
    for name, (wl, cp) in samples.items():
        out[name] = (statistics.median(wl) / n_steps, statistics.median(cp) / n_steps)
    return out


def summary(res: dict[str, object]) -> list[str]:
    """Markdown lines: the table and the ratio against issue 10's 1.2x target."""
    def row(label: str, key: str) -> str:
        wl, cp = res[key]
        return f"| {label} | {wl * 1e6:.3f} | {cp * 1e6:.3f} | {res['simulate'][1] / cp:.2f} |"

    sim_cpu = res["simulate"][1]
    ratio = sim_cpu / res["hand"][1]
    ratio_wall = res["simulate"][0] / res["hand"][0]
    l0 = ", ".join(f"{v:.1f}" for v in res["load_before"])
    l1 = ", ".join(f"{v:.1f}" for v in res["load_after"])
    verdict = "met" if ratio <= 1.2 else f"missed by {ratio / 1.2 - 1:.0%}"
    return [
        (f"Single run of the paper's arm against a hand-written compiled loop (`benchmarks/hand_loop.py`): "
         f"{res['n_steps']:,} steps, median of {res['repeats']} interleaved repeats after a warm-up; load average "
         f"(1, 5, 15 min) {l0} before, {l1} after (2 cores, shared)."),
        "",
        "| way | µs per step (wall) | µs per step (CPU) | `simulate` CPU over this |",
        "|---|---:|---:|---:|",
        row("`ditsmc.simulate` (compiled, every step recorded)", "simulate"),
        row("its engine alone (`run_single`: reference and noise drawn in the kernel, 20-float record, metrics, checks)", "engine"),
        row("its engine without the record (metrics and checks only)", "engine_norec"),
        row("the batch kernel with a block of one (`run_block`, what `simulate` ran before `run_single`)", "batch_engine"),
        row("hand-written `@njit` loop, with its noise drawn and x, u allocated", "hand"),
        row("hand-written `@njit` loop alone", "hand_loop"),
        row("the same loop with fdlibm sin/cos, internals recorded, metrics, checks", "hand_as_engine"),
        "",
        (f"`simulate` / hand-written run: **{ratio:.2f}x CPU** ({ratio_wall:.2f}x wall) against issue 10's "
         f"target of 1.2x: {verdict}. The two trajectories agree to 1e-12 rad over 50 s (`tests/test_hand_loop.py`)."),
        "",
        (f"Where the difference goes: the package's features (fdlibm sin/cos, internals recorded, metrics, checks) "
         f"written into the scalar loop cost {res['hand_as_engine'][1] / res['hand_loop'][1]:.2f}x the loop alone; "
         f"the engine without its record (`run_single` with the scenario packed, the reference sampled and the "
         f"noise drawn in the kernel: the hand run's noise and allocation cost "
         f"{(res['hand'][1] - res['hand_loop'][1]) * 1e9:.0f} ns per step) costs {res['engine_norec'][1] / res['hand_as_engine'][1]:.2f}x that loop, its record "
         f"{(res['engine'][1] - res['engine_norec'][1]) * 1e9:.0f} ns per step more, `simulate` around it "
         f"(validation, the controller built, the result) {(res['simulate'][1] - res['engine'][1]) * 1e9:.0f} ns. "
         f"The batch kernel with a block of one (the state, work and outputs in (rows x runs) arrays written and "
         f"reread phase by phase) costs {res['batch_engine'][1] / res['engine'][1]:.2f}x the single-run kernel."),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="5,000 steps, 3 repeats")
    ap.add_argument("--steps", type=int, default=50_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    n, reps = (5_000, 3) if args.quick else (args.steps, args.repeats)
    print("\n".join(summary(compare(n, reps))))


if __name__ == "__main__":
    main()
