"""The sinusoid analysis (Eq 18): scaling laws in omega and the limit frequencies."""

import numpy as np
import pytest

from auditor.platform import inverse_dynamics, load_platform
from auditor.platform.sine import sine_analysis, sine_demand


@pytest.fixture(scope="module")
def platform():
    return load_platform()


@pytest.mark.parametrize("model", ["paper", "exact"])
@pytest.mark.parametrize("dof, amp", [("surge", 0.1), ("pitch", 0.3), ("yaw", 0.4)])
def test_forces_are_static_plus_omega_squared(platform, dof, amp, model):
    """Along one cycle F(phi; omega) = F0(phi) + omega^2 F2(phi) exactly:
    rates scale with omega, accelerations and velocity products with omega^2."""
    F = {
        w: inverse_dynamics(platform, sine_demand(platform, dof, amp, w, samples=181), model).force for w in (0.7, 2.1)
    }
    static = sine_demand(platform, dof, amp, 1.0, samples=181)
    from auditor.platform import PlatformDemand

    F0 = inverse_dynamics(platform, PlatformDemand.static(static.t_s, static.p_base, static.rpy), model).force
    F2 = (F[0.7] - F0) / 0.7**2
    np.testing.assert_allclose(F[2.1], F0 + 2.1**2 * F2, rtol=1e-10, atol=1e-10)
    assert np.abs(F2).max() > 0.01


def test_limit_frequencies_are_tight(platform):
    """At the reported omega a limit is just reached; 1% above it is exceeded."""
    r = sine_analysis(platform, "surge", 0.1, 1.0)
    act = platform.actuator
    ws, wf = r.omega_limit["speed"], r.omega_limit["force"]
    at = sine_analysis(platform, "surge", 0.1, ws)
    assert np.abs(at.speed).max() == pytest.approx(act.max_speed, rel=1e-12)
    assert np.abs(sine_analysis(platform, "surge", 0.1, 1.01 * ws).speed).max() > act.max_speed
    at = sine_analysis(platform, "surge", 0.1, wf)
    assert np.abs(at.force).max() == pytest.approx(act.max_force, rel=1e-9)
    assert np.abs(sine_analysis(platform, "surge", 0.1, 0.99 * wf).force).max() < act.max_force
    assert np.abs(sine_analysis(platform, "surge", 0.1, 1.01 * wf).force).max() > act.max_force
    assert r.omega_limit["stroke"] is None


def test_speed_limit_falls_as_one_over_amplitude_for_small_motion(platform):
    """For small amplitude dL/dphi is linear in A1, so omega_speed ~ 1/A1."""
    w1 = sine_analysis(platform, "sway", 0.001, 1.0).omega_limit["speed"]
    w2 = sine_analysis(platform, "sway", 0.002, 1.0).omega_limit["speed"]
    assert w1 / w2 == pytest.approx(2.0, rel=1e-2)


def test_heave_moves_all_legs_alike_and_reaches_stroke(platform):
    r = sine_analysis(platform, "heave", 0.15, 0.1)
    np.testing.assert_allclose(r.length, np.repeat(r.length[:, :1], 6, axis=1), rtol=1e-13)
    assert r.omega_limit["stroke"] == 0.0  # 0.45 +- 0.15 m of heave needs 0.613 m legs


def test_rotation_about_cg_keeps_cg_still(platform):
    d = sine_demand(platform, "roll", 0.3, 1.0)
    from auditor.core.frames import matrices_from_rpy

    cg = d.p_base + matrices_from_rpy(d.rpy) @ platform.payload.cg
    np.testing.assert_allclose(cg, np.broadcast_to(platform.home[:3] + platform.payload.cg, cg.shape), atol=1e-15)


def test_sine_gives_a_verdict_at_the_requested_point(capsys):
    """The issue's case: 5 cm of heave at 1 rad/s is 241 % of the speed limit (leg speed
    A1 w |dL/dz| over 0.02 m/s) and exits 1; 1 cm at 0.3 rad/s passes and exits 0."""
    from auditor.cli import main

    assert main(["sine", "--dof", "heave", "--amplitude", "5cm", "--omega", "1"]) == 1
    assert "FAIL at omega = 1 rad/s: speed 241% (leg 1) of the limit" in capsys.readouterr().out
    assert main(["sine", "--dof", "heave", "--amplitude", "1cm", "--omega", "0.3"]) == 0
    assert "PASS at omega = 0.3 rad/s: every limit holds" in capsys.readouterr().out


def test_sine_refuses_a_motion_beyond_the_end_stops(capsys):
    from auditor.cli import main

    assert main(["sine", "--dof", "heave", "--amplitude", "5", "--omega", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "beyond the actuators' end stops 0.3..0.6 m" in err[0]
