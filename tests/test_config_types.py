"""The configuration types check themselves on construction (issue 29 item 2).

``Platform``, ``Actuator``, ``AuditLimits``, ``Payload`` and the ``CueingParams`` family validate in
``__post_init__``: a bad value raises :class:`ConfigError` naming the field as the file does
(``actuator.min_length``), whether it comes from a file, from the constructor or from
``dataclasses.replace``. The reference for each bad value is the range written in the type's
docstring (and in ``table1.toml`` / docs/cueing.md): e.g. a leg's stroke needs
``0 < min_length < max_length``, a rigid body's principal moments obey the triangle inequality
``I1 + I2 >= I3``, a tilt limit is an angle in (0, 90) deg. Every field of every type has a case
below, and a test fails when a field is added without one.
"""

import dataclasses
import pickle
import tomllib
from pathlib import Path

import numpy as np
import pytest

from auditor import cli
from auditor.commands.cueing import to_toml
from auditor.core.errors import ConfigError
from auditor.platform import load_platform
from auditor.platform.config import Actuator, AuditLimits, Payload, Platform, platform_from_dict, symmetric_joints
from cueing import CueingParams, load_cueing, params_from_dict, presets
from cueing import params as cp

ROOT = Path(__file__).parents[1]
SHIPPED = sorted((ROOT / "samples" / "platforms").glob("*.toml"))
PF = load_platform()

# --- bad values: (field, value, the text the message must hold) ------------------------------

ACTUATOR = [
    ("min_length", 0.0, "`actuator.min_length` must be > 0"),
    ("min_length", 0.7, "`actuator.min_length` (0.7) must be below `actuator.max_length` (0.6)"),
    ("max_length", 0.2, "`actuator.min_length` (0.3) must be below `actuator.max_length` (0.2)"),
    ("max_length", float("nan"), "`actuator.max_length` must be a finite number"),
    ("max_speed", "fast", "`actuator.max_speed` must be a finite number, got 'fast'"),
    ("max_speed", 0.0, "`actuator.max_speed` must be > 0"),
    ("max_force", -90.0, "`actuator.max_force` must be > 0"),
    ("max_force", 1e10, "`actuator.max_force` = 1e+10 is beyond any real platform"),
    ("m1", -0.1, "`actuator.m1` must be >= 0"),
    ("m2", True, "`actuator.m2` must be a finite number, got True"),
    ("d1", float("inf"), "`actuator.d1` must be a finite number"),
    ("l2", 1e3, "`actuator.l2` = 1000 is beyond any real platform"),
    ("I1c", -1e-3, "`actuator.I1c` must be >= 0"),
    ("I2c", None, "`actuator.I2c` must be a finite number, got None"),
]
LIMITS = [
    ("stroke_margin", -0.01, "`limits.stroke_margin` must be >= 0"),
    ("max_condition", 0.5, "`limits.max_condition` must be > 1"),
    ("max_condition", "big", "`limits.max_condition` must be a finite number"),
    ("base_joint_max_deg", 0.0, "`limits.base_joint_max_deg` must be > 0"),
    ("platform_joint_max_deg", 200.0, "`limits.platform_joint_max_deg` = 200 is beyond any real platform"),
]
PAYLOAD = [
    ("mass", 0.0, "`payload.mass` must be > 0"),
    ("mass", -4.0, "`payload.mass` must be > 0"),
    ("inertia", [1.0, 0.1, 0.1], "`payload.inertia` is not a rigid body's inertia"),  # 0.1 + 0.1 < 1
    ("inertia", np.ones((2, 2)), "`payload.inertia` must be 3 principal values or a 3x3 matrix"),
    ("inertia", [[0.1, 0.01, 0], [0, 0.1, 0], [0, 0, 0.1]], "`payload.inertia` must be finite and symmetric"),
    ("inertia", [0.09, -0.09, 0.18], "`payload.inertia` is not a rigid body's inertia"),
    ("cg", [0.0, 0.0], "`payload.cg` must be finite numbers of shape (3,), got shape (2,)"),
    ("cg", [0.0, 0.0, np.nan], "`payload.cg` must be finite numbers of shape (3,)"),
]
_TWIN = PF.base_joints.copy()
_TWIN[1] = _TWIN[0]
PLATFORM = [
    ("base_joints", np.zeros((5, 3)), "`joints.base` must be finite numbers of shape (6, 3), got shape (5, 3)"),
    ("base_joints", _TWIN, "[joints] base joints of legs 1 and 2 coincide"),
    ("platform_joints", np.full((6, 3), np.inf), "`joints.platform` must be finite numbers of shape (6, 3)"),
    ("platform_joints", "joints", "`joints.platform` must be numbers of shape (6, 3)"),
    ("home", [0.0, 0.0, -0.45], "`home` must be finite numbers of shape (6,), got shape (3,)"),
    ("home", [0.0, 0.0, 0.45, 0.0, 0.0, 0.0], "`home.z` must be negative"),
    ("home", [200.0, 0.0, -0.45, 0.0, 0.0, 0.0], "`home.x` = 200 is beyond any real platform"),
    ("home", [0.0, 0.0, -0.45, 0.0, 0.0, np.radians(400.0)], "`home.yaw_deg` = 400 is beyond any real platform"),
    ("home", [0.0, 0.0, -0.7, 0.0, 0.0, 0.0], "[home] leg 1 is 0.7"),  # legs 0.7 m > the 0.6 m stroke end
    ("payload", {"mass": 4.0}, "`payload` must be a Payload, got dict"),
    ("actuator", None, "`actuator` must be an Actuator, got NoneType"),
    ("limits", AuditLimits(stroke_margin=0.2), "`limits.stroke_margin` (0.2 m) leaves no usable stroke"),
    ("limits", {}, "`limits` must be an AuditLimits, got dict"),
    ("gravity", -9.8, "`gravity` must be >= 0"),
    ("name", 3, "`name` must be a string, got 3"),
    ("source", b"x", "`source` must be a string"),
    (
        "replay_clamp",
        [0.1, 0.1, 0.1],
        "`replay.max_offset_m` and `replay.max_offset_rad` must be 3 finite numbers each",
    ),
    ("replay_clamp", [0.1, 0.1, 0.0, 0.2, 0.2, 0.2], "must be > 0 on every axis"),
    ("replay_clamp", [0.1, 0.1, 0.1, 0.2, 0.2, 4.0], "`replay.max_offset_rad` holds 4, beyond any real platform"),
    ("replay_heave_zero_m", 5.0, "`replay.heave_zero_m` = 5 is beyond any real platform"),
    ("head_point", [0.0, 0.0], "`head_point` must be finite numbers of shape (3,), got shape (2,)"),
    ("head_point", [0.0, 0.0, -1e3], "`head_point` holds 1000, beyond any real platform"),
]

_CASES = {Actuator: ACTUATOR, AuditLimits: LIMITS, Payload: PAYLOAD, Platform: PLATFORM}
_VALID = {Actuator: PF.actuator, AuditLimits: AuditLimits(max_condition=180.0), Payload: PF.payload, Platform: PF}


def _fields(obj) -> dict:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}


def _platform_cases():
    for cls, cases in _CASES.items():
        for name, value, message in cases:
            yield pytest.param(cls, name, value, message, id=f"{cls.__name__}.{name}={value!r:.24}")


@pytest.mark.parametrize("cls, name, value, message", list(_platform_cases()))
def test_a_bad_platform_value_is_refused_by_constructor_and_replace(cls, name, value, message):
    """The constructor and ``dataclasses.replace`` give the same one-line ConfigError naming the field."""
    good = _VALID[cls]
    with pytest.raises(ConfigError) as made:
        cls(**(_fields(good) | {name: value}))
    with pytest.raises(ConfigError) as replaced:
        dataclasses.replace(good, **{name: value})
    assert message in str(made.value) and str(made.value) == str(replaced.value)
    assert "\n" not in str(made.value) and isinstance(made.value, ValueError)


@pytest.mark.parametrize("cls", list(_CASES))
def test_every_platform_field_has_a_bad_case(cls):
    assert {f.name for f in dataclasses.fields(cls)} == {name for name, _, _ in _CASES[cls]}


def test_the_issue_cases():
    """Issue 29: both were accepted and failed later as an internal error (exit 3)."""
    with pytest.raises(ConfigError, match=r"`joints\.base` must be finite numbers of shape \(6, 3\)"):
        dataclasses.replace(PF, base_joints=np.zeros((5, 3)))
    bad = dict(min_length=2.0, max_length=1.0, max_speed=0.02, max_force=90.0, m1=0, m2=0, d1=0, l2=0, I1c=0, I2c=0)
    with pytest.raises(ConfigError, match=r"`actuator\.min_length` \(2\.0\) must be below `actuator\.max_length`"):
        Actuator(**bad)


def test_a_file_and_a_constructor_give_the_same_line():
    """The message of a file's bad value is the constructor's, behind where it came from."""
    data = tomllib.loads((ROOT / "auditor" / "platform" / "table1.toml").read_text())
    data["actuator"]["min_length"] = 0.7
    with pytest.raises(ConfigError) as from_file:
        platform_from_dict(data)
    with pytest.raises(ConfigError) as from_code:
        dataclasses.replace(PF.actuator, min_length=0.7)
    assert str(from_file.value) == str(from_code.value)
    with pytest.raises(ConfigError) as from_file:
        params_from_dict({"tilt": {"angle_limit_deg": 95.0}}, "c.toml")
    with pytest.raises(ConfigError) as from_code:
        dataclasses.replace(CueingParams().tilt, angle_limit_deg=95.0)
    assert str(from_file.value) == f"{from_code.value} in c.toml"


def test_a_constructor_error_is_exit_2_in_one_line(tmp_path, capsys):
    """Through the command line: the file's value reaches the constructor, which refuses it."""
    text = (ROOT / "auditor" / "platform" / "table1.toml").read_text().replace("gravity = 9.80665", "gravity = -1.0")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert cli.main(["platform", "show", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.toml" in err and "`gravity` must be >= 0" in err


def test_values_are_normalised():
    """Numbers become floats; a platform's inertia may be 3 principal values; arrays are read-only."""
    a = dataclasses.replace(PF.actuator, max_force=90)
    assert type(a.max_force) is float
    p = Payload(4, [0.09, 0.09, 0.18], (0, 0, -0.05))
    np.testing.assert_array_equal(p.inertia, np.diag([0.09, 0.09, 0.18]))
    assert type(p.mass) is float and not p.inertia.flags.writeable and not p.cg.flags.writeable
    home = np.array([0.0, 0.0, -0.45, 0.0, 0.0, 0.0])
    pf = dataclasses.replace(PF, home=home, head_point=[0.0, 0.0, -1.0], replay_clamp=[0.1] * 3 + [0.2] * 3)
    home[2] = -0.5  # the platform holds its own copy
    assert pf.home[2] == -0.45
    for arr in (pf.base_joints, pf.platform_joints, pf.home, pf.head_point, pf.replay_clamp):
        assert not arr.flags.writeable


def test_replace_unchecked_and_unloaded_skip_only_the_whole_platform_checks():
    """A singular platform (every leg radial: psi read as half the pair angle) is refused by the
    constructor, built by ``replace_unchecked`` for model experiments; its fields are still checked.
    ``unloaded`` is the platform with a massless payload, the capacity's F0."""
    b, p = symmetric_joints(0.25, [0, 120, 240], 110, 0.2, [60, 180, 300], 10)
    with pytest.raises(ConfigError, match="home pose is singular"):
        dataclasses.replace(PF, base_joints=b, platform_joints=p)
    radial = PF.replace_unchecked(base_joints=b, platform_joints=p)
    assert radial.home_condition > 1e12 and not radial.base_joints.flags.writeable
    with pytest.raises(ConfigError, match=r"`joints\.base`"):
        PF.replace_unchecked(base_joints=np.zeros((5, 3)))
    with pytest.raises(TypeError, match="no field 'stroke'"):
        PF.replace_unchecked(stroke=1.0)
    empty = PF.unloaded
    assert empty is PF.unloaded and empty.payload.mass == 0.0 and PF.payload.mass == 4.0
    np.testing.assert_array_equal(empty.payload.inertia, PF.payload.inertia)
    assert empty.actuator is PF.actuator


def test_shipped_platforms_construct_and_round_trip():
    """The embedded default and every file in samples/platforms: read, turned back into a platform
    file from ``to_dict`` (explicit joints, angles in deg), and read again, they are the same."""
    platforms = [PF] + [load_platform(path) for path in SHIPPED]
    assert len(platforms) >= 3
    for pf in platforms:
        d = pf.to_dict()
        table = {
            "name": d["name"],
            "gravity": d["gravity"],
            "joints": {"base": d["base_joints"], "platform": d["platform_joints"]},
            "home": {k: d["home"][k] for k in ("x", "y", "z")}
            | {f"{k}_deg": float(np.degrees(d["home"][k])) for k in ("roll", "pitch", "yaw")},
            "payload": d["payload"],
            "actuator": d["actuator"],
            "limits": {k: v for k, v in d["limits"].items() if v is not None},
        }
        if "replay" in d:
            table["replay"] = d["replay"]
        if "head_point" in d:
            table["head_point"] = d["head_point"]
        again = platform_from_dict(tomllib.loads(to_toml(table)), source=pf.source)
        assert again.to_dict() == d, pf.source


def test_cueing_presets_construct_and_round_trip():
    """The defaults and every preset: to TOML (``cueing show``'s writer) and back give equal params,
    and rebuilding each section from its own fields gives it back (the constructors accept what they
    made)."""
    for params in [CueingParams()] + [load_cueing(name) for name in presets()]:
        assert params_from_dict(tomllib.loads(to_toml(params.to_dict())), "again") == params
        for name in CueingParams.SECTIONS:
            section = getattr(params, name)
            assert type(section)(**_fields(section)) == section
        assert dataclasses.replace(params) == params


# --- cueing: every field of every section --------------------------------------------------------

CUEING = {
    cp.ReferenceParams: [("offset_body_m", [0.0, 0.0], "`reference.offset_body_m`")],
    cp.ScaleParams: [
        ("specific_force", -0.5, "`scale.specific_force` must be >= 0"),
        ("body_rate", [1.0, 2.0], "`scale.body_rate`"),
        ("attitude", "half", "`scale.attitude`"),
    ],
    cp.LimitParams: [
        ("specific_force_m_s2", 0.0, "`limits.specific_force_m_s2` must be > 0"),
        ("body_rate_deg_s", [60.0, float("nan"), 60.0], "`limits.body_rate_deg_s` must be a finite number"),
        ("linear_fraction", 1.0, "expected a value in (0, 1), got 1, for `limits.linear_fraction`"),
    ],
    cp.TranslationParams: [
        ("hp_cutoff_hz", -0.4, "`translation.hp_cutoff_hz` must be > 0"),
        ("hp_damping", [1.0, 0.0, 1.0], "`translation.hp_damping` must be > 0"),
        ("return_cutoff_hz", 0.0, "`translation.return_cutoff_hz` must be > 0"),
    ],
    cp.TiltParams: [
        ("enabled", 1, "expected true or false, got 1, for `tilt.enabled`"),
        ("lp_cutoff_hz", 0.0, "`tilt.lp_cutoff_hz` must be > 0"),
        ("lp_damping", "one", "`tilt.lp_damping` must be a finite number"),
        ("rate_limit_deg_s", -3.0, "`tilt.rate_limit_deg_s` must be > 0"),
        ("angle_limit_deg", 90.0, "expected an angle in (0, 90) deg, got 90, for `tilt.angle_limit_deg`"),
    ],
    cp.RotationParams: [
        ("order", 3, "expected 1 or 2, got 3, for `rotation.order`"),
        ("hp_cutoff_hz", [0.16, 0.16, 1e7], "`rotation.hp_cutoff_hz` = 1e+07 is beyond"),
        ("hp_damping", None, "`rotation.hp_damping`"),
    ],
    cp.ReplayParams: [
        ("hp_cutoff_hz", -0.05, "`replay.hp_cutoff_hz` must be >= 0"),
        ("hp_order", True, "expected 1 or 2, got True, for `replay.hp_order`"),
        ("hp_damping", 0.0, "`replay.hp_damping` must be > 0"),
        ("angle_limit_deg", [15.0, 15.0, 95.0], "expected angles in (0, 90) deg, got [15.0, 15.0, 95.0]"),
    ],
    CueingParams: [
        ("mode", "predictive", "expected one of classical, attitude_replay, optimal, got 'predictive', for `mode`"),
        ("name", 3, "expected a string, got 3, for `name`"),
        ("source", None, "expected a string, got None, for `source`"),
        ("notes", ["a"], "expected a string, got ['a'], for `notes`"),
    ]
    + [(name, {}, f"expected a {cls.__name__}, got dict, for `{name}`") for name, cls in CueingParams.SECTIONS.items()],
}


def _cueing_cases():
    for cls, cases in CUEING.items():
        for name, value, message in cases:
            yield pytest.param(cls, name, value, message, id=f"{cls.__name__}.{name}={value!r:.24}")


@pytest.mark.parametrize("cls, name, value, message", list(_cueing_cases()))
def test_a_bad_cueing_value_is_refused_by_constructor_and_replace(cls, name, value, message):
    with pytest.raises(ConfigError) as made:
        cls(**{name: value})
    with pytest.raises(ConfigError) as replaced:
        dataclasses.replace(cls(), **{name: value})
    assert message in str(made.value) and str(made.value) == str(replaced.value)
    assert "\n" not in str(made.value)


@pytest.mark.parametrize("cls", list(CUEING))
def test_every_cueing_field_has_a_bad_case(cls):
    assert {f.name for f in dataclasses.fields(cls)} == {name for name, _, _ in CUEING[cls]}


def test_a_section_normalises_its_values():
    """One number means every axis; numbers become floats (as a file's values always did)."""
    s = cp.ScaleParams(specific_force=1, body_rate=(np.float64(0.25), 0.5, 1))
    assert s.specific_force == (1.0, 1.0, 1.0) and s.body_rate == (0.25, 0.5, 1.0)
    assert all(type(g) is float for g in s.specific_force + s.body_rate)


def test_scaled_is_the_checked_product():
    """``scaled`` skips re-checking what it did not change, so it must equal the checked build,
    and still refuse gains beyond any sane value."""
    p = load_cueing("reid-nahon-1986")
    for k_t, k_r in ((0.3, None), (2.0, 0.0), (0.0, 1.5)):
        q = p.scaled(k_t, k_r)
        k_r = k_t if k_r is None else k_r
        s = p.scale
        want = cp.ScaleParams(
            tuple(k_t * g for g in s.specific_force), tuple(k_r * g for g in s.body_rate),
            tuple(k_r * g for g in s.attitude),
        )  # fmt: skip
        assert q == dataclasses.replace(p, scale=want)
    huge = dataclasses.replace(p, scale=cp.ScaleParams(body_rate=1e6))
    with pytest.raises(ConfigError, match=r"`scale\.body_rate` = 1e\+07 is beyond"):
        huge.scaled(10.0)


def test_pickling_keeps_arrays_read_only():
    """Batch and serve workers get platforms pickled: unpickled, the arrays are read-only again, the
    values are equal, and the caches (made again where needed) are not carried."""
    pf = dataclasses.replace(load_platform(SHIPPED[0]), head_point=[0.0, 0.0, -1.0], replay_clamp=[0.1] * 3 + [0.2] * 3)
    assert pf.home_condition > 1  # fills the caches
    back = pickle.loads(pickle.dumps(pf))
    assert "home_kinematics" not in vars(back)
    arrays = ("base_joints", "platform_joints", "home", "head_point", "replay_clamp")
    for name in arrays:
        assert not getattr(back, name).flags.writeable, name
    assert not back.payload.inertia.flags.writeable and not back.payload.cg.flags.writeable
    assert back.to_dict() == pf.to_dict()
    assert back.home_condition == pf.home_condition
    p = load_cueing("attitude-replay")
    assert pickle.loads(pickle.dumps(p)) == p


def test_home_values_follow_the_fields_they_depend_on():
    """The home check's values are shared between platforms of the same joints, home and CG, and
    only those: each platform's equal the model run on it afresh (inverse_kinematics and Eq 15)."""
    from auditor.platform.kinematics import inverse_kinematics, structure_matrices

    lower = dataclasses.replace(PF, home=[0.0, 0.0, -0.5, 0.0, 0.0, 0.0])
    high_cg = dataclasses.replace(PF, payload=Payload(4.0, [0.09, 0.09, 0.18], [0.0, 0.0, -0.3]))
    twin = dataclasses.replace(PF, name="twin")
    for pf in (PF, lower, high_cg, twin):
        kin = inverse_kinematics(pf, pf.home_demand)
        np.testing.assert_array_equal(pf.home_kinematics.length, kin.length)
        np.testing.assert_array_equal(pf.home_structure, structure_matrices(pf, kin)[0][0])
    assert lower.home_kinematics.length[0, 0] > PF.home_kinematics.length[0, 0]
    assert not np.array_equal(high_cg.home_structure, PF.home_structure)
    assert twin.home_kinematics is PF.home_kinematics and not twin.home_structure.flags.writeable
