"""Stage 4 -- the closed loop: a discrete controller at Ts on the continuous nonlinear arm.

At each sample k: the controller sees the state plus measurement noise and the reference at k
and k+1, returns u(k); the plant integrates eq. 1 over [k Ts, (k+1) Ts) with u(k) + d(k) held.
"""

from __future__ import annotations

from dataclasses import asdict, is_dataclass
from typing import Any, Literal

import numpy as np

from ._validation import positive_float, vector
from .controllers.base import Controller, SlidingModeController
from .disturbances import Disturbance
from .model import Arm
from .plant import DEFAULT_SUBSTEPS, make_sample_map
from .references import Reference, sample
from .results import SimulationDiverged, SimulationResult

__all__ = ["simulate", "DEFAULT_STATE_BOUND"]

DEFAULT_STATE_BOUND = 1e3  # rad and rad/s: far past anything an arm tracks, short of overflow
INTERNAL_KEYS = ("sigma", "s", "E", "beta_hat", "switching", "D_hat")


def simulate(
    controller: Controller,
    reference: Reference,
    *,
    duration: float = 500.0,
    plant: Arm | None = None,
    x0: np.ndarray | None = None,
    disturbance: Disturbance | None = None,
    seed: int = 0,
    substeps: int = DEFAULT_SUBSTEPS,
    integrator: Literal["rk4", "dop853"] = "rk4",
    state_bound: float = DEFAULT_STATE_BOUND,
    on_divergence: Literal["raise", "return"] = "raise",
    engine: Literal["auto", "compiled", "python"] = "auto",
) -> SimulationResult:
    """Run ``controller`` on ``plant`` along ``reference`` for ``duration`` seconds.

    Parameters
    ----------
    controller : Controller
        Reset before the run.  Its ``Ts`` is the sampling period.
    reference : Reference
        E.g. :class:`~ditsmc.references.PaperReference`.
    duration : float
        Run length in s; the run has N = round(duration / Ts) samples.  Default 500 s (two
        periods of the paper's reference; the paper does not state its length).
    plant : Arm, optional
        The simulated arm.  Default: the controller's own model arm (no mismatch).
    x0 : array_like, shape (2n,), optional
        Initial state.  Default ``[q_r(0), 0]``: at the reference's start, at rest (§4.2:
        "initial positions set at 0 and 1").
    disturbance : Disturbance, optional
        Default: none.
    seed : int
        Seed of every random draw of the run.
    substeps : int
        RK4 steps per sample (see :mod:`ditsmc.plant`).
    integrator : {"rk4", "dop853"}
        ``"dop853"`` integrates each sample with ``solve_ivp`` at 1e-12 (a slow, tight
        reference); ``substeps`` is then not used and must be left at its default.
    state_bound : float
        A run whose |q| or |qd| passes this (rad, rad/s) is stopped as diverged.
    on_divergence : {"raise", "return"}
        ``"raise"`` raises :class:`SimulationDiverged` (carrying the partial result);
        ``"return"`` returns the partial result with ``status="diverged"``.
    engine : {"auto", "compiled", "python"}
        ``"compiled"``: the numba kernel of :mod:`ditsmc.engine` (built-in laws, TwoLinkArm,
        RK4); ``"python"``: the reference loop that calls ``controller.step`` each sample (any
        controller, any :class:`~ditsmc.model.Arm`); ``"auto"`` (default) takes the compiled
        one where it applies.  The two agree to 1e-12 rad over 500 s (``tests/test_engine.py``).

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationDiverged
        Naming the step, the controller and the cause, with ``.result`` holding all samples
        before that step.
    ValueError
        For bad arguments, naming them.
    """
    if not isinstance(controller, Controller):
        raise ValueError(f"controller must be a ditsmc Controller, got {type(controller).__name__}")
    Ts = controller.Ts
    duration = positive_float("duration", duration)
    n_steps = int(round(duration / Ts))
    if n_steps < 1:
        raise ValueError(f"duration={duration} s is shorter than one sample (Ts={Ts} s)")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    state_bound = positive_float("state_bound", state_bound)
    if on_divergence not in ("raise", "return"):
        raise ValueError(f"on_divergence must be 'raise' or 'return', got {on_divergence!r}")
    n = controller.n_joints
    if plant is None:
        plant = controller.model.arm if isinstance(controller, SlidingModeController) else None
        if plant is None:
            raise ValueError("plant is required for a controller without a model arm")
    if plant.n_joints != n:
        raise ValueError(f"plant has {plant.n_joints} joints, the controller {n}")
    if getattr(reference, "n_joints", n) != n:
        raise ValueError(f"reference has {reference.n_joints} joints, the controller {n}")
    if engine not in ("auto", "compiled", "python"):
        raise ValueError(f"engine must be 'auto', 'compiled' or 'python', got {engine!r}")
    disturbance = Disturbance() if disturbance is None else disturbance
    if integrator == "dop853" and substeps != DEFAULT_SUBSTEPS:
        raise ValueError("substeps applies only to integrator='rk4'")
    advance = make_sample_map(plant, Ts, substeps, integrator=integrator)  # validates substeps
    t_all, xr_all = sample(reference, Ts, n_steps)
    if x0 is None:
        x = np.concatenate([xr_all[0, :n], np.zeros(n)])
    else:
        x = vector("x0", x0, 2 * n)
    x_init = x.copy()
    stream = disturbance.stream(n_joints=n, Ts=Ts, seed=int(seed))

    from .engine import unsupported_reason

    why_not = unsupported_reason(controller, plant) or (
        "the compiled engine integrates with RK4 only" if integrator != "rk4" else None)
    if engine == "compiled" and why_not:
        raise ValueError(f"engine='compiled' cannot run this: {why_not}")
    engine_used = "python" if (engine == "python" or why_not) else "compiled"
    if engine_used == "python":
        keep, X, U, D, internals, stop = _run_python(controller, advance, x, xr_all, stream, n_steps, state_bound)
    else:
        keep, X, U, D, internals, stop = _run_compiled(
            controller, plant, x, xr_all, stream, n_steps, substeps, state_bound)

    config = {
        "controller": controller.describe() if hasattr(controller, "describe") else type(controller).__name__,
        "plant": _plain(plant),
        "reference": _plain(reference),
        "disturbance": disturbance.describe(),
        "duration": duration,
        "n_steps": n_steps,
        "substeps": substeps,
        "integrator": integrator,
        "engine": engine_used,
        "state_bound": state_bound,
        "x0": x_init.tolist(),
    }
    result = SimulationResult(
        t=t_all[:keep],  # views: every array here was made for this run
        x=X[:keep],
        xr=xr_all[:keep],
        u=U[:keep],
        d=D[:keep],
        internals={key: vals[:keep] for key, vals in internals.items()},
        config=config,
        seed=int(seed),
        status="ok" if stop is None else "diverged",
        diverged_at=None if stop is None else stop[0],
        cause=None if stop is None else stop[1],
    )
    if stop is not None and on_divergence == "raise":
        step, cause = stop
        name = getattr(controller, "name", type(controller).__name__)
        form = getattr(controller, "formulation", "")
        raise SimulationDiverged(
            f"{name} ({form}) diverged at step {step} (t = {step * Ts:.2f} s): {cause}; "
            f"the {keep} samples before it are in .result",
            step=step, cause=cause, result=result,
        )
    return result


def _run_python(controller, advance, x, xr_all, stream, n_steps, state_bound):
    """The reference engine: the controller's own ``step`` and the plant map, one sample at a time."""
    n = controller.n_joints
    dist = stream.draw(0, n_steps)
    X = np.empty((n_steps, 2 * n))
    U = np.empty((n_steps, n))
    rows: dict[str, list[np.ndarray]] = {key: [] for key in INTERNAL_KEYS}
    controller.reset()
    # the built-in laws' NumPy form, term by term (their step() runs the compiled kernel)
    step = controller.step_reference if isinstance(controller, SlidingModeController) else controller.step
    stop: tuple[int, str] | None = None
    for k in range(n_steps):
        X[k] = x
        u = step(x + dist.noise[k], xr_all[k], xr_all[k + 1])
        last = getattr(controller, "last", None)
        if last is not None:
            for key in INTERNAL_KEYS:
                rows[key].append(getattr(last, key))
        U[k] = u
        if not np.all(np.isfinite(u)):
            stop = (k, "torque u(k) is not finite")
            break
        try:
            x = advance(x, u + dist.d[k])
        except (OverflowError, ValueError, ZeroDivisionError) as exc:
            stop = (k + 1, f"state is not finite after torque {u} N*m ({exc})")
            break
        if not np.all(np.isfinite(x)):
            stop = (k + 1, f"state is not finite after torque {u} N*m")
            break
        if np.max(np.abs(x)) > state_bound:
            j = int(np.argmax(np.abs(x)))
            label = f"q{j + 1}" if j < n else f"qd{j - n + 1}"
            stop = (k + 1, f"|{label}| = {abs(x[j]):.3g} passed the state bound {state_bound:g}")
            break
    keep = n_steps if stop is None else stop[0]
    internals = {key: np.asarray(vals[:keep]) for key, vals in rows.items() if vals}
    return keep, X[:keep], U[:keep], dist.d[:keep], internals, stop


def _run_compiled(controller, plant, x, xr_all, stream, n_steps, substeps, state_bound):
    """The compiled engine as a batch of one, every step recorded."""
    from .engine import _kernel as K
    from .engine import cause_text, pack_params, run_block

    params = pack_params(controller, plant, state_bound=state_bound, late_step=n_steps)[:, None]
    out = run_block(params, x[None, :], [stream], xr_all, n_steps=n_steps, Ts=controller.Ts,
                    substeps=substeps, record=True)
    code = int(out.status[0])
    stop = None if code == K.OK else (int(out.stop[0]), cause_text(code, out.aux[:, 0], out.last_u[0], state_bound))
    keep = n_steps if stop is None else stop[0]
    rec = out.rec[0, :keep]
    internals = {
        "sigma": rec[:, 6:8], "s": rec[:, 8:10], "E": rec[:, 10:12], "beta_hat": rec[:, 12:14],
        "switching": rec[:, 14:16], "D_hat": rec[:, 16:20],
    }
    controller.reset()  # the controller object was not stepped; leave it as a fresh one
    return keep, rec[:, 0:4], rec[:, 4:6], out.d[0, :keep], internals, stop


def _plain(obj: Any) -> Any:
    """A dataclass as a dict of plain values (for the result's config)."""
    if is_dataclass(obj):
        out = {"type": type(obj).__name__}
        out.update({k: v for k, v in asdict(obj).items() if not callable(v)})
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in out.items()}
    return type(obj).__name__
