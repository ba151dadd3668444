"""The ``ditsmc`` command line: one subcommand per job, each in its own module.

A subcommand module provides ``add_arguments(parser)`` and ``run(args) -> int`` (the exit code);
it is imported only when its subcommand runs, so ``ditsmc --help`` stays fast.  Whatever goes
wrong ends in one line on stderr, never a traceback: a bad option or an unusable output path
exits 2 (argparse's convention), Ctrl-C exits 130 (128 + SIGINT, the shell's convention), and
an unexpected exception -- a bug -- exits 70 with its type and message (``DITSMC_TRACEBACK=1``
shows the traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys

from threadpoolctl import threadpool_limits

from ._interrupt import is_interrupt

SUBCOMMANDS = {
    "reproduce": ("ditsmc.reproduce", "reproduce the paper's Section 4: Table 2, Figures 3-12, report"),
    "check": ("ditsmc.check", "predict whether a controller design is internally stable"),
    "compare": ("ditsmc.comparison", "compare disturbance estimators and baselines under equal sensors and bandwidth"),
    "run": ("ditsmc.experiments.commands.run", "one run of an experiment file (TOML)"),
    "sweep": ("ditsmc.experiments.commands.sweep", "every run of an experiment file into a resumable store"),
    "summarize": ("ditsmc.experiments.commands.summarize", "mean, standard deviation and 95-percent confidence interval over seeds of a store"),
    "plot": ("ditsmc.experiments.commands.plot", "box plots, heat maps and confidence bands of a store"),
}

#: Exit status of an interrupted command (128 + SIGINT), of one whose stdout was closed early
#: (128 + SIGPIPE) and of a bug (``EX_SOFTWARE`` of sysexits.h).
EXIT_INTERRUPTED, EXIT_BROKEN_PIPE, EXIT_INTERNAL_ERROR = 130, 141, 70

_DESCRIPTION = ("Discrete-time sliding-mode trajectory control of robot arms (DSMC, DITSMC, ADITSMC): "
                "reproduce the paper's simulation study, check a controller design, run experiments "
                "and sweeps.")
_EPILOG = "Run 'ditsmc COMMAND --help' for the options and exit status of a command."

#: What argparse reads as a value, not an option, after an option that takes one: a word
#: starting with a minus sign and a digit or a point (``-17/19``, ``-1e-3``, ``-0.5,0.3``),
#: ``-inf`` or ``-nan``.  Python 3.11's own rule accepts only ``-12`` and ``-1.5``, so that
#: ``--alpha -17/19`` failed with "expected one argument"; no option of ditsmc starts so.
_NEGATIVE_VALUE = re.compile(r"-\.?\d|-(inf|nan)", re.IGNORECASE)


def _values_may_be_negative(parser: argparse.ArgumentParser) -> None:
    """Let ``parser`` read :data:`_NEGATIVE_VALUE` words as values (argparse keeps its rule in
    ``_negative_number_matcher``, an instance attribute in 3.11 and a class one from 3.13; the
    tests check that the override works on the Python that runs them)."""
    parser._negative_number_matcher = _NEGATIVE_VALUE  # type: ignore[attr-defined]


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return its exit status."""
    from . import __version__

    parser = argparse.ArgumentParser(prog="ditsmc", description=_DESCRIPTION, epilog=_EPILOG)
    parser.add_argument("--version", action="version", version=f"ditsmc {__version__}")
    _values_may_be_negative(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    argv = sys.argv[1:] if argv is None else list(argv)
    chosen = next((a for a in argv if not a.startswith("-")), None)
    chosen_parser: argparse.ArgumentParser | None = None
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        _values_may_be_negative(p)
        if name == chosen:
            mod = importlib.import_module(module)
            mod.add_arguments(p)
            p.set_defaults(_run=mod.run)
            chosen_parser = p
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        # An option the subcommand does not know: show that subcommand's usage, not the top one.
        (chosen_parser or parser).error(f"unrecognized arguments: {' '.join(unknown)}")
    if not hasattr(args, "_run"):
        parser.print_help(sys.stderr)
        return 2
    try:
        # The package's matrices are small (2n x 2n): BLAS threads only cost time there
        # (an 8 x 8 expm took 57 us on one OpenBLAS thread and 700 us on two, here).
        with threadpool_limits(limits=1, user_api="blas"):
            return int(args._run(args) or 0)
    except KeyboardInterrupt:
        # The subcommand has removed what it had half-written; say so in one line.
        print(f"ditsmc {args.command}: interrupted", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout closed early (``| head``): stop quietly, as a filter does
        try:  # so that the interpreter's last flush of stdout fails no more
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a file (captured)
            pass
        return EXIT_BROKEN_PIPE
    except Exception as exc:
        if is_interrupt(exc):  # Ctrl-C during a compiled call arrives as a SystemError caused by it
            print(f"ditsmc {args.command}: interrupted", file=sys.stderr, flush=True)
            return EXIT_INTERRUPTED
        if os.environ.get("DITSMC_TRACEBACK"):
            raise
        # A bug, not bad input (that is refused by name before this): still one line.
        print(f"ditsmc {args.command}: internal error: {type(exc).__name__}: {exc} (please report it; "
              "DITSMC_TRACEBACK=1 shows where it happened)", file=sys.stderr, flush=True)
        return EXIT_INTERNAL_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
