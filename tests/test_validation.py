"""Bad input gets a ValueError that names the argument (or field) and what was wrong --
never a TypeError/AttributeError from inside NumPy, a silent NaN, or invalid output."""

import dataclasses
import functools
import re
from fractions import Fraction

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


# --------------------------------------------------------------------------- references

from ditsmc.references import (  # noqa: E402
    ComplexReference,
    FunctionReference,
    PaperReference,
    SampledReference,
    reference_by_name,
    sample,
)


def _two_joint(t):
    return np.stack([np.sin(t), np.cos(t)], axis=-1)


@pytest.mark.parametrize("value", ["a", None, float("nan"), float("inf"), [1.0]])
def test_paper_reference_bad_omega_is_named(value):
    with pytest.raises(ValueError, match=r"^omega must"):
        PaperReference(omega=value)


@pytest.mark.parametrize("name", ["a", "w1", "b", "w2"])
@pytest.mark.parametrize("value", ["a", None, float("nan"), float("-inf")])
def test_complex_reference_bad_parameter_is_named(name, value):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        ComplexReference(**{name: value})


def test_references_store_floats():
    assert type(PaperReference(omega="0.1").omega) is float
    c = ComplexReference(a=np.float32(3), w1="0.035", b=np.int64(2), w2=0.087)
    assert all(type(getattr(c, k)) is float for k in ("a", "w1", "b", "w2"))
    np.testing.assert_array_equal(c(np.arange(5.0))[0], ComplexReference()(np.arange(5.0))[0])


@pytest.mark.parametrize("n_joints", ["2", 2.0, 0, -1, True, None])
def test_function_reference_n_joints_must_be_a_positive_int(n_joints):
    with pytest.raises(ValueError, match=r"^n_joints must be a positive integer"):
        FunctionReference(_two_joint, n_joints=n_joints)


@pytest.mark.parametrize("fn", [None, "sin", 3])
def test_function_reference_fn_must_be_callable(fn):
    with pytest.raises(ValueError, match=r"^fn must be callable"):
        FunctionReference(fn)


@pytest.mark.parametrize("h", [0, -1e-6, float("nan"), "a"])
def test_function_reference_h_must_be_positive(h):
    # h = 0 used to give qd = 0/0 = NaN silently.
    with pytest.raises(ValueError, match=r"^h must"):
        FunctionReference(_two_joint, h=h)


def test_function_reference_accepts_numpy_int_joints():
    r = FunctionReference(_two_joint, n_joints=np.int64(2))
    assert type(r.n_joints) is int
    q, qd = r(np.array([0.0, 1.0]))
    np.testing.assert_allclose(qd, np.stack([np.cos([0.0, 1.0]), -np.sin([0.0, 1.0])], axis=-1), atol=1e-8)


class _ThreeJoint:
    n_joints = 3

    def __call__(self, t):
        z = np.zeros((np.size(t), 3))
        return z, z


def test_sample_checks_the_shapes_against_n_joints():
    # Before: a 3-joint reference was sampled for a 2-joint run without complaint.
    with pytest.raises(ValueError, match=re.escape("reference returns q of shape (6, 3) for a 2-joint controller")):
        sample(_ThreeJoint(), 0.01, 5, n_joints=2)
    with pytest.raises(ValueError, match=re.escape("reference returns q of shape (6, 2) for a 3-joint controller")):
        sample(PaperReference(), 0.01, 5, n_joints=3)


def test_sample_checks_qd_against_n_joints():
    def ref(t):
        return _two_joint(t), _two_joint(t)[:, :1]
    with pytest.raises(ValueError, match=re.escape("reference returns qd of shape (6, 1) for a 2-joint controller")):
        sample(ref, 0.01, 5, n_joints=2)


def test_sample_with_n_joints_keeps_good_references():
    t, xr = sample(PaperReference(), 0.01, 5, n_joints=2)
    t0, xr0 = sample(PaperReference(), 0.01, 5)
    assert xr.shape == (6, 4)
    np.testing.assert_array_equal(xr, xr0)
    np.testing.assert_array_equal(t, t0)


@pytest.mark.parametrize("reference", [None, "paper", 3])
def test_sample_refuses_what_is_not_a_reference(reference):
    with pytest.raises(ValueError, match=r"^reference must be a Reference \(callable t -> \(q_r, qd_r\)\)"):
        sample(reference, 0.01, 5, n_joints=2)


@pytest.mark.parametrize("out", [np.zeros((6, 2)), (np.zeros((6, 2)),), "q"])
def test_sample_refuses_a_reference_that_does_not_return_a_pair(out):
    with pytest.raises(ValueError, match=r"^reference must return \(q_r, qd_r\)"):
        sample(lambda t: out, 0.01, 5)


def test_sample_without_n_joints_still_checks_q_and_qd_agree():
    with pytest.raises(ValueError, match=r"^reference returns q of shape \(6, 2\) and qd of shape \(6, 1\)"):
        sample(lambda t: (_two_joint(t), _two_joint(t)[:, :1]), 0.01, 5)


@pytest.mark.parametrize("n_steps", [-1, 2.5, "5", True])
def test_sample_bad_n_steps_is_named(n_steps):
    with pytest.raises(ValueError, match=r"^n_steps must"):
        sample(PaperReference(), 0.01, n_steps)


@pytest.mark.parametrize("n_joints", [0, "2", True, 2.0])
def test_sample_bad_n_joints_is_named(n_joints):
    with pytest.raises(ValueError, match=r"^n_joints must be a positive integer"):
        sample(PaperReference(), 0.01, 5, n_joints=n_joints)


def test_reference_by_name_refuses_a_non_string():
    with pytest.raises(ValueError, match=r"^reference must be one of"):
        reference_by_name(["paper"])


def test_sampled_reference_non_numeric_names_the_field():
    with pytest.raises(ValueError, match=r"^t must"):
        SampledReference(t=["a", "b"], q=[[0.0], [1.0]])
    with pytest.raises(ValueError, match=r"^q must"):
        SampledReference(t=[0.0, 1.0], q=[["a"], ["b"]])
    with pytest.raises(ValueError, match=r"^qd must"):
        SampledReference(t=[0.0, 1.0], q=[[0.0], [1.0]], qd=[[None], ["x"]])


# --------------------------------------------------------------------------- Disturbance

from ditsmc import Disturbance  # noqa: E402

NOISE_FIELDS = ("torque_noise_std", "position_noise_std", "velocity_noise_std")


@pytest.mark.parametrize("name", NOISE_FIELDS + ("load",))
@pytest.mark.parametrize("value", ["a", None, [1.0, "a"], [[1.0], [1.0, 2.0]], [[1.0, 2.0]], ()])
def test_disturbance_bad_field_is_named(name, value):
    # Before: NumPy's "could not convert string to float: 'a'", without the field's name.
    with pytest.raises(ValueError, match=rf"^{name} must"):
        Disturbance(**{name: value})


@pytest.mark.parametrize("name", NOISE_FIELDS + ("load",))
@pytest.mark.parametrize("value", [True, np.True_, [True, False], 1j, np.array([0.1, 0.2j])])
def test_disturbance_refuses_bools_and_complex_numbers(name, value):
    # before: torque_noise_std=True was a 1 N*m noise
    with pytest.raises(ValueError, match=rf"^{name} must be a real number or one real number per joint"):
        Disturbance(**{name: value})
    Disturbance(**{name: "0.5"})  # a numeric string stays accepted, as for every float argument


@pytest.mark.parametrize("name", NOISE_FIELDS)
def test_disturbance_negative_or_nan_noise_is_named(name):
    for value in (-0.1, float("nan"), (0.1, -0.1)):
        with pytest.raises(ValueError, match=rf"^{name} must be finite and >= 0"):
            Disturbance(**{name: value})


def test_disturbance_infinite_load_is_named():
    with pytest.raises(ValueError, match=r"^load must be finite"):
        Disturbance(load=(1.0, float("inf")))


@pytest.mark.parametrize("value", ["a", -1.0, float("nan")])
def test_disturbance_bad_load_time_is_named(value):
    with pytest.raises(ValueError, match=r"^load_time must"):
        Disturbance(load_time=value)


def test_disturbance_keeps_its_fields_and_stores_load_time_as_float():
    d = Disturbance(torque_noise_std=0.1, load=(5.0, -1.0), load_time="0.5")
    assert d.load == (5.0, -1.0) and d.torque_noise_std == 0.1
    assert type(d.load_time) is float and d.load_time == 0.5
    assert d == Disturbance(torque_noise_std=0.1, load=(5.0, -1.0), load_time=0.5)
    assert hash(d) == hash(Disturbance(torque_noise_std=0.1, load=(5.0, -1.0), load_time=0.5))
    # load_time="0.5" used to pass __post_init__ and then raise TypeError in stream().
    s = Disturbance(load=(5.0, -1.0), load_time="0.5").sample(n_steps=100, n_joints=2, Ts=0.01, seed=0)
    np.testing.assert_array_equal(s.d[:50], 0.0)
    np.testing.assert_array_equal(s.d[50:], np.tile([5.0, -1.0], (50, 1)))


def test_disturbance_per_joint_length_is_checked_against_n_joints():
    with pytest.raises(ValueError, match=re.escape("load must be a scalar or have shape (2,), got shape (3,)")):
        Disturbance(load=[1, 2, 3]).stream(n_joints=2, Ts=0.01, seed=0)
    with pytest.raises(ValueError, match=re.escape("torque_noise_std must be a scalar or have shape (2,)")):
        Disturbance(torque_noise_std=(0.1, 0.1, 0.1)).stream(n_joints=2, Ts=0.01, seed=0)
    Disturbance(load=[1, 2, 3]).stream(n_joints=3, Ts=0.01, seed=0)  # fine for 3 joints


@pytest.mark.parametrize("seed", [True, False, -1, 1.5, "3", None])
def test_disturbance_stream_bad_seed_is_named(seed):
    # bool is an int subclass: seed=True used to be taken as seed 1.
    with pytest.raises(ValueError, match=r"^seed must be a non-negative integer"):
        Disturbance().stream(n_joints=2, Ts=0.01, seed=seed)
    with pytest.raises(ValueError, match=r"^seed must be a non-negative integer"):
        Disturbance().sample(n_steps=3, n_joints=2, Ts=0.01, seed=seed)


def test_disturbance_stream_accepts_numpy_int_seed():
    a = Disturbance(torque_noise_std=0.1).sample(n_steps=5, n_joints=2, Ts=0.01, seed=np.int64(4))
    b = Disturbance(torque_noise_std=0.1).sample(n_steps=5, n_joints=2, Ts=0.01, seed=4)
    np.testing.assert_array_equal(a.d, b.d)


@pytest.mark.parametrize("Ts", [0.0, -0.01, float("nan"), "a"])
def test_disturbance_stream_bad_Ts_is_named(Ts):
    with pytest.raises(ValueError, match=r"^Ts must"):
        Disturbance(load=1.0, load_time=0.5).stream(n_joints=2, Ts=Ts, seed=0)


@pytest.mark.parametrize("n_joints", [0, "2", True, 2.0])
def test_disturbance_stream_bad_n_joints_is_named(n_joints):
    with pytest.raises(ValueError, match=r"^n_joints must be a positive integer"):
        Disturbance().stream(n_joints=n_joints, Ts=0.01, seed=0)


@pytest.mark.parametrize("n_steps", [-1, 2.5, "3"])
def test_disturbance_sample_bad_n_steps_is_named(n_steps):
    with pytest.raises(ValueError, match=r"^n_steps must"):
        Disturbance().sample(n_steps=n_steps, n_joints=2, Ts=0.01, seed=0)


# --------------------------------------------------------------------------- zoh

from ditsmc.discretize import zoh  # noqa: E402


@pytest.mark.parametrize(
    "A_l, B_l, name",
    [("a", np.zeros((2, 1)), "A_l"), (np.zeros((2, 2)), [["x"], [1.0]], "B_l"),
     (np.zeros((2, 2)), np.zeros(2), "B_l"), (np.full((2, 2), np.nan), np.zeros((2, 1)), "A_l"),
     (np.zeros((2, 2)), np.array([[np.inf], [0.0]]), "B_l"), (np.zeros((3, 3)), np.zeros((2, 1)), "A_l")],
)
def test_zoh_bad_matrix_is_named(A_l, B_l, name):
    # Before: NumPy's "could not convert", "not enough values to unpack", or silent NaN.
    with pytest.raises(ValueError, match=rf"^{name} must"):
        zoh(A_l, B_l, 0.01)


# --------------------------------------------------------------------------- bools, complex (issue 8 §2)
# float(True) is 1.0: before, discretize(arm, Ts=True) was a 1 s period and lambda1=True a gain
# of 1, while the integer checks refused bools.  The shared validator refuses them everywhere.

from ditsmc import ADITSMC, DITSMC, DSMC, Scenario, simulate, simulate_batch
from ditsmc.model import LinkData


def _build(cls, name, value):
    return cls(**{name: value})


def _float_arguments(arm, model):
    """(name, call taking the value) for every float argument of the pipeline."""
    ref = PaperReference()
    calls = [
        ("Ts", lambda v: ditsmc.discretize(arm, Ts=v)),
        ("Ts", lambda v: zoh(np.zeros((2, 2)), np.ones((2, 1)), v)),
        ("Ts", lambda v: sample(ref, v, 3)),
        ("lambda1", lambda v: DITSMC(model, lambda1=v)),
        ("lambda2", lambda v: ADITSMC(model, lambda2=v)),
        ("beta", lambda v: DSMC(model, beta=v)),
        ("zeta", lambda v: ADITSMC(model, zeta=v)),
        ("c", lambda v: DITSMC(model, c=v)),
        ("duration", lambda v: simulate(ADITSMC(model), ref, duration=v)),
        ("state_bound", lambda v: simulate(ADITSMC(model), ref, duration=0.1, state_bound=v)),
        ("duration", lambda v: simulate_batch([Scenario(ADITSMC(model))], ref, duration=v)),
        ("transient", lambda v: simulate_batch([Scenario(ADITSMC(model))], ref, duration=0.1, transient=v)),
        ("mass", lambda v: arm.with_payload(v)),
        ("distance", lambda v: arm.with_payload(1.0, distance=v)),
        ("omega", lambda v: PaperReference(omega=v)),
        ("w1", lambda v: ComplexReference(w1=v)),
        ("h", lambda v: FunctionReference(_two_joint, h=v)),
        ("load_time", lambda v: ditsmc.Disturbance(load_time=v)),
    ]
    calls += [(name, functools.partial(_build, ditsmc.TwoLinkArm, name)) for name in ARM_FIELDS]
    calls += [(f.name, functools.partial(_build, LinkData, f.name)) for f in dataclasses.fields(LinkData)]
    return calls


@pytest.mark.parametrize("value", [True, False, np.True_, np.array(True)], ids=["True", "False", "np.True_", "0-d"])
def test_every_float_argument_refuses_bools(arm, model, value):
    for name, call in _float_arguments(arm, model):
        with pytest.raises(ValueError, match=rf"^{name} must be a real number, not a bool"):
            call(value)


@pytest.mark.parametrize("value", [1 + 0j, np.complex128(0.01)], ids=["complex", "np.complex128"])
def test_every_float_argument_refuses_complex_numbers(arm, model, value):
    # np.complex128(0.01) passed float() with a warning, dropping nothing but the type
    for name, call in _float_arguments(arm, model):
        with pytest.raises(ValueError, match=rf"^{name} must be a real number, got the complex"):
            call(value)


def test_numeric_strings_and_numpy_scalars_stay_accepted(arm):
    assert ditsmc.discretize(arm, Ts="0.01").Ts == 0.01
    assert ditsmc.discretize(arm, Ts=np.float32(0.5)).Ts == 0.5
    assert ditsmc.discretize(arm, Ts=np.int64(1)).Ts == 1.0


@pytest.mark.parametrize("alpha", [float("inf"), float("-inf"), np.inf, True, (True, 3), (1, True)])
def test_alpha_inf_and_bools_are_a_clear_value_error(model, alpha):
    # before: OverflowError from fractions for inf; (True, 3) read as 1/3
    with pytest.raises(ValueError, match=r"^alpha must be a ratio of odd integers p/q"):
        ADITSMC(model, alpha=alpha)


@pytest.mark.parametrize("flag", ["no", "False", 0, 1, None, [True]])
def test_keep_trajectories_must_be_a_bool(model, flag):
    with pytest.raises(ValueError, match=r"^keep_trajectories must be True or False"):
        simulate_batch([Scenario(ADITSMC(model))], PaperReference(), duration=0.1, keep_trajectories=flag)


@pytest.mark.parametrize("what", ["controller", "scenario", "string", "number"])
def test_simulate_batch_of_something_that_is_not_scenarios_names_the_argument(model, what):
    # before: TypeError "'ADITSMC' object is not iterable" (a controller passed for [Scenario(controller)])
    ctrl = ADITSMC(model)
    value = {"controller": ctrl, "scenario": Scenario(ctrl), "string": "ADITSMC", "number": 3}[what]
    with pytest.raises(ValueError, match=r"^scenarios must be a sequence of Scenario"):
        simulate_batch(value, PaperReference(), duration=0.1)


@pytest.mark.parametrize("flag", ["no", 1, None])
def test_dynamics_jacobian_include_gravity_must_be_a_bool(arm, flag):
    with pytest.raises(ValueError, match=r"^include_gravity must be True or False"):
        arm.dynamics_jacobian(np.zeros(4), np.zeros(2), include_gravity=flag)


@pytest.mark.parametrize("value, what", [
    ([True, False], "bools"), (np.array([True, False]), "bools"), ([0.0, np.True_], "bools"),
    (np.array([1j, 0]), "complex numbers"), (["0", "1"], "strings"), (np.array(["0", "1"]), "strings"),
    ([0.0, None], "non-numbers"), ("01", "strings"),
])
def test_arrays_of_bools_complex_or_strings_are_refused_not_converted(arm, model, value, what):
    # before: np.asarray(..., dtype=float) read [True, False] as [1, 0] and ["0", "1"] as numbers
    with pytest.raises(ValueError, match=rf"^q_op must be an array of real numbers, got {what}"):
        ditsmc.discretize(arm, 0.01, q_op=value)
    x0 = value * 2 if isinstance(value, (list, str)) else np.concatenate([value, value])
    with pytest.raises(ValueError, match=rf"^x0 must be an array of real numbers, got {what}"):
        simulate(ADITSMC(model), PaperReference(), duration=0.1, x0=x0)
    with pytest.raises(ValueError, match=rf"^q must be an array of real numbers, got {what}"):
        arm.mass_matrix(value)


def test_sampled_reference_refuses_bool_samples():
    with pytest.raises(ValueError, match=r"^q must be an array of real numbers, got bools"):
        SampledReference(t=[0.0, 1.0], q=[[True, False], [False, True]])
    with pytest.raises(ValueError, match=r"^q must have shape \(2, n_joints\)"):
        SampledReference(t=[0.0, 1.0], q=np.zeros((2, 0)))


@pytest.mark.parametrize("reference", [PaperReference(), ComplexReference(),
                                       FunctionReference(_two_joint), SampledReference(t=[0.0, 10.0], q=np.zeros((2, 2)))],
                         ids=["paper", "complex", "function", "sampled"])
def test_references_refuse_times_of_the_wrong_shape_or_kind(reference):
    # before: t of shape (N, 2) gave q of shape (N, 2, 2); [True] read as t = 1 s
    with pytest.raises(ValueError, match=r"^t must be a time or a 1-D array of times in s, got shape \(3, 2\)"):
        reference(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"^t must be an array of real numbers, got bools"):
        reference([True])
    with pytest.raises(ValueError, match=r"^t must be finite"):
        reference(np.array([0.0, np.nan]))
    q, qd = reference(np.array([0.0, 1.0]))
    assert q.shape == qd.shape == (2, 2)


def test_run_arguments_refuse_strings_parameters_read_them():
    """simulate's, simulate_batch's and evaluate's run arguments refuse a string
    (``duration="5"`` ran 5 s); the parameters of arms, references and disturbances keep reading
    a numeric string as the number it spells (documented on TwoLinkArm)."""
    from ditsmc._validation import finite_float, positive_float, real_number

    for check in (real_number, positive_float, finite_float):
        for text in ("5", np.str_("5")):
            with pytest.raises(ValueError, match="^x must be a real number, not a string"):
                check("x", text, strings=False)
        assert check("x", "5") == 5.0
    model = ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01)
    ref = PaperReference()
    for name, call in (("duration", lambda: simulate(ADITSMC(model), ref, duration="0.1")),
                       ("state_bound", lambda: simulate(ADITSMC(model), ref, duration=0.1, state_bound="1e3")),
                       ("duration", lambda: simulate_batch([Scenario(ADITSMC(model))], ref, duration="0.1")),
                       ("transient", lambda: simulate_batch([Scenario(ADITSMC(model))], ref, duration=0.1,
                                                            transient="0")),
                       ("transient", lambda: ditsmc.evaluate(simulate(ADITSMC(model), ref, duration=0.1),
                                                             transient="0"))):
        with pytest.raises(ValueError, match=f"^{name} must be a real number, not a string"):
            call()
    assert ditsmc.TwoLinkArm(q01="9.5").q01 == 9.5


# ---------------------------------------------------------------------- durations and Ts
@pytest.mark.parametrize("duration, Ts, n", [
    (1.0, 0.01, 100), (0.3, 0.1, 3), (0.1 * 3, 0.1, 3), (12.34, 0.01, 1234), (0.01, 0.01, 1),
    (1.0 + 5e-11, 0.01, 100),  # 5e-9 samples from 100: within the 1e-9 relative tolerance
    (500.0, 0.01, 50_000), (1e300, 0.01, round(1e302)),
    (1.7e308, 0.01, round(Fraction(1.7e308) / Fraction(0.01))),  # 1.7e310 samples: past a float, exact
])
def test_a_whole_number_of_samples_is_accepted(duration, Ts, n):
    """0.3 / 0.1 is 2.9999999999999996 in floats: a multiple, to rounding."""
    from ditsmc._validation import sample_count

    assert sample_count("duration", duration, Ts) == n


@pytest.mark.parametrize("duration, Ts, says", [
    (1.005, 0.01, "duration = 1.005 s is 100.5 samples of Ts = 0.01 s, not a whole number; give 1 s "
                  "(100 samples) or 1.01 s (101 samples)"),
    (1.0 + 2e-9, 0.01, "give 1 s (100 samples) or 1.01 s (101 samples)"),  # 2e-7 samples off: past the tolerance
    (12.345, 0.01, "give 12.34 s (1,234 samples) or 12.35 s (1,235 samples)"),
    (0.25, 0.1, "duration = 0.25 s is 2.5 samples of Ts = 0.1 s, not a whole number; give 0.2 s (2 samples) or 0.3 s"),
    (0.004, 0.01, "duration=0.004 s is shorter than one sample (Ts=0.01 s); the shortest run is 0.01 s"),
    (0.006, 0.01, "duration=0.006 s is shorter than one sample"),  # it ran one sample of 0.01 s
])
def test_another_duration_is_refused_naming_ts_and_the_two_nearest(duration, Ts, says):
    """It was rounded to the nearest sample without a word (1.005 s ran 100 or 101 samples)."""
    from ditsmc._validation import sample_count

    with pytest.raises(ValueError, match=re.escape(says)) as exc:
        sample_count("duration", duration, Ts)
    assert str(exc.value).startswith("duration")


def test_simulate_and_simulate_batch_refuse_a_duration_off_the_samples():
    ctrl = ditsmc.ADITSMC(ditsmc.discretize(ditsmc.TwoLinkArm(), 0.01))
    says = re.escape("duration = 0.055 s is 5.5 samples of Ts = 0.01 s, not a whole number; give 0.05 s (5 samples) "
                     "or 0.06 s (6 samples)")
    with pytest.raises(ValueError, match="^" + says):
        ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=0.055)
    with pytest.raises(ValueError, match="^" + says):
        ditsmc.simulate_batch([ditsmc.Scenario(ctrl)], ditsmc.PaperReference(), duration=0.055, transient=0.0)
    with pytest.raises(ValueError, match="^" + says):
        ditsmc.check.check_design(ctrl, ditsmc.PaperReference(), duration=0.055)
    assert len(ditsmc.simulate(ctrl, ditsmc.PaperReference(), duration=0.1 * 3 / 10).t) == 3  # 0.030000000000000002 s


@pytest.mark.parametrize("argv, says", [
    (["reproduce", "--horizon", "100.005"], "--horizon = 100.005 s is 10000.5 samples of Ts = 0.01 s, not a whole number; "
                                            "give 100 s (10,000 samples) or 100.01 s (10,001 samples)"),
    (["check", "--duration", "1.234"], "argument --duration: duration = 1.234 s is 123.4 samples"),
    (["compare", "--duration", "30.001"], "--duration = 30.001 s is 3000.1 samples"),
])
def test_the_cli_refuses_a_duration_off_the_samples(argv, says, capsys, tmp_path):
    from ditsmc.cli import main

    try:
        rc = main([*argv, *(["--out", str(tmp_path / "x")] if argv[0] != "check" else [])])
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and says in err.strip().splitlines()[-1] and "Traceback" not in err, err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("make, says", [
    (lambda: ditsmc.Sensor(angle_noise_std=1e308), "angle_noise_std = 1e+308 rad is beyond 100000 rad"),
    (lambda: ditsmc.Sensor(velocity_noise_std=[0.0, 2e5]), "velocity_noise_std = 200000 rad/s is beyond 100000 rad/s"),
])
def test_a_sensors_noise_is_held_to_the_angle_bound(make, says):
    """An angle noise of 1e308 rad reached the law, which refused its state mid-run (ditsmc compare
    --angle-noise 1e308: "internal error: ValueError: x must have entries of magnitude <= 1e+150")."""
    with pytest.raises(ValueError, match="^" + re.escape(says)):
        make()
    ditsmc.Sensor(angle_noise_std=1e5)  # the bound itself is accepted
    # the Disturbance's measurement noise is not held to it: a run it drives off the floats is a
    # run that diverged (test_simulation's test_a_run_driven_off_the_floats_stops_as_diverged...)
    ditsmc.Disturbance(position_noise_std=1e300, torque_noise_std=1e300)


@pytest.mark.parametrize("argv, says", [
    (["--angle-noise", "1e308"], "--angle-noise: angle_noise_std = 1e+308 rad is beyond 100000 rad"),
    (["--sweep", "0,1e6"], "--sweep level: angle_noise_std = 1e+06 rad is beyond 100000 rad"),
])
def test_compare_refuses_an_angle_noise_beyond_the_bound_by_its_option(argv, says, capsys, tmp_path):
    from ditsmc.cli import main

    assert main(["compare", "--out", str(tmp_path / "c"), *argv]) == 2
    err = capsys.readouterr().err
    assert err == f"ditsmc compare: error: {says}: the measured angles would be where sin and cos lose accuracy " \
                  "(ditsmc holds angles and angular velocities to +-1e5)\n", err
    assert not (tmp_path / "c").exists()
