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
