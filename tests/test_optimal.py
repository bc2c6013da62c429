"""The optimal cueing (docs/optimal.md): a receding-horizon QP whose demand the normal audit passes.

The references are independent of the optimiser: the full audit (kinematics, dynamics, every limit)
judges its demand; a flight made from a motion the rig can perform has a perfect cue (error 0); the
spline's algebra is checked against its own closed-form derivatives.
"""

import dataclasses
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import perception
from auditor.audit import audit, optimal
from auditor.audit import limits as lim
from auditor.audit.optimal import OptimalCueError, optimal_cue
from auditor.audit.optimal_qp import KNOT_STATE, MID_STATE, WindowQP, knot_maps, mid_maps, spline_at
from auditor.core.series import FlightSeries
from auditor.logs import read_flight
from auditor.platform import inverse_dynamics, load_platform
from cueing import load_cueing

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
SCHEMA = ROOT / "reports" / "schema" / "report-1.schema.json"


def _bump(t, amp, w):
    """``amp (1 - cos w t)^2`` and its first two derivatives: zero, at rest, at t = 0 (closed forms)."""
    c, s = np.cos(w * t), np.sin(w * t)
    x = amp * (1 - c) ** 2
    v = 2 * amp * w * (1 - c) * s
    a = 2 * amp * w**2 * (s * s + (1 - c) * c)
    return x, v, a


def followable_flight(seconds=8.0, fs=50.0):
    """A flight whose perceived motion is a motion of P itself, slow and small: the vehicle's body rates
    and specific force are the platform's own channels at the head point (perception.platform_channels)
    for this pose trajectory, so a perfect cue exists, and it starts at rest at home as the cue does."""
    pf = load_platform()
    t = np.arange(0.0, seconds, 1.0 / fs)
    amp = np.array([0.002, -0.0015, 0.001, 0.004, -0.003, 0.003])  # m and rad; peaks four times these
    w = np.array([0.5, 0.6, 0.7, 0.55, 0.45, 0.65])
    x, v, a = (np.stack(k, axis=1) for k in zip(*(_bump(t, amp[i], w[i]) for i in range(6))))
    ch = perception.platform_channels(x[:, 3:], v[:, 3:], a[:, 3:], a[:, :3], np.asarray(pf.payload.cg))
    return FlightSeries(t, x[:, 3:], ch[:, :3], ch[:, 3:])


def sample_head(seconds):
    fl = read_flight(SAMPLE)
    m = int(np.searchsorted(fl.t_s, fl.t_s[0] + seconds))
    return FlightSeries(fl.t_s[:m] - fl.t_s[0], fl.rpy[:m], fl.omega_body[:m], fl.f_body[:m])


def violent_flight(seconds=1.5, fs=50.0, seed=3):
    """Far beyond any small rig: body rates of a few rad/s and specific forces of +-2 g, random."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1.0 / fs)
    n = t.size
    rates = np.cumsum(rng.normal(0, 0.4, (n, 3)), axis=0)
    rates -= rates.mean(axis=0)
    f = np.array([0.0, 0.0, -9.80665]) + np.cumsum(rng.normal(0, 2.0, (n, 3)), axis=0) * 0.2
    return FlightSeries(t, np.zeros((n, 3)), np.clip(rates, -3, 3), np.clip(f, -20, 20))


def tight_rig():
    pf = load_platform()
    return dataclasses.replace(pf, actuator=dataclasses.replace(pf.actuator, max_speed=0.006, max_force=70.0))


def worst_utilisation(platform, demand):
    util = lim.utilisations(
        lim.checked_values(platform, inverse_dynamics(platform, demand)), lim.limit_values(platform)
    )
    return max(float(np.max(u)) for u in util.values())


def test_spline_maps_are_the_splines_own_state():
    """The knot and mid-step maps give the B-spline's value and derivatives (spline_at, and central
    differences of its value), so the QP constrains the motion the demand really holds."""
    rng = np.random.default_rng(0)
    dt, n = 0.1, 8
    c = rng.normal(size=(n + 3, 1))
    W, Wm = knot_maps(dt, n), mid_maps(dt, n)
    k = np.arange(n)
    at_knots = np.stack(spline_at(c, dt, np.zeros(n), k), axis=0)[:, :, 0]  # state at knots 0..n-1
    assert np.allclose(W[:, : n - 1] @ c[:, 0], at_knots[:, 1:])  # W's row k-1 is knot k
    at_mid = np.stack(spline_at(c, dt, np.full(n, 0.5), k), axis=0)[:, :, 0]
    assert np.allclose(Wm @ c[:, 0], at_mid)
    h = 1e-5
    q = lambda s: spline_at(c, dt, np.array([s]), np.array([3]))[0][0, 0]  # noqa: E731
    qd = spline_at(c, dt, np.array([0.3]), np.array([3]))[1][0, 0]
    assert qd == pytest.approx((q(0.3 + h / dt) - q(0.3 - h / dt)) / (2 * h), rel=1e-6)
    assert KNOT_STATE.shape == (3, 3) and MID_STATE.shape == (3, 4)


@pytest.mark.parametrize("model", ["paper", "exact"])
def test_the_linearisation_is_the_models_own_jacobian(model):
    """The windows' Jacobian takes large steps in the velocities and accelerations, exact only because
    the rigid bodies' outputs are quadratic in the velocities and linear in the accelerations (leg
    lengths depend on the pose alone, leg speeds linearly on the velocity). Checked on the model
    itself: second differences in an acceleration and third in a velocity vanish to round-off, the
    lengths do not move with either, nor the speeds with an acceleration; and the Jacobian is the one
    of tiny central steps in every variable (a model with friction, sign(speed), would fail here)."""
    pf = load_platform()
    op = load_cueing("optimal").optimal
    prob = optimal._problem(pf, model, np.asarray(pf.payload.cg), op, perception.load_perception(None), np.ones(6))
    rng = np.random.default_rng(1)
    S = np.concatenate([rng.normal(0, 0.01, (40, 6)), rng.normal(0, 0.05, (40, 6)), rng.normal(0, 0.5, (40, 6))], 1)
    out = lambda x: optimal._outputs(prob, x)  # noqa: E731
    f0 = out(S)
    scale = np.abs(f0).max(axis=0) + 1.0
    for i in range(6, 18):
        e = np.zeros(18)
        e[i] = 0.7
        fp, fm, f2 = out(S + e), out(S - e), out(S + 2 * e)
        assert np.all(fp[:, :6] == f0[:, :6])  # lengths: the pose alone
        if i >= 12:
            assert np.all(fp[:, 6:12] == f0[:, 6:12])  # speeds: not the acceleration
            assert np.max(np.abs(fp - 2 * f0 + fm) / scale) < 1e-12  # linear in it
        else:
            assert np.max(np.abs((fp - 2 * f0 + fm)[:, 6:12]) / scale[6:12]) < 1e-12  # speeds linear
            assert np.max(np.abs(f2 - 3 * fp + 3 * f0 - fm) / scale) < 1e-12  # quadratic
    q0, D = optimal._linearised(prob, S)
    assert np.allclose(q0, f0, rtol=1e-12, atol=1e-12)  # a batch's kernels, numpy's on 40 states
    h = 1e-6
    tiny = np.stack([(out(S + h * np.eye(18)[i]) - out(S - h * np.eye(18)[i])) / (2 * h) for i in range(18)], axis=2)
    assert np.max(np.abs(D - tiny) / scale[None, :, None]) < 1e-6
    s0, Ds = optimal._speeds_linearised(prob, S)
    assert np.allclose(s0, f0[:, 6:12], rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(Ds - tiny[:, 6:12]) / scale[None, 6:12, None]) < 1e-6


def test_follows_a_flight_the_rig_can_follow():
    """A slow, small flight made of a platform motion: the optimal demand reproduces it, every channel's
    RMS error within 5 % of its threshold, and the normal audit passes it."""
    result = audit(followable_flight(), load_platform(), load_cueing("optimal"), series=False)
    assert result.passed
    channels = dict(result.fidelity.fidelity.channels)
    assert max(c.rms_error_thr for c in channels.values()) <= 0.05, {k: c.rms_error_thr for k, c in channels.items()}
    assert result.info.cueing.details["optimal"]["solver"] == "daqp"
    assert result.suggested_scale.overall is None  # the scale search is skipped
    # its motion is slow: the knot grid holds it all, and nothing is warned of
    assert max(result.info.cueing.details["optimal"]["beyond_grid_thr"]) < 0.01
    assert not [w for w in result.warnings if "knots" in w]


@pytest.mark.parametrize(
    "make_flight, make_platform",
    [
        (lambda: sample_head(8.0), load_platform),
        (violent_flight, load_platform),
        (violent_flight, tight_rig),
    ],
    ids=["sample", "violent", "violent-tight-rig"],
)
def test_never_crosses_a_limit_on_the_full_model(make_flight, make_platform):
    """Whatever the flight and the rig, the demand holds every limit on the full model (the audit's
    kinematics and dynamics at every sample), and the normal audit passes it."""
    flight, pf = make_flight(), make_platform()
    cue = optimal_cue(flight, pf, load_cueing("optimal"))
    assert worst_utilisation(pf, cue.result.demand) <= 1.0
    result = audit(flight, pf, load_cueing("optimal"), series=False)
    assert result.passed


def _total(flight, **optimal):
    params = load_cueing("optimal")
    params = dataclasses.replace(params, optimal=dataclasses.replace(params.optimal, **optimal))
    return audit(flight, load_platform(), params, series=False).fidelity.fidelity.total_thr


@pytest.fixture(scope="module")
def head_total():
    """The sample's first 8 s: (flight, total_thr with the preset's settings)."""
    flight = sample_head(8.0)
    return flight, _total(flight)


def test_total_is_stable_in_the_tolerance(head_total):
    """A tolerance ten times tighter changes total_thr by less than 2 %: the answer is the problem's,
    not the solver's (measured: 1.49925 and 1.49925)."""
    flight, base = head_total
    assert _total(flight, tolerance=1e-6) == pytest.approx(base, rel=0.02)


def test_total_is_stable_in_the_horizon(head_total):
    """Doubling the preview (3 s to 6 s) changes total_thr by less than 2 % (issue 30's criterion;
    measured: 1.4993 and 1.5198, 1.4 %). With the channels weighed alike the longer horizon lowered the
    solver's own cost and raised total_thr (1.577 -> 1.611, 2.1 %): the cost was not the metric; with
    ``weighting = "metric"`` it is, to first order."""
    flight, base = head_total
    assert _total(flight, horizon_s=6.0) == pytest.approx(base, rel=0.02)


_DIGEST = """
import hashlib, sys
sys.path.insert(0, {tests!r})
from test_optimal import sample_head
from auditor.audit.optimal import optimal_cue
from auditor.platform import load_platform
from cueing import load_cueing
d = optimal_cue(sample_head(4.0), load_platform(), load_cueing("optimal")).result.demand
h = hashlib.sha256()
for k in ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc"):
    h.update(getattr(d, k).tobytes())
print(h.hexdigest())
"""


def test_the_two_solvers_find_the_same_cue():
    """daqp (an active-set method, the default) and osqp (ADMM) are independent solvers of each window's
    QP: on the sample's first 4 s they keep the same motion, to their tolerances (1e-5), and score the
    same (measured: the same total_thr to 4 digits on the first 30 s, 1.5248)."""
    pf, params = load_platform(), load_cueing("optimal")
    assert params.optimal.solver == "daqp"
    by = {}
    for solver in ("daqp", "osqp"):
        p = dataclasses.replace(params, optimal=dataclasses.replace(params.optimal, solver=solver))
        by[solver] = optimal_cue(sample_head(4.0), pf, p)
    a, b = by["daqp"].result.demand, by["osqp"].result.demand
    assert np.max(np.abs(a.p_base - b.p_base)) < 1e-4  # m
    assert np.max(np.abs(a.rpy - b.rpy)) < 1e-4  # rad
    assert by["daqp"].info.objective == pytest.approx(by["osqp"].info.objective, rel=1e-4)
    from importlib.metadata import version

    assert by["daqp"].info.solver_version == version("daqp")
    assert by["osqp"].info.solver_version == version("osqp")
    # each reports its own iterations, summed over its solves
    assert by["daqp"].info.iterations > 0 and by["osqp"].info.iterations > by["daqp"].info.iterations


def test_daqp_stopping_short_falls_back_to_osqp(monkeypatch):
    """A daqp solve that stops short (its iteration limit; a 10-minute flight's elastic stage did) is
    solved with osqp instead, counted in ``fallbacks`` (the first, coarser solve's too): the cue is
    osqp's where daqp gave up."""
    from auditor.audit import optimal_qp

    real = optimal_qp.WindowQP._daqp
    calls = []

    def short(self, q, A, lo, hi, warm, elastic):  # the whitened problem, as solve hands it to daqp
        calls.append(1)
        if len(calls) % 2:  # every other solve stops short
            return np.full(self.n, np.nan), "daqp: iteration limit", 0
        return real(self, q, A, lo, hi, warm, elastic)

    monkeypatch.setattr(optimal_qp.WindowQP, "_daqp", short)
    pf, params = load_platform(), load_cueing("optimal")
    got = optimal_cue(sample_head(3.0), pf, params)
    assert got.info.fallbacks == (len(calls) + 1) // 2 > 0
    assert got.info.to_dict()["fallbacks"] == got.info.fallbacks
    osqp = dataclasses.replace(params, optimal=dataclasses.replace(params.optimal, solver="osqp"))
    ref = optimal_cue(sample_head(3.0), pf, osqp).result.demand
    assert np.max(np.abs(got.result.demand.p_base - ref.p_base)) < 1e-4  # the same cue, whichever solved


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_an_elastic_solve_crosses_only_the_rows_the_guess_crosses(solver):
    """Two rows no point meets together: ``|z0 + 5| <= 1`` and ``|z0| <= 1`` (closed form). The guess
    z = 0 crosses the first and meets the second, which only the screening brings in. The plain solve
    has no solution; "crossed" holds the row the guess meets and crosses the other as little as it
    can (z0 = -1, the first row at 4); "screened" shares the crossing between the two (least squares of
    the two slacks: z0 = -2.5, each row 1.5 over). Both stages' tolerance and the second stage's room
    (ELASTIC_ROOM, 1e-3 of a row) leave z0 within 1e-2 of these."""
    from auditor.audit import optimal as opt

    n = 3
    qp = WindowQP(n, 1e-8, solver)
    P, q = np.eye(n), np.zeros(n)
    rows = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    mid, cap = np.array([5.0, 0.0]), np.array([1.0, 1.0])
    terminal, warm = np.zeros((0, n)), np.zeros(n)
    plain = opt._screened(qp, P, q, rows, mid, cap, terminal, warm)
    assert plain.status not in opt.ACCEPTED
    held = opt._screened(qp, P, q, rows, mid, cap, terminal, warm, elastic="crossed")
    assert held.status in opt.ACCEPTED and held.z[0] == pytest.approx(-1.0, abs=1e-2)
    shared = opt._screened(qp, P, q, rows, mid, cap, terminal, warm, elastic="screened")
    assert shared.status in opt.ACCEPTED and shared.z[0] == pytest.approx(-2.5, abs=1e-2)
    assert np.allclose(held.z[1:], 0.0, atol=1e-6) and np.allclose(shared.z[1:], 0.0, atol=1e-6)


def test_same_inputs_same_demand_whatever_the_threads():
    """Twice in one process, and in processes offered 1 or 2 BLAS/OpenMP/numba threads: the same demand
    bit for bit (daqp and osqp are single-threaded; the dense algebra runs on one BLAS thread)."""
    pf, params = load_platform(), load_cueing("optimal")
    a = optimal_cue(sample_head(4.0), pf, params).result.demand
    b = optimal_cue(sample_head(4.0), pf, params).result.demand
    for k in ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc"):
        assert np.array_equal(getattr(a, k), getattr(b, k))
    h = hashlib.sha256()
    for k in ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc"):
        h.update(getattr(a, k).tobytes())
    code = _DIGEST.format(tests=str(ROOT / "tests"))
    for threads in ("1", "2"):
        env = {**os.environ, "OMP_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads, "NUMBA_NUM_THREADS": threads}
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True, check=True
        )
        assert out.stdout.strip() == h.hexdigest()


def _head_csv(tmp_path, seconds):
    """The sample's first ``seconds`` as a flight CSV (the ``export`` columns): a short log for the CLI."""
    fl = sample_head(seconds)
    log = tmp_path / "head.csv"
    cols = np.column_stack([fl.t_s, fl.rpy, fl.omega_body, fl.f_body])
    np.savetxt(log, cols, delimiter=",", header="t,roll,pitch,yaw,p,q,r,fx,fy,fz", comments="")
    return log


def test_check_cueing_optimal_passes_with_its_reference(tmp_path, capsys):
    """`check --cueing optimal --with-optimal` on the sample's first 6 s: exit 0, and the JSON report, valid
    against the schema, holds fidelity.optimal with the same keys as fidelity's and the solver record."""
    import jsonschema

    from auditor.cli import main

    log = _head_csv(tmp_path, 6.0)
    out = tmp_path / "r.json"
    assert main(["check", str(log), "--cueing", "optimal", "--with-optimal", "--json", str(out), "-q"]) == 0
    d = json.loads(out.read_text())
    jsonschema.validate(d, json.loads(SCHEMA.read_text()))
    opt = d["fidelity"]["optimal"]
    assert set(opt["channels"]) == set(d["fidelity"]["channels"])
    for name, c in opt["channels"].items():
        assert set(c) == set(d["fidelity"]["channels"][name])
    assert opt["total_thr"] == pytest.approx(d["fidelity"]["total_thr"])  # the audited cue is the reference
    assert d["cueing"]["optimal"]["solver_version"] == WindowQP(1, 1e-5, "daqp").version()
    assert d["suggested_scale"]["status"] == "not_searched"
    # the sample's specific force carries felt vibration above the grid's 5 Hz, which the feedthrough
    # passes: what the grid leaves is not felt, and nothing is warned of
    assert d["cueing"]["optimal"]["feedthrough_hz"] == 2.5
    assert max(d["cueing"]["optimal"]["beyond_grid_thr"]) < optimal.BEYOND_GRID_WARN
    assert not [w for w in d["warnings"] if "knots" in w]


def test_the_grid_is_warned_of_once_without_the_feedthrough(tmp_path):
    """With ``optimal.feedthrough_hz = 0`` the sample's vibration above the grid's 5 Hz stays in the
    cue's error: one warning (the audited cue is also the reference), which suggests the feedthrough."""
    from auditor.cli import main

    log = _head_csv(tmp_path, 6.0)
    toml = tmp_path / "off.toml"
    preset = (ROOT / "cueing" / "presets" / "optimal.toml").read_text()
    assert "\nfeedthrough_hz = 2.5 " in preset
    toml.write_text(preset.replace("\nfeedthrough_hz = 2.5 ", "\nfeedthrough_hz = 0 "))
    out = tmp_path / "r.json"
    assert main(["check", str(log), "--cueing", str(toml), "--with-optimal", "--json", str(out), "-q"]) == 0
    d = json.loads(out.read_text())
    beyond = d["cueing"]["optimal"]["beyond_grid_thr"]
    assert len(beyond) == 6 and max(beyond) >= optimal.BEYOND_GRID_WARN
    assert "feedthrough_gain" not in d["cueing"]["optimal"]
    (line,) = [w for w in d["warnings"] if "knots" in w]
    assert "optimal.feedthrough_hz (now 0, off)" in line


def test_with_optimal_beside_the_default_cueing(tmp_path):
    """--with-optimal on the default washout: the reference is solved on the same flight and reported
    beside the audited cue; without it the key is absent. The reference (the ``optimal`` preset, its
    feedthrough on) leaves nothing felt beyond its grid on the sample: no warning."""
    import jsonschema

    from auditor.run import RunConfig, run_check

    flight = sample_head(6.0)
    plain = run_check(flight, RunConfig(suggest=False, series=False)).result.to_dict()
    assert "optimal" not in plain["fidelity"]
    d = run_check(flight, RunConfig(suggest=False, series=False, with_optimal=True)).result.to_dict()
    jsonschema.validate(d, json.loads(SCHEMA.read_text()))
    assert d["fidelity"]["optimal"]["solver"]["horizon_s"] == 3.0
    assert d["fidelity"]["optimal"]["total_thr"] > 0
    assert max(d["fidelity"]["optimal"]["solver"]["beyond_grid_thr"]) < optimal.BEYOND_GRID_WARN
    assert not [w for w in d["warnings"] if "knots" in w]
    assert not [w for w in plain["warnings"] if "knots" in w]


def test_the_reference_beats_the_washout_at_its_suggested_scale():
    """The best cue found is no worse than the default washout at its suggested scale (both pass;
    measured on the sample's first 6 s: 0.943 against 0.959 at scale 0.306; with the channels weighed
    alike the optimal cue scored 0.965, worse)."""
    from auditor.run import RunConfig, run_check

    d = run_check(sample_head(6.0), RunConfig(series=False, with_optimal=True)).result.to_dict()
    assert d["fidelity"]["optimal"]["total_thr"] <= d["fidelity"]["at_suggested"]["total_thr"]


def test_solver_failure_is_one_line_and_no_report(tmp_path, monkeypatch, capsys):
    """A solver that fails: exit 2, one line naming the solver and its status, no report written."""
    from auditor.audit import optimal_qp
    from auditor.cli import main

    def failing(self, P, q, A, lo, hi, warm, elastic=None):
        return optimal_qp.Solved(np.full(self.n, np.nan), "primal infeasible", float("nan"), 0)

    monkeypatch.setattr(optimal_qp.WindowQP, "solve", failing)
    with pytest.raises(OptimalCueError, match="primal infeasible"):
        optimal_cue(sample_head(2.0), load_platform(), load_cueing("optimal"))
    log = _head_csv(tmp_path, 3.0)
    out = tmp_path / "r.json"
    capsys.readouterr()
    assert main(["check", str(log), "--cueing", "optimal", "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("auditor: error: ") and "daqp" in err[0], err
    assert not out.exists()


def test_replay_plans_the_optimal_cue_at_scale_one_for_suggested(tmp_path, capsys):
    """`replay --cueing optimal --scale suggested --dry-run`: the optimal cue has no scale search, so
    "suggested" is scale 1 (not "no scale passes"); the frames as sent are within the limits."""
    from auditor.cli import main

    log = _head_csv(tmp_path, 4.0)
    out = tmp_path / "plan.json"
    argv = ["replay", str(log), "--cueing", "optimal", "--scale", "suggested", "--dry-run", "--json", str(out)]
    assert main([*argv, "--to", f"csv://{tmp_path / 'frames.csv'}"]) == 0, capsys.readouterr().err
    plan = json.loads(out.read_text())["plan"]
    assert plan["scale"] == 1.0 and max(plan["utilisation"].values()) <= 1.0


def test_the_frames_as_sent_at_the_flights_rate_hold_every_limit():
    """The optimal cue is for replay: its poses sent as frames at the flight's own rate, as the replay
    checks them (backward differences, ``sent_demand``), hold every limit, and the replay plans them at
    that rate. On the sample's 20-32 s the spline checked at its samples alone reached 1.012 of the
    speed limit so (a backward difference looks half a sample back, between the samples checked)."""
    from auditor.replay.plan import plan_frames, sent_demand

    fl, pf = read_flight(SAMPLE), load_platform()
    part = FlightSeries(fl.t_s[1000:1600] - fl.t_s[1000], fl.rpy[1000:1600], fl.omega_body[1000:1600],
                        fl.f_body[1000:1600])  # fmt: skip
    result = audit(part, pf, load_cueing("optimal"), series=True)
    d = result.series
    pose = np.column_stack([d.p_base, d.rpy_platform])
    sent = sent_demand(part.t_s - part.t_s[0], pose)
    assert worst_utilisation(pf, sent) <= 1.0
    frames = plan_frames(result, pf, 50.0)
    assert max(frames.utilisation.values()) <= 1.0


def test_a_window_left_no_motion_within_the_limits_is_solved_again_from_the_one_before(monkeypatch):
    """A window whose every attempt crosses a limit on the full model (here made to, at 1.5 s: the check
    reports 2.0 for it however it is solved) sends the solve back to the window before, solved again
    with a smaller margin; the demand that comes out still holds every limit on the real check."""
    from auditor.audit import optimal

    real = optimal._worst_utilisation
    seen = {"refused": 0}

    def check(platform, demand, model, limits):
        if demand.t_s[0] >= 1.5 - 1e-9 and demand.t_s[0] < 1.5 + 1e-6 and seen["refused"] <= optimal.MAX_SHRINKS:
            seen["refused"] += 1
            return 2.0
        return real(platform, demand, model, limits)

    monkeypatch.setattr(optimal, "_worst_utilisation", check)
    pf, params = load_platform(), load_cueing("optimal")
    cue = optimal_cue(sample_head(3.0), pf, params)
    assert seen["refused"] == optimal.MAX_SHRINKS + 1  # every attempt of that window, then the one before
    assert cue.info.margin <= params.optimal.margin * optimal.SHRINK + 1e-12
    monkeypatch.setattr(optimal, "_worst_utilisation", real)
    assert worst_utilisation(pf, cue.result.demand) <= 1.0


def test_a_first_window_left_no_motion_is_refused_in_one_line(monkeypatch):
    """With no window before it to go back to, the refusal names the time and the margin reached."""
    from auditor.audit import optimal

    monkeypatch.setattr(optimal, "_worst_utilisation", lambda *a: 2.0)
    with pytest.raises(OptimalCueError, match=r"utilisation 2\.000\) after 0\.00 s, even at margin") as e:
        optimal_cue(sample_head(2.0), load_platform(), load_cueing("optimal"))
    assert "\n" not in str(e.value)


def test_the_tilt_stays_within_max_tilt_deg():
    """``optimal.max_tilt_deg``: P's roll and pitch from home stay within it at every sample (here half
    the tilt the sample's first 4 s take otherwise: 0.36 deg, so 0.18), and the demand passes the audit."""
    params = load_cueing("optimal")
    free = optimal_cue(sample_head(4.0), load_platform(), params).result.demand
    home = np.asarray(load_platform().home[3:5])
    tilt = float(np.degrees(np.max(np.abs(free.rpy[:, :2] - home))))
    assert tilt > 0.2
    params = dataclasses.replace(params, optimal=dataclasses.replace(params.optimal, max_tilt_deg=tilt / 2))
    demand = optimal_cue(sample_head(4.0), load_platform(), params).result.demand
    assert np.max(np.abs(demand.rpy[:, :2] - home)) <= np.radians(tilt / 2) * 1.02  # the spline between knots
    assert worst_utilisation(load_platform(), demand) <= 1.0


def yawing_flight(seconds=4.0, fs=50.0, rate=0.6):
    """A sustained yaw rate (rad/s, level, 1 g): the perceived yaw keeps asking the platform to turn on."""
    t = np.arange(0.0, seconds, 1.0 / fs)
    n = t.size
    rpy = np.zeros((n, 3))
    rpy[:, 2] = rate * t
    omega = np.zeros((n, 3))
    omega[:, 2] = rate * np.clip(t / 0.5, 0.0, 1.0)
    return FlightSeries(t, rpy, omega, np.tile([0.0, 0.0, -9.80665], (n, 1)))


def test_the_yaw_stays_within_max_yaw_deg():
    """``optimal.max_yaw_deg``: P's yaw from home stays within it at the knots, and within 10 % of it
    between them (the spline passes a bound held at every knot by 8 % here), where a sustained yaw rate
    turns it further otherwise (here 1 deg); an aggressive flight's cue turned to 110 deg without it,
    where the legs' forces grew a hundredfold between linearisations and the cue was refused."""
    pf, params = load_platform(), load_cueing("optimal")
    assert params.optimal.max_yaw_deg == 60.0
    home = float(pf.home[5])
    free = optimal_cue(yawing_flight(), pf, params).result.demand
    assert np.max(np.abs(free.rpy[:, 2] - home)) > np.radians(1.5)  # the bound below binds
    params = dataclasses.replace(params, optimal=dataclasses.replace(params.optimal, max_yaw_deg=1.0))
    demand = optimal_cue(yawing_flight(), pf, params).result.demand
    assert np.max(np.abs(demand.rpy[:, 2] - home)) <= np.radians(1.0) * 1.10  # the spline between knots
    assert worst_utilisation(pf, demand) <= 1.0


def test_a_refusal_names_the_limit_and_where(monkeypatch):
    """A cue refused after every retry names the limit it crosses worst, its leg and its time, and what
    to try: here every check from 1 s on is made to fail (2.0), so the solve backtracks and gives up."""
    import re

    from auditor.audit import optimal

    real = optimal._worst_utilisation

    def check(platform, demand, model, limits):
        return 2.0 if demand.t_s[0] >= 1.0 - 1e-9 else real(platform, demand, model, limits)

    monkeypatch.setattr(optimal, "_worst_utilisation", check)
    with pytest.raises(OptimalCueError) as err:
        optimal_cue(sample_head(2.0), load_platform(), load_cueing("optimal"))
    text = str(err.value)
    assert re.search(r"\((stroke|speed|force|singularity)(, leg [1-6])?, at \d+\.\d\d s, utilisation 2\.000\)", text), (
        text
    )
    assert "--scale" in text and "optimal.max_yaw_deg" in text


def test_the_weights_first_solve_is_unchecked_and_the_cue_is_checked(monkeypatch):
    """``weighting = "metric"``: the first, coarser solve only gives the channels' RMS errors, so its
    windows skip the full model's check (and the solves again it calls for); every window the cue keeps
    is checked, and the demand passes the audit."""
    from auditor.audit import optimal

    calls = []
    real_first = optimal._metric_weights
    real_check = optimal._worst_utilisation

    def first(*args, **kwargs):
        calls.append("first")
        out = real_first(*args, **kwargs)
        calls.append("first done")
        return out

    def check(*args, **kwargs):
        calls.append("check")
        return real_check(*args, **kwargs)

    monkeypatch.setattr(optimal, "_metric_weights", first)
    monkeypatch.setattr(optimal, "_worst_utilisation", check)
    got = optimal_cue(sample_head(3.0), load_platform(), load_cueing("optimal"))
    assert calls[:2] == ["first", "first done"]  # no check within the first solve
    windows = -(-3.0 // 0.5)  # each window the cue keeps, and the whole demand once more
    assert calls[2:].count("check") >= windows + 1
    assert got.info.weighting == "metric" and len(got.info.channel_weights) == 6
    assert worst_utilisation(load_platform(), got.result.demand) <= 1.0


def _spy_on_daqp(qp, refusal=None):
    """Make ``qp`` call daqp through a spy: the list it returns records, for each call, whether a start was
    passed; with ``refusal``, a call with a start answers that exit instead of solving."""
    real, starts = qp._daqp_module, []

    class Spy:
        @staticmethod
        def solve(*args, **kw):
            starts.append("primal_start" in kw)
            if refusal is not None and "primal_start" in kw:
                return np.full(qp.n, np.nan), np.nan, refusal, {"iterations": 0}
            return real.solve(*args, **kw)

    qp._daqp_module = Spy
    return starts


@pytest.mark.parametrize("refusal", [-6, -2, -4])
def test_daqp_starts_from_the_guess_and_from_scratch_when_that_fails(refusal):
    """daqp's ``primal_start`` builds its first working set from the rows the guess meets with equality.
    Minimise ``1/2 |z|^2 - z0`` with ``z0 <= 0.5`` (closed form: z = (0.5, 0, 0), one active row): warm or
    cold, the same z, and a guess that is not finite is not passed. A start whose set daqp refuses as
    overdetermined (its exit -6), or from which it stops short (cycling -2, the iteration limit -4), forced
    here, is solved again from an empty set, not reported as a failure."""
    n = 3
    P, q = np.eye(n), np.array([-1.0, 0.0, 0.0])
    A, lo, hi = np.array([[1.0, 0.0, 0.0]]), np.array([-np.inf]), np.array([0.5])
    qp = WindowQP(n, 1e-9, "daqp")
    for warm in (None, np.array([0.5, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.full(n, np.nan)):
        got = qp.solve(P, q, A, lo, hi, warm)
        assert got.status == "solved" and got.iterations >= 0
        np.testing.assert_allclose(got.z, [0.5, 0.0, 0.0], atol=1e-12)
    starts = _spy_on_daqp(qp, refusal)
    got = qp.solve(P, q, A, lo, hi, np.array([0.5, 0.0, 0.0]))
    assert starts == [True, False] and got.status == "solved" and qp.fallbacks == 0
    np.testing.assert_allclose(got.z, [0.5, 0.0, 0.0], atol=1e-12)
    starts.clear()
    qp.solve(P, q, A, lo, hi, np.full(n, np.nan))
    assert starts == [False]


def test_daqp_does_not_retry_rows_that_leave_no_solution():
    """Rows no point meets (``z0 <= -1`` and ``z0 >= 1``) are infeasible from any start: daqp's exit -1 is
    reported as it is (the caller's elastic mode answers it), with no second solve from an empty set."""
    from auditor.audit import optimal_qp

    n = 2
    qp = WindowQP(n, 1e-9, "daqp")
    starts = _spy_on_daqp(qp)
    A = np.array([[1.0, 0.0], [1.0, 0.0]])
    got = qp.solve(np.eye(n), np.zeros(n), A, np.array([-np.inf, 1.0]), np.array([-1.0, np.inf]), np.zeros(n))
    assert got.status == optimal_qp.DAQP_INFEASIBLE and starts == [True]


def test_factor_is_the_cholesky_factor_and_its_inverse():
    """``P = R'R`` with ``R`` upper triangular, ``R R^-1 = I``; a P that is not positive definite raises."""
    from auditor.audit.optimal_qp import factor

    rng = np.random.default_rng(4)
    A = rng.normal(size=(40, 40))
    P = A @ A.T + 1e-3 * np.eye(40)
    R, Ri = factor(P)
    assert np.array_equal(R, np.triu(R)) and np.all(np.diag(R) > 0)
    assert np.allclose(R.T @ R, P, rtol=1e-12, atol=1e-10)
    assert np.allclose(R @ Ri, np.eye(40), atol=1e-9)
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        factor(P - 2 * np.linalg.eigvalsh(P)[0] * np.eye(40) - np.eye(40))


def test_daqp_solves_the_whitened_problem_with_the_closed_form_answer():
    """daqp is handed the window's QP in ``w = R z`` (``P = R'R``): the identity for a Hessian, which it
    takes as diagonal and so skips its own Cholesky and the ``A R^-1`` product of its set-up (O(m n) for
    O(m n^2): 38 % of its time on 534 captured windows of the aggressive flight, 54 % on 66 elastic first
    stages). The answer is the
    problem's own. Closed form on a badly conditioned P (condition 1e6, like the windows' jerk-scaled
    Hessians) with one row active: ``z_u = -P^-1 q``, ``lam = (a z_u - b) / (a P^-1 a)``, ``z = z_u - lam
    P^-1 a``; the objective reported is ``1/2 z'Pz + q'z`` at it, and the elastic first stage's Hessian is
    diagonal too."""
    rng = np.random.default_rng(3)
    n = 12
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    P = Q @ np.diag(np.logspace(0, 6, n)) @ Q.T
    q, a = rng.standard_normal(n), rng.standard_normal(n)
    z_u = -np.linalg.solve(P, q)
    b = a @ z_u - 1.0  # the row cuts the unconstrained optimum off
    lam = (a @ z_u - b) / (a @ np.linalg.solve(P, a))
    z = z_u - lam * np.linalg.solve(P, a)
    qp = WindowQP(n, 1e-10, "daqp")
    hessians = []
    real = qp._daqp_module

    class Spy:
        @staticmethod
        def solve(H, *args, **kw):
            hessians.append(H.copy())
            return real.solve(H, *args, **kw)

    qp._daqp_module = Spy
    for warm in (None, z_u, z):
        got = qp.solve(P, q, a[None, :], np.array([-np.inf]), np.array([b]), warm)
        assert got.status == "solved"
        np.testing.assert_allclose(got.z, z, rtol=1e-7, atol=1e-9 * np.abs(z).max())
        assert got.objective == pytest.approx(0.5 * z @ P @ z + q @ z, rel=1e-9)
    # elastic: a row no point meets with the first; the first stage's Hessian is diag(eps, .., 1, ..)
    rows = np.vstack([a, a])
    qp.solve(P, q, rows, np.array([-np.inf, b + 5.0]), np.array([b, np.inf]), None, elastic=2)
    assert all(np.count_nonzero(H - np.diag(np.diag(H))) == 0 for H in hessians)
    assert any(H.shape[0] == n + 2 for H in hessians)


@pytest.mark.parametrize("hz, fs", [(10.0, 100.0), (20.0, 200.0)])
def test_beyond_grid_is_the_perceived_motion_the_knots_cannot_hold(hz, fs):
    """A vibration of the specific force along x at 10 or 20 Hz, sampled at ten times that, has no mean
    over any 0.1 s knot cell (whole periods, the cells' edges on samples, where the trapezoid integral is
    exact), so the grid holds none of it, and ``beyond_grid`` is its whole perceived RMS: in the steady
    state, ``|H(j w)| A / sqrt(2)`` over the threshold, with the otolith's ``H(s) = K (1 + tau_a s) /
    ((1 + tau_L s)(1 + tau_S s))`` (within 5 %: the perception filters' own discretisation loses about
    3 % at a tenth of the sample rate). A 0.2 Hz vibration is held: its cell means follow it, less than
    1 % of it is left. The other channels are at rest: nothing."""
    felt = perception.load_perception()
    amp = 0.5
    t = np.arange(0.0, 60.0, 1.0 / fs)
    n = t.size
    oto, thr = felt.otolith, felt.thresholds.si[3]
    for f_hz in (hz, 0.2):
        f = np.zeros((n, 3))
        f[:, 0], f[:, 2] = amp * np.sin(2 * np.pi * f_hz * t), -9.80665
        flight = FlightSeries(t, np.zeros((n, 3)), np.zeros((n, 3)), f)
        got = optimal.beyond_grid(flight, np.concatenate([flight.omega_body, f], axis=1), 0.1, felt)
        s = 2j * np.pi * f_hz
        H = oto.gain[0] * (1 + oto.tau_a_s[0] * s) / ((1 + oto.tau_l_s[0] * s) * (1 + oto.tau_s_s[0] * s))
        whole = abs(H) * amp / np.sqrt(2) / thr
        if f_hz == hz:
            assert got[3] == pytest.approx(whole, rel=0.05)
        else:
            assert got[3] < 0.01 * whole
        assert max(got[[0, 1, 2, 4, 5]]) < 1e-6


def test_the_grid_warning_names_the_felt_channels_only():
    info = optimal.OptimalInfo(
        "daqp", "0.11.0", 3.0, 0.5, 0.1, 0.95, 1.0, 10, 100, 0, beyond_grid_thr=(0.1, 0.2, 0.3, 1.25, 0.99, 0.5)
    )
    line = info.grid_warning()
    assert line is not None and "fx 1.25" in line and "fy" not in line and "5 Hz" in line
    assert "beyond_grid_thr" in info.to_dict()
    quiet = dataclasses.replace(info, beyond_grid_thr=(0.5,) * 6)
    assert quiet.grid_warning() is None
    unknown = dataclasses.replace(info, beyond_grid_thr=None)
    assert unknown.grid_warning() is None and "beyond_grid_thr" not in unknown.to_dict()
    # the feedthrough is suggested for a specific-force channel only, and named when it is on
    assert "optimal.feedthrough_hz (now 0, off)" in line
    fed = dataclasses.replace(info, feedthrough_hz=2.5, feedthrough_gain=1.0)
    fed_line = fed.grid_warning()
    assert fed_line is not None and "lower optimal.feedthrough_hz (now 2.5)" in fed_line
    assert "less the specific force the feedthrough passes" in fed_line
    assert fed.to_dict()["feedthrough_gain"] == 1.0 and "feedthrough_gain" not in info.to_dict()
    rates = dataclasses.replace(fed, beyond_grid_thr=(1.5, 0.2, 0.3, 0.5, 0.5, 0.5))
    rates_line = rates.grid_warning()
    assert rates_line is not None and "roll_rate 1.50" in rates_line and "feedthrough_hz" not in rates_line
