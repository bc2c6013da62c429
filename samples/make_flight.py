"""Write a representative multirotor flight as a real MAVLink telemetry log.

The flight is defined analytically (smooth velocity and heading profiles),
so every signal is physically consistent:

- the NED acceleration ``a_ned`` is the derivative of the velocity; the
  accelerometer reads the specific force ``f_ned = a_ned - g_ned`` (with
  ``g_ned = (0, 0, +9.80665)``), rotated into the body: ``f_body = R^T f_ned``;
- the attitude is the one a multirotor must hold to produce that force:
  the thrust axis (body -z) points along ``f_ned`` minus a small rotor-drag
  term, with the yaw of the profile;
- body rates follow from the attitude by Eq 8 (``auditor.core.frames``).

Manoeuvres over 120 s (two minutes, so the committed file stays near
600 kB at 50 Hz): ground idle, takeoff to about 12 m, forward flight at
10 m/s (pitched nose down), banked S-turns (about 22 deg bank), a hard
stop (about 25 deg nose up), sharp lateral jinks (30-40 deg of roll at
0.5 Hz) with pitch doublets, a pirouette with vertical bobbing, a figure
of eight, descent, landing, idle.

Streams, as an ArduPilot copter sends them with raised rates: ATTITUDE and
RAW_IMU at 50 Hz (MAVLink 2); SCALED_IMU2 and GLOBAL_POSITION_INT at 10 Hz;
VFR_HUD at 4 Hz; HEARTBEAT, SYS_STATUS and SYSTEM_TIME at 1 Hz from the
autopilot (system 1, component 1); a MAVLink 1 HEARTBEAT at 1 Hz from the
ground station (system 255, component 190). With ``--hour`` the same flight
is repeated for the given duration with the fuller stream set of a
telemetry log recorded for analysis (about 44 MB an hour), for
``benchmarks/bench_logs.py``.

Everything is deterministic (seeded noise, no wall clock), so the committed
``samples/flight.tlog`` is reproducible byte for byte::

    python samples/make_flight.py                 # writes samples/flight.tlog
    python samples/make_flight.py --hour --duration 3600 --out /tmp/hour.tlog
"""

import argparse
import os
import sys
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from auditor.core.frames import body_rates_from_euler_rates  # noqa: E402

G = 9.80665
FLIGHT_S = 120.0
DT_MODEL = 0.005  # s, the model's own step (200 Hz)
EPOCH_US = 1_700_000_000_000_000  # receive stamps: a fixed wall clock
BOOT_S = 31.0  # the autopilot booted this long before the log starts
DRAG = 0.25  # 1/s, rotor drag per unit velocity


def _step(t, a, b):
    """Smooth step from 0 (t <= a) to 1 (t >= b), C1 continuous."""
    x = np.clip((t - a) / (b - a), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _box(t, a, b, edge=1.0):
    return _step(t, a, a + edge) - _step(t, b - edge, b)


def flight_profile(t):
    """The flight's kinematics on the model time base.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time in s, 0 .. 120.

    Returns
    -------
    v_ned : ndarray, shape (n, 3)
        Velocity, m/s, NED.
    yaw : ndarray, shape (n,)
        Heading of the body, rad (unwrapped).
    """
    speed = (
        10 * _step(t, 15, 21) - 4 * _step(t, 25, 28) + 4 * _step(t, 30, 33)
        - 10 * _step(t, 64, 66.5) + 6 * _step(t, 96, 99) - 6 * _step(t, 110, 112)
    )  # fmt: skip
    turn_rate = 0.4 * _box(t, 36, 50) - 0.4 * _box(t, 50, 64)
    turn_rate = turn_rate + 0.7 * np.sin(2 * np.pi * (t - 97) / 13) * _box(t, 97, 110)
    heading = np.cumsum(turn_rate) * DT_MODEL
    jinks = _box(t, 68, 84, 2.0)
    v_n = speed * np.cos(heading) + 1.5 * np.sin(2 * np.pi * 0.7 * (t - 68)) * jinks
    v_e = speed * np.sin(heading) + 1.8 * np.sin(2 * np.pi * 0.5 * (t - 68)) * jinks
    climb = _box(t, 6, 12)
    descend = _box(t, 110, 118, 2.0)
    bob = 0.8 * np.sin(2 * np.pi * 0.4 * (t - 86)) * _box(t, 86, 96)
    v_d = -2.5 * climb + bob
    v_d = v_d - descend * np.sum(v_d) / np.sum(descend)  # land where it took off
    spin = np.cumsum(1.0 * _box(t, 86, 96, 2.0)) * DT_MODEL
    yaw = 0.3 + heading + spin
    return np.column_stack((v_n, v_e, v_d)), yaw


def flight_states(duration_s):
    """Attitude, rates and specific force of the flight, repeated to fill ``duration_s``.

    Returns
    -------
    t : ndarray, shape (n,)
        s from the start of the log.
    rpy : ndarray, shape (n, 3)
        rad, ZYX Euler, body w.r.t. NED (yaw wrapped to [-pi, pi)).
    omega_body : ndarray, shape (n, 3)
        rad/s, body frame.
    f_body : ndarray, shape (n, 3)
        Specific force, m/s^2, body frame.
    p_ned, v_ned : ndarray, shape (n, 3)
        Position (m, from the take-off point) and velocity (m/s), NED.
    """
    t1 = np.arange(0.0, FLIGHT_S, DT_MODEL)
    v1, yaw1 = flight_profile(t1)
    reps = int(np.ceil(duration_s / FLIGHT_S))
    t = np.arange(reps * t1.shape[0]) * DT_MODEL
    v = np.tile(v1, (reps, 1))
    yaw = np.concatenate([yaw1 + k * (yaw1[-1] - yaw1[0]) for k in range(reps)])
    t, rpy, omega, f_body, p, v = multirotor_states(t, v, yaw)
    keep = t <= duration_s
    return t[keep], rpy[keep], omega[keep], f_body[keep], p[keep], v[keep]


def multirotor_states(t, v, yaw):
    """Attitude, rates and specific force of a multirotor flying velocity ``v`` with heading ``yaw``.

    The thrust axis (body -z) points along the specific force minus the
    rotor drag ``-DRAG v``; the heading sets the rotation about it.

    Parameters
    ----------
    t : ndarray, shape (n,)
        s, uniform with step :data:`DT_MODEL`.
    v : ndarray, shape (n, 3)
        Velocity, m/s, NED.
    yaw : ndarray, shape (n,)
        Heading, rad (unwrapped).

    Returns
    -------
    t, rpy, omega_body, f_body, p_ned, v_ned
        As :func:`flight_states` returns them.
    """
    a = np.gradient(v, DT_MODEL, axis=0)
    p = np.cumsum(v, axis=0) * DT_MODEL
    f_ned = a - np.array([0.0, 0.0, G])
    thrust = f_ned + DRAG * v  # f = thrust + drag, drag = -k v
    b3 = -thrust / np.linalg.norm(thrust, axis=1, keepdims=True)
    c = np.column_stack((np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)))
    b2 = np.cross(b3, c)
    b2 /= np.linalg.norm(b2, axis=1, keepdims=True)
    b1 = np.cross(b2, b3)
    R = np.stack((b1, b2, b3), axis=2)  # body -> NED, columns are body axes
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    pitch = -np.arcsin(np.clip(R[:, 2, 0], -1, 1))
    yaw_u = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    rpy = np.column_stack((roll, pitch, yaw_u))
    omega = body_rates_from_euler_rates(rpy, np.gradient(rpy, DT_MODEL, axis=0))
    f_body = np.einsum("nji,nj->ni", R, f_ned)
    rpy[:, 2] = (rpy[:, 2] + np.pi) % (2 * np.pi) - np.pi
    return t, rpy, omega, f_body, p, v


def _at(t_model, x, t):
    """Sample model arrays at times t (linear interpolation, column-wise)."""
    return np.column_stack([np.interp(t, t_model, x[:, k]) for k in range(x.shape[1])])


def _boot_ms(ts):
    """Vehicle boot time in ms of receive-side times ``ts`` (s), as sent."""
    return np.round((ts + BOOT_S) * 1000).astype(np.int64)


class _Records:
    """The records being built: the two senders, the latency noise and the list, in emission order.

    One generator ``rng`` draws every random number (latencies and sensor
    noise) in the order the streams are emitted, so the file is reproducible
    byte for byte.
    """

    def __init__(self, mavlink, rng, t_end):
        self.mavlink, self.rng, self.t_end = mavlink, rng, t_end
        self.ap = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.out = []

    def emit(self, link, t_s, msg, v1=False):
        latency = 0.012 + 0.008 * self.rng.random()
        stamp = EPOCH_US + int(round((t_s + latency) * 1e6))
        self.out.append((stamp, bytes(msg.pack(link, force_mavlink1=v1))))

    def times(self, rate, phase=0.0):
        return np.arange(phase, self.t_end, 1.0 / rate)

    def imu(self, t, f_body, omega, rate, phase, noise_a=0.25, noise_g=0.01):
        """A sensor stream: noise and vibration added, quantised as sent (mg, mrad/s)."""
        ts = self.times(rate, phase)
        f = _at(t, f_body, ts) + self.rng.normal(0, noise_a, (ts.shape[0], 3))
        f[:, 2] += 0.3 * np.sin(2 * np.pi * 37.0 * ts)  # rotor vibration, aliased
        w = _at(t, omega, ts) + self.rng.normal(0, noise_g, (ts.shape[0], 3))
        acc_mg = np.clip(np.round(f / G * 1000), -32768, 32767).astype(int)
        gyr_mrad = np.clip(np.round(w * 1000), -32768, 32767).astype(int)
        return ts, acc_mg, gyr_mrad


def _attitude(rec, t, rpy, omega):
    """ATTITUDE, 50 Hz: the EKF's smooth estimate."""
    ta = rec.times(50)
    att = _at(t, np.column_stack((rpy[:, :2], np.unwrap(rpy[:, 2]), omega)), ta)
    att[:, 2] = (att[:, 2] + np.pi) % (2 * np.pi) - np.pi
    for ts, ms, a in zip(ta, _boot_ms(ta), att):
        rec.emit(rec.ap, ts, rec.mavlink.MAVLink_attitude_message(int(ms), *map(float, a)))


def _imus(rec, t, f_body, omega, hour):
    """RAW_IMU at 50 Hz, SCALED_IMU2 (10 Hz, 50 with ``hour``), SCALED_IMU3 (50 Hz, ``hour`` only)."""
    mavlink = rec.mavlink
    ts, acc, gyr = rec.imu(t, f_body, omega, 50, 0.004)
    for tt, a, g in zip(ts, acc, gyr):
        us = int(round((tt + BOOT_S) * 1e6))
        rec.emit(rec.ap, tt, mavlink.MAVLink_raw_imu_message(us, *map(int, a), *map(int, g), 210, -35, 402, 0, 4512))
    ts, acc, gyr = rec.imu(t, f_body, omega, 50 if hour else 10, 0.006)
    for tt, ms, a, g in zip(ts, _boot_ms(ts), acc, gyr):
        msg = mavlink.MAVLink_scaled_imu2_message(int(ms), *map(int, a), *map(int, g), 205, -31, 398, 4490)
        rec.emit(rec.ap, tt, msg)
    if hour:
        ts, acc, gyr = rec.imu(t, f_body, omega, 50, 0.008)
        for tt, ms, a, g in zip(ts, _boot_ms(ts), acc, gyr):
            msg = mavlink.MAVLink_scaled_imu3_message(int(ms), *map(int, a), *map(int, g), 0, 0, 0, 4470)
            rec.emit(rec.ap, tt, msg)


def _position(rec, t, rpy, p, v, hour):
    """GLOBAL_POSITION_INT at 10 Hz; with ``hour`` also the fuller 10 Hz set of an analysis log."""
    mavlink = rec.mavlink
    lat0, lon0, m_per_deg = 47.3977419, 8.5455938, 111_319.5
    tg = rec.times(10, 0.01)
    pg, vg = _at(t, p, tg), _at(t, v, tg)
    yg = _at(t, rpy[:, 2:3], tg)[:, 0]
    rg = _at(t, rpy, tg)
    for tt, ms, pp, vv, yy, rr in zip(tg, _boot_ms(tg), pg, vg, yg, rg):
        lat = int(round((lat0 + pp[0] / m_per_deg) * 1e7))
        lon = int(round((lon0 + pp[1] / (m_per_deg * np.cos(np.radians(lat0)))) * 1e7))
        hdg = int(round(np.degrees(yy) % 360 * 100)) % 36000
        rec.emit(rec.ap, tt, mavlink.MAVLink_global_position_int_message(
            int(ms), lat, lon, int(round((488.0 - pp[2]) * 1000)), int(round(-pp[2] * 1000)),
            *[int(round(x * 100)) for x in vv], hdg))  # fmt: skip
        if hour:
            rec.emit(rec.ap, tt, mavlink.MAVLink_local_position_ned_message(int(ms), *map(float, pp), *map(float, vv)))
            rec.emit(rec.ap, tt, mavlink.MAVLink_ahrs2_message(*map(float, rr), float(-pp[2]), lat, lon))
            rec.emit(rec.ap, tt, mavlink.MAVLink_servo_output_raw_message(
                int(ms) * 1000, 0, *[1500 + int(50 * np.sin(tt + k)) for k in range(8)]))  # fmt: skip
            rec.emit(rec.ap, tt, mavlink.MAVLink_rc_channels_message(
                int(ms), 16, *[1500 + int(30 * np.sin(0.3 * tt + k)) for k in range(18)], 255))  # fmt: skip
            rec.emit(rec.ap, tt, mavlink.MAVLink_scaled_pressure_message(int(ms), 955.2 + pp[2] * 0.12, 0.0, 3120))


def _hud(rec, t, rpy, p, v, hour):
    """VFR_HUD at 4 Hz; with ``hour`` also VIBRATION."""
    mavlink = rec.mavlink
    th = rec.times(4, 0.03)
    for tt, vv, yy, pp in zip(th, _at(t, v, th), _at(t, rpy[:, 2:3], th)[:, 0], _at(t, p, th)):
        gs = float(np.hypot(vv[0], vv[1]))
        hd = int(np.degrees(yy) % 360)
        rec.emit(rec.ap, tt, mavlink.MAVLink_vfr_hud_message(gs, gs, hd, 48, float(-pp[2]), float(-vv[2])))
        if hour:
            rec.emit(rec.ap, tt, mavlink.MAVLink_vibration_message(int((tt + BOOT_S) * 1e6), 2.1, 2.4, 3.0, 0, 0, 0))


def _housekeeping(rec):
    """1 Hz: HEARTBEAT, SYS_STATUS, SYSTEM_TIME from the vehicle, a MAVLink 1 HEARTBEAT from the ground station."""
    mavlink = rec.mavlink
    for k, tt in enumerate(rec.times(1, 0.05)):
        armed = 6 < tt % FLIGHT_S < 119
        base_mode = 0x59 | (0x80 if armed else 0)  # custom mode enabled, stabilise, armed flag
        rec.emit(rec.ap, tt, mavlink.MAVLink_heartbeat_message(2, 3, base_mode, 5, 4 if armed else 3, 3))  # quad, AP
        rec.emit(rec.ap, tt + 0.002, mavlink.MAVLink_sys_status_message(
            0x3FFFFF, 0x3FFFFF, 0x3FFFFF, 310, 16100 - k % 600, 1200, 88 - k // 40 % 80, 0, 0, 0, 0, 0, 0))  # fmt: skip
        rec.emit(rec.ap, tt + 0.004, mavlink.MAVLink_system_time_message(
            (EPOCH_US // 1000 + int(tt * 1000)) * 1000, int((tt + BOOT_S) * 1000)))  # fmt: skip
        rec.emit(rec.gcs, tt + 0.3, mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), v1=True)  # GCS, MAVLink 1


def build_records(duration_s=FLIGHT_S, hour=False, seed=3):
    """All records of the log as (receive stamp in us, frame bytes), in stamp order."""
    return records_of_states(*flight_states(duration_s), hour=hour, seed=seed)


def records_of_states(t, rpy, omega, f_body, p, v, hour=False, seed=3):
    """The log's records of any flight's states (as :func:`flight_states` returns them), in stamp order.

    Other flight shapes (``benchmarks/corpus.py``) use this to write their
    states with the same streams, rates, noise and quantisation.
    """
    rec = _Records(mavlink, np.random.default_rng(seed), t[-1])
    _attitude(rec, t, rpy, omega)
    _imus(rec, t, f_body, omega, hour)
    _position(rec, t, rpy, p, v, hour)
    _hud(rec, t, rpy, p, v, hour)
    _housekeeping(rec)
    rec.out.sort(key=lambda r: r[0])
    return rec.out


def write_tlog(path, records):
    """Write records as a tlog: 8-byte big-endian stamp, then the frame."""
    with open(path, "wb") as fh:
        for stamp, frame in records:
            fh.write(stamp.to_bytes(8, "big"))
            fh.write(frame)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("flight.tlog"))
    ap.add_argument("--duration", type=float, default=FLIGHT_S, help="s (the 120 s flight repeats)")
    ap.add_argument("--hour", action="store_true", help="the fuller stream set of the benchmark log")
    args = ap.parse_args(argv)
    records = build_records(args.duration, hour=args.hour)
    write_tlog(args.out, records)
    print(f"{args.out}: {len(records)} records, {os.path.getsize(args.out)} bytes")


if __name__ == "__main__":
    main()
