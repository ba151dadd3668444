"""ditsmc._forked: one call computed in a forked child (ditsmc reproduce's share of "Beyond the paper")."""

import os
import threading
import time

import numpy as np
import pytest

from ditsmc._forked import Forked, can_fork

pytestmark = pytest.mark.skipif(not can_fork(), reason="no fork here, or another thread runs")


def _pid_and_sum(a):
    return os.getpid(), float(np.sum(a))


def _fails():
    raise ValueError("planted failure")


def test_the_value_comes_back_from_another_process():
    """The child sees the parent's data (a copy: nothing is pickled on the way in) and returns
    its value through the pipe; it ran in another process."""
    a = np.arange(10.0)
    with Forked(_pid_and_sum, a) as job:
        pid, total = job.result()
    assert pid != os.getpid() and total == 45.0
    with pytest.raises(RuntimeError, match="already collected"):
        job.result()


def test_a_failure_in_the_child_is_raised_here_with_its_traceback():
    with Forked(_fails) as job, pytest.raises(RuntimeError, match=r"(?s)forked process failed.*ValueError: planted failure"):
        job.result()


def test_close_stops_a_child_still_running_and_refuses_to_fork_beside_a_thread():
    job = Forked(time.sleep, 60)
    t0 = time.perf_counter()
    job.close()
    job.close()  # idempotent
    assert time.perf_counter() - t0 < 5
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert not can_fork()
        with pytest.raises(RuntimeError, match="no other thread"):
            Forked(_fails)
    finally:
        stop.set()
        t.join()
