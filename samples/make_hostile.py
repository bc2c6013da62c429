"""Write flight logs whose clocks are hostile, with the truth they must give.

The flight is ``make_flight.py``'s (physically consistent attitude and
specific force), cut to ``duration`` s of wall time. What happens to the
clocks, each switchable:

- ``reboot_at``: the autopilot reboots at this wall time (s) and is silent for
  ``reboot_s``; its boot clock restarts, so the second boot's stamps start
  near ``BOOT2_S`` again;
- per-stream radio delays (tlog): ATTITUDE arrives ``LATENCY_S["ATTITUDE"]``
  after it was stamped, RAW_IMU ``LATENCY_S["RAW_IMU"]`` (0.9 s later);
- ``stale_at``: a burst of three ATTITUDE frames stamped 1.4 s earlier (late
  packets) arrives at this wall time, between two on-time ones;
- ``absurd_at``: one CRC-valid ATTITUDE frame (an ATT record in DataFlash)
  stamped 4e6 s (1e8 s) ahead of its neighbours;
- ``imu_from``: the IMU stream starts at this wall time, half way;
- ``receive_rate``: the tlog's receive clock runs at this many s per s;
- ``imu_unix``: RAW_IMU's ``time_usec`` is Unix time, not boot time (tlog).

Frames are packed with pymavlink's encoder (MAVLink 2, ``ardupilotmega``);
the DataFlash file is FMT-defined records (``0xA3 0x95 type payload``) with
ATT (TimeUS, Roll, Pitch, Yaw in deg) and IMU (TimeUS, GyrX..Z in rad/s,
AccX..Z in m/s^2), as pymavlink's DFReader reads them.

:func:`truth` gives attitude and specific force for a (boot, vehicle time)
pair, which is what the tests compare the exported series with::

    python samples/make_hostile.py --out /tmp/hostile.tlog
    python samples/make_hostile.py --bin --out /tmp/hostile.bin
"""

import argparse
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from samples.make_flight import EPOCH_US, flight_states  # noqa: E402

BOOT1_S = 31.0  # boot time of the first boot at wall time 0
BOOT2_S = 2.0  # boot time of the second boot's first sample
LATENCY_S = {"ATTITUDE": 0.010, "RAW_IMU": 0.900}
ABSURD_S = {"tlog": 4.0e6, "bin": 1.0e8}
STALE_BACK_S = 1.4


@dataclass(frozen=True)
class Scenario:
    """What the generator does to the clocks (see the module docstring)."""

    duration: float = 30.0
    rate_hz: float = 50.0
    reboot_at: float | None = 15.0
    reboot_s: float = 3.0
    stale_at: float | None = 6.0
    absurd_at: float | None = 9.0
    imu_from: float = 4.0
    receive_rate: float = 1.0
    imu_unix: bool = False
    latency: dict = field(default_factory=lambda: dict(LATENCY_S))


def boot_of(sc: Scenario, wall):
    """Boot (0 or 1) and vehicle time (s) of each wall time."""
    wall = np.asarray(wall, dtype=np.float64)
    if sc.reboot_at is None:
        return np.zeros(wall.shape, int), wall + BOOT1_S
    second = wall >= sc.reboot_at + sc.reboot_s
    vt = np.where(second, wall - (sc.reboot_at + sc.reboot_s) + BOOT2_S, wall + BOOT1_S)
    return second.astype(int), vt


def wall_of(sc: Scenario, boot, vt):
    """Inverse of :func:`boot_of`: wall time of a (boot, vehicle time)."""
    boot, vt = np.asarray(boot), np.asarray(vt, dtype=np.float64)
    if sc.reboot_at is None:
        return vt - BOOT1_S
    return np.where(boot == 1, vt - BOOT2_S + sc.reboot_at + sc.reboot_s, vt - BOOT1_S)


def truth(sc: Scenario, boot, vt):
    """Roll (rad) and specific force (m/s^2, body) at a boot's vehicle time.

    Returns
    -------
    roll : ndarray, shape (n,)
    f_body : ndarray, shape (n, 3)
    """
    t, rpy, _, f_body, _, _ = flight_states(sc.duration + 1.0)
    w = wall_of(sc, boot, vt)
    return np.interp(w, t, rpy[:, 0]), np.column_stack([np.interp(w, t, f_body[:, k]) for k in range(3)])


def _samples(sc: Scenario, phase: float, start: float = 0.0):
    """Wall times of a stream at the scenario's rate, skipping the reboot's silence."""
    w = np.arange(start + phase, sc.duration, 1.0 / sc.rate_hz)
    if sc.reboot_at is not None:
        w = w[(w < sc.reboot_at) | (w >= sc.reboot_at + sc.reboot_s)]
    return w


def _states(sc: Scenario, w):
    t, rpy, omega, f_body, _, _ = flight_states(sc.duration + 1.0)

    def at(x):
        return np.column_stack([np.interp(w, t, x[:, k]) for k in range(x.shape[1])])

    return at(rpy), at(omega), at(f_body)


def tlog_records(sc: Scenario) -> list:
    """(receive stamp in us, frame bytes) of every frame, in receive order."""
    ap = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    out = []

    def emit(wall_rx, msg):
        stamp = EPOCH_US + int(round(wall_rx * sc.receive_rate * 1e6))
        out.append((stamp, bytes(msg.pack(ap))))

    wa = _samples(sc, 0.0)
    rpy, omega, _ = _states(sc, wa)
    boot, vt = boot_of(sc, wa)
    for w, v, a, o in zip(wa, vt, rpy, omega):
        msg = mavlink.MAVLink_attitude_message(int(round(v * 1000)), *map(float, a), *map(float, o))
        emit(w + sc.latency["ATTITUDE"], msg)
    if sc.stale_at is not None:
        ws = sc.stale_at - STALE_BACK_S + np.array([0.0, 0.24, 0.5])
        r, o, _ = _states(sc, ws)
        _, v = boot_of(sc, ws)
        for k in range(3):  # received between two on-time frames
            msg = mavlink.MAVLink_attitude_message(int(round(v[k] * 1000)), *map(float, r[k]), *map(float, o[k]))
            emit(sc.stale_at + 0.001 * (k + 1) + sc.latency["ATTITUDE"], msg)
    if sc.absurd_at is not None:
        _, v = boot_of(sc, [sc.absurd_at])
        msg = mavlink.MAVLink_attitude_message(int(round((v[0] + ABSURD_S["tlog"]) * 1000)), 1.0, 0.5, 0.0, 0, 0, 0)
        emit(sc.absurd_at + 0.003 + sc.latency["ATTITUDE"], msg)
    wi = _samples(sc, 0.004, sc.imu_from)
    _, omega_i, f = _states(sc, wi)
    _, vi = boot_of(sc, wi)
    if sc.imu_unix:
        vi = EPOCH_US * 1e-6 + wi
    acc = np.round(f / 9.80665 * 1000).astype(int)
    gyr = np.round(omega_i * 1000).astype(int)
    for w, v, a, g in zip(wi, vi, acc, gyr):
        msg = mavlink.MAVLink_raw_imu_message(int(round(v * 1e6)), *map(int, a), *map(int, g), 0, 0, 0, 0, 0)
        emit(w + sc.latency["RAW_IMU"], msg)
    for w in np.arange(0.05, sc.duration, 1.0):
        if sc.reboot_at is None or not (sc.reboot_at <= w < sc.reboot_at + sc.reboot_s):
            emit(w, mavlink.MAVLink_heartbeat_message(2, 3, 0x59, 5, 4, 3))
    out.sort(key=lambda r: r[0])
    return out


def write_tlog(path, records) -> Path:
    """Write records as a tlog: 8-byte big-endian receive stamp (us), then the frame."""
    p = Path(path)
    with open(p, "wb") as fh:
        for stamp, frame in records:
            fh.write(int(stamp).to_bytes(8, "big") + frame)
    return p


def _fmt(type_id: int, name: str, fmt: str, labels: str) -> bytes:
    length = 3 + struct.calcsize("<" + fmt.replace("n", "4s").replace("N", "16s").replace("Z", "64s"))
    body = struct.pack("<BB4s16s64s", type_id, length, name.encode(), fmt.encode(), labels.encode())
    return bytes((0xA3, 0x95, 0x80)) + body


def bin_bytes(sc: Scenario) -> bytes:
    """A DataFlash log of the scenario (no receive clock: reboot, stale burst, absurd stamp, late IMU)."""
    recs = [(-1.0, _fmt(0x80, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")),
            (-1.0, _fmt(1, "ATT", "Qfff", "TimeUS,Roll,Pitch,Yaw")),
            (-1.0, _fmt(2, "IMU", "Qffffff", "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"))]  # fmt: skip

    def att(w, v, r):
        return w, bytes((0xA3, 0x95, 1)) + struct.pack("<Qfff", int(round(v * 1e6)), *np.degrees(r))

    wa = _samples(sc, 0.0)
    rpy, _, _ = _states(sc, wa)
    _, vt = boot_of(sc, wa)
    recs += [att(w, v, r) for w, v, r in zip(wa, vt, rpy)]
    if sc.stale_at is not None:
        ws = sc.stale_at - STALE_BACK_S + np.array([0.0, 0.24, 0.5])
        r, _, _ = _states(sc, ws)
        _, v = boot_of(sc, ws)
        recs += [att(sc.stale_at + 0.001 * (k + 1), v[k], r[k]) for k in range(3)]
    if sc.absurd_at is not None:
        _, v = boot_of(sc, [sc.absurd_at])
        recs.append(att(sc.absurd_at + 0.003, v[0] + ABSURD_S["bin"], np.array([1.0, 0.5, 0.0])))
    wi = _samples(sc, 0.004, sc.imu_from)
    _, omega, f = _states(sc, wi)
    _, vi = boot_of(sc, wi)
    for w, v, o, a in zip(wi, vi, omega, f):
        recs.append((w, bytes((0xA3, 0x95, 2)) + struct.pack("<Qffffff", int(round(v * 1e6)), *o, *a)))
    recs.sort(key=lambda r: r[0])
    return b"".join(r[1] for r in recs)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--bin", action="store_true", help="write DataFlash instead of a tlog")
    ap.add_argument("--receive-rate", type=float, default=1.0, help="s of receive clock per s (tlog)")
    ap.add_argument("--imu-unix", action="store_true", help="RAW_IMU stamped in Unix time (tlog)")
    args = ap.parse_args(argv)
    sc = Scenario(receive_rate=args.receive_rate, imu_unix=args.imu_unix)
    if args.bin:
        args.out.write_bytes(bin_bytes(sc))
    else:
        write_tlog(args.out, tlog_records(sc))
    print(f"{args.out}: {args.out.stat().st_size} bytes")


if __name__ == "__main__":
    main()
