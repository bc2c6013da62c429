"""The replay protocols' contract and the emulator as a base: its state machine message by message,
its actuators (lag, speed and acceleration limits), its faults, its summary's check, and the CLI.

The 6DOF2000E's bytes are read here with ``struct`` from the layout in docs/replay.md, not with the
protocol's own decoder. Leg lengths of heave-only poses come from the closed form of a level
platform, ``L = sqrt(d^2 + (z + r_z - b_z)^2)`` with ``d`` the horizontal distance between a leg's
joints, not from the model's code.
"""

import json
import socket
import struct
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import _hostile as H
import numpy as np
import pytest

from auditor.core.demand import PlatformDemand
from auditor.core.errors import ConfigError
from auditor.platform import leg_lengths, load_platform
from auditor.replay.emulator import FAULT_BITS, Emulator, _lag_accel_limited, _lag_speed_limited
from auditor.replay.plan import utilisation_by_limit
from auditor.replay.protocols import KINDS, STATES, Feedback, Packet, make_protocol

ROOT = Path(__file__).resolve().parents[1]
PLATFORM = load_platform()
HOME = np.asarray(PLATFORM.home, dtype=float)
VMAX = PLATFORM.actuator.max_speed
#: The interface's machine-state codes (docs/replay.md).
CODES = {"idle": 1, "standby": 2, "engaged": 3, "parking": 7, "fault": 8, "disabled": 11, "inhibited": 12}
MCW = {"dof_mode": 170, "engage": 180, "pose": 130, "park": 210}


def heave_length(z: float) -> float:
    """Every leg's length (m) with P level at height z (B's z, down): all legs alike on Table 1."""
    b, r = PLATFORM.base_joints, PLATFORM.platform_joints
    d = np.hypot(*(r[:, :2] - b[:, :2]).T)
    L = np.sqrt(d**2 + (z + r[:, 2] - b[:, 2]) ** 2)
    assert np.ptp(L) < 1e-15
    return float(L[0])


def heave_pose(dz_up: float) -> np.ndarray:
    return HOME + np.array([0.0, 0.0, -dz_up, 0.0, 0.0, 0.0])


def answer(data: bytes) -> dict:
    """A 6DOF2000E answer read from the bytes: faults, state code, DOF-mode bit, heave (m, up)."""
    assert len(data) == 40
    faults, _io, state = struct.unpack(">III", data[:12])
    roll, pitch, heave, surge, yaw, lateral = struct.unpack(">6f", data[12:36])
    return {"faults": faults, "state": state & 0x0F, "dof": bool(state & 0x20), "heave": heave}


class Host:
    """A host on a UDP socket: the emulator's answers to what it sends come back here."""

    def __init__(self, emu: Emulator, direct: bool = False):
        self.emu, self.direct, self.seq = emu, direct, 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(10.0)

    def send(self, kind: str, pose=HOME, seq: int | None = None) -> dict:
        """Send one command (``direct``: straight into the emulator's receive); its answer, read."""
        self.seq = self.seq + 1 if seq is None else seq
        (data,) = self.emu.protocol.encode(Packet(kind, self.seq, np.asarray(pose, dtype=float)))
        if self.direct:
            self.emu._receive(data, self.sock.getsockname())
        else:
            self.sock.sendto(data, self.emu.address)
        return answer(self.sock.recv(64))

    def close(self):
        self.sock.close()


def _emulator(**kw) -> Emulator:
    kw = {"engage_s": 0.0, "park_s": 0.0, "rate_hz": 60.0} | kw
    return Emulator(PLATFORM, "moog6dof", "127.0.0.1", 0, **kw)


def _engaged(**kw) -> tuple[Emulator, Host]:
    emu = _emulator(**kw)
    host = Host(emu, direct=True)
    host.send("dof_mode")
    assert host.send("engage")["state"] == CODES["engaged"]  # engage_s 0: at once
    return emu, host


# --- the protocols' contract ---------------------------------------------------------------------


def test_each_packet_kind_encodes_exactly_that_command():
    """moog6dof: one datagram a kind with its MCW, the mode and engage commands at neutral (the host
    holds the command data there until engaged); udp-json and csv have no mode command ([])."""
    assert KINDS == ("dof_mode", "engage", "pose", "park")
    pose = HOME + np.array([0.01, -0.02, -0.03, 0.1, -0.05, 0.2])
    moog = make_protocol("moog6dof", PLATFORM)
    assert moog.handshake and not make_protocol("udp-json", PLATFORM).handshake
    assert not make_protocol("csv", PLATFORM).handshake
    for kind in KINDS:
        (data,) = moog.encode(Packet(kind, 4, pose))
        mcw, *dofs, spare = struct.unpack(">I6fI", data)
        assert (mcw, spare) == (MCW[kind], 4)
        want = [0.1, -0.05, 0.03, 0.01, 0.2, -0.02] if kind == "pose" else [0.0] * 6
        assert np.allclose(dofs, want, atol=1e-7), kind
        assert moog.decode(data).kind == kind
    for name in ("udp-json", "csv"):
        p = make_protocol(name, PLATFORM)
        assert p.encode(Packet("dof_mode", 0, HOME)) == []
        for kind in KINDS[1:]:
            (data,) = p.encode(Packet(kind, 2, pose))
            assert p.decode(data.rstrip(b"\n") if name == "csv" else data).kind == kind
    assert 220 not in {struct.unpack(">I", moog.encode(Packet(k, 0, HOME))[0][:4])[0] for k in KINDS}
    with pytest.raises(ConfigError, match="protocol 'moog': one of csv, moog6dof, udp-json"):
        make_protocol("moog", PLATFORM)


def test_the_moog_feedback_carries_the_interfaces_state_codes_and_the_dof_mode_bit_only_in_dof_mode():
    moog = make_protocol("moog6dof", PLATFORM)
    assert set(CODES) | {"unknown"} == set(STATES)
    for state, code in CODES.items():
        for dof in (False, True):
            data = moog.encode_feedback(Feedback(state, HOME, 0x5 if state == "fault" else 0, dof))
            got = answer(data)
            assert (got["state"], got["dof"]) == (code, dof), state
            fb = moog.decode_feedback(data)
            assert (fb.state, fb.dof_mode, fb.faults) == (state, dof, 0x5 if state == "fault" else 0)
    odd = struct.pack(">III6fI", 0, 0, 0x25, *[0.0] * 6, 0)  # state 5: not one the interface names
    assert moog.decode_feedback(odd).state == "unknown" and moog.decode_feedback(odd).dof_mode


def _platform_file(tmp_path, replay: str) -> Path:
    path = tmp_path / "p.toml"
    path.write_text(H.platform_toml() + "\n[replay]\n" + replay)
    return path


def test_the_heave_zero_is_a_setting_of_the_platform_file(tmp_path):
    """[replay] heave_zero_m: the heave the base takes for home. moog6dof sends heave = heave_zero_m +
    (home_z - z) and reads it back the same way; to_dict writes the key as the file spells it, so the
    table written back is the same platform; absurd values are refused naming the key."""
    assert PLATFORM.replay_heave_zero_m == 0.0 and "replay" not in PLATFORM.to_dict()
    pf = load_platform(_platform_file(tmp_path, "heave_zero_m = -0.2286\n"))
    assert pf.replay_heave_zero_m == -0.2286 and pf.replay_clamp is None
    assert pf.to_dict()["replay"] == {"heave_zero_m": -0.2286}
    again = tmp_path / "again.toml"
    table = "".join(f"{k} = {json.dumps(v)}\n" for k, v in pf.to_dict()["replay"].items())
    again.write_text(H.platform_toml() + "\n[replay]\n" + table)
    assert tomllib.loads(again.read_text())["replay"] == pf.to_dict()["replay"]
    assert load_platform(again).replay_heave_zero_m == pf.replay_heave_zero_m
    both = load_platform(_platform_file(tmp_path, "heave_zero_m = 0.1\nmax_offset_m = [0.1, 0.1, 0.1]\n"
                                                  "max_offset_rad = [0.2, 0.2, 0.2]\n"))  # fmt: skip
    assert both.to_dict()["replay"] == {"max_offset_m": [0.1] * 3, "max_offset_rad": [0.2] * 3, "heave_zero_m": 0.1}

    moog = make_protocol("moog6dof", pf)
    for up in (0.0, 0.01, -0.02):
        (data,) = moog.encode(Packet("pose", 1, heave_pose(up)))
        assert struct.unpack(">f", data[12:16])[0] == pytest.approx(-0.2286 + up, abs=1e-7)
        fb = moog.decode_feedback(moog.encode_feedback(Feedback("engaged", heave_pose(up))))
        assert np.allclose(fb.pose, heave_pose(up), atol=1e-7)
    (engage,) = moog.encode(Packet("engage", 0, HOME))
    assert struct.unpack(">f", engage[12:16])[0] == pytest.approx(-0.2286, abs=1e-7)

    for bad, why in (("heave_zero_m = 5.0", "replay.heave_zero_m"), ('heave_zero_m = "low"', "replay.heave_zero_m"),
                     ("heave_zero_m = nan", "replay.heave_zero_m"), ("max_offset_m = [0.1, 0.1, 0.1]",
                     "replay.max_offset_rad"), ("heave_zero = 0.1", "unknown key `heave_zero`")):  # fmt: skip
        with pytest.raises(ConfigError, match=why.replace(".", r"\.")):
            load_platform(_platform_file(tmp_path, bad + "\n"))


# --- the state machine ---------------------------------------------------------------------------


def test_the_state_machine_message_by_message_over_udp():
    """Idle, no mode: ENGAGE is refused. DOF_MODE: the bit. ENGAGE: STANDBY (2) for engage_s, however
    often repeated, then ENGAGED (3). Set-points are followed only while engaged. PARK: PARKING (7)
    for park_s while the actuators return, then IDLE (1), and serve returns once parked and idle."""
    engage_s, park_s = 1.0, 1.0
    emu = _emulator(engage_s=engage_s, park_s=park_s)
    done = threading.Event()

    def serve():
        emu.serve(until_park=True)
        done.set()

    threading.Thread(target=serve, daemon=True).start()
    host = Host(emu)
    try:
        assert host.send("engage") == {"faults": 0, "state": 1, "dof": False, "heave": 0.0}
        assert host.send("pose", heave_pose(0.0001))["state"] == 1
        assert host.send("dof_mode") == {"faults": 0, "state": 1, "dof": True, "heave": 0.0}
        t0 = time.monotonic()
        assert host.send("engage")["state"] == CODES["standby"]
        states = []
        while not states or states[-1] != CODES["engaged"]:  # the host's handshake: ENGAGE until engaged
            states.append(host.send("engage")["state"])
            assert time.monotonic() - t0 < 60
        waited = time.monotonic() - t0
        assert set(states[:-1]) <= {CODES["standby"]} and waited >= engage_s  # never engaged early
        up = 0.0
        for _ in range(30):  # a slow rise at 0.5 of the speed limit (legs move 0.96 of the heave)
            up += 0.5 * VMAX / 60 / 0.96
            got = host.send("pose", heave_pose(up))
            assert got["state"] == CODES["engaged"] and got["faults"] == 0
        t1 = time.monotonic()
        assert host.send("park")["state"] == CODES["parking"]
        assert host.send("pose", heave_pose(up))["state"] in (CODES["parking"], CODES["idle"])
        while True:
            got = host.send("park")
            if got["state"] == CODES["idle"]:
                break
            assert got["state"] == CODES["parking"] and time.monotonic() - t1 < 60
        assert time.monotonic() - t1 >= park_s and got["dof"]
        assert done.wait(10)
    finally:
        host.close()
    s = emu.summary()
    emu.close()
    assert s["state"] == "idle" and s["faults"] == 0 and s["fault"] == ""
    assert s["frames"] == 30 and s["not_engaged"] == 2 and s["dof_mode"] == 1
    assert s["engage"] == 2 + len(states) and s["park"] >= 2
    assert s["over_limits"] == [] and s["final_offset_from_home"] < 1e-9  # settled at neutral


def test_udp_json_has_no_handshake_its_engage_and_park_are_immediate():
    emu = Emulator(PLATFORM, "udp-json", "127.0.0.1", 0, engage_s=5.0, park_s=5.0)
    proto = emu.protocol
    sink = ("127.0.0.1", 9)
    emu._receive(proto.encode(Packet("engage", 0, HOME))[0], sink)
    assert emu.state == "engaged"
    emu._receive(proto.encode(Packet("pose", 1, HOME))[0], sink)
    emu._receive(proto.encode(Packet("park", 2, HOME))[0], sink)
    assert emu.state == "idle" and emu.summary()["frames"] == 1
    emu.close()


# --- faults --------------------------------------------------------------------------------------


def test_a_set_point_beyond_a_legs_stroke_faults_it_and_later_set_points_are_ignored():
    """z 0.15 m above home: every leg at sqrt(d^2 + 0.6^2) = 0.613 m, beyond Table 1's 0.6 m."""
    emu, host = _engaged()
    assert heave_length(HOME[2] - 0.15) > PLATFORM.actuator.max_length
    got = host.send("pose", heave_pose(0.15))
    assert got["state"] == CODES["fault"] and got["faults"] == FAULT_BITS["stroke"]
    assert "stroke" in emu.fault and "leg 1" in emu.fault
    assert host.send("pose", HOME)["state"] == CODES["fault"]  # ignored: no recovery by set-points
    assert host.send("park")["state"] == CODES["fault"]  # latched
    s = emu.summary()
    assert s["frames"] == 0 and s["not_engaged"] == 1 and s["state"] == "fault" and s["faults"] == 1
    emu.close()
    host.close()


@pytest.mark.parametrize("ratio, faults", [(0.9, 0), (1.02, 0), (1.2, FAULT_BITS["speed"])])
def test_a_jump_beyond_the_actuators_speed_faults_it(ratio, faults):
    """A heave step whose legs must move ``ratio`` times the speed limit in one frame (lengths from the
    closed form): within FOLLOW_MARGIN (5 %) it lags, beyond it faults."""
    emu, host = _engaged()
    target = HOME[2] - 1e-3  # 1 mm up: find the step whose leg speed is ratio * VMAX at 60 Hz
    dL_dz = (heave_length(target) - heave_length(HOME[2])) / (target - HOME[2])
    dz = ratio * VMAX / 60 / abs(dL_dz)
    got = host.send("pose", heave_pose(dz))
    assert got["faults"] == faults, (ratio, emu.fault)
    assert got["state"] == (CODES["fault"] if faults else CODES["engaged"])
    if faults:
        assert f"{ratio * VMAX:.3g} m/s" in emu.fault
    emu.close()
    host.close()


@pytest.mark.parametrize("max_accel, faults", [(None, 0), (0.7, 0), (0.5, FAULT_BITS["acceleration"])])
def test_a_jump_beyond_max_accel_faults_it(max_accel, faults):
    """From rest, a rise at half the speed limit: the first frame's leg acceleration is 0.5 VMAX x 60 =
    0.6 m/s^2 (one-sided differences), the later ones 0; it faults only where that exceeds
    --max-accel by more than 5 %."""
    emu, host = _engaged(max_accel=max_accel)
    dL_dz = abs(heave_length(HOME[2] - 1e-3) - heave_length(HOME[2])) / 1e-3
    got = [host.send("pose", heave_pose(k * 0.5 * VMAX / 60 / dL_dz))["faults"] for k in range(1, 6)]
    assert got == ([faults] * 5 if faults else [0] * 5)
    assert emu.state == ("fault" if faults else "engaged")
    if faults:
        assert "acceleration" in emu.fault and "0.6 m/s^2" in emu.fault and "--max-accel 0.5" in emu.fault
    emu.close()
    host.close()


def test_a_junction_where_the_motion_stops_in_one_frame_faults_it_and_a_brake_does_not():
    """Item 7's junction: a rise at half the speed limit that stops dead (a ramp planned from rest at
    the last pose) asks 0.5 VMAX x 60 = 0.6 m/s^2 of the legs in one frame, beyond --max-accel 0.5;
    braking over 12 frames asks 0.05 m/s^2. (Replay before issue 26 faulted it at its ramp out: 0.53
    m/s^2 on the 8 s sample, where replay now stays below 0.1.)"""
    dL_dz = abs(heave_length(HOME[2] - 1e-3) - heave_length(HOME[2])) / 1e-3
    dz = 0.5 * VMAX / 60 / dL_dz  # heave a frame at half the speed limit
    ease = np.linspace(0, 1, 13)[1:] * dz  # from rest up to speed in 12 frames
    for stop, faults in (("dead", FAULT_BITS["acceleration"]), ("brake", 0)):
        emu, host = _engaged(max_accel=0.5)
        steps = np.concatenate([ease, np.full(20, dz), np.zeros(10) if stop == "dead" else ease[::-1]])
        first = host.seq + 1  # the sequence number of the first set-point
        for up in np.cumsum(steps):
            got = host.send("pose", heave_pose(up))
        assert got["faults"] == faults, (stop, emu.fault)
        if faults:
            stopped = first + len(ease) + 20  # the first frame that does not move
            assert emu.fault.startswith(f"acceleration: set-point {stopped} ") and "0.6 m/s^2" in emu.fault
        emu.close()
        host.close()


# --- the actuators -------------------------------------------------------------------------------


def _ode_speed_limited(L0, T, dt, tau, vmax):
    """An independent integration of dL/dt = clip((T - L) / tau, -vmax, vmax) (scipy's RK45)."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, L: np.clip((T - L) / tau, -vmax, vmax), (0, dt), L0, rtol=1e-11, atol=1e-14)
    return sol.y[:, -1]


def test_the_speed_limited_lag_is_exact():
    """The closed form (saturated at vmax until the error is vmax tau, then exp(-t/tau)) against an ODE
    solver, for errors inside and beyond the saturation and intervals shorter and longer than it."""
    L0 = np.array([0.45, 0.46, 0.47, 0.48, 0.50, 0.52])
    T = np.array([0.45, 0.4601, 0.48, 0.44, 0.5005, 0.60])
    for dt in (0.001, 1 / 60, 0.2, 2.0, 20.0):
        L, v = _lag_speed_limited(L0, T, dt, 0.05, 0.02)
        np.testing.assert_allclose(L, _ode_speed_limited(L0, T, dt, 0.05, 0.02), rtol=0, atol=1e-10)
        assert np.all(np.abs(v) <= 0.02 + 1e-15)
    L, _ = _lag_speed_limited(L0, T, 1 / 60, 1.0, 1e3)  # never saturated: the first-order lag exactly
    np.testing.assert_allclose(L, L0 + (T - L0) * (1 - np.exp(-1 / 60)), rtol=0, atol=1e-15)


def test_the_acceleration_limited_actuators_keep_their_limits_and_arrive():
    """Each call's speed change is at most amax dt and its speed at most vmax; with amax huge it is the
    speed-limited lag; a 5 cm move from rest reaches its target no sooner than full acceleration
    allows, t = sqrt(2 d / amax) (or d / vmax + vmax / (2 amax) once at vmax), and ends at rest."""
    L0, T = np.full(6, 0.45), np.full(6, 0.45) + np.array([0.05, -0.05, 0.01, 0.0, 0.002, -0.03])
    L, v = _lag_accel_limited(L0, np.zeros(6), T, 0.3, 0.05, 0.02, 1e9)  # explicit 1 ms steps: their error
    np.testing.assert_allclose(L, _lag_speed_limited(L0, T, 0.3, 0.05, 0.02)[0], rtol=0, atol=1e-6)  # ~h/2tau
    amax, vmax, dt = 0.05, 0.02, 1 / 60
    L, v, t, arrived = L0.copy(), np.zeros(6), 0.0, None
    while t < 30:
        L1, v1 = _lag_accel_limited(L, v, T, dt, 0.05, vmax, amax)
        assert np.all(np.abs(v1 - v) <= amax * dt + 1e-12) and np.all(np.abs(v1) <= vmax + 1e-12)
        L, v, t = L1, v1, t + dt
        if arrived is None and abs(L[0] - T[0]) < 1e-4:
            arrived = t
    d = 0.05 - 1e-4
    t_min = d / vmax + vmax / (2 * amax) if d > vmax**2 / (2 * amax) else np.sqrt(2 * d / amax)
    assert arrived is not None and arrived >= t_min - dt
    np.testing.assert_allclose(L, T, rtol=0, atol=1e-9)
    assert np.all(np.abs(v) < 1e-9)


def test_the_emulators_feedback_is_the_pose_of_its_lagging_legs():
    """Between two packets each actuator closes 1 - exp(-dt/tau) of the way (unsaturated: a step
    within the speed limit); the pose it reports makes exactly those lengths."""
    emu, host = _engaged(tau_s=0.2, rate_hz=1.0)  # 1 s between set-points on the sender's timeline
    target = heave_pose(0.002)  # 2 mm: 1.9 mm of leg in 1 s, within 0.02 m/s; /tau = 0.0096 < 0.02
    host.send("pose", target)
    before, t0 = emu.length.copy(), emu._last_arrival
    time.sleep(0.05)
    fed = host.send("pose", target)
    frac = 1 - np.exp(-(emu._last_arrival - t0) / 0.2)
    z = emu.protocol.decode(emu.protocol.encode(Packet("pose", 0, target))[0]).pose[2]  # as float32 carried it
    np.testing.assert_allclose(emu.length, before + (heave_length(z) - before) * frac, rtol=0, atol=1e-12)
    np.testing.assert_allclose(leg_lengths(PLATFORM, emu.pose)[0], emu.length, rtol=0, atol=1e-10)
    assert 0 < fed["heave"] < 0.002 and emu.state == "engaged"
    emu.close()
    host.close()


# --- the summary's check -------------------------------------------------------------------------


def test_the_summary_judges_what_arrived_by_one_sided_differences():
    """A constant-speed rise that starts in one frame: its acceleration there is the full v/dt with
    backward differences (central ones would halve it). The summary equals the model on a demand
    whose derivatives are built here with np.diff on the sender's timeline (seq / rate)."""
    emu, host = _engaged()
    seqs = np.r_[np.arange(1, 21), np.arange(22, 41)]  # one frame skipped by the sender: a gap in seq
    v = 0.3 * VMAX
    poses = np.array([heave_pose(0.0 if k < 10 else v * (k - 10) / 60) for k in seqs])
    for k, p in zip(seqs, poses):
        assert host.send("pose", p, seq=int(k))["state"] == CODES["engaged"]
    s = emu.summary()
    t = (seqs - seqs[0]) / 60.0
    vel = np.zeros_like(poses)
    vel[1:] = np.diff(poses, axis=0) / np.diff(t)[:, None]
    acc = np.zeros_like(poses)
    acc[1:] = np.diff(vel, axis=0) / np.diff(t)[:, None]
    demand = PlatformDemand(t, poses[:, :3], poses[:, 3:], vel[:, :3], vel[:, 3:], acc[:, :3], acc[:, 3:])
    want = utilisation_by_limit(PLATFORM, demand)
    assert s["limits"] == {k: round(u, 4) for k, u in want.items()}
    assert s["frames"] == len(seqs) and s["gaps"] == 0 and s["over_limits"] == []
    emu.close()
    host.close()


# --- the command ---------------------------------------------------------------------------------


def _emulate(*options):
    cmd = [sys.executable, "-m", "auditor", "emulate", *options]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("argv, message", [
    (["emulate", "--engage-s", "-1"], "argument --engage-s: expected a duration in s in [0, 3600], got -1"),
    (["emulate", "--park-s", "1e9"], "argument --park-s: expected a duration in s in [0, 3600], got 1e9"),
    (["emulate", "--idle-s", "inf"], "argument --idle-s: expected a finite number, got 'inf'"),
    (["emulate", "--max-accel", "0"], "argument --max-accel: expected an acceleration in m/s^2 in (0, 1e+06], got 0"),
    (["emulate", "--tau-s", "0"], "argument --tau-s: expected a time constant in s in (0, 60], got 0"),
    (["emulate", "--tau-s", "-0.1"], "argument --tau-s: expected a time constant in s in (0, 60], got -0.1"),
    (["emulate", "--rate", "0.5"], "argument --rate: expected a frame rate in Hz in [1, 1000], got 0.5"),
    (["replay", "LOG", "--to", "csv://x", "--rate", "nan"], "argument --rate: expected a finite number, got 'nan'"),
    (["replay", "LOG", "--to", "csv://x", "--max-late-ms", "0"], "argument --max-late-ms: expected a lateness"),
    (["replay", "LOG", "--to", "csv://x", "--feedback-timeout-s", "-1"], "argument --feedback-timeout-s: expected"),
    (["replay", "LOG", "--to", "csv://x", "--engage-timeout-s", "1e5"], "argument --engage-timeout-s: expected"),
    (["replay", "LOG", "--to", "csv://x", "--park-timeout-s", "nan"], "argument --park-timeout-s: expected a finite"),
    (["replay", "LOG", "--to", "csv://x", "--feedback-tolerance", "nan", "1"], "argument --feedback-tolerance"),
    (["replay", "LOG", "--to", "csv://x", "--feedback-tolerance", "0.1", "0"], "argument --feedback-tolerance"),
    (["submit", "LOG", "--server", "http://x", "--scale", "nan"], "argument --scale: expected a finite number"),
    (["submit", "LOG", "--server", "http://x", "--scale", "0"], "argument --scale: expected a cue scale"),
    (["submit", "LOG", "--server", "http://x", "--timeout", "0"], "argument --timeout: expected a time in s"),
])  # fmt: skip
def test_bad_numeric_options_of_emulate_replay_and_submit_are_one_line_and_exit_2(capsys, argv, message):
    """Every numeric option of emulate, replay and submit goes through the shared bounded types
    (auditor.commands.options): refused as the line is parsed, before any file or socket is opened.
    Before, ``emulate --tau-s 1e-300`` ran and ``submit --scale nan`` and ``replay --feedback-tolerance
    nan 1`` were accepted."""
    from auditor.cli import main

    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1


def test_a_rehearsal_that_faults_the_emulator_fails_loudly(tmp_path):
    """The CLI: a set-point beyond the stroke faults it; once the host's PARK has been answered for
    --park-s it stops, says FAULT with the reason, writes the schema's JSON and exits 1."""
    from reports import schema_validator

    out = tmp_path / "emu.json"
    proc = _emulate("--listen", "127.0.0.1:0", "--engage-s", "0.2", "--park-s", "0.2", "--json", str(out))
    line = proc.stderr.readline()
    port = int(line.rsplit(":", 1)[1])
    moog = make_protocol("moog6dof", PLATFORM)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.settimeout(10)

        def send(kind, pose=HOME):
            sock.sendto(moog.encode(Packet(kind, 1, pose))[0], ("127.0.0.1", port))
            return answer(sock.recv(64))

        assert send("dof_mode")["dof"]
        while send("engage")["state"] != CODES["engaged"]:
            time.sleep(1 / 60)
        assert send("pose", heave_pose(0.15))["state"] == CODES["fault"]
        while proc.poll() is None:
            sock.sendto(moog.encode(Packet("park", 2, HOME))[0], ("127.0.0.1", port))
            time.sleep(1 / 60)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stderr
    assert "FAULT (0x1): stroke: set-point 1 puts leg 1 at 0.6" in stderr and ", fault" in stderr
    body = json.loads(out.read_text())
    schema_validator("auditor.emulate/1").validate(body)
    assert body["state"] == "fault" and body["faults"] == 1 and body["frames"] == 0
