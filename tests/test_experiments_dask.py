"""The Dask executor on a real LocalCluster: a worker killed by its PID mid-sweep has its block
rerun elsewhere, and the store equals the serial one, bit for bit; an n-joint arm and a MuJoCo
plant give the local executor's store, the workers building them from the files (a task is plain
data); first compilations wait for a machine-wide lock (numba #4807)."""

from __future__ import annotations

import io
import json
import os
import pickle
import shutil
import signal
from pathlib import Path
from typing import ClassVar

import distributed  # the dask extra, part of the test extra: a missing install fails here, not skipped
import pytest

import ditsmc
from ditsmc.cli import main
from ditsmc.experiments import Store, load, make_plan, run_sweep

EXP = """\
[arm]
name = "paper"
[controller]
law = "DITSMC"
[disturbance]
torque_noise_std = 0.039
[run]
duration = 60.0
transient = 5.0
seed = 3
[sweep]
grid = { "controller.lambda1" = [0.95, 0.975], "disturbance.torque_noise_std" = [0.02, 0.05] }
seeds = 6
"""


def _same(a: Path, b: Path) -> None:
    assert (a / "metrics.csv").read_bytes() == (b / "metrics.csv").read_bytes()
    la = sorted((a / "runs.jsonl").read_text().splitlines())
    assert la == sorted((b / "runs.jsonl").read_text().splitlines())
    assert len({json.loads(x)["run_key"] for x in la}) == len(la)


def _dead(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "State:\tZ" in status


def test_killed_worker_mid_sweep_gives_the_serial_store(tmp_path: Path) -> None:
    path = tmp_path / "exp.toml"
    path.write_text(EXP)
    exp, builder = load(path)
    serial = run_sweep(exp, builder, tmp_path / "serial", workers=1, block_size=1)
    assert serial.ran == 24
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, silence_logs=50)
    client = distributed.Client(cluster)
    try:
        pids = client.run(os.getpid)
        assert len(pids) == 2 and all(a.startswith("tcp://127.0.0.1:") for a in pids)
        killed: list[int] = []

        def kill_a_busy_worker(done, recorded) -> None:
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys and w in pids]
            assert busy, "no worker holds a task: the kill would not be mid-task"
            os.kill(pids[busy[0]], signal.SIGKILL)  # its blocks are rerun on the other worker
            killed.append(pids[busy[0]])

        summary = run_sweep(exp, builder, tmp_path / "dask", executor="dask", scheduler=cluster.scheduler_address,
                            block_size=2, on_block=kill_a_busy_worker)
        assert killed, "no worker was killed"
        assert summary.ran == 24 and summary.already == 0
        assert _dead(killed[0])  # gone or a zombie (its nanny restarts another process)
    finally:
        client.close()
        cluster.close()
    _same(tmp_path / "dask", tmp_path / "serial")


def test_default_local_cluster_listens_on_localhost_only(tmp_path: Path, monkeypatch, capsys) -> None:
    import ditsmc.experiments.dask_executor as dx

    seen = []

    class Recording(distributed.LocalCluster):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            http = [sock.getsockname()[0] for sock in self.scheduler.http_server._sockets.values()]
            seen.append((self.scheduler_address, http, [w.worker_address for w in self.workers.values()]))

    monkeypatch.setattr(dx, "LocalCluster", Recording)
    path = tmp_path / "exp.toml"
    path.write_text(EXP.replace("seeds = 6", "seeds = 1"))
    assert main(["sweep", str(path), "--out", str(tmp_path / "d"), "--executor", "dask", "--workers", "2",
                 "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")
    (address, http, workers), = seen
    assert address.startswith("tcp://127.0.0.1:") and set(http) == {"127.0.0.1"}
    assert len(workers) == 2 and all(w.startswith("tcp://127.0.0.1:") for w in workers)
    assert main(["sweep", str(path), "--out", str(tmp_path / "l"), "--quiet"]) == 0
    _same(tmp_path / "d", tmp_path / "l")
    assert len(Store.read(tmp_path / "d").records()) == 4


# --------------------------------------------------------------------------- n-joint arms and MuJoCo
N_JOINT = """\
[arm]
name = "planar3"
[controller]
law = "ADITSMC"
[reference]
kind = "sinusoid"
amplitude = [0.3, 0.2, 0.1]
omega = 0.5
[disturbance]
torque_noise_std = 0.01
[run]
duration = 0.5
transient = 0.1
[sweep]
grid = { "controller.lambda1" = [0.95, 0.975], "sensor.angle_noise_std" = [0.0, 1e-4] }
seeds = 2
"""
MUJOCO = """\
[arm]
name = "paper"
[plant]
kind = "mujoco"
path = "paper.xml"
[controller]
law = "ADITSMC"
[disturbance]
torque_noise_std = 0.039
[run]
duration = 0.5
transient = 0.1
[sweep]
grid = { "controller.estimator" = ["tde", "eso"], "disturbance.torque_noise_std" = [0.02, 0.05] }
seeds = 2
"""


@pytest.fixture(scope="module")
def cluster():
    """A real LocalCluster: two worker processes on 127.0.0.1."""
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, silence_logs=50)
    try:
        yield cluster
    finally:
        cluster.close()


def _folder(tmp_path: Path, name: str, text: str) -> Path:
    folder = tmp_path / name
    folder.mkdir()
    shutil.copy(ditsmc.robots.path("paper", "mjcf"), folder / "paper.xml")
    (folder / "exp.toml").write_text(text)
    return folder / "exp.toml"


class _Only(pickle.Unpickler):
    """Unpickles only the classes a task may hold (plain data): no arm, model or controller."""

    ALLOWED: ClassVar[set[tuple[str, str]]] = {("ditsmc.experiments.dask_executor", "Task"), ("ditsmc.experiments.config", "Experiment"),
               ("ditsmc.experiments.plan", "RunSpec"), ("pathlib", "PosixPath"), ("pathlib._local", "PosixPath")}

    def find_class(self, module: str, name: str):
        if (module, name) not in self.ALLOWED:
            raise pickle.UnpicklingError(f"a task holds {module}.{name}")
        return super().find_class(module, name)


@pytest.mark.parametrize("kind", ["planar3", "mujoco"])
def test_n_joint_arm_and_mujoco_plant_on_dask_give_the_local_store(tmp_path: Path, cluster, kind: str,
                                                                   monkeypatch) -> None:
    from ditsmc.experiments import dask_executor as dx

    path = _folder(tmp_path, kind, N_JOINT if kind == "planar3" else MUJOCO)
    exp, builder = load(path)
    local = run_sweep(exp, builder, tmp_path / "local")
    assert local.ran == 8 and local.diverged == 0
    shipped = []
    run_dask = dx.run_dask

    def checked(tasks, **kw):  # what the sweep hands to Dask is plain data: no class beyond _Only's
        tasks = list(tasks)
        for task in tasks:
            back = _Only(io.BytesIO(pickle.dumps(task))).load()
            assert back.exp.text == exp.text and back.specs == task.specs
        shipped.extend(tasks)
        return run_dask(tasks, **kw)

    monkeypatch.setattr(dx, "run_dask", checked)
    exp, builder = load(path)
    with distributed.Client(cluster) as client:
        before = client.run(lambda: len(__import__("ditsmc.experiments.dask_executor").experiments.dask_executor._BUILDERS))
        summary = run_sweep(exp, builder, tmp_path / "dask", executor="dask", scheduler=cluster.scheduler_address,
                            block_size=2)
        built = client.run(lambda: sorted(__import__("ditsmc.experiments.dask_executor").experiments
                                          .dask_executor._BUILDERS))
    assert summary.ran == 8 and sum(len(t.specs) for t in shipped) == 8 and len(shipped) == 4
    _same(tmp_path / "dask", tmp_path / "local")
    # the workers built the experiment themselves (one Builder each, from the files)
    assert sum(len(v) for v in built.values()) - sum(before.values()) >= 1


def test_a_worker_that_builds_another_arm_refuses(tmp_path: Path) -> None:
    """A worker whose file at arm.path differs from the client's names the key and runs nothing."""
    from ditsmc.experiments import dask_executor as dx
    from ditsmc.experiments.sweep import block_specs

    folder = tmp_path / "f"
    folder.mkdir()
    shutil.copy(ditsmc.robots.path("planar3", "urdf"), folder / "arm.urdf")
    path = folder / "exp.toml"
    path.write_text(N_JOINT.replace('name = "planar3"', 'path = "arm.urdf"'))
    exp, builder = load(path)
    (key, specs), *_ = block_specs(builder, make_plan(exp), block_size=2, executor="dask", workers=2)
    dx._BUILDERS.clear()
    assert len(dx.run_task(dx.Task(key=key, exp=exp, specs=specs)).records) == 2
    dx._BUILDERS.clear()
    urdf = (folder / "arm.urdf").read_text()
    (folder / "arm.urdf").write_text(urdf.replace("<robot", "<!-- edited -->\n<robot", 1))
    with pytest.raises(RuntimeError, match=r"builds .*exp.toml otherwise than the client: arm.sha256 differ"):
        dx.run_task(dx.Task(key=key, exp=exp, specs=specs))
    dx._BUILDERS.clear()


def test_first_compilations_wait_for_the_machine_wide_lock(tmp_path: Path) -> None:
    """warm_points compiles (or loads numba's cache) only while holding the lock: a process
    holding it keeps the warm-up waiting."""
    import fcntl
    import tempfile
    import threading

    from ditsmc.experiments import dask_executor as dx

    path = _folder(tmp_path, "w", N_JOINT)
    _, builder = load(path)
    points = list(builder._points.values())
    dx._WARMED.clear()
    with open(os.path.join(tempfile.gettempdir(), dx.LOCK_NAME), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done: list[int] = []
        thread = threading.Thread(target=lambda: done.append(dx.warm_points(points)))
        thread.start()
        thread.join(0.5)
        assert thread.is_alive() and not done  # waiting for the lock
        fcntl.flock(lock, fcntl.LOCK_UN)
    thread.join(60)
    # planar3 on the n-joint kernel without and with the sensor (its own specialization): two kinds
    assert done == [2]
    assert dx.warm_points(points) == 0  # each kind once per process
