"""Whether an exception is a Ctrl-C in disguise.

A SIGINT that arrives while a numba-compiled function runs is raised by CPython when the call
returns, as ``SystemError: CPUDispatcher(...) returned a result with an exception set`` with the
KeyboardInterrupt as its cause.  The commands treat that as the interruption it is (exit 130,
one line), not as a bug.
"""

from __future__ import annotations

__all__ = ["is_interrupt"]


def is_interrupt(exc: BaseException) -> bool:
    """True if ``exc`` is a KeyboardInterrupt or was caused by one (its ``__cause__`` or
    ``__context__`` chain holds one)."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False
