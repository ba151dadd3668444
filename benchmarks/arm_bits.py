"""Every output bit of the compiled arm engine on a few scenarios: store them, or compare with stored ones.

    python benchmarks/arm_bits.py save FILE.npz     # on the reference branch (e.g. main)
    python benchmarks/arm_bits.py check FILE.npz    # after a change: every array equal, bit for bit

For changes to the engine's speed that must not move a result bit (issue 10): the Panda and
planar3, the three laws, saturation on and off, the start-up fade, torque and measurement noise,
"fixed" linearization, RK4 x 1 and x 2, a diverging run, and a batch.  ``ctrl.step`` (the
compiled n-joint law called from Python) along one run too.
"""

from __future__ import annotations

import sys

import numpy as np

import ditsmc
from ditsmc import ADITSMC, DITSMC, DSMC, Disturbance, FunctionReference, robots

TS = 0.01


def sines(home: np.ndarray, amp: float = 0.3) -> FunctionReference:
    w = np.linspace(0.2, 0.6, home.size)
    return FunctionReference(lambda t: (home + amp * np.sin(w * t[:, None]), amp * w * np.cos(w * t[:, None])),
                             n_joints=home.size)


def scenarios():
    panda, planar3 = robots.load("panda"), robots.load("planar3")
    homes = {"panda": np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4]),
             "planar3": np.array([0.3, -0.5, 0.4])}
    arms = {"panda": panda, "planar3": planar3}
    for name, arm in arms.items():
        home = homes[name]
        n = home.size
        ref = sines(home)
        for law in (ADITSMC, DITSMC, DSMC):
            for noise in (Disturbance(torque_noise_std=0.02),
                          Disturbance(torque_noise_std=0.02, position_noise_std=1e-4, velocity_noise_std=1e-3)):
                yield (f"{name}-{law.__name__}-noise{int(noise.position_noise_std != 0)}",
                       lambda law=law, arm=arm, ref=ref, noise=noise: ditsmc.simulate(
                           law(ditsmc.discretize(arm, TS)), ref, duration=3.0, disturbance=noise, seed=3))
        # saturation off, fade off, zero D_hat(0), started away from the reference
        yield (f"{name}-nosat", lambda arm=arm, ref=ref, n=n, home=home: ditsmc.simulate(
            ADITSMC(ditsmc.discretize(arm, TS), saturate=False, startup_time=0.0, d_hat0="zero"), ref,
            duration=2.0, x0=np.concatenate([home + 0.1, np.zeros(n)]), disturbance=Disturbance(torque_noise_std=0.05),
            seed=1))
        # saturating hard: a big offset with the fade off
        yield (f"{name}-clip", lambda arm=arm, ref=ref, n=n, home=home: ditsmc.simulate(
            ADITSMC(ditsmc.discretize(arm, TS), startup_time=0.0), ref, duration=2.0,
            x0=np.concatenate([home + 0.8, np.zeros(n)]), seed=2))
        yield (f"{name}-rk4x1", lambda arm=arm, ref=ref: ditsmc.simulate(
            DITSMC(ditsmc.discretize(arm, TS)), ref, duration=2.0, substeps=1,
            disturbance=Disturbance(torque_noise_std=0.02), seed=4))
        yield (f"{name}-literal", lambda arm=arm, ref=ref: ditsmc.simulate(
            ADITSMC(ditsmc.discretize(arm, TS), formulation="literal"), ref, duration=1.0,
            on_divergence="return", seed=5))
        yield (f"{name}-diverge", lambda arm=arm, ref=ref, n=n, home=home: ditsmc.simulate(
            ADITSMC(ditsmc.discretize(arm, TS), saturate=False, startup_time=0.0), ref, duration=2.0,
            x0=np.concatenate([home + 2.0, np.zeros(n)]), state_bound=5.0, on_divergence="return", seed=6))


def run_all() -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, fn in scenarios():
        r = fn()
        assert r.config.get("engine") == "compiled", (name, r.config.get("engine"))
        out[f"{name}/x"] = r.x
        out[f"{name}/u"] = r.u
        out[f"{name}/d"] = r.d
        out[f"{name}/diverged_at"] = np.array(-1 if r.diverged_at is None else r.diverged_at)
        if r.saturation is not None:
            out[f"{name}/saturation"] = r.saturation
        for k, v in r.internals.items():
            out[f"{name}/int/{k}"] = np.asarray(v)
    # a batch of Panda runs (seeds), each run's arrays
    panda = robots.load("panda")
    home = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    sc = [ditsmc.Scenario(controller=ADITSMC(ditsmc.discretize(panda, TS)),
                          disturbance=Disturbance(torque_noise_std=0.02), seed=s) for s in range(4)]
    b = ditsmc.simulate_batch(sc, sines(home), duration=1.0, transient=0.5, keep_trajectories=True)
    for key in ("mse", "iafv", "max_abs_error", "rms_error", "diverged_at"):
        out[f"batch/{key}"] = np.asarray(getattr(b, key))
    for i, r in enumerate(b.results):
        out[f"batch{i}/x"] = r.x
        out[f"batch{i}/u"] = r.u
    # ctrl.step along a run
    for name in ("panda", "planar3"):
        arm = robots.load(name)
        for law in (ADITSMC, DITSMC, DSMC):
            ctrl = law(ditsmc.discretize(arm, TS))
            n = arm.n_joints
            rng = np.random.default_rng(7)
            xr = rng.normal(size=(51, 2 * n)) * 0.3
            us = [ctrl.step(xr[k] + 0.01 * rng.normal(size=2 * n), xr[k], xr[k + 1]) for k in range(50)]
            out[f"step-{name}-{law.__name__}"] = np.array(us)
    return out


def main() -> None:
    mode, path = sys.argv[1], sys.argv[2]
    got = run_all()
    if mode == "save":
        np.savez(path, **got)
        print(f"saved {len(got)} arrays to {path}")
        return
    ref = dict(np.load(path))
    bad = [k for k in ref if k not in got or got[k].shape != ref[k].shape
           or not np.array_equal(got[k], ref[k], equal_nan=True)]
    extra = [k for k in got if k not in ref]
    print(f"{len(ref)} arrays compared: {len(bad)} differ, {len(extra)} new")
    for k in bad[:20]:
        print("  DIFFERS:", k)
    sys.exit(1 if bad or extra else 0)


if __name__ == "__main__":
    main()
