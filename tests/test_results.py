"""Results files: .npz and .csv give back the same bits; a truncated or foreign file is refused
with a ValueError naming it, and nothing is ever unpickled."""

import pickle
import zipfile

import numpy as np
import pytest

import ditsmc
from ditsmc import ADITSMC, DITSMC, Disturbance, SimulationResult, simulate

FIELDS = ("t", "x", "xr", "u", "d")


def assert_same_bits(back: SimulationResult, res: SimulationResult) -> None:
    """Equal bytes, shapes and dtypes (so NaN payloads and -0.0 count), and equal metadata."""
    for name in FIELDS:
        a, b = getattr(res, name), getattr(back, name)
        assert (b.shape, b.dtype) == (a.shape, a.dtype) and b.tobytes() == a.tobytes(), name
    assert back.internals.keys() == res.internals.keys()
    for key, a in res.internals.items():
        b = back.internals[key]
        assert (b.shape, b.dtype) == (a.shape, a.dtype) and b.tobytes() == a.tobytes(), key
    assert (back.config, back.seed, back.status, back.diverged_at, back.cause) == (
        res.config, res.seed, res.status, res.diverged_at, res.cause)


@pytest.fixture(scope="module")
def runs(model):
    ok = simulate(ADITSMC(model), ditsmc.PaperReference(), duration=3.0, seed=7,
                  disturbance=Disturbance(torque_noise_std=0.039, velocity_noise_std=1e-4))
    partial = simulate(DITSMC(model, formulation="literal"), ditsmc.PaperReference(), duration=5.0,
                       on_divergence="return")
    python = simulate(DITSMC(model, formulation="literal"), ditsmc.PaperReference(), duration=5.0,
                      on_divergence="return", engine="python")
    with np.errstate(all="ignore"):
        empty = simulate(ditsmc.DSMC(model, beta=1e308, beta_scaling="none"), ditsmc.PaperReference(),
                         duration=1.0, on_divergence="return", state_bound=1e5)  # u(0) is not finite
    assert ok.ok and not partial.ok and not python.ok and len(empty.t) == 0
    assert 0 < len(partial.t) < 500 and partial.cause  # a partial result with its cause
    return {"ok": ok, "partial": partial, "python": python, "empty": empty}


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
@pytest.mark.parametrize("which", ["ok", "partial", "python", "empty"])
def test_save_then_load_gives_the_same_bits(runs, tmp_path, suffix, which):
    res = runs[which]
    assert_same_bits(SimulationResult.load(res.save(tmp_path / f"run{suffix}")), res)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_awkward_floats_and_shapes_round_trip(tmp_path, suffix):
    """The values decimal text gets wrong if printed short: NaN, +-inf, -0.0, the smallest
    subnormal, the largest float, 0.1 + 0.2, and internals of three dimensions."""
    rng = np.random.default_rng(3)
    special = np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324, np.finfo(float).max, 0.1 + 0.2, 1 / 3])
    N = len(special)
    x = rng.standard_normal((N, 4)) * 10.0 ** rng.integers(-300, 300, size=(N, 4))
    x[:, 0] = special
    res = SimulationResult(
        t=np.arange(N) * 0.01, x=x, xr=rng.standard_normal((N, 4)), u=special[::-1, None] * np.ones((1, 2)),
        d=np.zeros((N, 2)), internals={"gain": rng.standard_normal((N, 2, 3)), "E": rng.standard_normal((N, 2))},
        config={"note": "hand-made", "x0": [0.1, 1.0]}, seed=11, status="diverged", diverged_at=N,
        cause="a cause with, commas and \"quotes\"\nand a newline",
    )
    assert_same_bits(SimulationResult.load(res.save(tmp_path / f"odd{suffix}")), res)


def test_csv_stays_a_plain_table(runs, tmp_path):
    res = runs["ok"]
    path = res.save(tmp_path / "run.csv")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# {") and lines[1].startswith("t,q1,q2,qd1,qd2,q1_ref,")
    table = np.loadtxt(path, delimiter=",", skiprows=2)
    assert table.shape == (len(res.t), 1 + 4 + 4 + 2 + 2 + 14)
    np.testing.assert_array_equal(table[:, 1:5], res.x)


def test_csv_refuses_what_text_cannot_hold_exactly(runs, tmp_path):
    res = runs["ok"]
    odd = SimulationResult(t=res.t, x=res.x, xr=res.xr, u=res.u, d=res.d,
                           internals={"z": np.ones((len(res.t), 1), dtype=complex)})
    with pytest.raises(ValueError, match="internals__z has dtype complex128.*save to .npz"):
        odd.save(tmp_path / "odd.csv")
    assert not list(tmp_path.iterdir())
    assert_same_bits(SimulationResult.load(odd.save(tmp_path / "odd.npz")), odd)


def _zip_of_text(path):
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("readme.txt", "not arrays")


def _foreign_arrays(path):
    np.savez(path, a=np.arange(3.0), b=np.eye(2))


def _our_arrays_without_meta(path, res):
    np.savez(path, t=res.t, x=res.x, xr=res.xr, u=res.u, d=res.d)


def _meta_without_arrays(path, res):
    np.savez(path, meta=np.array('{"config": {}, "seed": 0, "status": "ok", "diverged_at": null, "cause": null}'))


def _wrong_shapes(path, res):
    np.savez(path, meta=np.array('{"config": {}, "seed": 0, "status": "ok", "diverged_at": null, "cause": null}'),
             t=res.t, x=res.x[:-1], xr=res.xr, u=res.u, d=res.d)


def _other_format(path, res):
    np.savez(path, meta=np.array('{"format": "someone.Else"}'), t=res.t)


@pytest.mark.parametrize(
    "name, make, match",
    [
        ("empty.npz", lambda p, r: p.write_bytes(b""), "the file is empty"),
        ("empty.csv", lambda p, r: p.write_bytes(b""), "the file is empty"),
        ("text.npz", lambda p, r: p.write_text("q1,q2\n0,1\n"), "not an .npz archive.*b'q1,q"),
        ("text.csv", lambda p, r: p.write_text("q1,q2\n0,1\n"), "first line is not the '# {...}' metadata"),
        ("binary.csv", lambda p, r: p.write_bytes(b"\x89PNG\r\n\x1a\n\xff"), "not UTF-8"),
        ("zip.npz", lambda p, r: _zip_of_text(p), "no 'meta' entry.*readme.txt"),
        ("foreign.npz", lambda p, r: _foreign_arrays(p), r"no 'meta' entry \(it holds a, b\)"),
        ("nometa.npz", _our_arrays_without_meta, "no 'meta' entry"),
        ("noarrays.npz", _meta_without_arrays, "lacks the array"),
        ("shapes.npz", _wrong_shapes, r"x has shape \(299, 4\), expected \(300, 4\)"),
        ("format.npz", _other_format, "its format is 'someone.Else'"),
        ("json.csv", lambda p, r: p.write_text("# {not json\nt\n"), "metadata is not JSON"),
        ("layout.csv", lambda p, r: p.write_text('# {"config": {}}\nt\n'), "no column layout"),
        ("object.csv", lambda p, r: p.write_text('# {"n_samples": 1, "columns": [["t", [], "|O"]]}\nt\n1.0\n'),
         "column 't' has layout"),
    ],
)
def test_a_foreign_file_is_refused_naming_it(runs, tmp_path, name, make, match):
    path = tmp_path / name
    make(path, runs["ok"])
    with pytest.raises(ValueError, match=match) as info:
        SimulationResult.load(path)
    assert str(info.value).startswith(str(path))


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
@pytest.mark.parametrize("keep", [0.0, 0.25, 0.5, 0.9, 0.999])
def test_a_truncated_file_is_refused_naming_it(runs, tmp_path, suffix, keep):
    whole = runs["partial"].save(tmp_path / f"whole{suffix}").read_bytes()
    cut = tmp_path / f"cut{suffix}"
    cut.write_bytes(whole[: max(1, int(keep * len(whole)))])
    with pytest.raises(ValueError, match="truncated|not an .npz|is not the '# {...}'") as info:
        SimulationResult.load(cut)
    assert str(info.value).startswith(str(cut))


def test_whole_rows_missing_from_a_csv_are_noticed(runs, tmp_path):
    lines = runs["ok"].save(tmp_path / "run.csv").read_text().splitlines(keepends=True)
    short = tmp_path / "short.csv"
    short.write_text("".join(lines[:-3]))  # cut at a line end: every line still complete
    with pytest.raises(ValueError, match=f"holds {len(lines) - 5} rows, its metadata says {len(lines) - 2}"):
        SimulationResult.load(short)
    garbled = tmp_path / "garbled.csv"
    garbled.write_text("".join(lines[:5] + ["0.1,oops\n"] + lines[6:]))
    with pytest.raises(ValueError, match="garbled.csv: a row is not 27 numbers"):
        SimulationResult.load(garbled)


def test_a_corrupt_npz_member_is_refused(runs, tmp_path):
    raw = bytearray(runs["ok"].save(tmp_path / "run.npz").read_bytes())
    raw[len(raw) // 2] ^= 0xFF  # one flipped byte inside an array: the zip's CRC catches it
    bad = tmp_path / "bad.npz"
    bad.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="bad.npz: is truncated or corrupt.*CRC"):
        SimulationResult.load(bad)


class _Planted:
    """Unpickling this writes a file: the proof that load() unpickled."""

    marker = None

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def test_nothing_is_unpickled(tmp_path):
    marker = tmp_path / "unpickled"
    _Planted.marker = marker
    arr = np.empty(1, dtype=object)
    arr[0] = _Planted()
    path = tmp_path / "planted.npz"
    np.savez(path, meta=arr, t=arr)
    assert b"unpickled" in path.read_bytes() and pickle  # the payload is really in the file
    with pytest.raises(ValueError, match="planted.npz: holds an object array.*refused"):
        SimulationResult.load(path)
    assert not marker.exists()


# ---------------------------------------------------------------- memory, checked before a run
def _traced(fn):
    """Peak and retained bytes that ``fn`` allocates through NumPy and Python (tracemalloc)."""
    import gc
    import tracemalloc

    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        out = fn()
        now, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return out, peak - base, now - base


def test_the_batch_memory_estimate_holds_to_a_measurement(model):
    """tracemalloc over a kept batch of 20 runs x 10,000 steps (two blocks of 10 on the two
    workers): the estimate is at or above the measured peak and within 10 % of it; the results keep 27 floats per run-step (t, x, x_r, u,
    d and the 14 internals: 2.16 MB per 10,000 steps), counted by hand."""
    from ditsmc.batch import batch_memory

    ref, dist = ditsmc.PaperReference(), Disturbance(torque_noise_std=0.039, velocity_noise_std=1e-4)
    ditsmc.simulate_batch([ditsmc.Scenario(ADITSMC(model), disturbance=dist)] * 2, ref, duration=0.5,
                          transient=0.0, keep_trajectories=True)  # compiled and warm before measuring
    R, N = 20, 10_000
    scenarios = [ditsmc.Scenario(ADITSMC(model), disturbance=dist, seed=i) for i in range(R)]
    batch, peak, kept = _traced(lambda: ditsmc.simulate_batch(scenarios, ref, duration=N * 0.01,
                                                              keep_trajectories=True, workers=2))
    estimate = batch_memory(R, N, keep_trajectories=True, workers=2)
    assert peak <= estimate <= 1.10 * peak, (peak, estimate)
    held = sum(a.nbytes for r in batch.results for a in (r.t, r.x, r.xr, r.u, r.d, *r.internals.values()))
    assert held == R * N * 27 * 8 and kept == pytest.approx(held, rel=0.01)
    _, peak, _ = _traced(lambda: ditsmc.simulate_batch(scenarios, ref, duration=N * 0.01, workers=2))
    estimate = batch_memory(R, N, keep_trajectories=False, workers=2)
    assert peak <= estimate <= 1.20 * peak, (peak, estimate)  # small: chunk buffers and the reference
    # many short runs: the fixed bytes per run (noise generators, parameters) dominate
    R, N = 300, 500
    scenarios = [ditsmc.Scenario(ADITSMC(model), disturbance=dist, seed=i) for i in range(R)]
    _, peak, _ = _traced(lambda: ditsmc.simulate_batch(scenarios, ref, duration=N * 0.01, transient=0.0, workers=2))
    estimate = batch_memory(R, N, keep_trajectories=False, workers=2)
    assert peak <= estimate <= 1.20 * peak, (peak, estimate)


def test_a_batch_too_big_for_the_machine_is_refused_before_it_runs(model, monkeypatch):
    from ditsmc import _memory, batch

    def no_sampling(*args, **kwargs):
        raise AssertionError("the batch started although it cannot fit")

    monkeypatch.setattr(batch, "sample", no_sampling)
    scenarios = [ditsmc.Scenario(ADITSMC(model), seed=i) for i in range(1000)]
    with pytest.raises(ValueError, match=r"keep_trajectories=True for 1,000 runs × 10,000,000 steps needs "
                                         r"about 3\.92 TB of memory, and .* is available \(MemAvailable"):
        ditsmc.simulate_batch(scenarios, ditsmc.PaperReference(), duration=1e5, keep_trajectories=True)
    with pytest.raises(ValueError, match=r"duration=1e\+09 s \(1,000 runs × 100,000,000,000 steps .*needs about 8 TB"):
        ditsmc.simulate_batch(scenarios, ditsmc.PaperReference(), duration=1e9)
    monkeypatch.setattr(_memory, "available_bytes", lambda: (10**6, "a test's figure"))
    with pytest.raises(ValueError, match=r"4 runs × 1,000 steps needs about 1\.7\d MB of memory, and 1 MB is "
                                         r"available \(a test's figure\): shorten duration, pass fewer"):
        ditsmc.simulate_batch(scenarios[:4], ditsmc.PaperReference(), duration=10.0, keep_trajectories=True)
    monkeypatch.undo()
    monkeypatch.setattr(_memory, "available_bytes", lambda: None)  # nothing to compare with: run
    assert len(ditsmc.simulate_batch(scenarios[:4], ditsmc.PaperReference(), duration=1.0, transient=0.0).mse) == 4
