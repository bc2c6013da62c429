"""The performance envelope (issue 7): largest feasible amplitude, binding limits, payload."""

import dataclasses

import numpy as np
import pytest

from auditor.audit import limits as lim
from auditor.platform import eq17_payload, inverse_dynamics, load_platform, payload_capacity
from auditor.platform.envelope import (
    DOFS,
    cycle_utilisation,
    envelope,
    half_cycle_phases,
    payload_curve,
    sine_demands,
)
from auditor.platform.sine import sine_analysis, sine_demand
from reports.envelope import envelope_csv, envelope_to_dict, payload_csv, payload_to_dict

FREQS = np.array([0.01, 0.02, 0.3, 2.0, 8.0])  # Hz: stroke-, speed- and high-frequency cells


@pytest.fixture(scope="module")
def platform():
    return load_platform()


@pytest.fixture(scope="module")
def env(platform):
    return envelope(platform, "all", FREQS)


@pytest.fixture(scope="module")
def fast_platform(platform):
    """Table 1 with fast, weak actuators, so that force binds at high frequency."""
    act = dataclasses.replace(platform.actuator, max_speed=2.0, max_force=40.0)
    return dataclasses.replace(platform, actuator=act)


def full_cycle_passes(platform, dof, amplitude, omega, model="paper"):
    """Independent check: sine_demand over a full cycle, the audit's own limit test."""
    demand = sine_demand(platform, dof, amplitude, omega, samples=361)
    loads = inverse_dynamics(platform, demand, model, condition=False)
    values = lim.checked_values(platform, loads)
    limits = lim.limit_values(platform)
    return all(np.max(values[k]) <= limits[k].value for k in ("stroke", "speed", "force"))


def test_amplitude_is_the_largest_feasible(platform, env):
    """At the envelope no limit is exceeded; at 1.01 times it one is (same phases)."""
    assert env.amplitude.shape == (6, len(FREQS))
    for i, dof in enumerate(env.dofs):
        for j, w in enumerate(env.omega):
            a = env.amplitude[i, j]
            assert env.binding[i, j] in ("stroke", "speed", "force"), (dof, j)
            assert full_cycle_passes(platform, dof, a, w), (dof, env.frequency_hz[j])
            assert not full_cycle_passes(platform, dof, 1.01 * a, w), (dof, env.frequency_hz[j])
            assert not full_cycle_passes(platform, dof, (1 + env.rtol) * a, w), (dof, j)
    assert np.all(env.utilisation <= 1.0)
    # the binding limit is close to its limit: within rtol of amplitude, times the
    # utilisation's sensitivity to amplitude (above 1 for stroke, measured from mid-stroke)
    which = np.array([["stroke", "speed", "force"].index(b) for b in env.binding.ravel()])
    u = env.utilisation.reshape(-1, 3)[np.arange(which.size), which]
    assert np.all(u > 0.99)


def test_full_cycle_check_with_the_batched_evaluator(platform, env):
    """The batched evaluator agrees: all utilisations <= 1 at A, one > 1 at 1.01 A."""
    k = np.repeat([DOFS.index(d) for d in env.dofs], len(FREQS))
    w = np.tile(env.omega, 6)
    a = env.amplitude.ravel()
    phase = half_cycle_phases(env.phases)
    u_at, _ = cycle_utilisation(platform, k, a, w, phase)
    u_up, _ = cycle_utilisation(platform, k, 1.01 * a, w, phase)
    assert np.all(u_at <= 1) and np.all(u_up.max(axis=1) > 1)


def test_half_cycle_equals_the_full_cycle(platform):
    """|speed| and force at phi and 2 pi - phi coincide, in both models."""
    rng = np.random.default_rng(7)
    k = rng.integers(0, 6, 8)
    a = np.where(k < 3, 0.05, 0.3) * rng.uniform(0.2, 1, 8)
    w = rng.uniform(0.5, 30, 8)
    for model in ("paper", "exact"):
        half, _ = cycle_utilisation(platform, k, a, w, half_cycle_phases(91), model=model)
        full, _ = cycle_utilisation(platform, k, a, w, np.linspace(0, 2 * np.pi, 181), model=model)
        np.testing.assert_allclose(half, full, rtol=1e-12)


def test_batched_demand_is_sine_demand(platform):
    """sine_demands stacks exactly the cycles sine_demand gives, one per row."""
    phase = half_cycle_phases(11)
    d = sine_demands(platform, [0, 3, 5], [0.1, 0.3, 0.2], [1.0, 2.0, 3.0], phase)
    for row, (dof, a, w) in enumerate([("surge", 0.1, 1.0), ("roll", 0.3, 2.0), ("yaw", 0.2, 3.0)]):
        ref = sine_demand(platform, dof, a, w, samples=21)
        sl = slice(row * 11, row * 11 + 11)
        for f in ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc"):
            np.testing.assert_allclose(getattr(d, f)[sl], getattr(ref, f)[:11], rtol=0, atol=1e-15)


def test_speed_bound_amplitude_falls_as_one_over_omega(platform):
    """Where speed binds at small amplitude, dL/dphi is linear in A: A omega is constant."""
    f = np.geomspace(2.0, 20.0, 5)
    e = envelope(platform, ["sway", "pitch", "heave"], f)
    assert np.all(e.binding == "speed")
    product = e.amplitude * e.omega[None, :]
    # within the 0.1% bracket, plus 0.1% of curvature of dL/dphi in A at 1 cm of sway
    np.testing.assert_allclose(product, np.broadcast_to(product[:, -1:], product.shape), rtol=2e-3)
    slope = np.polyfit(np.log(e.omega), np.log(e.amplitude.T), 1)[0]
    np.testing.assert_allclose(slope, -1.0, atol=2e-3)
    # and exactly: at the envelope the speed utilisation is 1 to within rtol
    np.testing.assert_allclose(e.utilisation[..., 1], 1.0, atol=e.rtol)


def test_speed_bound_agrees_with_sine_analysis(platform, env):
    """sine_analysis at the envelope amplitude puts the speed limit at that frequency."""
    i, j = env.dofs.index("surge"), 2
    assert env.binding[i, j] == "speed"
    a, w = env.amplitude[i, j], env.omega[j]
    w_speed = sine_analysis(platform, "surge", a, w, samples=361).omega_limit["speed"]
    assert w <= w_speed <= w * (1 + env.rtol)


def test_stroke_binds_at_low_frequency_whatever_the_frequency(platform, env):
    i = env.dofs.index("surge")
    assert list(env.binding[i, :2]) == ["stroke", "stroke"]
    assert env.amplitude[i, 0] == pytest.approx(env.amplitude[i, 1], rel=2 * env.rtol)
    r = sine_analysis(platform, "surge", env.amplitude[i, 0], 1.0, samples=361)
    assert r.omega_limit["stroke"] is None
    assert sine_analysis(platform, "surge", 1.01 * env.amplitude[i, 0], 1.0, samples=361).omega_limit["stroke"] == 0.0


def test_force_binds_for_fast_weak_actuators(fast_platform):
    """With 2 m/s, 40 N actuators force binds at high frequency, and the cells are tight."""
    f = np.array([3.0, 10.0])
    e = envelope(fast_platform, ["surge", "roll"], f)
    assert np.all(e.binding == "force"), e.binding
    for i, dof in enumerate(e.dofs):
        for j, w in enumerate(e.omega):
            assert full_cycle_passes(fast_platform, dof, e.amplitude[i, j], w)
            assert not full_cycle_passes(fast_platform, dof, 1.01 * e.amplitude[i, j], w)


def test_exact_model_envelope_is_tight(platform):
    e = envelope(platform, ["yaw"], [0.01, 1.0], model="exact")
    for j, w in enumerate(e.omega):
        assert full_cycle_passes(platform, "yaw", e.amplitude[0, j], w, "exact")
        assert not full_cycle_passes(platform, "yaw", 1.01 * e.amplitude[0, j], w, "exact")


def test_home_that_fails_gives_zero_amplitude(platform):
    weak = dataclasses.replace(platform, actuator=dataclasses.replace(platform.actuator, max_force=5.0))
    e = envelope(weak, ["surge"], [0.1, 1.0])
    assert np.all(e.amplitude == 0) and np.all(e.binding == "force")


def test_rotation_point_changes_the_envelope(platform):
    cg = envelope(platform, ["roll"], [0.5])
    origin = envelope(platform, ["roll"], [0.5], about=[0.0, 0.0, 0.0])
    assert cg.amplitude[0, 0] != pytest.approx(origin.amplitude[0, 0], rel=1e-2)


def test_table_outputs(env):
    d = envelope_to_dict(env)
    assert d["schema"] == "auditor.envelope/1" and list(d["dofs"]) == list(DOFS)
    assert len(d["dofs"]["roll"]["amplitude"]) == len(FREQS) and d["dofs"]["roll"]["unit"] == "rad"
    import json

    json.dumps(d)
    rows = envelope_csv(env).splitlines()
    assert rows[0].startswith("dof,frequency_hz,omega_rad_s,amplitude,unit,binding,leg")
    assert len(rows) == 1 + 6 * len(FREQS)
    assert rows[1].split(",")[0] == "surge"


def test_bad_arguments(platform):
    from auditor.core.errors import ConfigError

    with pytest.raises(ConfigError, match="DOFs"):
        envelope(platform, ["twist"], [1.0])
    with pytest.raises(ConfigError, match="frequencies"):
        envelope(platform, ["surge"], [0.0])
    with pytest.raises(ConfigError, match="amplitude"):
        payload_curve(platform, "surge", -1.0)


# ---- payload (Eq 17) ------------------------------------------------------------------


@pytest.mark.parametrize("dof, amp", [("surge", 0.05), ("pitch", 0.2), ("heave", 0.03)])
def test_eq17_payload_put_back_gives_the_force_limit(platform, dof, amp):
    """Eq 17's payload in the model gives exactly +-max_force on the binding leg,
    and no leg beyond it anywhere on the cycle."""
    f = np.array([0.05, 0.5, 2.0])
    curve = payload_curve(platform, dof, amp, f)
    fmax = platform.actuator.max_force
    for j, w in enumerate(curve.omega):
        m = curve.mass[j]
        assert np.isfinite(m) and m > 0
        d = sine_demands(platform, [DOFS.index(dof)], [amp], [w], half_cycle_phases(181))
        k = int(np.argmin(np.abs(half_cycle_phases(181) - curve.phase[j])))
        leg = curve.leg[j] - 1
        one = type(d)(*(getattr(d, fld)[k : k + 1] for fld in d.__dataclass_fields__))
        mass17, _ = eq17_payload(platform, one, leg, curve.force[j])
        assert mass17[0] == pytest.approx(m, rel=1e-10)
        heavy = dataclasses.replace(platform, payload=dataclasses.replace(platform.payload, mass=m))
        F = inverse_dynamics(heavy, d).force
        assert F[k, leg] == pytest.approx(curve.force[j], rel=1e-10)
        assert np.abs(F).max() <= fmax * (1 + 1e-10)


def test_payload_curve_is_payload_capacity_per_cycle(platform):
    """The batched curve equals payload_capacity called on each cycle (reference loop)."""
    f = np.array([0.02, 0.4, 3.0])
    curve = payload_curve(platform, "roll", 0.3, f, model="exact")
    for j, w in enumerate(curve.omega):
        d = sine_demands(platform, [3], [0.3], [w], half_cycle_phases(181))
        ref = payload_capacity(platform, d, model="exact")
        assert curve.mass[j] == pytest.approx(ref.mass, rel=1e-12)
        assert curve.leg[j] == ref.leg + 1 and curve.force[j] == ref.force


def test_payload_falls_with_frequency_and_flags_kinematics(platform):
    curve = payload_curve(platform, "surge", 0.05, np.geomspace(0.01, 5, 12))
    m = curve.mass[np.isfinite(curve.mass)]
    assert m[0] > 20 and np.all(np.diff(m) < 1e-9 * m[:-1])
    assert curve.kinematic_ok[0] and not curve.kinematic_ok[-1]  # speed fails fast
    d = payload_to_dict(curve)
    assert d["schema"] == "auditor.payload/1" and len(d["mass_kg"]) == 12
    assert payload_csv(curve).splitlines()[0].startswith("frequency_hz,omega_rad_s,mass_kg")


def test_csv_and_json_read_back_to_the_result(env, platform):
    """The files of ``reports.envelope`` hold the model's arrays: read back by the standard library
    (``csv.DictReader``, ``json.loads``), the envelope's CSV gives every amplitude to its 6
    significant digits (relative error <= 5e-6) and every utilisation to 6 decimals, and the
    payload curve's NaN (no mass carries a 5 cm surge at 8 Hz and above) is an empty cell and a
    JSON null, never the string "nan"."""
    import csv
    import io
    import json

    rows = list(csv.DictReader(io.StringIO(envelope_csv(env))))
    got = np.array([float(r["amplitude"]) for r in rows]).reshape(env.amplitude.shape)
    np.testing.assert_allclose(got, env.amplitude, rtol=5e-6, atol=1e-300)
    u = np.array([[float(r[f"{k}_utilisation"]) for k in ("stroke", "speed", "force")] for r in rows])
    np.testing.assert_allclose(u.reshape(env.utilisation.shape), env.utilisation, rtol=0, atol=5e-7)
    assert [r["binding"] for r in rows] == env.binding.ravel().tolist()
    assert [int(r["leg"]) for r in rows] == env.leg.ravel().tolist()
    d = json.loads(json.dumps(envelope_to_dict(env)))
    assert d["dofs"]["pitch"]["amplitude"] == env.curve("pitch").tolist()

    curve = payload_curve(platform, "surge", 0.05, [0.05, 8.0, 10.0])
    assert np.isfinite(curve.mass[0]) and np.isnan(curve.mass[1:]).all()
    cells = list(csv.DictReader(io.StringIO(payload_csv(curve))))
    assert float(cells[0]["mass_kg"]) == pytest.approx(curve.mass[0], rel=5e-6)
    assert [c["mass_kg"] for c in cells[1:]] == ["", ""] and [c["leg"] for c in cells[1:]] == ["0", "0"]
    p = json.loads(json.dumps(payload_to_dict(curve)))
    assert p["mass_kg"][1:] == [None, None] and p["force_n"][1:] == [None, None]
