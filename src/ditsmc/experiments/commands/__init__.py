"""The experiment subcommands of ``ditsmc``: ``run``, ``sweep``, ``summarize``, ``plot``.

Each module has ``add_arguments(parser)`` and ``run(args) -> int`` (see :mod:`ditsmc.cli`).
Exit codes: 0 done, 1 a run or the cluster failed (finished runs are kept) -- and for ``run``,
its one run diverged (printed with its step and cause, saved with ``--out``); a sweep's diverged
runs are results, recorded in the store, and it exits 0 -- 2 a bad file, option or store
(nothing written), 130 interrupted.
"""

from __future__ import annotations

import sys


def fail(command: str, message: object, code: int = 2) -> int:
    """Print one line ``ditsmc COMMAND: message`` on stderr and return ``code``."""
    text = " ".join(str(message).split("\n"))
    print(f"ditsmc {command}: {text}", file=sys.stderr)
    return code
