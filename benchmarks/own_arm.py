"""The README's "Your own arm" numbers and figure: ADITSMC on the shipped Panda and planar3,
the controller's model from the URDF (pinocchio), the plant the MJCF in MuJoCo.

    python benchmarks/own_arm.py            # prints the tables, writes docs/panda_tracking.png

1. Tracking: q_r = q_home + 0.3 sin(w_i t), w_i = 0.2 ... 0.6 rad/s, 0.02 N*m torque noise,
   60 s, started on the reference; the same with the plant's last link 20 % heavier.
2. Start-up: started at rest at q = 0, 15 s, for Table 1's zeta and the default zeta, with and
   without the start-up fade: max |e| from 10 s on, share of clipped samples, peak |u| / limit.
"""

from __future__ import annotations

import copy
import platform
import sys
import time
from pathlib import Path

import numpy as np

import ditsmc
from ditsmc import (
    ADITSMC,
    Disturbance,
    FunctionReference,
    MujocoPlant,
    robots,
    simulate,
)

ROOT = Path(__file__).resolve().parents[1]
HOME = {
    "panda": np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4]),
    "planar3": np.array([1.0, -0.8, 0.6]),
}
NOISE = Disturbance(torque_noise_std=0.02)


def sines_about(home: np.ndarray, amp: float = 0.3) -> FunctionReference:
    w = np.linspace(0.2, 0.6, home.size)
    return FunctionReference(lambda t: (home + amp * np.sin(w * t[:, None]), amp * w * np.cos(w * t[:, None])),
                             n_joints=home.size)


def tracking() -> ditsmc.SimulationResult:
    arm = robots.load("panda")
    ref = sines_about(HOME["panda"])
    mj = MujocoPlant(robots.path("panda", "mjcf"))
    heavy_model = copy.deepcopy(mj.model)
    heavy_model.body_mass[-1] *= 1.2
    heavy_model.body_inertia[-1] *= 1.2
    print("| Panda, 60 s, 0.02 N*m noise | max abs e after 5 s, per joint (rad) | peak abs u / limit | s |")
    print("|---|---|---:|---:|")
    out = None
    for label, plant in (("MuJoCo plant", mj), ("last link 20 % heavier in the plant", MujocoPlant(heavy_model))):
        t0 = time.perf_counter()
        res = simulate(ADITSMC(ditsmc.discretize(arm, 0.01)), ref, duration=60.0, disturbance=NOISE, seed=0, plant=plant)
        secs = time.perf_counter() - t0
        e = np.abs(res.e[res.t >= 5.0]).max(axis=0)
        print(f"| {label} | {' '.join(f'{v:.1e}' for v in e)} | {(np.abs(res.u) / arm.torque_limits).max():.2f} | {secs:.1f} |")
        out = out or res
    return out


def startup() -> None:
    print()
    print("| arm | zeta | startup_time | max abs e from 10 s (rad) | clipped samples | peak abs u / limit |")
    print("|---|---:|---:|---:|---:|---:|")
    for name in ("panda", "planar3"):
        arm = robots.load(name)
        plant = MujocoPlant(robots.path(name, "mjcf"))
        for zeta in (100.0, 0.1):
            for T in (0.0, 3.0):
                ctrl = ADITSMC(ditsmc.discretize(arm, 0.01), zeta=zeta, startup_time=T)
                res = simulate(ctrl, sines_about(HOME[name]), duration=15.0, disturbance=NOISE, seed=0,
                               x0=np.zeros(2 * arm.n_joints), plant=plant)
                e = np.abs(res.e[res.t >= 10.0]).max()
                print(f"| {name} | {zeta:g} | {T:g} | {e:.1e} | {100 * res.saturation.max():.0f} % | "
                      f"{(np.abs(res.u) / arm.torque_limits).max():.2f} |")


def figure(res: ditsmc.SimulationResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
    for j in range(res.n_joints):
        ax1.plot(res.t, res.q[:, j], lw=1, label=f"joint {j + 1}")
        ax2.plot(res.t, 1e3 * res.e[:, j], lw=0.6)
    ax1.plot(res.t, res.q_ref, "k:", lw=0.6)
    ax1.set_ylabel("q (rad); reference dotted")
    ax1.legend(ncol=4, fontsize=7, loc="upper right")
    ax2.set_ylabel("e = q - q_r (mrad)")
    ax2.set_xlabel("t (s)")
    ax2.set_ylim(-4, 4)
    ax1.set_title("Default ADITSMC on the Panda (model: URDF via pinocchio; plant: MJCF in MuJoCo), "
                  "0.02 N·m torque noise", fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"\nwrote {path.relative_to(ROOT)}")


def main() -> None:
    import mujoco

    print(f"{platform.processor() or platform.machine()}, Python {sys.version.split()[0]}, NumPy {np.__version__}, "
          f"MuJoCo {mujoco.__version__}; Ts = 10 ms, MuJoCo RK4 at 2 ms\n")
    res = tracking()
    startup()
    figure(res, ROOT / "docs" / "panda_tracking.png")


if __name__ == "__main__":
    main()
