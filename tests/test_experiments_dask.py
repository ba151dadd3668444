"""The Dask executor on a real LocalCluster: a worker killed by its PID mid-sweep has its block
rerun elsewhere, and the store equals the serial one, bit for bit."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import distributed  # the dask extra, part of the test extra: a missing install fails here, not skipped

from ditsmc.cli import main
from ditsmc.experiments import Store, load, run_sweep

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
