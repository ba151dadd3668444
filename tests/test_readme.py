"""The README's Python examples run as written (in a temporary directory) and compute what the
README says they compute: the numbers it quotes from ``ditsmc reproduce`` (to the digits it
prints), and the torque the contract gives back."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
TEXT = README.read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", TEXT, flags=re.DOTALL)
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def last_digit(s: str) -> float:
    """The value of one unit in the last printed digit of ``s`` ("3.78e-08" -> 1e-10)."""
    mant, _, exp = s.lower().partition("e")
    decimals = len(mant.partition(".")[2])
    return 10.0 ** (int(exp or 0) - decimals)


def assert_same_text_and_numbers(got: str, quoted: str) -> None:
    """Same words; every number of ``got`` equals the README's to 0.6 of its last printed digit
    (0.5 is the README's rounding; the rest allows a last-digit tie to round the other way on a
    machine whose libm or SIMD sin/cos differs by an ulp)."""
    assert NUMBER.sub("#", got) == NUMBER.sub("#", quoted), (got, quoted)
    for g, q in zip(NUMBER.findall(got), NUMBER.findall(quoted)):
        assert abs(float(g) - float(q)) <= 0.6 * last_digit(q), (g, q, quoted)


def readme_table_row(name: str) -> list[str]:
    """The printed Table 2 row of ``name`` in the README's "What `ditsmc reproduce` printed"."""
    block = TEXT.split("$ ditsmc reproduce", 1)[1].split("```", 1)[0]
    rows = [line.split() for line in block.splitlines() if line.startswith(name + " ")]
    assert len(rows) == 2, rows  # Table 2 at seed 0, then Table 2 over the seeds
    return rows[0]


def test_the_readme_has_examples():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_example_runs(code, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    ns = {"__name__": "__readme__"}
    exec(compile(code, str(README), "exec"), ns)
    out = capsys.readouterr().out
    assert out  # each example prints what it computed
    if "claims_text" in code:
        check_claims_example(out)
    elif "MujocoPlant" in code:
        check_own_arm_example(ns, out, tmp_path)
    elif 'estimator="momentum"' in code:
        check_estimator_example(ns, out)
    elif "ditsmc.simulate" in code:
        check_library_example(ns, out, tmp_path)


def check_claims_example(out):
    """It prints the statement the README shows under `ditsmc reproduce`: its verdict sentence
    and every bullet, word for word, numbers to the README's digits."""
    quoted = TEXT.split("$ ditsmc reproduce", 1)[1].split("```", 1)[0]
    verdict = re.search(r"^For our implementation: (.*)$", quoted, flags=re.MULTILINE).group(1)
    printed = re.search(r"^For our implementation: (.*)$", out, flags=re.MULTILINE).group(1)
    assert_same_text_and_numbers(printed, verdict)
    over_quoted = re.search(r"^Over \d+ seeds .*$", quoted, flags=re.MULTILINE).group(0)
    over_printed = re.search(r"^Over \d+ seeds .*$", out, flags=re.MULTILINE).group(0)
    assert_same_text_and_numbers(over_printed, over_quoted)
    bullets_quoted = re.findall(r"^- .*$", quoted, flags=re.MULTILINE)
    bullets_printed = re.findall(r"^- .*$", out, flags=re.MULTILINE)
    assert len(bullets_quoted) == 6 and len(bullets_printed) == len(bullets_quoted)
    for got, want in zip(bullets_printed, bullets_quoted):
        assert_same_text_and_numbers(got, want)


def check_own_arm_example(ns, out, tmp_path):
    """"Your own arm": the Panda on MuJoCo keeps |e| <= 0.004 rad per joint after 5 s (the
    README's table: 2.5e-3 at most, joint 7) within the torque limits, prints what it computed,
    and the plot is written."""
    res, arm = ns["res"], ns["arm"]
    e = np.abs(res.e[res.t >= 5]).max(axis=0)
    assert res.ok and res.config["engine"] == "python" and np.all(e <= 0.004), e
    assert 1e-3 < e[-1] <= 2.6e-3  # joint 7, the README's 2.5e-3 over 60 s
    assert np.all(np.abs(res.u) <= arm.torque_limits) and not res.saturation.any()
    assert str(e.round(5)) in out and str(res.saturation) in out
    assert (tmp_path / "panda_error.png").stat().st_size > 0


def check_library_example(ns, out, tmp_path):
    """The 500 s ADITSMC run scores what the README's Table 2 row for ADITSMC says (MSE, IAFV,
    max |e| per joint after 20 s, to the digits printed); the saved file holds the run; and the
    contract's ``step`` from the run's first sample gives back the run's first torque."""
    import ditsmc

    m = ns["ditsmc"].evaluate(ns["res"]).as_dict()
    assert repr(m) in out
    row = readme_table_row("ADITSMC")  # name, MSE, paper MSE, ratio, IAFV, paper IAFV, ratio, e1, e2, status
    for key, quoted in (("mse", row[1]), ("iafv", row[4]), ("max_abs_e1", row[7]), ("max_abs_e2", row[8])):
        assert abs(m[key] - float(quoted)) <= 0.6 * last_digit(quoted), (key, m[key], quoted)
    back = ditsmc.SimulationResult.load(tmp_path / "run.npz")
    np.testing.assert_array_equal(back.x, ns["res"].x)
    assert back.seed == 0 and back.config["disturbance"]["torque_noise_std"] == 0.039
    np.testing.assert_allclose(ns["u"], ns["res"].u[0], rtol=1e-12)


def check_estimator_example(ns, out):
    """The momentum-observer example ("Beyond the paper") prints what it computed, and meets the
    README's target on its 30 s run: |e| <= 0.004 rad after 20 s."""
    m = ns["m"]
    assert f"{m.max_abs_error.max():.2g}" in out and f"{m.iafv:.3g}" in out
    assert m.max_abs_error.max() <= 0.004
