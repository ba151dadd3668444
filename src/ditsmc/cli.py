"""The ``ditsmc`` command line: one subcommand per job, each in its own module.

A subcommand module provides ``add_arguments(parser)`` and ``run(args) -> int`` (the exit code);
it is imported only when its subcommand runs, so ``ditsmc --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = {
    "reproduce": ("ditsmc.reproduce", "reproduce the paper's Section 4: Table 2, Figures 3-12, report"),
    "check": ("ditsmc.check", "predict whether a controller design is internally stable"),
    "run": ("ditsmc.experiments.commands.run", "one run of an experiment file (TOML)"),
    "sweep": ("ditsmc.experiments.commands.sweep", "every run of an experiment file into a resumable store"),
    "summarize": ("ditsmc.experiments.commands.summarize", "mean, standard deviation and 95-percent confidence interval over seeds of a store"),
    "plot": ("ditsmc.experiments.commands.plot", "box plots, heat maps and confidence bands of a store"),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ditsmc", description=__doc__.splitlines()[0])
    from . import __version__

    parser.add_argument("--version", action="version", version=f"ditsmc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            mod = importlib.import_module(module)
            mod.add_arguments(p)
            p.set_defaults(_run=mod.run)
    args = parser.parse_args(argv)
    if not hasattr(args, "_run"):
        parser.print_help()
        return 2
    return int(args._run(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
