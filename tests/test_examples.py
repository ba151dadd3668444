"""The experiment files in examples/ validate, and each runs (shortened) through the CLI into a
store that summarize and plot read."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from ditsmc.cli import main
from ditsmc.experiments import load, make_plan

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# file -> (runs planned, swept keys, figures plot draws)
EXPECTED = {
    "monte_carlo.toml": (60, ["controller.law"], ["iafv_box.png", "mse_box.png"]),
    "gain_grid.toml": (100, ["controller.lambda1", "controller.lambda2"],
                       ["iafv_heatmap.png", "iafv_lines.png", "mse_heatmap.png", "mse_lines.png"]),
    "payload.toml": (100, ["plant.payload"], ["iafv_box.png", "mse_box.png"]),
    "estimators.toml": (20, ["controller.estimator", "disturbance.position_noise_std"],
                        ["iafv_heatmap.png", "iafv_lines.png", "mse_heatmap.png", "mse_lines.png"]),
    "encoder.toml": (30, ["sensor.counts_per_rev", "controller.estimator"],
                     ["iafv_heatmap.png", "iafv_lines.png", "mse_heatmap.png", "mse_lines.png"]),
}


def test_every_example_is_listed() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.toml")) == sorted([*EXPECTED, "single_run.toml"])


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_example_validates_and_runs_shortened(name: str, tmp_path: Path, capsys) -> None:
    runs, swept, figures = EXPECTED[name]
    exp, _ = load(EXAMPLES / name)
    assert len(make_plan(exp)) == runs and list(exp.grid) == swept
    short = re.sub(r"seeds = \d+", "seeds = 2", (EXAMPLES / name).read_text())
    short = re.sub(r"duration = [\d.]+", "duration = 2.0", short).replace("transient = 20.0", "transient = 1.0")
    path = tmp_path / name
    path.write_text(short)
    assert main(["sweep", str(path), "--out", str(tmp_path / "s"), "--quiet"]) == 0
    assert main(["summarize", str(tmp_path / "s"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs_done"] == out["runs_planned"] == runs // exp.seeds * 2
    assert main(["plot", str(tmp_path / "s")]) == 0
    assert sorted(p.name for p in (tmp_path / "s" / "plots").iterdir()) == figures


def test_single_run_example(capsys) -> None:
    assert main(["run", str(EXAMPLES / "single_run.toml")]) == 0
    assert re.match(r"^\S+single_run.toml: ok; MSE \S+ rad², IAFV \S+ N·m; after 10 s: max\|e1\| ", capsys.readouterr().out)
