"""Ctrl-C during a compiled call: numba's dispatcher hands it back as a SystemError caused by the
KeyboardInterrupt; the step and the commands treat it as the interruption it is."""

from __future__ import annotations

import numpy as np
import pytest

import ditsmc
from ditsmc import cli
from ditsmc._interrupt import is_interrupt
from ditsmc.controllers import _compiled


def _disguised() -> SystemError:
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise SystemError("CPUDispatcher(<function contract_step>) returned a result with an exception set") from ki
    except SystemError as exc:
        return exc


def test_is_interrupt_follows_the_cause_chain():
    assert is_interrupt(KeyboardInterrupt())
    assert is_interrupt(_disguised())
    assert not is_interrupt(SystemError("a real one"))
    try:
        try:
            raise ValueError("x")
        except ValueError:
            raise SystemError("y")  # context, not a Ctrl-C
    except SystemError as exc:
        assert not is_interrupt(exc)


def test_step_turns_the_disguised_interrupt_back_into_keyboardinterrupt(monkeypatch):
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01))
    x = np.array([0.3, -0.2, 0.1, 0.05])
    ctrl.step(x, x, x)  # the compiled step is built

    def interrupted(*args):
        raise _disguised()

    monkeypatch.setattr(_compiled, "contract_step", interrupted)
    with pytest.raises(KeyboardInterrupt):
        ctrl.step(x, x, x)

    def broken(*args):
        raise SystemError("a real one")

    monkeypatch.setattr(_compiled, "contract_step", broken)
    with pytest.raises(SystemError, match="a real one"):
        ctrl.step(x, x, x)


def test_the_cli_says_interrupted_not_internal_error(monkeypatch, capsys):
    from ditsmc import reproduce

    def run(args):
        raise _disguised()

    monkeypatch.setattr(reproduce, "run", run)
    code = cli.main(["reproduce", "--out", "unused", "--quiet"])
    assert code == 130
    assert capsys.readouterr().err == "ditsmc reproduce: interrupted\n"


# ---------------------------------------------------------------- Ctrl-C while the drawing processes fork
needs_sigmask = pytest.mark.skipif(not hasattr(__import__("signal"), "pthread_sigmask"), reason="needs pthread_sigmask")


def _main_thread_sigint():
    # to the main thread, which blocks it (a signal to the process may go to another thread that
    # earlier tests left running, and from there interrupt this one at once: not lost either)
    import signal
    import threading

    signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)


@needs_sigmask
def test_a_ctrl_c_while_the_drawing_processes_fork_is_delivered_after_not_lost():
    """A SIGINT sent inside ``figures._children_ignore_sigint`` (where the drawing processes are
    forked) arrives as KeyboardInterrupt as the block ends; it used to be ignored there and lost
    (the run then exited 0).  The parent's own mask is as before."""
    import signal
    import time

    from ditsmc import figures

    mask = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    reached_end = False
    with pytest.raises(KeyboardInterrupt):
        with figures._children_ignore_sigint():
            _main_thread_sigint()
            time.sleep(0.05)  # blocked: nothing happens yet
            reached_end = True
    assert reached_end
    assert signal.pthread_sigmask(signal.SIG_BLOCK, set()) == mask


@needs_sigmask
def test_drawing_processes_ignore_ctrl_c_and_one_landing_as_they_start_stops_them(monkeypatch):
    """``figures._drawing_pool``: its processes ignore SIGINT (one sent to a worker leaves it
    working); a SIGINT that lands while they are forked raises KeyboardInterrupt as they start,
    and the pool is terminated, not left running idle."""
    import multiprocessing
    import os
    import signal

    from ditsmc import figures

    pool = figures._drawing_pool(1)
    try:
        (child,) = pool._pool
        os.kill(child.pid, signal.SIGINT)
        assert pool.apply(os.getpid, ()) == child.pid  # still there, still working
    finally:
        pool.terminate()
        pool.join()

    ctx = multiprocessing.get_context("fork")
    made = []

    def pool_then_ctrl_c(*args, **kwargs):
        made.append(type(ctx).Pool(ctx, *args, **kwargs))
        _main_thread_sigint()
        return made[-1]

    monkeypatch.setattr(ctx, "Pool", pool_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        figures._drawing_pool(2)
    (started,) = made
    assert len(started._pool) == 2 and not any(w.is_alive() for w in started._pool)
