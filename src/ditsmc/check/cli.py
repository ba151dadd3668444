"""``ditsmc check``: the options and the run (:func:`add_arguments`, :func:`run`)."""

from __future__ import annotations

import argparse
import json
from typing import Sequence

import numpy as np

from ..disturbances import Disturbance
from ..references import FunctionReference
from .design import DesignCheck, check_design

#: Exit codes of ``ditsmc check``.
EXIT_STABLE, EXIT_UNSTABLE, EXIT_USAGE, EXIT_MARGINAL = 0, 1, 2, 3
_GAINS = {  # option -> the laws that take it
    "lambda1": ("DITSMC", "ADITSMC"),
    "lambda2": ("DITSMC", "ADITSMC"),
    "alpha": ("DITSMC", "ADITSMC"),
    "zeta": ("ADITSMC",),
    "beta": ("DSMC", "DITSMC"),
    "beta_scaling": ("DSMC", "DITSMC"),
}
_EPILOG = """\
exit status:
  0  every design checked is stable
  1  at least one design is unstable
  3  none is unstable, at least one is marginal
  2  bad arguments

The plant is the paper's arm (eq. 57-60), with --payload KG added on link 2 as a mismatch the
controller does not know.  With --arm NAME_OR_PATH (a shipped arm: paper, planar3, panda; or a
URDF/MJCF file) the model and the plant are that arm, the reference is q_c + 0.3 sin(w_i t) on
every joint (q_c the middle of the joint's position limits, 0 where it has none; w_i spread over
0.2-0.6 rad/s), and the laws take their defaults for arms other than the paper's.  --q-op applies with --linearization fixed (the literal formulation's
default); the corrected formulation re-linearizes at q_r(k) unless told otherwise.
"""


def _gain(text: str) -> float | list[float]:
    """A gain option: one number, or one per joint separated by commas (``20,0.3``)."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or one number per joint separated by commas, got {text!r}") from None
    return values[0] if len(values) == 1 else values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ditsmc check`` (see ``ditsmc check --help``)."""
    from ..paper import CONTROLLERS, PAPER_TORQUE_NOISE_STD

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("--setup", choices=("paper", "complex"), default=None,
                        help="reference: §4.2's sin/cos ('paper', default) or §4.3's 3 sin + 2 cos ('complex')")
    parser.add_argument("--arm", metavar="NAME_OR_PATH", default=None,
                        help="check on this arm instead of the paper's: a shipped arm "
                             "(ditsmc.robots.names()) or a URDF/MJCF file")
    parser.add_argument("--controller", nargs="+", choices=tuple(CONTROLLERS), default=None,
                        metavar="{ADITSMC,DITSMC,DSMC}", help="laws to check (default: all three)")
    parser.add_argument("--formulation", choices=("corrected", "literal"), default="corrected",
                        help="sliding variable: corrected S = [c I, I] (default) or the paper's literal e = q - q_r")
    parser.add_argument("--lambda1", type=_gain, help="eq. 11 (Table 1: 0.975; or one per joint: a,b,...)")
    parser.add_argument("--lambda2", type=_gain, help="eq. 11 (Table 1: 1.135; or one per joint: a,b,...)")
    parser.add_argument("--alpha", type=str, help="eq. 12, a ratio of odd integers such as 17/19 (Table 1)")
    parser.add_argument("--zeta", type=_gain, help="eq. 19, ADITSMC (Table 1: 100; or one per joint: a,b,...)")
    parser.add_argument("--beta", type=_gain, help="eq. 18/62, DSMC and DITSMC (Table 1: 0.05; or one per joint: a,b,...)")
    parser.add_argument("--beta-scaling", dest="beta_scaling", choices=("ts2", "none"),
                        help="beta in units of Ts^2 (corrected default) or as printed (literal default)")
    parser.add_argument("--c", type=_gain, help="corrected sliding variable's position weight, 1/s "
                        "(default 20); or one per joint: a,b,...")
    parser.add_argument("--linearization", choices=("reference", "fixed"),
                        help="re-linearize at q_r(k) each step, or keep the model at --q-op "
                             "(default: reference for corrected, fixed for literal)")
    parser.add_argument("--q-op", dest="q_op", nargs="+", type=float, metavar="Q",
                        help="linearization point in rad for --linearization fixed, one angle per "
                             "joint, each within +-1e5 rad (default all 0)")
    parser.add_argument("--payload", type=float, default=None, metavar="KG",
                        help="point mass on link 2 of the paper's arm, plant only (model mismatch), kg (default 0)")
    parser.add_argument("--noise", type=float, default=PAPER_TORQUE_NOISE_STD, metavar="NM",
                        help=f"white torque-noise std, N*m, for kappa (default {PAPER_TORQUE_NOISE_STD}, the calibrated level)")
    parser.add_argument("--duration", type=float, default=500.0, metavar="S", help="horizon, s, a multiple of Ts = 0.01 s (default 500)")
    parser.add_argument("--n-points", dest="n_points", type=int, default=501, metavar="N",
                        help="reference points checked (default 501)")
    parser.add_argument("--tol", type=float, default=1e-3, help="unit-circle tolerance (default 1e-3)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.set_defaults(_check_parser=parser)


def run(args: argparse.Namespace) -> int:
    """Run ``ditsmc check``; print the reports; return the exit status (see the epilog)."""
    from ..discretize import discretize
    from ..model import TwoLinkArm
    from ..paper import CONTROLLERS, PAPER_TS
    from ..references import reference_by_name

    parser: argparse.ArgumentParser | None = getattr(args, "_check_parser", None)

    def fail(option: str, message: str) -> int:
        text = f"argument --{option.replace('_', '-')}: {message}"
        if parser is not None:
            parser.error(text)  # exits with status 2
        raise ValueError(text)

    names = list(dict.fromkeys(args.controller or CONTROLLERS))
    given = {k: getattr(args, k) for k in _GAINS if getattr(args, k) is not None}
    for key, laws in _GAINS.items():
        if key in given and not set(laws) & set(names):
            return fail(key, f"applies only to {' and '.join(laws)}, not to {', '.join(names)}")
    if args.c is not None and args.formulation == "literal":
        return fail("c", "applies only to --formulation corrected (the literal sliding error is e = q - q_r)")
    linearization = args.linearization or ("fixed" if args.formulation == "literal" else "reference")
    if args.q_op is not None and linearization != "fixed":
        return fail("q_op", "applies only with --linearization fixed (the model is re-linearized at q_r(k))")
    arm_spec = getattr(args, "arm", None)
    if arm_spec is None:
        setup = args.setup or "paper"
        model_arm = TwoLinkArm()
        try:
            plant = TwoLinkArm().with_payload(args.payload or 0.0)
        except ValueError as exc:  # with_payload refuses a mass that overflows the inertia too
            return fail("payload", str(exc))
        reference = reference_by_name(setup)
    else:
        if args.setup is not None:
            return fail("setup", "applies to the paper's arm; with --arm the reference is q_c + 0.3 sin(w_i t) "
                                 "on every joint (see --help)")
        if args.payload is not None:
            return fail("payload", "applies to the paper's arm (a point mass on its link 2), not to --arm")
        try:
            model_arm = _load_arm(arm_spec)
        except (ValueError, ImportError) as exc:
            return fail("arm", str(exc))
        plant = model_arm
        setup = f"arm {arm_spec}"
        reference = arm_reference(model_arm)
    if args.q_op is not None and len(args.q_op) != model_arm.n_joints:
        return fail("q_op", f"needs one angle per joint: {model_arm.n_joints}, got {len(args.q_op)}")
    try:
        disturbance = Disturbance(torque_noise_std=args.noise)
    except ValueError as exc:
        return fail("noise", str(exc))
    try:
        model = discretize(model_arm, PAPER_TS, q_op=args.q_op)
    except ValueError as exc:
        return fail("q_op", str(exc))
    checks: list[DesignCheck] = []
    skipped: dict[str, list[str]] = {}
    for name in names:
        kw = {k: v for k, v in given.items() if name in _GAINS[k]}
        skipped[name] = [f"--{k.replace('_', '-')}" for k in given if k not in kw]
        try:
            ctrl = CONTROLLERS[name](
                model, formulation=args.formulation, c=args.c, linearization=linearization, **kw
            )
        except ValueError as exc:
            return fail(_option_in(str(exc), ("lambda1", "lambda2", "alpha", "zeta", "beta_scaling", "beta", "c"), "controller"), str(exc))
        try:
            checks.append(check_design(
                ctrl, reference, plant=plant, disturbance=disturbance, duration=args.duration,
                n_points=args.n_points, tol=args.tol,
            ))
        except ValueError as exc:
            # a gain the user gave and the message names first (the design's gains reach here
            # when a derived quantity such as the 2-cycle overflows), then the check's own options
            named = [k for k in (*given, *(["c"] if args.c is not None else [])) if f"{k}=" in str(exc)]
            return fail(_option_in(str(exc), (*named, "duration", "n_points", "tol"), named[0] if named else "setup"), str(exc))
    verdicts = [c.verdict for c in checks]
    status = (
        EXIT_UNSTABLE if "unstable" in verdicts else EXIT_MARGINAL if "marginal" in verdicts else EXIT_STABLE
    )
    if args.json:
        payload = {
            "setup": setup,
            "exit_status": status,
            "checks": [
                {**c.as_dict(), "options_not_applied": skipped[n]} for n, c in zip(names, checks)
            ],
        }
        print(json.dumps(payload, indent=2, allow_nan=False))
    else:
        for n, c in zip(names, checks):
            print(c.format())
            if skipped[n]:
                print(f"  (not applicable to {n}: {', '.join(skipped[n])})")
            print()
        print("summary: " + ", ".join(f"{n} {v}" for n, v in zip(names, verdicts)) + f" -> exit {status}")
    return status


def _load_arm(spec: str):
    """A shipped arm by name, else a URDF/MJCF file by path."""
    from .. import robots
    from ..arms.loader import load_arm

    return robots.load(spec) if spec in robots.names() else load_arm(spec)


def arm_reference(arm) -> FunctionReference:
    """The reference ``ditsmc check --arm`` checks along: q_c + 0.3 sin(w_i t), q_c the middle of
    each joint's position limits (0 where unlimited), w_i = 0.2 ... 0.6 rad/s over the joints."""
    n = arm.n_joints
    centre = np.zeros(n)
    limits = getattr(arm, "position_limits", None)
    if limits is not None:
        lim = np.asarray(limits, float)
        finite = np.all(np.isfinite(lim), axis=1)
        centre[finite] = lim[finite].mean(axis=1)
    w = np.linspace(0.2, 0.6, n) if n > 1 else np.array([0.4])
    return FunctionReference(
        lambda t: (centre + 0.3 * np.sin(w * t[:, None]), 0.3 * w * np.cos(w * t[:, None])),
        n_joints=n, name="q_c + 0.3 sin(w_i t)",
    )


def _option_in(message: str, options: Sequence[str], default: str) -> str:
    """The option a ValueError's message names (messages start with the argument's name)."""
    for opt in options:
        if message.startswith(opt + " ") or message.startswith(opt + "=") or f" {opt} " in message[:40]:
            return opt
    return default
