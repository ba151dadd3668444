"""``ditsmc sweep EXP.toml --out STORE``: every run of an experiment file into a store,
resumable: rerun the same command after any interruption and only what is missing runs."""

from __future__ import annotations

import argparse

from ..._interrupt import is_interrupt
from . import fail

_EPILOG = """\
exit status:
  0    every planned run is in the store; runs that diverged are results of the sweep, recorded
       with their step and cause and counted in the summary line ("N ok, M diverged")
  1    a run or the cluster failed (not a divergence: an error, a full disk); the finished runs
       are kept, and rerunning the same command resumes
  2    a bad file, option or store (nothing written)
  70   an internal error (a bug), printed as one line (DITSMC_TRACEBACK=1 shows where)
  130  interrupted (Ctrl-C); the finished runs are kept, rerun the same command to resume

ditsmc run, whose output is one run, exits 1 when that run diverged, as ditsmc reproduce does
when a run of Table 2 does.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("experiment", metavar="EXP.toml", help="the experiment file")
    parser.add_argument("--out", required=True, metavar="STORE", help="the store directory (created or resumed)")
    parser.add_argument("--executor", choices=("local", "dask"), default="local",
                        help="local (default: this process, all cores, no network port) or dask")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="a running Dask scheduler, [tcp|tls|ws|wss://]HOST:PORT (its form, and that it "
                             "accepts a connection, are checked before anything runs); default: a LocalCluster "
                             "on 127.0.0.1")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="threads (local) or LocalCluster worker processes (dask); default one per core")
    parser.add_argument("--block-size", type=int, metavar="RUNS",
                        help="runs per block (per Dask task); default from the run length")
    parser.add_argument("--quiet", action="store_true", help="print nothing but errors")


def run(args: argparse.Namespace) -> int:
    if args.scheduler is not None and args.executor != "dask":
        return fail("sweep", "--scheduler applies only to --executor dask")
    if args.scheduler is not None and args.workers is not None:
        return fail("sweep", "--workers sizes the LocalCluster; with --scheduler the cluster's own workers run")
    if args.scheduler is not None:
        from ..sweep import scheduler_address, unreachable

        try:
            scheduler_address("--scheduler", args.scheduler)
        except ValueError as exc:
            return fail("sweep", exc)
        why = unreachable(args.scheduler)
        if why:
            return fail("sweep", f"--scheduler {args.scheduler!r}: {why}; is a `dask scheduler` running there? "
                                 "(nothing written)")
    if not args.out.strip():  # Path("") is the current directory
        return fail("sweep", f"--out must name a store directory, got {args.out!r}")
    for name in ("workers", "block_size"):
        v = getattr(args, name)
        if v is not None and v < 1:
            return fail("sweep", f"--{name.replace('_', '-')} must be >= 1, got {v}")
    from ..build import load
    from ..config import ConfigError
    from ..store import StoreError
    from ..sweep import run_sweep

    try:
        exp, builder = load(args.experiment)
    except ConfigError as exc:
        return fail("sweep", exc)
    try:
        summary = run_sweep(exp, builder, args.out, executor=args.executor, scheduler=args.scheduler,
                            workers=args.workers, block_size=args.block_size, progress=not args.quiet)
    except StoreError as exc:
        return fail("sweep", exc)
    except KeyboardInterrupt:
        return fail("sweep", f"interrupted; finished runs are in {args.out}: rerun the same command to resume", 130)
    except OSError as exc:
        return fail("sweep", f"{type(exc).__name__}: {exc}; finished runs are kept in {args.out}", 1)
    except Exception as exc:  # a run or the cluster failed: say so in one line, keep the store
        if is_interrupt(exc):  # Ctrl-C during a compiled call: a SystemError caused by it
            return fail("sweep", f"interrupted; finished runs are in {args.out}: rerun the same command to resume", 130)
        return fail("sweep", f"{type(exc).__name__}: {exc}; finished runs are kept in {args.out}, "
                             "rerun the same command to resume", 1)
    if not args.quiet:
        print(summary.line())
    return 0
