"""Stage 4 -- the closed loop: a discrete controller at Ts on the continuous nonlinear arm.

At each sample k: the controller sees the state plus measurement noise and the reference at k
and k+1, returns u(k); the plant integrates eq. 1 over [k Ts, (k+1) Ts) with u(k) + d(k) held.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ._memory import check_memory, format_count
from ._validation import NonFiniteResult, initial_state, one_of, positive_float, sample_count, seed_value
from .controllers.base import Controller, SlidingModeController
from .discretize import DiscreteModel
from .disturbances import Disturbance
from .model import Arm
from .mujoco_plant import MujocoPlant
from .plant import DEFAULT_SUBSTEPS, make_sample_map
from .references import PaperReference, Reference, sample, sample_times
from .sensors import Sensor, check_run_sensor
from .results import SimulationDiverged, SimulationResult, run_config

__all__ = ["simulate", "DEFAULT_STATE_BOUND"]

DEFAULT_STATE_BOUND = 1e3  # rad and rad/s: far past anything an arm tracks, short of overflow
INTERNAL_KEYS = ("sigma", "s", "E", "beta_hat", "switching", "D_hat")
# Peak bytes per sample of a two-joint run, measured with tracemalloc (ADITSMC, PaperReference,
# torque noise): compiled 216-218 over 10,000 and 100,000 steps on the single-run kernel, with
# the paper's or the complex reference (the 20-float record, d, t and x_r are kept: 2.16 MB per
# 10,000 steps), 225-232 on the batch kernel's block of one (its chunk buffers; what simulate
# runs where the single-run kernel is not compiled); Python 1126 over 2,000 steps, 1163 over 300
# (each step's internals as small arrays before they are stacked).  Rounded up;
# tests/test_simulation.py holds them to a measurement.
BYTES_PER_STEP = {"compiled": 235, "python": 1200}


def simulate(
    controller: Controller,
    reference: Reference,
    *,
    duration: float = 500.0,
    plant: Arm | MujocoPlant | None = None,
    x0: np.ndarray | None = None,
    disturbance: Disturbance | None = None,
    seed: int = 0,
    substeps: int | None = None,
    integrator: Literal["rk4", "dop853"] = "rk4",
    state_bound: float = DEFAULT_STATE_BOUND,
    on_divergence: Literal["raise", "return"] = "raise",
    engine: Literal["auto", "compiled", "python"] = "auto",
    sensor: Sensor | None = None,
) -> SimulationResult:
    """Run ``controller`` on ``plant`` along ``reference`` for ``duration`` seconds.

    Parameters
    ----------
    controller : Controller
        Reset before the run.  Its ``Ts`` is the sampling period.
    reference : Reference
        E.g. :class:`~ditsmc.references.PaperReference`.
    duration : float
        Run length in s, a whole number N of sampling periods (to 1e-9 relative: another
        duration is refused, naming the two nearest); the run has N samples after x0.  Default
        500 s (two periods of the paper's reference; the paper does not state its length).
    plant : Arm or MujocoPlant, optional
        The simulated arm.  Default: the controller's own model arm (no mismatch).  A
        :class:`~ditsmc.mujoco_plant.MujocoPlant` integrates with MuJoCo at its own timestep
        (Ts must be a multiple of it) in the Python engine; ``substeps`` and ``integrator``
        do not apply to it and are refused with it.
    x0 : array_like, shape (2n,), optional
        Initial state ``[q, qd]``, rad and rad/s, each entry within ``state_bound`` (a state
        outside it would stop the run at its first step).  Default ``[q_r(0), 0]``: at the
        reference's start, at rest (§4.2: "initial positions set at 0 and 1").
    disturbance : Disturbance, optional
        Default: none.
    seed : int
        Seed of every random draw of the run.
    substeps : int, optional
        RK4 steps per sample (default 2, see :mod:`ditsmc.plant`).
    integrator : {"rk4", "dop853"}
        ``"dop853"`` integrates each sample with ``solve_ivp`` at 1e-12 (a slow, tight
        reference); ``substeps`` does not apply to it and is refused with it.
    state_bound : float
        A run whose |q| or |qd| passes this (rad, rad/s) is stopped as diverged.
    on_divergence : {"raise", "return"}
        ``"raise"`` raises :class:`SimulationDiverged` (carrying the partial result);
        ``"return"`` returns the partial result with ``status="diverged"``.
    engine : {"auto", "compiled", "python"}
        ``"compiled"``: the numba kernels of :mod:`ditsmc.engine` (built-in laws, RK4; a
        TwoLinkArm by eq. 57-60 unrolled, any loaded :class:`~ditsmc.arms.RigidBodyArm` by
        compiled rigid-body dynamics over its exported tree); ``"python"``: the reference loop that calls ``controller.step`` each sample (any
        controller, any :class:`~ditsmc.model.Arm`); ``"auto"`` (default) takes the compiled
        one where it applies.  The two agree to 1e-12 rad over 500 s (``tests/test_engine.py``).
    sensor : Sensor, optional
        What the controller measures (:mod:`ditsmc.sensors`): angle noise, encoder
        quantization, a velocity from differenced angles.  Applied after the disturbance's
        measurement noise, in whichever engine runs the same run without a sensor (compiled:
        the paper's arm on the batch kernel as a block of one, a loaded arm on the n-joint
        kernel; the same bits as in any batch, 1e-12 rad from the Python engine but with an
        encoder and ``velocity="difference"``, whose quantized angles let the engines' 1e-14
        roundings part them by a count after a few hundred samples).  What the
        controller saw is recorded as ``internals["measured"]``, shape (N, 2n), rad and rad/s.
        Default: none (the state plus the disturbance's measurement noise).

    Returns
    -------
    SimulationResult
        With ``saturation`` (fraction of samples whose torque was clipped, per joint) when
        the controller applies torque limits.

    Raises
    ------
    SimulationDiverged
        Naming the step, the controller and the cause, with ``.result`` holding all samples
        before that step.
    ValueError
        For bad arguments, naming them; or, before anything runs, if the run would need more
        memory than is available (the steps, the bytes needed and available: the compiled
        engine keeps 2.16 MB per 10,000 steps).
    """
    if not isinstance(controller, Controller):
        raise ValueError(f"controller must be a ditsmc Controller, got {type(controller).__name__}")
    Ts = controller.Ts
    duration = positive_float("duration", duration, strings=False)
    n_steps = sample_count("duration", duration, Ts)
    seed = seed_value("seed", seed)
    state_bound = positive_float("state_bound", state_bound, strings=False)
    one_of("on_divergence", on_divergence, ("raise", "return"))
    one_of("engine", engine, ("auto", "compiled", "python"))
    n = controller.n_joints
    if plant is None:
        model = getattr(controller, "model", None)
        if not isinstance(model, DiscreteModel):
            raise ValueError("plant is required for a controller without a model arm")
        plant = model.arm
    mujoco_plant = isinstance(plant, MujocoPlant)
    if not (mujoco_plant or isinstance(plant, Arm)):
        raise ValueError(f"plant must be an Arm (e.g. ditsmc.TwoLinkArm()) or a MujocoPlant, got {type(plant).__name__}")
    if plant.n_joints != n:
        raise ValueError(f"plant has {plant.n_joints} joints, the controller {n}")
    disturbance = Disturbance() if disturbance is None else disturbance
    if not isinstance(disturbance, Disturbance):
        raise ValueError(f"disturbance must be a ditsmc.Disturbance, got {type(disturbance).__name__}")
    if sensor is not None:
        check_run_sensor(sensor, disturbance, n)
    if sensor is not None and sensor.ideal:
        sensor = None  # measures the state exactly: nothing to model
    if integrator == "dop853" and substeps is not None:
        raise ValueError("substeps applies only to integrator='rk4'")
    if mujoco_plant:
        if substeps is not None or integrator != "rk4":
            raise ValueError("substeps and integrator do not apply to a MujocoPlant: MuJoCo integrates "
                             "with its own integrator and timestep (MujocoPlant(integrator=, timestep=))")
        substeps = plant.substeps(Ts)  # refuses a Ts that is not a multiple of the timestep
        advance = plant.sample_map(Ts)
    else:
        substeps = DEFAULT_SUBSTEPS if substeps is None else substeps
        arm_map = make_sample_map(plant, Ts, substeps, integrator=integrator)  # validates both

        def advance(x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
            return arm_map(x, u + d)
    from .engine import compiled_route

    if mujoco_plant:
        route, why_not = None, "a MujocoPlant runs in the Python engine"
    else:
        route, why_not = compiled_route(controller, plant, state_bound=state_bound)
        if integrator != "rk4":
            route, why_not = None, "the compiled engine integrates with RK4 only"
    if engine == "compiled" and why_not:
        raise ValueError(f"engine='compiled' cannot run this: {why_not}")
    engine_used = "python" if (engine == "python" or why_not) else "compiled"
    # before the first allocation; a sensor records what the law saw besides (2n floats per step)
    check_memory(n_steps * (BYTES_PER_STEP[engine_used] * max(n, 2) // 2 + (16 * n if sensor else 0)),
                 f"duration={duration:g} s ({format_count(n_steps)} steps of Ts={Ts:g} s, {engine_used} engine)",
                 "shorten duration (simulate keeps every sample; for metrics alone over a long "
                 "horizon, simulate_batch keeps none)")
    from .engine import single_kernel_pays

    paper_omega = None
    if (engine_used == "compiled" and route == "two_link" and sensor is None and type(reference) is PaperReference
            and single_kernel_pays()):
        # the single-run kernel samples the paper's reference itself, as sample() does (the same
        # bits), in the shadow of its arithmetic: here only x_r(0), for x0
        paper_omega = reference.omega
        t_all = sample_times(Ts, n_steps)
        xr_all = np.empty((n_steps + 1, 2 * n))
        xr_all[0] = sample(reference, Ts, 0, n_joints=n)[1][0]
    else:
        t_all, xr_all = sample(reference, Ts, n_steps, n_joints=n)
    x = np.concatenate([xr_all[0, :n], np.zeros(n)]) if x0 is None else initial_state("x0", x0, n, state_bound)
    x_init = x.copy()
    stream = disturbance.stream(n_joints=n, Ts=Ts, seed=seed)
    sensor_stream = None if sensor is None else sensor.stream(n_joints=n, Ts=Ts, seed=seed)

    saturation = None
    if engine_used == "python":
        keep, X, U, D, internals, stop, saturation = _run_python(
            controller, advance, x, xr_all, stream, n_steps, state_bound, sensor_stream)
    elif route == "arm":
        keep, X, U, D, internals, stop, saturation = _run_compiled_arm(
            controller, plant, x, xr_all, stream, n_steps, substeps, state_bound, sensor_stream)
    else:
        keep, X, U, D, internals, stop = _run_compiled(
            controller, plant, x, xr_all, stream, n_steps, substeps, state_bound, paper_omega, sensor_stream)

    config = run_config(
        controller=controller, plant=plant.describe() if mujoco_plant else plant, reference=reference, disturbance=disturbance,
        duration=duration, n_steps=n_steps, substeps=substeps if integrator == "rk4" else None,
        integrator=f"mujoco {plant.integrator}" if mujoco_plant else integrator, engine=engine_used, state_bound=state_bound, x0=x_init,
        **({} if sensor is None else {"sensor": sensor.describe()}),
    )
    result = SimulationResult(
        t=t_all[:keep],  # views: every array here was made for this run
        x=X[:keep],
        xr=xr_all[:keep],
        u=U[:keep],
        d=D[:keep],
        internals={key: vals[:keep] for key, vals in internals.items()},
        config=config,
        seed=seed,
        saturation=saturation,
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


def _run_python(controller, advance, x, xr_all, stream, n_steps, state_bound, sensor=None):
    """The reference engine: the controller's own ``step`` and the plant map, one sample at a time.
    Also returns the fraction of samples whose torque the controller clipped, per joint (None
    when it reports no clipping)."""
    from .engine import state_bound_cause, state_nonfinite_cause

    n = controller.n_joints
    dist = stream.draw(0, n_steps)
    X = np.empty((n_steps, 2 * n))
    U = np.empty((n_steps, n))
    rows: dict[str, list[np.ndarray]] = {key: [] for key in INTERNAL_KEYS}
    M = None if sensor is None else np.empty((n_steps, 2 * n))
    clipped: list[np.ndarray] = []
    controller.reset()
    # The built-in laws' NumPy form, term by term (their step() runs the compiled kernel), as
    # the compiled engine runs it: any finite measurement (step() has a limit for a real arm);
    # a non-finite one, or a law that overflows, is a NaN torque, which stops the run.
    ours = isinstance(controller, SlidingModeController)
    step = controller._reference_law if ours else controller.step
    stop: tuple[int, str] | None = None
    nan_u = np.full(n, np.nan)
    for k in range(n_steps):
        X[k] = x
        measured = x + dist.noise[k]
        if sensor is not None:
            measured = sensor.measure(measured)
            M[k] = measured
        if ours and not np.isfinite(measured).all():
            u = nan_u
        else:
            try:
                u = np.asarray(step(measured, xr_all[k], xr_all[k + 1]), dtype=float)
            except NonFiniteResult:  # the law overflowed (refused by step): the run diverged here
                u = nan_u
        if u.shape != (n,):
            raise ValueError(f"{type(controller).__name__}.step returned shape {u.shape}; the "
                             f"contract is a torque of shape ({n},)")
        last = getattr(controller, "last", None)
        if last is not None:
            for key in INTERNAL_KEYS:
                value = getattr(last, key, None)  # a baseline controller has no sliding variable
                if value is not None:
                    rows[key].append(value)
            if getattr(last, "saturated", None) is not None:
                clipped.append(last.saturated)
        U[k] = u
        if not np.all(np.isfinite(u)):
            stop = (k, "torque u(k) is not finite")
            break
        x = advance(x, u, dist.d[k])
        if not np.all(np.isfinite(x)):
            stop = (k + 1, state_nonfinite_cause(u, dist.d[k]))
            break
        if np.max(np.abs(x)) > state_bound:
            j = int(np.argmax(np.abs(x)))
            label = f"q{j + 1}" if j < n else f"qd{j - n + 1}"
            stop = (k + 1, state_bound_cause(label, abs(x[j]), state_bound, u, dist.d[k]))
            break
    keep = n_steps if stop is None else stop[0]
    internals = {}
    for key, vals in rows.items():
        if vals:
            width = np.size(vals[0])
            internals[key] = np.asarray(vals[:keep]).reshape(keep, width)
    if M is not None:
        internals["measured"] = M[:keep]
    saturation = np.asarray(clipped[:keep], dtype=float).mean(axis=0) if clipped and keep else None
    return keep, X[:keep], U[:keep], dist.d[:keep], internals, stop, saturation


def _run_compiled(controller, plant, x, xr_all, stream, n_steps, substeps, state_bound, paper_omega=None,
                  sensor=None):
    """The compiled engine's single-run kernel, every step recorded; or the batch kernel with a
    block of one where that one is loaded and the single-run kernel would compile (the same bits),
    and for a run with a ``sensor`` (a SensorStream: the batch kernel's sensor specialization; the
    single-run kernel has no sensor model, and a block of one gives a run the bits it has in any
    batch).  With ``paper_omega`` (the single-run kernel only), ``xr_all`` holds x_r(0) and the
    kernel samples the paper's reference into it."""
    from .engine import _kernel as K
    from .engine import cause_text, pack_params, run_block, run_single, single_kernel_pays, split_record

    params = pack_params(controller, plant, state_bound=state_bound, late_step=n_steps)
    kw = {"n_steps": n_steps, "Ts": controller.Ts, "substeps": substeps, "record": True}
    if paper_omega is not None:
        out = run_single(params, x, stream, xr_all, paper_omega=paper_omega, **kw)
    elif sensor is None and single_kernel_pays():
        out = run_single(params, x, stream, xr_all, **kw)
    else:
        out = run_block(params[:, None], x[None, :], [stream], xr_all, sensors=None if sensor is None else [sensor], **kw)
    code = int(out.status[0])
    stop = None if code == K.OK else (int(out.stop[0]), cause_text(code, out.aux[:, 0], out.last_u[0], state_bound,
                                                                    out.last_d[0]))
    keep = n_steps if stop is None else stop[0]
    x_rec, u_rec, internals = split_record(out.rec[0, :keep])
    controller.reset()  # the controller object was not stepped; leave it as a fresh one
    return keep, x_rec, u_rec, out.d[0, :keep], internals, stop


def _run_compiled_arm(controller, plant, x, xr_all, stream, n_steps, substeps, state_bound, sensor=None):
    """The compiled engine for a loaded arm as a batch of one, every step recorded (with the
    run's ``sensor``, a SensorStream, if any)."""
    from .engine import arm as EA

    n = controller.n_joints
    P, TM, TP = EA.pack_arm(controller, plant, state_bound=state_bound, late_step=n_steps)
    out = EA.run_arm_block(P[None], TM[None], TP[None], x[None, :], [stream], xr_all, n_steps=n_steps,
                           Ts=controller.Ts, substeps=substeps, record=True,
                           sensors=None if sensor is None else [sensor])
    code = int(out.status[0])
    stop = None if code == 0 else (int(out.stop[0]), EA.arm_cause_text(code, out.aux[0], out.last_u[0], state_bound,
                                                                        n, out.last_d[0]))
    keep = n_steps if stop is None else stop[0]
    x_rec, u_rec, cols = EA.split_arm_record(out.rec[0, :keep], n)
    cols.pop("saturated")
    saturation = None
    if controller.torque_limits is not None and keep:
        # the share of samples clipped, from the kernel's count of the kept samples' flags: the
        # bits of the recorded column's mean (sums of 0/1 are exact) without its strided pass
        # (6.5 ms per 50,000 Panda samples)
        saturation = out.acc[0, EA.AK.A_END + 2 * n:EA.AK.A_END + 3 * n] / keep
    controller.reset()  # the controller object was not stepped; leave it as a fresh one
    return keep, x_rec, u_rec, out.d[0, :keep], cols, stop, saturation
