"""``ditsmc plot STORE``: box plots over the seeds (one swept key), heat maps (two), lines with
95 % confidence bands; PNG files in ``STORE/plots/``."""

from __future__ import annotations

import argparse

from . import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("store", metavar="STORE", help="a store written by ditsmc sweep")
    parser.add_argument("--out", metavar="DIR", help="where the PNG files go (default STORE/plots)")


def run(args: argparse.Namespace) -> int:
    from ..plot import plot_store
    from ..store import Store, StoreError

    try:
        paths = plot_store(Store.read(args.store), out_dir=args.out)
    except StoreError as exc:
        return fail("plot", exc)
    for p in paths:
        print(p)
    return 0
