"""``ditsmc run EXP.toml [--out DIR]``: one run of an experiment file (no ``[sweep]``); prints
its metrics, and with ``--out`` saves it as a store of one run, trajectory included.  Exits 1
when the run diverged (as ``ditsmc reproduce`` does), after printing and saving what it computed."""

from __future__ import annotations

import argparse
import sys

from . import fail

EXIT_OK, EXIT_DIVERGED, EXIT_USAGE = 0, 1, 2

_EPILOG = """\
exit status:
  0    the run finished
  1    the run diverged: its line gives the step and the cause, and with --out the store holds
       the run up to that step (metrics and trajectory); or the run failed (one line says why)
  2    a bad file or option (nothing written)
  70   an internal error (a bug), printed as one line (DITSMC_TRACEBACK=1 shows where)
  130  interrupted (Ctrl-C)
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("experiment", metavar="EXP.toml", help="the experiment file (without [sweep])")
    parser.add_argument("--out", metavar="DIR", help="save the run (manifest, metrics, trajectory) as a store here")


def run(args: argparse.Namespace) -> int:
    from ..build import load
    from ..config import ConfigError
    from ..execute import execute_block
    from ..plan import make_plan
    from ..store import StoreError
    from ..sweep import make_blocks, run_sweep

    if args.out is not None and not args.out.strip():  # was read as no --out: the run was not saved
        return fail("run", f"--out must name a store directory, got {args.out!r}")
    try:
        exp, builder = load(args.experiment, keep_trajectories=True if args.out else None)
        if exp.is_sweep:
            n = len(make_plan(exp))
            raise ConfigError(f"{exp.name}: has a [sweep] of {n} runs; run it with ditsmc sweep {exp.name} --out STORE")
    except ConfigError as exc:
        return fail("run", exc)
    try:
        if args.out:
            run_sweep(exp, builder, args.out)
            from ..store import Store

            rec = next(iter(Store.read(args.out).records().values()))
        else:
            block = next(make_blocks(builder, make_plan(exp), block_size=1, executor="local", workers=1))
            rec = execute_block(block, 1).records[0]
    except StoreError as exc:
        return fail("run", exc)
    except Exception as exc:
        return fail("run", f"{type(exc).__name__}: {exc}", 1)
    m = rec["metrics"]
    def g(v: object) -> str:
        return "nan" if v is None else f"{v:.4g}"
    n = sum(1 for k in m if k.startswith("max_abs_e"))
    late = ", ".join(f"max|e{j}| {g(m[f'max_abs_e{j}'])} rad, rms e{j} {g(m[f'rms_e{j}'])} rad" for j in range(1, n + 1))
    if rec["status"] != "ok" and all(m[f"max_abs_e{j}"] is None for j in range(1, n + 1)):
        Ts = exp.base["run"]["Ts"]  # the run stopped before the transient ended: nothing to score, not "nan"
        late = f"no sample (the run stopped at t = {rec['diverged_at'] * Ts:g} s)"
    status = rec["status"] if rec["status"] == "ok" else f"{rec['status']} at step {rec['diverged_at']}: {rec['cause']}"
    print(f"{exp.name}: {status}; MSE {g(m['mse'])} rad², IAFV {g(m['iafv'])} N·m; after "
          f"{exp.base['run']['transient']:g} s: {late}" + (f"; saved in {args.out}" if args.out else ""), flush=True)
    if rec["status"] != "ok":
        kept = f"; the run up to it is saved in {args.out}" if args.out else ""
        print(f"ditsmc run: the run diverged at step {rec['diverged_at']} ({rec['cause']}){kept}; exit code 1",
              file=sys.stderr)
        return EXIT_DIVERGED
    return EXIT_OK
