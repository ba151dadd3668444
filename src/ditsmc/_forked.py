"""One function call computed in a forked child process while the caller goes on.

``ditsmc reproduce`` runs part of its Python-engine runs ("Beyond the paper") this way, on the
second core, beside the seed batch's threads and the figure-drawing processes.  The child is a
copy of this process (nothing is imported or pickled on the way in); only the return value
comes back, pickled through a pipe from the child this process forked (no file is unpickled).
Like the figure-drawing processes (:mod:`ditsmc.figures`), the child ignores Ctrl-C (the parent
stops it) and, on Linux, is killed by the kernel when the parent dies.
"""

from __future__ import annotations

import ctypes
import os
import pickle
import signal
import sys
import threading
import traceback
from collections.abc import Callable
from typing import Any

__all__ = ["Forked", "can_fork", "compile_beside"]


def can_fork() -> bool:
    """Whether :class:`Forked` may fork here: a platform with ``os.fork`` and no other thread
    running in this process (a lock held by another thread at the fork would stay held in the
    child forever)."""
    return hasattr(os, "fork") and threading.active_count() == 1


def compile_beside(child: Callable[[], object], parent: Callable[[], object]) -> bool:
    """Run ``child()`` in a forked child process while this process runs ``parent()``; for
    compiling two halves of an engine into numba's on-disk cache on two cores (the two halves
    must go to different cache files, so that no file has two writers).

    The child ignores Ctrl-C (the parent's to handle) and leaves by ``os._exit`` (no atexit
    handlers, no buffers flushed twice); if ``parent()`` raises or is interrupted, the child is
    killed and waited for, and the exception goes on.  Use only where :func:`can_fork` is true.
    Returns whether ``child()`` returned without an exception.
    """
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            child()
            code = 0
        finally:
            os._exit(code)
    try:
        parent()
        _, status = os.waitpid(pid, 0)
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        raise
    return os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0


class Forked:
    """``fn(*args)`` computed in a forked child, started at construction.

    :meth:`result` waits for it and returns its value (or raises ``RuntimeError`` with the
    child's traceback); :meth:`close` (``with`` does it) stops a child still running.  Use only
    where :func:`can_fork` is true.
    """

    def __init__(self, fn: Callable[..., Any], /, *args: Any) -> None:
        if not can_fork():
            raise RuntimeError("Forked needs os.fork and no other thread running")
        read, write = os.pipe()
        for stream in (sys.stdout, sys.stderr):  # nothing buffered here is written twice
            stream.flush()
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:  # the child: compute, send, and leave without running the parent's cleanup
            status = 0
            try:
                os.close(read)
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                _die_with(parent)
                try:
                    payload = pickle.dumps((True, fn(*args)), protocol=pickle.HIGHEST_PROTOCOL)
                except BaseException:
                    payload = pickle.dumps((False, traceback.format_exc()))
                with os.fdopen(write, "wb") as fh:
                    fh.write(payload)
            except BaseException:
                status = 1
            finally:
                os._exit(status)
        os.close(write)
        self._pid: int | None = pid
        self._read: int | None = read

    def result(self) -> Any:
        """Wait for the child and return ``fn(*args)``.

        Raises
        ------
        RuntimeError
            The child raised (its traceback is the message) or died without answering.
        """
        if self._read is None:
            raise RuntimeError("Forked.result: already collected or closed")
        with os.fdopen(self._read, "rb") as fh:
            self._read = None
            data = fh.read()  # until the child closes its end: done, or dead
        _, status = os.waitpid(self._pid, 0)
        self._pid = None
        if not data:
            raise RuntimeError(f"the forked process ended without a result (wait status {status})")
        ok, value = pickle.loads(data)
        if not ok:
            raise RuntimeError(f"the forked process failed:\n{value}")
        return value

    def close(self) -> None:
        """Stop the child if it still runs, and release it (idempotent)."""
        if self._read is not None:
            os.close(self._read)
            self._read = None
        if self._pid is not None:
            try:
                os.kill(self._pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(self._pid, 0)
            self._pid = None

    def __enter__(self) -> Forked:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _die_with(parent: int) -> None:
    """In the child: be killed when ``parent`` dies (Linux ``prctl(PR_SET_PDEATHSIG)``), and leave
    at once if it died before that took effect."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(1)
