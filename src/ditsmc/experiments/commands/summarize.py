"""``ditsmc summarize STORE [--json]``: per grid point and metric, mean, standard deviation and
95 % confidence interval over the seeds."""

from __future__ import annotations

import argparse
import json

from . import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("store", metavar="STORE", help="a store written by ditsmc sweep or ditsmc run --out")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    from ..store import Store, StoreError
    from ..summary import format_table, summarize

    try:
        store = Store.read(args.store)
        groups = summarize(store)
    except StoreError as exc:
        return fail("summarize", exc)
    planned = store.manifest.get("runs_planned")
    done = sum(g.runs for g in groups)
    if args.json:
        print(json.dumps({"store": str(store.root), "runs_planned": planned, "runs_done": done,
                          "swept_keys": store.manifest.get("swept_keys", []),
                          "ci": "95 % of the mean, Student t over the ok runs' seeds",
                          "groups": [g.as_dict() for g in groups]}, indent=1))
    else:
        print(f"{store.root}: {done} of {planned} runs; mean ± 95 % CI half-width (Student t) and (std) over seeds")
        print(format_table(groups))
    return 0
