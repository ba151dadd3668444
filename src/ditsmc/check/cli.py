"""``ditsmc check``: the options and the run (:func:`add_arguments`, :func:`run`)."""

from __future__ import annotations

import argparse
import json
from typing import Sequence

from ..disturbances import Disturbance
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
controller does not know.  --q-op applies with --linearization fixed (the literal formulation's
default); the corrected formulation re-linearizes at q_r(k) unless told otherwise.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ditsmc check`` (see ``ditsmc check --help``)."""
    from ..paper import CONTROLLERS, PAPER_TORQUE_NOISE_STD

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("--setup", choices=("paper", "complex"), default="paper",
                        help="reference: §4.2's sin/cos ('paper', default) or §4.3's 3 sin + 2 cos ('complex')")
    parser.add_argument("--controller", nargs="+", choices=tuple(CONTROLLERS), default=None,
                        metavar="{ADITSMC,DITSMC,DSMC}", help="laws to check (default: all three)")
    parser.add_argument("--formulation", choices=("corrected", "literal"), default="corrected",
                        help="sliding variable: corrected S = [c I, I] (default) or the paper's literal e = q - q_r")
    parser.add_argument("--lambda1", type=float, help="eq. 11 (Table 1: 0.975)")
    parser.add_argument("--lambda2", type=float, help="eq. 11 (Table 1: 1.135)")
    parser.add_argument("--alpha", type=str, help="eq. 12, a ratio of odd integers such as 17/19 (Table 1)")
    parser.add_argument("--zeta", type=float, help="eq. 19, ADITSMC (Table 1: 100)")
    parser.add_argument("--beta", type=float, help="eq. 18/62, DSMC and DITSMC (Table 1: 0.05)")
    parser.add_argument("--beta-scaling", dest="beta_scaling", choices=("ts2", "none"),
                        help="beta in units of Ts^2 (corrected default) or as printed (literal default)")
    parser.add_argument("--c", type=float, help="corrected sliding variable's position weight, 1/s (default 20)")
    parser.add_argument("--linearization", choices=("reference", "fixed"),
                        help="re-linearize at q_r(k) each step, or keep the model at --q-op "
                             "(default: reference for corrected, fixed for literal)")
    parser.add_argument("--q-op", dest="q_op", nargs=2, type=float, metavar=("Q1", "Q2"),
                        help="linearization point in rad for --linearization fixed (default 0 0)")
    parser.add_argument("--payload", type=float, default=0.0, metavar="KG",
                        help="point mass on link 2 of the plant only (model mismatch), kg (default 0)")
    parser.add_argument("--noise", type=float, default=PAPER_TORQUE_NOISE_STD, metavar="NM",
                        help=f"white torque-noise std, N*m, for kappa (default {PAPER_TORQUE_NOISE_STD}, the calibrated level)")
    parser.add_argument("--duration", type=float, default=500.0, metavar="S", help="horizon, s (default 500)")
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
    try:
        plant = TwoLinkArm().with_payload(args.payload)
    except ValueError as exc:
        return fail("payload", str(exc))
    try:
        disturbance = Disturbance(torque_noise_std=args.noise)
    except ValueError as exc:
        return fail("noise", str(exc))
    try:
        model = discretize(TwoLinkArm(), PAPER_TS, q_op=args.q_op)
    except ValueError as exc:
        return fail("q_op", str(exc))
    reference = reference_by_name(args.setup)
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
            return fail(_option_in(str(exc), ("duration", "n_points", "tol"), "setup"), str(exc))
    verdicts = [c.verdict for c in checks]
    status = (
        EXIT_UNSTABLE if "unstable" in verdicts else EXIT_MARGINAL if "marginal" in verdicts else EXIT_STABLE
    )
    if args.json:
        payload = {
            "setup": args.setup,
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


def _option_in(message: str, options: Sequence[str], default: str) -> str:
    """The option a ValueError's message names (messages start with the argument's name)."""
    for opt in options:
        if message.startswith(opt + " ") or message.startswith(opt + "=") or f" {opt} " in message[:40]:
            return opt
    return default
