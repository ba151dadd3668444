"""The command line: one line on stderr for whatever goes wrong, never a traceback; the checks
that run before any simulation; Ctrl-C and a killed parent; honest progress."""

import contextlib
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from ditsmc import reproduce
from ditsmc.cli import main

SRC = Path(__file__).resolve().parents[1] / "src"


def _env(**extra):
    env = dict(os.environ, PYTHONPATH=f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    env.update(extra)
    return env


def _cli(*argv, **kw):
    return subprocess.run([sys.executable, "-m", "ditsmc", *argv], capture_output=True, text=True,
                          env=_env(), timeout=120, **kw)


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if anything gets simulated: the checks must come first."""
    def refuse(*args, **kwargs):
        raise AssertionError("a simulation ran before the options were checked")
    monkeypatch.setattr(reproduce, "simulate_plan", refuse, raising=False)
    monkeypatch.setattr(reproduce, "simulate_runs", refuse)


# ---------------------------------------------------------------------- the top level
def test_python_m_ditsmc_is_the_cli():
    done = _cli("--version")
    assert done.returncode == 0 and done.stdout.strip() == "ditsmc 0.1.0", done.stderr


def test_top_level_help_reads_as_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "``" not in out and "reproduce" in out and "check" in out


@pytest.mark.parametrize("command", ["reproduce", "check"])
def test_an_unknown_option_after_a_subcommand_shows_that_subcommands_usage(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--no-such-option"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: ditsmc {command} ")
    assert f"ditsmc {command}: error: unrecognized arguments: --no-such-option" in err


def test_reproduce_help_has_an_exit_status_table(capsys):
    with pytest.raises(SystemExit):
        main(["reproduce", "--help"])
    out = capsys.readouterr().out
    table = out[out.index("exit status:"):]
    for status in ("0", "1", "2", "4", "70", "130"):
        assert re.search(rf"^  {status} +\S", table, flags=re.M), status
    assert "``" not in out and "--quiet" in out


def test_a_bug_is_still_one_line_with_exit_70(capsys, monkeypatch):
    def bug(args):
        raise ZeroDivisionError("deep inside")
    monkeypatch.setattr(reproduce, "run", bug)
    assert main(["reproduce"]) == 70
    err = capsys.readouterr().err
    assert err.strip() == ("ditsmc reproduce: internal error: ZeroDivisionError: deep inside (please report it; "
                           "DITSMC_TRACEBACK=1 shows where it happened)")
    monkeypatch.setenv("DITSMC_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        main(["reproduce"])


def test_a_closed_stdout_ends_quietly_with_exit_141():
    code = ("import sys, ditsmc.reproduce as r\n"
            "r.run = lambda args: [print('x' * 10000, flush=True) for _ in range(1000)]\n"
            "from ditsmc.cli import main\nsys.exit(main(['reproduce']))\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    proc.stdout.read(10)
    proc.stdout.close()  # what `| head` does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141 and err == ""


# ---------------------------------------------------------------------- options, before anything runs
def _one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("ditsmc reproduce: error: ") and "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("argv, option", [
    (["--horizon", "-1"], "--horizon"), (["--horizon", "nan"], "--horizon"), (["--horizon", "inf"], "--horizon"),
    (["--horizon", "0.01"], "--horizon"), (["--noise", "-0.1"], "--noise"), (["--noise", "inf"], "--noise"),
    (["--jobs", "0"], "--jobs"), (["--seed", "-1"], "--seed"), (["--noise-levels", "0,-1"], "--noise-levels"),
    (["--noise-levels", "0,nan"], "--noise-levels"),
])
def test_a_bad_value_is_one_line_naming_the_option_and_nothing_else(tmp_path, capsys, no_simulation, argv, option):
    rc = main(["reproduce", "--out", str(tmp_path / "x"), *argv])
    captured = capsys.readouterr()
    assert rc == 2
    line = _one_error_line(captured.err)
    assert option in line
    assert "formulation," not in captured.err  # the banner does not echo the bad value first
    assert captured.out == "" and not (tmp_path / "x").exists()


@pytest.mark.parametrize("text", ["0,,1", "0,", ",0.02", " , "])
def test_noise_levels_with_an_empty_item_are_refused(text, capsys, no_simulation):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--noise-levels", text])
    assert exc.value.code == 2
    assert "argument --noise-levels" in capsys.readouterr().err


def test_empty_noise_levels_mean_none():
    assert reproduce._levels("") == () and reproduce._levels("0, 0.02") == (0.0, 0.02)


@pytest.mark.parametrize("horizon", ["1e9", "1e300", "1.7e308"])
def test_a_horizon_too_long_for_the_memory_is_one_line_with_the_memory_it_needs(horizon, tmp_path, capsys,
                                                                                no_simulation):
    rc = main(["reproduce", "--horizon", horizon, "--out", str(tmp_path / "x")])
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2
    assert line.startswith(f"ditsmc reproduce: error: --horizon {float(horizon):g} s needs about ")
    assert re.search(r"needs about (\S+ [kMGTPE]?B|more than 1e308 B) of memory", line), line
    assert "available" in line and not (tmp_path / "x").exists()


def test_the_library_refuses_the_same_horizon_before_simulating(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("simulated before checking the memory")
    monkeypatch.setattr(reproduce, "simulate_batch", refuse)
    with pytest.raises(ValueError, match=r"^horizon 1e\+09 s needs about .* of memory"):
        reproduce.run_study(horizon=1e9)


def test_memory_needed_counts_the_bytes_a_kept_run_holds():
    """The estimate's bytes per kept sample equal what a real result holds (its arrays'
    nbytes, counted here); the runs in flight add what the engine holds while building them."""
    from ditsmc.batch import _RESULT_STEP, batch_memory

    spec = reproduce.RunSpec(controller="ADITSMC", horizon=3.0)
    (r,) = reproduce.simulate_runs([spec], workers=1)
    res = r.result
    held = sum(a.nbytes for a in (res.t, res.x, res.xr, res.u, res.d, *res.internals.values()))
    assert held == _RESULT_STEP * 300
    assert reproduce.memory_needed([spec, spec], workers=2) == batch_memory(1, 300, keep_trajectories=True)
    long = reproduce.RunSpec(controller="DSMC", horizon=6.0)
    assert reproduce.memory_needed([spec, long], workers=1) == (_RESULT_STEP * 300
                                                               + batch_memory(1, 600, keep_trajectories=True))
    huge = reproduce.RunSpec(controller="DSMC", horizon=1.7e308)
    assert reproduce.memory_needed([huge]) > 10**300  # an exact int, no overflow


@pytest.mark.parametrize("make, why", [
    (lambda d: (d / "file").write_text("mine") and d / "file", "exists and is not a directory"),
    (lambda d: Path("/dev/null"), "exists and is not a directory"),
    (lambda d: (d / "file").write_text("mine") and d / "file" / "sub", "which is not a directory"),
    (lambda d: "", "must name a directory"),
    (lambda d: Path("."), "current directory"),
    (lambda d: (d / "mine").mkdir() or (d / "mine" / "notes.txt").write_text("keep") and d / "mine",
     "'notes.txt', which a run did not write"),
    (lambda d: (d / "mine").mkdir() or (d / "mine" / "runs").mkdir() or (d / "mine" / "runs" / "a.txt").write_text(
        "keep") and d / "mine", "'runs/a.txt'"),
])
def test_an_out_that_cannot_hold_the_output_is_refused_before_any_simulation(tmp_path, capsys, monkeypatch,
                                                                           no_simulation, make, why):
    monkeypatch.chdir(tmp_path)
    out = make(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    rc = main(["reproduce", "--horizon", "2", "--no-claims-map", "--out", str(out)])
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2 and "--out" in line and why in line, line
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before  # nothing touched


def _unprivileged(fn):
    """``fn()`` as a user that permission bits bind (tests often run as root, whom they do not):
    in a forked child that drops to uid/gid 65534, returning what ``fn`` returns (JSON)."""
    if os.geteuid() != 0:
        return fn()
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover -- the child
        try:
            os.close(read)
            os.setgid(65534)
            os.setuid(65534)
            os.write(write, json.dumps(fn()).encode())
        finally:
            os._exit(0)
    os.close(write)
    with os.fdopen(read) as fh:
        data = fh.read()
    os.waitpid(pid, 0)
    return json.loads(data)


@pytest.mark.parametrize("sub", ["", "new"])
def test_a_read_only_out_is_refused(sub, no_simulation):
    cwd = os.getcwd()
    base = Path(tempfile.mkdtemp())
    try:
        base.chmod(0o755)
        ro = base / "ro"
        ro.mkdir(mode=0o555)
        ro.chmod(0o555)
        out = ro / sub if sub else ro

        def attempt():
            os.chdir(base)
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                rc = main(["reproduce", "--horizon", "2", "--no-claims-map", "--out", str(out)])
            return rc, err.getvalue()

        rc, err = _unprivileged(attempt)
        line = _one_error_line(err)
        assert rc == 2 and "--out" in line and ("read-only" in line or "cannot create files" in line), line
        assert list(ro.iterdir()) == []
    finally:
        os.chdir(cwd)
        (base / "ro").chmod(0o755)
        shutil.rmtree(base)


# ---------------------------------------------------------------------- interrupted, killed
def _children(pid):
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                status = Path(f"/proc/{entry}/status").read_text()
            except OSError:
                continue
            if re.search(rf"^PPid:\s+{pid}$", status, flags=re.M):
                kids.append(int(entry))
    return kids


def _running(pid):
    try:
        return "\nState:\tZ" not in Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False


def _start_reproduce(out, *extra, **env):
    return subprocess.Popen([sys.executable, "-m", "ditsmc", "reproduce", "--horizon", "30", "--noise-levels", "",
                             "--no-claims-map", "--jobs", "2", "--out", str(out), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=_env(**env), start_new_session=True)


#: What ``ditsmc reproduce`` logs once :func:`ditsmc.figures.draw_ahead` has returned: the drawing
#: processes run, and the parent no longer holds SIGINT back (it blocks it while it forks them; a
#: Ctrl-C inside that window arrives as the window ends, which tests/test_interrupt.py checks).
DRAWING = re.compile(r"\] drawing \d+ figures in 2 processes, beside what follows\n")  # the whole line:
# tqdm.write writes the newline apart from the text


def _wait_for_drawing_processes(proc, timeout=120.0):
    """Read ``proc``'s stderr up to the line :data:`DRAWING` and return (the text read, the
    drawing processes: two children besides the forked share of "Beyond the paper").  Waiting
    for the line, not for the children to appear, is what makes the tests below deterministic:
    the children appear inside the window in which the parent blocks SIGINT.  Read from the
    descriptor (not the text file object, whose read-ahead ``communicate`` would not see)."""
    import select

    fd, data, end = proc.stderr.fileno(), b"", time.monotonic() + timeout
    while not DRAWING.search(data.decode(errors="replace")):
        ready, _, _ = select.select([fd], [], [], max(end - time.monotonic(), 0.0))
        chunk = os.read(fd, 65536) if ready else b""
        if not chunk:  # EOF (the run ended) or the timeout
            proc.kill()
            pytest.fail(f"no drawing line: {data.decode(errors='replace')}{proc.communicate()}")
        data += chunk
    kids = _children(proc.pid)
    if len(kids) < 2:
        proc.kill()
        pytest.fail(f"the figures were not drawn in two processes: {kids} {data.decode()}{proc.communicate()}")
    return data.decode(), kids


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc to find the drawing processes")
def test_ctrl_c_while_drawing_is_one_line_exit_130_and_leaves_nothing_half_written(tmp_path):
    out, tmp = tmp_path / "paper", tmp_path / "tmp"
    tmp.mkdir()
    proc = _start_reproduce(out, TMPDIR=str(tmp))  # the figures drawn ahead go to a temporary directory
    head, kids = _wait_for_drawing_processes(proc)
    assert sum(map(_running, kids)) >= 2  # still drawing when the Ctrl-C comes
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C does: the whole foreground process group
    stdout, rest = proc.communicate(timeout=60)
    stderr = head + rest
    assert proc.returncode == 130, stderr
    assert stderr.splitlines()[-1] == "ditsmc reproduce: interrupted"
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr and stdout == ""
    end = time.monotonic() + 5
    while any(_running(k) for k in kids) and time.monotonic() < end:
        time.sleep(0.02)
    assert not any(_running(k) for k in kids)  # the drawing processes were stopped
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [tmp]  # no staging sibling, no figures/.*.tmp anywhere
    assert list(tmp.iterdir()) == []  # nor the figures drawn ahead


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc to find the drawing processes")
def test_the_drawing_processes_end_with_their_parent(tmp_path):
    out = tmp_path / "paper"
    proc = _start_reproduce(out)
    _, kids = _wait_for_drawing_processes(proc)
    assert sum(map(_running, kids)) >= 2
    proc.kill()  # SIGKILL: the parent gets no chance to stop them
    proc.communicate(timeout=60)
    end = time.monotonic() + 5
    while any(_running(k) for k in kids) and time.monotonic() < end:
        time.sleep(0.02)
    assert not any(_running(k) for k in kids)
    written = sorted(tmp_path.rglob("*"))
    time.sleep(1.0)
    assert sorted(tmp_path.rglob("*")) == written  # nobody writes on
    assert not out.exists()  # the half-built output never took the directory's place


# ---------------------------------------------------------------------- progress
@pytest.fixture
def no_writing(monkeypatch):
    """Skip the figures and the report: these tests are about what comes before."""
    monkeypatch.setattr(reproduce, "write_outputs", lambda study, out, **kw: {
        "files": [], "figures": {}, "times": {"figures": 0.0, "report": 0.0, "data": 0.0}})


def test_progress_is_a_live_bar_on_a_terminal(tmp_path):
    """A real terminal (a pty) on stderr: tqdm's bar, redrawn in place, beside a line per run.
    Stopped by Ctrl-C once the simulations are done (the figures are not the point here)."""
    import fcntl
    import pty
    import struct
    import termios

    main_fd, tty_fd = pty.openpty()
    fcntl.ioctl(tty_fd, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 150, 0, 0))  # 40 x 150 characters
    proc = subprocess.Popen([sys.executable, "-m", "ditsmc", "reproduce", "--horizon", "2", "--noise-levels", "",
                             "--no-claims-map", "--out", str(tmp_path / "paper")], stdout=subprocess.DEVNULL, stderr=tty_fd,
                            env=_env(), start_new_session=True)
    os.close(tty_fd)
    shown = b""
    while b"simulations done" not in shown:
        try:
            data = os.read(main_fd, 4096)
        except OSError:  # EIO: the other end is closed
            data = b""
        if not data:
            break
        shown += data
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=60)
    os.close(main_fd)
    text = shown.decode(errors="replace")
    # tqdm's bar, redrawn in place
    assert re.search(r"\r(simulating|compiling the engine): +\d+%\|[^\r]*\| *\d/9", text), text
    assert "run  9/9:" in text and "simulations done" in text


class _Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.parametrize("quiet", [False, True])
def test_quiet_silences_the_bar_and_the_lines(quiet, tmp_path, monkeypatch, no_writing):
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    rc = main(["reproduce", "--horizon", "0.5", "--noise-levels", "", "--no-claims-map", "--out", str(tmp_path / "p"),
               *(["--quiet"] if quiet else [])])
    assert rc == 0
    if quiet:
        assert err.getvalue() == ""
    else:
        assert re.search(r"\d+%\|[^\r]*\| *\d/9", err.getvalue()) and "run  9/9:" in err.getvalue()


def test_the_first_run_says_the_engine_is_compiling(tmp_path, capsys, monkeypatch, no_writing):
    monkeypatch.setattr(reproduce, "_engine_will_compile", lambda: True)
    rc = main(["reproduce", "--horizon", "0.5", "--noise-levels", "", "--no-claims-map", "--out", str(tmp_path / "p")])
    err = capsys.readouterr().err
    assert rc == 0
    assert err.index("compiling the simulation engine (first run only") < err.index("run  1/")


def test_the_engine_compiles_only_without_a_cache(tmp_path):
    """Asked in fresh processes: with an empty numba cache the engine will compile; with the
    cache that a run here has filled, it will not.  And not in a process that has it loaded."""
    reproduce.simulate_runs([reproduce.RunSpec(controller="ADITSMC", horizon=0.05)], workers=1)
    assert reproduce._engine_will_compile() is False
    probe = [sys.executable, "-c", "from ditsmc import reproduce; print(reproduce._engine_will_compile())"]
    cold = subprocess.run(probe, capture_output=True, text=True, env=_env(NUMBA_CACHE_DIR=str(tmp_path)), timeout=120)
    assert cold.stdout.strip() == "True", cold.stderr
    warm = subprocess.run(probe, capture_output=True, text=True, env=_env(), timeout=120)
    assert warm.stdout.strip() == "False", warm.stderr


# ---------------------------------------------------------------------- values that start with a minus sign
@pytest.mark.parametrize("argv, option, says", [
    (["check", "--alpha", "-17/19"], "--alpha", "alpha must lie in (0, 1), got -17/19"),
    (["check", "--lambda1", "-0.5,0.3"], "--lambda1", "lambda1 must be finite and > 0 on every joint"),
    (["check", "--beta", "-1e-3"], "--beta", "beta must be > 0, got -0.001"),
    (["check", "--linearization", "fixed", "--q-op", "-1e-3", "-inf"], "--q-op", "q_op must be finite"),
    (["check", "--payload", "-2e0"], "--payload", ""),
    (["reproduce", "--noise-levels", "-0.1,0.2"], "--noise-levels", "must be >= 0, got -0.1"),
    (["reproduce", "--noise", "-1e-3"], "--noise", ""),
    (["compare", "--sweep", "-1e-4,0"], "--sweep", ""),
    (["compare", "--angle-noise", "-.5"], "--angle-noise", ""),
])
def test_a_negative_value_is_read_as_a_value_and_refused_by_its_own_check(argv, option, says, capsys, tmp_path,
                                                                          no_simulation):
    """Python 3.11's argparse reads only -12 and -1.5 as values: "--alpha -17/19", "-1e-3" and
    "-0.5,0.3" were options, and the error was "argument --alpha: expected one argument"."""
    try:
        rc = main([*argv, *(["--out", str(tmp_path / "x")] if argv[0] != "check" else [])])
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and "expected" not in err and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"ditsmc {argv[0]}: error: ") and option in last and says in last, last
    assert not (tmp_path / "x").exists()


def test_a_negative_angle_in_scientific_notation_is_a_linearization_point(capsys):
    """-1e-3 is an angle, not an option: the check runs at q_op = (-0.001, 0.2)."""
    rc = main(["check", "--controller", "DSMC", "--duration", "1", "--n-points", "3", "--linearization", "fixed",
               "--q-op", "-1e-3", "0.2", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == out["exit_status"] and len(out["checks"]) == 1
