"""The comparison of estimators and baselines (ditsmc.comparison) and its report section."""

import math

import numpy as np
import pytest

from ditsmc import comparison as C
from ditsmc.report import _beyond_section


def test_estimators_alone_rank_as_their_equations_say():
    rows = {r.label: r for r in C.estimator_response(duration=2.0)}
    assert set(rows) == {"tde", "filtered-tde", "momentum", "eso"}
    # one-step delay: back within 10 % of a step after one sample, lag of about half a sample + 1
    assert rows["tde"].step_settle == C.PAPER_TS
    # first-order at the bandwidth: 10 % after ln(10) / bandwidth (to the next sample, one of delay)
    for name in ("filtered-tde", "momentum"):
        assert abs(rows[name].step_settle - math.log(10) / C.BANDWIDTH) <= 0.025, name
    # at rest with 1e-4 rad angle noise: the delay estimate differences the angle; the momentum
    # observer sees it only through M(q), C and G -- at least 100x quieter
    assert rows["momentum"].rest_std * 100 < rows["tde"].rest_std
    assert rows["filtered-tde"].rest_std < rows["tde"].rest_std


def test_tracking_rows_and_step_load_on_a_short_run():
    rows = C.tracking(duration=3.0, transient=1.0, labels=["ADITSMC + momentum", "computed torque"])
    assert [r.label for r in rows] == ["ADITSMC + momentum", "computed torque"]
    assert all(r.status == "ok" and r.engine == "python" and r.us_per_step > 0 for r in rows)
    table = C.format_tracking(rows, transient=1.0)
    assert "ADITSMC + momentum" in table and "after 1 s" in table
    back = C.step_load_recovery("PID + gravity", at=1.0, after=2.0)
    assert 0.0 < back < 2.0


def test_report_section_renders_every_table():
    b = C.run_beyond(horizon=1.0)
    assert b.duration == 1.0 and b.transient == 0.5
    text = "\n".join(_beyond_section(b))
    for label in [*C.DESIGNS, *C.PAPER_DESIGNS, "momentum", "eso"]:
        assert label in text, label
    assert np.isfinite([r.iafv for r in b.noisy]).all()


def test_a_forked_share_gives_the_comparison_computed_here():
    """start_beyond(fork=True) computes FORKED_SHARE in a forked process (ditsmc reproduce): every
    number equals run_beyond's but the timed us/step and the elapsed wall time; the rows keep
    their order.  Run in a fresh interpreter: the fork needs a process where no other thread runs
    (earlier tests may leave some here)."""
    import os
    import subprocess
    import sys

    if not hasattr(os, "fork"):
        pytest.skip("no fork on this platform")
    code = """
from dataclasses import replace
from ditsmc import comparison as C
here = C.run_beyond(horizon=1.0)
with C.start_beyond(horizon=1.0, fork=True) as run:
    assert run.forked
    there = run.finish()
untimed = lambda rows: [replace(r, us_per_step=0.0) for r in rows]
assert untimed(there.extended) == untimed(here.extended) and untimed(there.noisy) == untimed(here.noisy)
assert there.estimators == here.estimators and (there.duration, there.transient) == (here.duration, here.transient)
assert {label for part, label in C.FORKED_SHARE} <= {r.label for r in there.noisy}
print("equal")
"""
    src = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0 and done.stdout.strip() == "equal", done.stderr


def test_compare_cli_names_bad_options(capsys):
    from ditsmc.cli import main

    for argv, name in ((["--duration", "-1"], "--duration"), (["--sweep", "x"], "--sweep"),
                       (["--velocity-filter", "50"], "--velocity-filter applies only to --velocity difference"),
                       (["--velocity", "difference", "--velocity-filter", "-1"], "--velocity-filter must be > 0"),
                       (["--angle-noise", "-1"], "--angle-noise must be >= 0"),
                       (["--angle-noise", "nan"], "--angle-noise must be finite"),
                       # read as 1,2 and run; simulate's memory error from inside the runs (exit 70)
                       (["--sweep", "1e-4,,1e-3"], "--sweep must be comma-separated numbers with none empty"),
                       (["--duration", "1e12"], "--duration 1e+12 s (100,000,000,000,000 steps")):
        assert main(["compare", *argv]) == 2
        err = capsys.readouterr().err
        assert name in err and "Traceback" not in err
