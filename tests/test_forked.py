"""ditsmc._forked: one call computed in a forked child (ditsmc reproduce's share of "Beyond the paper").

Forked refuses to fork beside another thread, and earlier tests may leave threads in this process
(Dask's, say): the checks run in a fresh interpreter, where only its main thread runs.
"""

import os
import subprocess
import sys
import textwrap

import pytest

SRC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork on this platform")


def _run(body: str) -> str:
    code = textwrap.dedent('''
        import os, sys, threading, time
        import numpy as np
        from ditsmc._forked import Forked, can_fork

        def pid_and_sum(a):
            return os.getpid(), float(np.sum(a))

        def fails():
            raise ValueError("planted failure")
    ''') + textwrap.dedent(body)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_value_comes_back_from_another_process():
    """The child sees the parent's data (a copy: nothing is pickled on the way in) and returns
    its value through the pipe; it ran in another process; a result is collected once."""
    out = _run('''
        with Forked(pid_and_sum, np.arange(10.0)) as job:
            pid, total = job.result()
        assert pid != os.getpid() and total == 45.0, (pid, total)
        try:
            job.result()
        except RuntimeError as exc:
            assert "already collected" in str(exc)
            print("ok")
    ''')
    assert out.strip() == "ok"


def test_a_failure_in_the_child_is_raised_here_with_its_traceback():
    out = _run('''
        with Forked(fails) as job:
            try:
                job.result()
            except RuntimeError as exc:
                print(exc)
    ''')
    assert "forked process failed" in out and "ValueError: planted failure" in out and "Traceback" in out


def test_close_stops_a_child_still_running_and_refuses_to_fork_beside_a_thread():
    out = _run('''
        job = Forked(time.sleep, 60)
        t0 = time.perf_counter()
        job.close()
        job.close()  # idempotent
        assert time.perf_counter() - t0 < 5
        stop = threading.Event()
        t = threading.Thread(target=stop.wait)
        t.start()
        assert not can_fork()
        try:
            Forked(fails)
        except RuntimeError as exc:
            assert "no other thread" in str(exc)
            print("refused")
        stop.set()
        t.join()
        assert can_fork()
    ''')
    assert out.strip() == "refused"
