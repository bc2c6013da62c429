"""The platform file: the Table 1 default and the errors for bad files."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from auditor.core.errors import ConfigError
from auditor.platform import load_platform
from auditor.platform.config import platform_from_dict

ROOT = Path(__file__).parents[1]
TABLE1 = ROOT / "samples" / "platforms" / "table1.toml"


def _table1():
    return tomllib.loads(TABLE1.read_text())


def test_default_is_table1():
    """auditor's reading of Table 1 (docs/model.md): joints, home, payload and actuator."""
    pf = load_platform()
    assert pf.to_dict() | {"source": ""} == load_platform(TABLE1).to_dict() | {"source": ""}
    az_b = np.rad2deg(np.arctan2(pf.base_joints[:, 1], pf.base_joints[:, 0])) % 360
    az_p = np.rad2deg(np.arctan2(pf.platform_joints[:, 1], pf.platform_joints[:, 0])) % 360
    np.testing.assert_allclose(az_b, [27.5, 92.5, 147.5, 212.5, 267.5, 332.5])
    np.testing.assert_allclose(az_p, [57.5, 62.5, 177.5, 182.5, 297.5, 302.5])
    np.testing.assert_allclose(np.linalg.norm(pf.base_joints, axis=1), 0.25)
    np.testing.assert_allclose(np.linalg.norm(pf.platform_joints, axis=1), 0.2)
    np.testing.assert_array_equal(pf.home, [0, 0, -0.45, 0, 0, 0])
    assert pf.payload.mass == 4.0
    np.testing.assert_array_equal(pf.payload.inertia, np.diag([0.09, 0.09, 0.18]))
    np.testing.assert_array_equal(pf.payload.cg, [0, 0, -0.05])
    a = pf.actuator
    assert (a.min_length, a.max_length, a.max_speed, a.max_force) == (0.3, 0.6, 0.02, 90.0)
    # Table 1's 0.01 kg m^2 about the base joint at L = 0.3 m (parallel axis)
    assert a.I1c + a.m1 * (0.3 - a.d1) ** 2 == pytest.approx(0.01, rel=1e-12)
    assert a.I2c + a.m2 * a.l2**2 == pytest.approx(0.01, rel=1e-12)
    assert pf.gravity == 9.80665


def test_explicit_joints_equal_symmetric_form():
    pf = load_platform()
    data = _table1()
    data["joints"] = {"base": pf.base_joints.tolist(), "platform": pf.platform_joints.tolist()}
    np.testing.assert_array_equal(platform_from_dict(data).base_joints, pf.base_joints)


def _edit(table, key, value):
    data = _table1()
    if table:
        data[table][key] = value
    else:
        data[key] = value
    return data


@pytest.mark.parametrize(
    "table, key, value, match",
    [
        ("actuator", "stroke", 0.3, "unknown key `stroke` in \\[actuator\\]"),
        ("", "colour", "red", "unknown key `colour`"),
        ("payload", "mass", -1.0, "`payload.mass` must be > 0"),
        ("actuator", "m1", -0.1, "`actuator.m1` must be >= 0"),
        ("actuator", "min_length", 0.7, "`actuator.min_length` .* must be below"),
        ("actuator", "max_speed", "fast", "`actuator.max_speed` must be a finite number"),
        ("payload", "inertia", [1.0, 0.1, 0.1], "not a rigid body's inertia"),
        ("payload", "cg", [0, 0], "`payload.cg` must be finite numbers of shape \\(3,\\)"),
        ("home", "z", 0.45, "`home.z` must be negative"),
        ("home", "z", -0.7, "leg 1 is .* outside the usable stroke"),
        ("limits", "stroke_margin", 0.2, "leaves no usable stroke"),
        ("limits", "max_condition", 0.5, "`limits.max_condition` must be > 1"),
        ("joints", "base_pair_angle_deg", 0.0, "base joints of legs .* coincide"),
    ],
)
def test_bad_values_name_the_key(table, key, value, match):
    with pytest.raises(ConfigError, match=match):
        platform_from_dict(_edit(table, key, value))


def test_half_angle_reading_is_singular():
    """psi read as half the pair angle: every leg radial, nothing resists yaw."""
    data = _table1()
    data["joints"]["base_pair_angle_deg"] = 110.0
    data["joints"]["platform_pair_angle_deg"] = 10.0
    with pytest.raises(ConfigError, match="home pose is singular"):
        platform_from_dict(data)


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = = not toml")
    with pytest.raises(ConfigError, match="bad.toml: not a valid TOML file"):
        load_platform(bad)
    missing = tmp_path / "p.toml"
    missing.write_text('name = "x"\n')
    with pytest.raises(ConfigError, match="p.toml: missing table \\[joints\\]"):
        load_platform(missing)
