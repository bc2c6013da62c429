"""auditor replay and auditor emulate: the packet layouts, the plan's ramps, the moog6dof handshake
message by message, and replays over loopback to the emulator, which checks every set-point it
receives with the model.

The flight is the first 4 s of the sample (tests/_hostile.py), audited at its suggested scale: a
replay takes its 4 s plus two ramps of about 2.25 s in real time. Real-time tests assert what was
sent and received (sequence numbers, poses, states), never that a frame arrived on time: on a
loaded machine a frame may be skipped, and is counted. The junctions are tested in-process in
tests/test_replay_junctions.py.

A replay runs in a process of its own where the process is the point: the rehearsal of two
processes, SIGINT, and a platform that falls silent while a replay runs; the others call the
command line's main in this process.
"""

import json
import random
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import _hostile as H
import numpy as np
import pytest

from auditor.platform import load_platform
from auditor.replay.emulator import Emulator
from auditor.replay.plan import RAMP_MARGIN, ramp, safe_ramp, utilisation_by_limit
from auditor.replay.protocols import KINDS, Feedback, Packet, make_protocol, protocols

ROOT = Path(__file__).resolve().parents[1]
#: A late frame stops a replay only past this (default 100 ms): a busy machine may delay one, and these
#: tests are about what is sent, not about the watchdog's lateness bound (tested on the clock alone).
PATIENT = ("--max-late-ms", "500")
PLATFORM = load_platform()
HOME = np.asarray(PLATFORM.home, dtype=float)


@pytest.fixture(scope="module")
def tiny_log(tmp_path_factory):
    """The first 1.5 s of the sample: for what needs a replay but not a long one (about 6 s with the ramps)."""
    return H.tlog_corpus(1.5).write(tmp_path_factory.mktemp("replay") / "tiny.tlog")


@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    return H.tlog_corpus(4.0).write(tmp_path_factory.mktemp("replay") / "short.tlog")


def _replay(log, to, *options, **kw):
    cmd = [sys.executable, "-m", "auditor", "replay", str(log), "--to", to, *options]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _main(capsys, *argv: str) -> tuple[int, str, str]:
    """``auditor ARGV`` in this process (the command line's own main), where the process boundary is not
    what is tested: exit status, stdout, stderr."""
    from auditor.cli import main

    capsys.readouterr()
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def _emulator(protocol, until_park=True, **kw):
    kw = {"engage_s": 0.3, "park_s": 0.3, **kw}
    emu = Emulator(PLATFORM, protocol, "127.0.0.1", 0, **kw)
    done = threading.Event()
    stop = threading.Event()

    def serve():
        emu.serve(stop, until_park=until_park, idle_s=None if until_park else 5.0)
        done.set()

    threading.Thread(target=serve, daemon=True).start()
    return emu, stop, done


def test_the_protocols_are_found_by_name_and_round_trip():
    assert list(protocols()) == ["csv", "moog6dof", "udp-json"]
    pose = HOME + np.array([0.01, -0.02, 0.03, 0.1, -0.05, 0.2])
    for name, cls in protocols().items():
        p = cls(HOME)
        (data,) = p.encode(Packet("pose", 7, pose, 1.5))
        back = p.decode(data)
        assert back.kind == "pose" and back.seq == 7 and np.allclose(back.pose, pose, atol=1e-7), name
        with pytest.raises(ValueError):
            p.decode(b"\x00\x01junk")


def test_the_moog_6dof2000e_layout():
    """32 bytes big-endian: MCW, roll, pitch, heave (up), surge, yaw, lateral as offsets from neutral,
    and the spare word carrying the counter; one datagram a packet kind; the answer is 40 bytes."""
    p = protocols()["moog6dof"](HOME)
    offset = np.array([0.01, -0.02, 0.03, 0.1, -0.05, 0.2])  # x forward, y right, z down; roll, pitch, yaw
    (data,) = p.encode(Packet("pose", 9, HOME + offset))
    assert len(data) == 32
    mcw, roll, pitch, heave, surge, yaw, lateral, spare = struct.unpack(">I6fI", data)
    assert (mcw, spare) == (130, 9)
    assert np.allclose([roll, pitch, heave, surge, yaw, lateral], [0.1, -0.05, -0.03, 0.01, 0.2, -0.02], atol=1e-7)
    mcw = {k: [struct.unpack(">I", d[:4])[0] for d in p.encode(Packet(k, 0, HOME))] for k in KINDS}
    assert mcw == {"dof_mode": [170], "engage": [180], "pose": [130], "park": [210]}  # never DISABLE (220)
    answer = p.encode_feedback(Feedback("engaged", HOME + offset))
    assert len(answer) == 40 and struct.unpack(">I", answer[8:12])[0] & 0x0F == 3
    fb = p.decode_feedback(answer)
    assert fb.state == "engaged" and np.allclose(fb.pose, HOME + offset, atol=1e-7)


def test_a_ramp_is_at_rest_at_both_ends_and_within_its_margin():
    """Minimum-jerk: s(0) = 0, s(1) = 1, s' and s'' zero at both ends; its derivatives are the poses'."""
    end = HOME + np.array([0.03, -0.02, -0.02, 0.05, 0.04, 0.1])
    t, d = ramp(HOME, end, 2.0, 200.0)
    pose = np.column_stack([d.p_base, d.rpy])
    assert np.allclose(pose[0], HOME) and np.allclose(pose[-1], end)
    for a in (d.v_base, d.rpy_rate, d.a_base, d.rpy_acc):
        assert np.allclose(a[[0, -1]], 0.0, atol=1e-12)
    assert np.allclose(np.gradient(pose, t, axis=0)[5:-5], np.column_stack([d.v_base, d.rpy_rate])[5:-5], atol=1e-4)
    duration, poses = safe_ramp(PLATFORM, HOME, end, 60.0)
    _, checked = ramp(HOME, end, duration, 60.0)
    assert max(utilisation_by_limit(PLATFORM, checked).values()) <= RAMP_MARGIN
    _, faster = ramp(HOME, end, duration / 2, 60.0)
    assert duration == 2.0 or max(utilisation_by_limit(PLATFORM, faster).values()) > RAMP_MARGIN


def test_a_rehearsal_of_a_whole_flight_with_auditor_emulate(short_log, tmp_path):
    """`auditor emulate` (engage 2 s, park 1 s) and `auditor replay` over loopback, two processes: the
    handshake, every frame the plan made (in order, the poses as planned, within every limit by the
    emulator's own check), parked at neutral and idle; --json and --rrd agree with what arrived."""
    emu_json, out, rrd = tmp_path / "emulate.json", tmp_path / "replay.json", tmp_path / "replay.rrd"
    emu = subprocess.Popen([sys.executable, "-m", "auditor", "emulate", "--listen", "127.0.0.1:0", "--engage-s", "2",
                            "--park-s", "1", "--json", str(emu_json)], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        port = int(emu.stderr.readline().strip().rsplit(":", 1)[1])
        proc = _replay(short_log, f"moog6dof://127.0.0.1:{port}", "--scale", "suggested", "--json", str(out),
                       "--rrd", str(rrd), *PATIENT)  # fmt: skip
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 0, stderr
        emu.communicate(timeout=30)
    finally:
        emu.kill()
    assert emu.returncode == 0
    from reports import schema_validator

    body, s = json.loads(out.read_text()), json.loads(emu_json.read_text())
    schema_validator("auditor.replay/1").validate(body)
    schema_validator("auditor.emulate/1").validate(s)
    sent = body["sent"]
    assert sent["stopped"] == "" and sent["last_state"] == "idle" and sent["engage_s"] >= 1.9 and sent["park_s"] > 0
    assert s["frames"] == sent["frames_sent"] == body["plan"]["frames"] - sent["timing"]["skipped"]
    assert s["reordered"] == s["repeated"] == s["invalid"] == s["not_engaged"] == s["faults"] == 0
    assert s["dof_mode"] >= 1 and s["engage"] > 1 and s["park"] >= 1  # repeated until the state came
    assert s["state"] == "idle" and s["over_limits"] == [] and s["final_offset_from_home"] < 1e-5
    timing = sent["timing"]
    assert timing["frames"] == s["frames"] and timing["p50_ms"] <= timing["p99_ms"] <= timing["max_ms"]
    assert "lateness p50" in stdout
    series = _rrd_series(rrd)
    t_sent, z_sent = series["/replay/z/sent"]
    assert z_sent.size == s["frames"] and t_sent[0] < 0 < t_sent[-1]  # the ramp in before flight time 0
    frames = _plan(short_log)
    keep = np.isin(np.round(frames.t_s, 6), np.round(t_sent, 6))  # the frames sent (a skipped one is not)
    assert np.allclose(z_sent, frames.pose[keep, 2], atol=1e-12)
    t_fb, z_fb = series["/replay/z/feedback"]
    assert z_fb.size > 0 and np.max(np.abs(z_fb - np.interp(t_fb, t_sent, z_sent))) < 0.02


def _plan(log):
    """The frames replay plans for ``log`` at its suggested scale (the command's own steps, in-process)."""
    import auditor
    from auditor.replay.plan import plan_frames
    from cueing import load_cueing

    params = load_cueing(None)
    scale = min(auditor.check(log, PLATFORM, params, scale=1.0, suggest=True).suggested_scale.overall, 1.0)
    return plan_frames(auditor.check(log, PLATFORM, params, scale=scale, suggest=False), PLATFORM, 60.0)


def _rrd_series(path) -> dict:
    """Entity -> (times s, values) of the recording's scalars, read with rerun's own reader."""
    import pyarrow as pa
    import rerun as rr

    out: dict = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        if chunk.is_static:
            continue
        b = chunk.to_record_batch()
        if "Scalars:scalars" not in b.schema.names:
            continue
        t = b.column("flight_time").cast(pa.int64()).to_numpy() * 1e-9
        v = np.array([c[0] for c in b.column("Scalars:scalars").to_pylist()], dtype=float)
        t0, v0 = out.get(chunk.entity_path, (np.zeros(0), np.zeros(0)))
        out[chunk.entity_path] = (np.concatenate([t0, t]), np.concatenate([v0, v]))
    return {k: (t[np.argsort(t, kind="stable")], v[np.argsort(t, kind="stable")]) for k, (t, v) in out.items()}


def test_an_interruption_at_a_random_moment_sends_the_planned_stop(short_log, tmp_path):
    """SIGINT at a seeded moment of a real replay over loopback: the emulator receives the plan's
    frames up to the last sent, then exactly the frames stop_after plans for that frame (computed
    here in-process; tests/test_replay_junctions.py holds them to the limits and the junction
    bound at many moments), in order, within every limit, and ends parked at neutral."""
    from auditor.replay.plan import stop_after

    seed = random.randrange(1 << 30)
    at = random.Random(seed).uniform(0.2, 6.0)  # from mid ramp in to the ramp out
    emu, stop, done = _emulator("udp-json")
    out = tmp_path / "replay.json"
    proc = _replay(short_log, f"udp-json://127.0.0.1:{emu.address[1]}", "--scale", "suggested", "--json", str(out),
                   *PATIENT)  # fmt: skip
    end = time.monotonic() + 60
    while not emu.received and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(at)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert done.wait(10), f"seed {seed}"
    s, sent = emu.summary(), json.loads(out.read_text())["sent"]
    emu.close()
    assert proc.returncode == 2 and "ramped to neutral" in stderr and sent["stopped"] == "interrupted", seed
    assert s["frames"] == sent["frames_sent"] + sent["stop_ramp_frames"] and sent["stop_ramp_frames"] > 0, seed
    assert s["over_limits"] == [] and s["state"] == "idle" and s["final_offset_from_home"] < 1e-5, (seed, s)
    assert s["reordered"] == 0 and s["repeated"] == 0, seed
    frames = _plan(short_log)
    seq = np.array([r[1] for r in emu.received])
    got = np.array([r[2] for r in emu.received])
    first, n = seq[0], sent["frames_sent"]  # the plan's frame 0 (udp-json: one engage before it); the flight's
    last = int(seq[n - 1] - first)
    assert np.allclose(got[:n], frames.pose[seq[:n] - first], atol=1e-9), seed
    planned = stop_after(PLATFORM, frames, last)
    # the stop's numbers follow its schedule from the frame after the last one due (sent or skipped)
    offsets = [o for o in range(6) if seq[n:][-1] - seq[n] + o < len(planned)
               and np.allclose(got[n:], planned.pose[seq[n:] - seq[n] + o], atol=1e-9)]  # fmt: skip
    assert offsets and got[n:].shape[0] <= len(planned), seed
    assert planned.worst <= 1.0 and sent["stop_utilisation"] == pytest.approx(planned.worst, abs=1e-4), seed


def test_a_failing_audit_sends_nothing(short_log, capsys):
    emu = Emulator(PLATFORM, "moog6dof", "127.0.0.1", 0)
    status, stdout, stderr = _main(capsys, "replay", str(short_log), "--to", f"moog6dof://127.0.0.1:{emu.address[1]}",
                                   "--scale", "1")  # fmt: skip
    emu.serve(until_park=False, idle_s=0.5)
    s = emu.summary()
    emu.close()
    assert status == 1 and "refused: the audit fails" in stderr and "--scale suggested" in stderr
    assert stdout.startswith("auditor check: FAIL")
    assert s["frames"] == s["engage"] == s["park"] == s["invalid"] == 0


def test_a_csv_sink_and_a_dry_run(tiny_log, tmp_path, capsys, monkeypatch):
    frames = tmp_path / "frames.csv"
    out = tmp_path / "replay.json"
    status, _, stderr = _main(capsys, "replay", str(tiny_log), "--to", f"csv://{frames}", "--scale", "suggested",
                              "--rate", "100", "--json", str(out), *PATIENT)  # fmt: skip
    assert status == 0, stderr
    body = json.loads(out.read_text())
    lines = frames.read_text().splitlines()
    assert lines[0] == "seq,kind,t,x,y,z,roll,pitch,yaw"
    kinds = [line.split(",")[1] for line in lines[1:]]
    assert kinds[0] == "engage" and kinds[-1] == "park" and set(kinds[1:-1]) == {"pose"}
    seq = [int(line.split(",")[0]) for line in lines[2:-1]]
    # frame i is number i + 1 (the engage is 0); a frame skipped on a busy machine leaves its number out
    n, sent = body["plan"]["frames"], body["sent"]
    assert seq == sorted(set(seq)) and set(seq) <= set(range(1, n + 1))
    assert len(seq) == sent["frames_sent"] == n - sent["timing"]["skipped"]
    status, stdout, _ = _main(capsys, "replay", str(tiny_log), "--to", "moog6dof://127.0.0.1:9", "--scale",
                              "suggested", "--dry-run")  # fmt: skip
    assert status == 0 and "dry run" in stdout and "nothing sent" in stdout
    monkeypatch.chdir(tmp_path)
    status, stdout, stderr = _main(capsys, "replay", str(tiny_log), "--to", "csv://x.csv", "--scale", "suggested",
                                   "--dry-run", "--json", "-")  # fmt: skip
    from reports import schema_validator

    body = json.loads(stdout[stdout.index("{") :])
    schema_validator("auditor.replay/1").validate(body)
    assert status == 0 and body["sent"] is None and not (tmp_path / "x.csv").exists() and "dry run" in stderr


@pytest.mark.parametrize("options, words", [
    (["--to", "tcp://x:1"], "expected PROTOCOL://HOST:PORT"),
    (["--to", "moog6dof://host-only"], "expected moog6dof://HOST:PORT"),
    (["--to", "csv://f.csv", "--rate", "5000"], "argument --rate: expected a frame rate in Hz in [1, 1000], got 5000"),
    (["--to", "csv://f.csv", "--scale", "big"], "a number > 0 or 'suggested'"),
    (["--to", "csv://f.csv", "--park-timeout-s", "0"], "--park-timeout-s: expected a time in s in (0, 3600], got 0"),
    (["--to", "csv://f.csv", "--engage-timeout-s", "-1"], "--engage-timeout-s: expected a time in s in (0, 3600]"),
])  # fmt: skip
def test_bad_options_are_one_line_and_exit_2(short_log, tmp_path, monkeypatch, capsys, options, words):
    """In-process (the command line's own main): each is refused before the audit and before any packet."""
    from auditor.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["replay", str(short_log), *options]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "f.csv").exists()


def _clamped_platform(tmp_path, m, rad):
    path = tmp_path / "clamped.toml"
    path.write_text(H.platform_toml() + f"\n[replay]\nmax_offset_m = {m}\nmax_offset_rad = {rad}\n")
    return path


def test_the_platform_files_clamps_refuse_frames_beyond_them_before_anything_is_sent(short_log, tmp_path, capsys):
    """[replay] clamps are the last line of defence; frames that would need one are refused at plan
    time (exit 2), so a clamp that acts while sending is a bug (exit 3)."""
    from auditor.replay.plan import clamped

    tight = _clamped_platform(tmp_path, "[0.001, 0.001, 0.001]", "[0.001, 0.001, 0.001]")
    emu = Emulator(PLATFORM, "moog6dof", "127.0.0.1", 0)
    status, _, stderr = _main(capsys, "replay", str(short_log), "--to", f"moog6dof://127.0.0.1:{emu.address[1]}",
                              "--scale", "suggested", "--platform", str(tight))  # fmt: skip
    emu.serve(until_park=False, idle_s=0.5)
    frames = emu.summary()["frames"]
    emu.close()
    assert status == 2 and "beyond the platform file's [replay] clamp on" in stderr, stderr
    assert frames == 0
    pf = load_platform(tight)
    inside, acted = clamped(pf, HOME + 0.0005)
    assert not acted and np.array_equal(inside, HOME + 0.0005)
    cut, acted = clamped(pf, HOME + np.array([0.01, -0.01, 0, 0, 0, 0.01]))
    assert acted and np.allclose(cut - HOME, [0.001, -0.001, 0, 0, 0, 0.001])
    assert load_platform().replay_clamp is None and "replay" not in load_platform().to_dict()
    with pytest.raises(Exception, match="must be > 0 on every axis"):
        load_platform(_clamped_platform(tmp_path, "[0.1, 0.0, 0.1]", "[0.1, 0.1, 0.1]"))


def test_a_platform_that_never_answers_gets_no_flight_and_one_that_falls_silent_is_ramped_home(short_log, capsys):
    """moog6dof answers every command: no answer to DOF_MODE, repeated each period, refuses the flight
    (exit 2, one line naming the state: none) and a single PARK follows; an emulator that goes away
    mid-flight stops the replay once its feedback is older than the timeout."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as mute:  # bound, never answering
        mute.bind(("127.0.0.1", 0))
        port = mute.getsockname()[1]
        status, _, stderr = _main(capsys, "replay", str(short_log), "--to", f"moog6dof://127.0.0.1:{port}",
                                  "--scale", "suggested", "--engage-timeout-s", "1")  # fmt: skip
        mute.settimeout(0.5)
        got = []
        try:
            while True:
                got.append(struct.unpack(">I", mute.recv(64)[:4])[0])
        except TimeoutError:
            pass
    assert status == 2, stderr
    assert "did not answer in DOF mode within 1 s (last state reported: no answer)" in stderr, stderr
    assert len(stderr.strip().splitlines()) == 1, stderr
    assert got[-1] == 210 and set(got[:-1]) == {170} and len(got) > 2  # DOF_MODE repeated, then one PARK

    emu, stop, done = _emulator("moog6dof")
    proc = _replay(short_log, f"moog6dof://127.0.0.1:{emu.address[1]}", "--scale", "suggested",
                   "--feedback-timeout-s", "0.5", "--park-timeout-s", "1", *PATIENT)  # fmt: skip
    end = time.monotonic() + 60
    while len(emu.received) < 60 and time.monotonic() < end:
        time.sleep(0.01)
    stop.set()
    done.wait(5)
    emu.close()  # it stops answering
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "no feedback for 0.5 s" in stderr and "ramped to neutral" in stderr, stderr
    assert "did not report idle after PARK within 1 s (last state reported: engaged)" in stderr, stderr


class _Recorder:
    """A UDP link that notes, for each datagram sent, its MCW and what the base had last reported."""

    def __init__(self, link, proto):
        self.link, self.proto = link, proto
        self.state, self.dof_mode = None, False
        self.log: list[tuple[int, str | None, bool]] = []  # (MCW, last state reported, DOF mode reported)

    def send(self, datagrams):
        for d in datagrams:
            self.log.append((struct.unpack(">I", d[:4])[0], self.state, self.dof_mode))
        self.link.send(datagrams)

    def answers(self):
        out = self.link.answers()
        for d in out:
            fb = self.proto.decode_feedback(d)
            if fb is not None:
                self.state, self.dof_mode = fb.state, fb.dof_mode
        return out


def _tiny_frames(n=30):
    """A 0.5 s plan: a minimum-jerk move of 1 mm up and back, from and to home (no audit needed; its
    legs move at about 8 mm/s, within the 20 mm/s of the platform)."""
    from auditor.replay.plan import Frames

    _, up = ramp(HOME, HOME + np.array([0, 0, -0.001, 0, 0, 0]), n / 120.0, 60.0)
    pose = np.column_stack([up.p_base, up.rpy])
    pose = np.concatenate([pose, pose[-2::-1]])
    t = np.arange(len(pose)) / 60.0
    return Frames(t, pose, np.ones(len(pose), dtype=np.int8), 60.0, 0.0, 0.0, {})


def test_the_moog6dof_handshake_message_by_message():
    """Against the emulator (engage 0.4 s, park 0.3 s), what the host sent in each state, in order:
    DOF_MODE while no answer had the DOF-mode bit; ENGAGE while the base was not engaged (idle, then
    standby: repeated); NEW_POSITION once engaged, one a frame; PARK until it reported idle (through
    parking); then nothing. The emulator counted each, saw no set-point while not engaged, and
    ended idle at neutral."""
    from auditor.replay.link import UdpLink
    from auditor.replay.session import Options, run_session

    emu, stop, done = _emulator("moog6dof", until_park=False, engage_s=0.4, park_s=0.3)
    proto = make_protocol("moog6dof", PLATFORM)
    link = _Recorder(UdpLink(*emu.address), proto)
    frames = _tiny_frames()
    out = run_session(link, proto, frames, PLATFORM, Options(engage_timeout_s=10, park_timeout_s=10))
    time.sleep(0.2)
    stop.set()
    assert done.wait(5)
    link.link.close()
    s = emu.summary()
    emu.close()
    assert out.stopped == "" and out.last_state == "idle" and out.engage_s >= 0.4 and out.park_s >= 0.3
    runs = [m for i, (m, _, _) in enumerate(link.log) if i == 0 or link.log[i - 1][0] != m]
    assert runs == [170, 180, 130, 210]  # each command a run of its own, in this order
    by = {m: [(st, dof) for mm, st, dof in link.log if mm == m] for m in (170, 180, 130, 210)}
    assert all(not dof for _, dof in by[170])
    assert by[180][0][1] and {st for st, _ in by[180]} <= {"idle", "standby"} and "standby" in {st for st, _ in by[180]}
    assert {st for st, _ in by[130]} == {"engaged"} and len(by[130]) == out.frames_sent == len(frames) - out.timing[
        "skipped"]  # fmt: skip
    assert by[210][0][0] == "engaged" and {st for st, _ in by[210][1:]} <= {"parking", "engaged"}
    assert "parking" in {st for st, _ in by[210]} and link.state == "idle"
    assert (s["dof_mode"], s["engage"], s["park"]) == (len(by[170]), len(by[180]), len(by[210]))
    assert s["not_engaged"] == s["faults"] == 0 and s["frames"] == out.frames_sent and s["state"] == "idle"
    assert len(by[180]) > 1 and len(by[210]) > 1  # repeated at the rate while the base got there
    seq = [r[1] for r in emu.received]
    assert seq == sorted(set(seq))


@pytest.mark.parametrize("which", ["engage", "park"])
def test_a_handshake_timeout_names_the_last_state_reported(which):
    """A base slower than the timeout: the session says which state it was left in (standby while
    engaging, parking while parking); a refused engage sends no frame and parks the base."""
    from auditor.replay.link import UdpLink
    from auditor.replay.session import Options, run_session

    slow = {"engage_s": 5.0, "park_s": 0.2} if which == "engage" else {"engage_s": 0.2, "park_s": 5.0}
    emu, stop, done = _emulator("moog6dof", until_park=False, **slow)
    proto = make_protocol("moog6dof", PLATFORM)
    link = _Recorder(UdpLink(*emu.address), proto)
    opt = Options(engage_timeout_s=0.5, park_timeout_s=0.5) if which == "engage" else Options(park_timeout_s=0.5)
    out = run_session(link, proto, _tiny_frames(), PLATFORM, opt)
    stop.set()
    done.wait(5)
    link.link.close()
    s = emu.summary()
    emu.close()
    if which == "engage":
        assert out.stopped.startswith("the platform did not report engaged within 0.5 s (last state reported: standby)")
        assert out.frames_sent == 0 and s["frames"] == 0 and 130 not in {m for m, _, _ in link.log}
        assert link.log[-1][0] == 210 and out.last_state == "idle" and out.park_s is not None  # parked from standby
    else:
        assert out.stopped == "the platform did not report idle after PARK within 0.5 s (last state reported: parking)"
        assert out.frames_sent == s["frames"] > 0 and out.park_s is None and out.last_state == "parking"


class _SlowLink:
    """A link whose fifth send takes 150 ms (a stalled network stack, a busy machine)."""

    def __init__(self):
        self.sent = []

    def send(self, datagrams):
        self.sent += datagrams
        if len(self.sent) == 5:
            time.sleep(0.15)

    def answers(self):
        return []


def test_the_clock_sends_at_absolute_deadlines_and_a_late_frame_stops_it():
    """Frames at 200 Hz: lateness stays small and never adds up; a stall past --max-late-ms stops the run
    before the late frame is sent; a stall past one period but within the margin skips that frame."""
    from auditor.replay.clock import send

    proto = protocols()["udp-json"](HOME)
    poses = np.tile(HOME, (40, 1))
    t = np.arange(40) / 200.0
    link = _SlowLink()
    run = send(link, proto, t, poses, 200.0, max_late_s=0.1)
    assert run.stopped.startswith("a frame was") and "(more than 100 ms)" in run.stopped
    assert run.sent == 5 and len(link.sent) == 5
    link = _SlowLink()
    run = send(link, proto, t, poses, 200.0, max_late_s=0.5)
    assert run.stopped == "" and run.sent + run.skipped == 40
    seqs = [json.loads(d)["seq"] for d in link.sent]
    assert len(seqs) == run.sent and seqs == sorted(set(seqs)) and set(seqs) <= set(range(40))
    assert run.indices == seqs  # what --rrd shows as sent: exactly these frames
    # the schedule held (absolute deadlines): the frames due during the 150 ms stall were skipped, their
    # numbers left out, instead of all of them going out 150 ms late
    assert run.skipped >= 25 and max(np.diff(seqs)) >= 25
    stats = run.stats(1 / 200.0)
    assert stats["frames"] == run.sent and stats["skipped"] == run.skipped
    # the skipped frames are in the lateness figures (before: "max 1 ms, 0 late" for this stall)
    assert stats["max_ms"] >= 140.0 and stats["late"] >= run.skipped


def test_a_wrong_heave_zero_is_refused_once_engaged_before_any_frame(tmp_path):
    """The emulator's base (heave zero 0) reports engaged at its neutral, heave 0; a host whose platform
    file says heave_zero_m = -0.2286 reads that as 0.2286 m below home (z = home_z + heave_zero_m -
    heave), beyond --feedback-tolerance: it refuses, sends no NEW_POSITION, and parks."""
    from auditor.replay.link import UdpLink
    from auditor.replay.session import Options, run_session

    path = tmp_path / "old_firmware.toml"
    path.write_text(H.platform_toml() + "\n[replay]\nheave_zero_m = -0.2286\n")
    host_platform = load_platform(path)
    emu, stop, done = _emulator("moog6dof", until_park=False, engage_s=0.1, park_s=0.1)
    proto = make_protocol("moog6dof", host_platform)
    link = _Recorder(UdpLink(*emu.address), proto)
    out = run_session(link, proto, _tiny_frames(), host_platform, Options(engage_timeout_s=5, park_timeout_s=5))
    stop.set()
    done.wait(5)
    link.link.close()
    s = emu.summary()
    emu.close()
    assert out.stopped == ("the platform reports engaged 0.2286 m from neutral on z: check the platform file's "
                           "[replay] heave_zero_m"), out.stopped  # fmt: skip
    assert out.frames_sent == s["frames"] == 0 and 130 not in {m for m, _, _ in link.log}
    assert link.log[-1][0] == 210 and s["state"] == "idle"


def test_frames_over_a_limit_as_sent_are_refused_naming_the_flights_own_rate():
    """A flight whose frames as sent cross the speed limit is refused before anything is sent, in one
    line that names the rate at which the frames are the audited samples themselves (the optimal cue
    holds every limit as sent at that rate); at that rate the line does not suggest it again."""
    from types import SimpleNamespace

    from auditor.replay.plan import NotReplayable, plan_frames

    t = np.arange(0.0, 4.0, 1.0 / 50.0)
    pose = np.tile(np.asarray(PLATFORM.home, dtype=float), (t.size, 1))
    pose[:, 0] += 0.02 * np.sin(2 * np.pi * t) * np.sin(np.pi * t / 4) ** 2  # 0.13 m/s at its peak
    result = SimpleNamespace(series=SimpleNamespace(p_base=pose[:, :3], rpy_platform=pose[:, 3:]), gaps=(), t_s=t)
    with pytest.raises(NotReplayable, match=r"speed limit .*\(at the flight's own 50 Hz the frames are its audited"):
        plan_frames(result, PLATFORM, 60.0)
    with pytest.raises(NotReplayable) as at_own:
        plan_frames(result, PLATFORM, 50.0)
    assert "speed limit" in str(at_own.value) and "own" not in str(at_own.value)
