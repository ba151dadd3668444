"""``ditsmc check --arm NAME_OR_PATH``: the design checker on any arm (issue 9, "Must show")."""

import json

import numpy as np
import pytest

from ditsmc import robots
from ditsmc.check.cli import arm_reference
from ditsmc.cli import main


def test_check_arm_by_name_and_by_path(capsys, tmp_path):
    """planar3 by name and its URDF by path give the same verdict and numbers; the model is the
    plant, so the delay-estimate margin rho(I - Mbar M(q)^-1) is 0 to rounding (an invariant:
    Mbar = M(q_r) = M(q) on the reference)."""
    args = ["--controller", "ADITSMC", "--duration", "20", "--n-points", "21", "--json"]
    assert main(["check", "--arm", "planar3", *args]) == 0
    by_name = json.loads(capsys.readouterr().out)
    assert by_name["setup"] == "arm planar3"
    (check,) = by_name["checks"]
    assert check["verdict"] == "stable"
    assert check["design"]["zeta"] == 0.1 and check["design"]["startup_time"] == 3.0  # arm defaults
    path = robots.path("planar3")
    assert main(["check", "--arm", str(path), *args]) == 0
    (by_path,) = json.loads(capsys.readouterr().out)["checks"]
    assert by_path["verdict"] == "stable"
    assert by_path["delay_margin"] == check["delay_margin"]


def test_check_arm_text_names_the_reference(capsys):
    assert main(["check", "--arm", "panda", "--controller", "ADITSMC", "--duration", "10", "--n-points", "11"]) == 0
    out = capsys.readouterr().out
    assert "reference: q_c + 0.3 sin(w_i t)" in out and "Verdict: STABLE" in out
    # what the check takes of the arm and what it leaves out, said, not silently ignored: the
    # damping (in every part's feed-forward), the torque limits (no part) and the torque noise
    # (part (f))
    assert ("damping 0.003 N*m*s/rad (in the feed-forward), torque limits (87, 87, 87, 87, 12, 12, 12) N*m "
            "not modelled (every part of the check is unsaturated)") in out
    assert "left out of (f)'s prediction, though set: torque noise std 0.039 N*m\n" in out


@pytest.mark.parametrize("extra, option", [
    (["--arm", "no_such_arm.urdf"], "--arm"),
    (["--arm", "planar3", "--payload", "2"], "--payload"),
    (["--arm", "planar3", "--setup", "complex"], "--setup"),
    (["--arm", "panda", "--linearization", "fixed", "--q-op", "0", "1"], "--q-op"),
])
def test_check_arm_bad_options_name_the_option(capsys, extra, option):
    with pytest.raises(SystemExit) as exc:
        main(["check", "--controller", "ADITSMC", *extra])
    assert exc.value.code == 2
    assert f"argument {option}:" in capsys.readouterr().err


def test_arm_reference_is_centred_in_the_position_limits():
    arm = robots.load("panda")
    ref = arm_reference(arm)
    q, qd = ref(np.array([0.0]))
    np.testing.assert_allclose(q[0], arm.position_limits.mean(axis=1), atol=1e-15)
    np.testing.assert_allclose(qd[0], 0.3 * np.linspace(0.2, 0.6, 7), atol=1e-15)
