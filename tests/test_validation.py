"""Bad input gets a ValueError that names the argument (or field) and what was wrong --
never a TypeError/AttributeError from inside NumPy, a silent NaN, or invalid output."""

import re

import numpy as np
import pytest

import ditsmc
from ditsmc.mjcf import two_link_mjcf

# --------------------------------------------------------------------------- mjcf


@pytest.mark.parametrize("value", [np.float64(10.0), np.float32(10.0), np.int64(10), "10", 10])
def test_mjcf_writes_plain_numbers_whatever_the_argument_type(value):
    # repr(np.float64(10)) is "np.float64(10.0)" and repr("10") is "'10'": neither is MJCF.
    xml = two_link_mjcf(m1=value, m2=value, g=value)
    assert 'mass="10.0"' in xml
    assert 'gravity="0 -10.0 0"' in xml
    assert "np." not in xml and "'" not in xml


def test_mjcf_with_numpy_scalars_loads_in_mujoco():
    mujoco = pytest.importorskip("mujoco")
    args = dict(m1=np.float64(10), l1=np.float64(1), lc1=np.float32(0.5), I1=np.float64(0.83),
                m2=np.int64(10), lc2=np.float64(0.875), I2=np.float64(1.32375), g=np.float64(9.8),
                timestep=np.float64(0.005))
    m = mujoco.MjModel.from_xml_string(two_link_mjcf(**args))
    np.testing.assert_allclose(m.body_mass[1:], [10.0, 10.0])
    np.testing.assert_allclose(m.opt.gravity, [0.0, -9.8, 0.0])
    assert m.opt.timestep == 0.005


@pytest.mark.parametrize("name, value", [("m1", "a"), ("I2", -1.0), ("timestep", 0.0), ("g", np.nan)])
def test_mjcf_bad_argument_is_named(name, value):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        two_link_mjcf(**{name: value})
    with pytest.raises(ValueError, match=r"^integrator must"):
        two_link_mjcf(integrator="rk4")


# --------------------------------------------------------------------------- TwoLinkArm

ARM_FIELDS = ("v", "q01", "q02", "g", "g1", "g2", "l1")


def test_arm_stores_the_converted_floats():
    # A numeric string or NumPy scalar is accepted and stored as a float, so the dynamics
    # work (before: v="13.33" built, then mass_matrix raised TypeError).
    arm = ditsmc.TwoLinkArm(**{name: str(getattr(ditsmc.TwoLinkArm(), name)) for name in ARM_FIELDS})
    ref = ditsmc.TwoLinkArm()
    for name in ARM_FIELDS:
        assert type(getattr(arm, name)) is float
        assert getattr(arm, name) == getattr(ref, name)
    np.testing.assert_array_equal(arm.mass_matrix([0.3, 0.4]), ref.mass_matrix([0.3, 0.4]))
    assert type(ditsmc.TwoLinkArm(v=np.float64(13.33)).v) is float
    assert ditsmc.TwoLinkArm(v=np.float64(13.33)) == ref


def test_from_links_accepts_what_it_validates():
    a = ditsmc.TwoLinkArm.from_links(m1="10", l1=np.float64(1.0), m2=np.int64(10))
    b = ditsmc.TwoLinkArm.from_links()
    for name in ARM_FIELDS:
        assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-12)


@pytest.mark.parametrize("name", ARM_FIELDS)
@pytest.mark.parametrize("value", ["a", None, float("nan"), float("inf"), [1.0, 2.0]])
def test_arm_bad_parameter_is_named(name, value):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        ditsmc.TwoLinkArm(**{name: value})


def test_arm_k11_is_public_and_read_only():
    assert ditsmc.TwoLinkArm().k11 == 2.0
    assert ditsmc.TwoLinkArm(m11="printed").k11 == 1.0
    arm = ditsmc.TwoLinkArm()
    assert arm._k11 == arm.k11  # the old private name stays an alias
    with pytest.raises(AttributeError):
        arm.k11 = 1.0


# --------------------------------------------------------------------------- discretize


@pytest.mark.parametrize("arm", ["arm", None, 2, object()])
def test_discretize_refuses_what_is_not_an_arm(arm):
    with pytest.raises(ValueError, match=r"^arm must be an Arm"):
        ditsmc.discretize(arm, 0.01)


@pytest.mark.parametrize("flag", ["no", "False", 0, 1, None, [True]])
def test_discretize_include_gravity_must_be_a_bool(arm, flag):
    with pytest.raises(ValueError, match=r"^include_gravity must be True or False"):
        ditsmc.discretize(arm, 0.01, include_gravity=flag)


@pytest.mark.parametrize("flag", [True, False, np.True_, np.False_])
def test_discretize_include_gravity_accepts_bools(arm, flag):
    m = ditsmc.discretize(arm, 0.01, include_gravity=flag)
    assert m.include_gravity is bool(flag)
