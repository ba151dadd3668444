"""Saying so when a compiled kernel is about to be compiled (numba's on-disk cache is cold).

A first run in a fresh environment spends seconds compiling before its first step; without a
word it looks hung.  :func:`announce_compile` prints one line on stderr before such a compilation,
at most once per kernel and process.
"""

from __future__ import annotations

import sys

__all__ = ["announce_compile", "will_compile"]

_announced: set[int] = set()


def will_compile(kernel: object) -> bool:
    """Whether calling ``kernel`` (a numba dispatcher) compiles it: nothing is loaded in this
    process and numba's on-disk cache holds nothing for its current source and this process's
    CPU target (an entry's key holds numba's ``magic_tuple``: triple, CPU name and features, so
    a kernel cached with the other vector width of :mod:`ditsmc._wide` does not count).

    Reads numba's cache index through numba internals (``Dispatcher._cache``); where they cannot
    be read, True: better to announce a compilation that does not come than to stay silent.
    """
    if getattr(kernel, "signatures", None):
        return False
    try:
        target = kernel.targetctx.codegen().magic_tuple()
        return not any(key[1] == target for key in kernel._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 -- any change in numba's internals
        return True


def announce_compile(kernel: object, what: str, seconds: str) -> None:
    """Print ``ditsmc: compiling WHAT (first run only ...)`` on stderr if ``kernel`` will compile."""
    if id(kernel) in _announced or not will_compile(kernel):
        return
    _announced.add(id(kernel))
    print(f"ditsmc: compiling {what} (first run only: numba caches it for the next runs; {seconds})",
          file=sys.stderr, flush=True)
