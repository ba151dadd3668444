"""``ditsmc plot STORE``: box plots over the seeds (one swept key), heat maps (two), lines with
95 % confidence bands; PNG files in ``STORE/plots/``."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("store", metavar="STORE", help="a store written by ditsmc sweep")
    parser.add_argument("--out", metavar="DIR", help="where the PNG files go (default STORE/plots)")


def run(args: argparse.Namespace) -> int:
    from ..plot import plot_store
    from ..store import Store, StoreError

    if args.out is not None:
        problem = _not_a_directory(Path(args.out))
        if problem:
            return fail("plot", f"--out {args.out}: {problem}")
    try:
        paths = plot_store(Store.read(args.store), out_dir=args.out)
    except StoreError as exc:
        return fail("plot", exc)
    except OSError as exc:  # a full disk, say: the figures written so far stay
        return fail("plot", f"could not write the figures: {type(exc).__name__}: {exc}", 1)
    for p in paths:
        print(p)
    return 0


def _not_a_directory(out: Path) -> str | None:
    """Why ``out`` cannot hold the figures (it is a file, or under one), else None."""
    if out.exists():
        return None if out.is_dir() else "exists and is not a directory"
    ancestor = out.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    return None if ancestor.is_dir() else f"is under {ancestor}, which is not a directory"
