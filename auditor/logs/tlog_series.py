"""Choose the autopilot and the sources of a tlog, in SI units.

Sources, in order of preference (a later one is taken only when it has
more than 1.2 times the samples of the earlier one):

- attitude: ATTITUDE (roll, pitch, yaw), ATTITUDE_QUATERNION (q1..q4);
- body rates: ATTITUDE / ATTITUDE_QUATERNION (rollspeed, pitchspeed,
  yawspeed), then the gyro of the IMU streams below;
- specific force: HIGHRES_IMU, SCALED_IMU, RAW_IMU, SCALED_IMU2,
  SCALED_IMU3 (xacc, yacc, zacc). A stream whose accelerometer reads
  (nearly) zero throughout is an absent sensor and is not used.

Units come from pymavlink's ``fieldunits_by_name`` (mG, mrad/s, rad/s, ms,
us, ...) through :func:`auditor.logs.mavlink_dialect.si_factor`.
"""

from dataclasses import dataclass

import numpy as np

from auditor.core.errors import LogFormatError
from auditor.logs.mavlink_dialect import dialect, ids_by_name, layouts, si_factor
from auditor.logs.streams import Stream, pick, rpy_from_quaternions
from auditor.logs.tlog import TlogFrames, decode

ATTITUDE_MSGS = ("ATTITUDE", "ATTITUDE_QUATERNION")
IMU_MSGS = ("HIGHRES_IMU", "SCALED_IMU", "RAW_IMU", "SCALED_IMU2", "SCALED_IMU3")
CLOCK_FIELDS = ("time_boot_ms", "time_usec")
MAV_AUTOPILOT_INVALID = 8
NOT_VEHICLES = {6, 18, 26, 27, 30, 31}  # GCS, onboard controller, gimbal, ADSB, camera, charging station


@dataclass(frozen=True)
class Vehicle:
    """One (system, component) pair seen in a log.

    Attributes
    ----------
    system, component : int
    frames : int
        Frames it sent.
    mav_type, autopilot : str or None
        From its HEARTBEAT (enum names without the prefix), None without one.
    """

    system: int
    component: int
    frames: int
    mav_type: str | None
    autopilot: str | None


def _enum_name(enum: str, value: int) -> str:
    entries = dialect().enums.get(enum, {})
    e = entries.get(int(value))
    return e.name.replace(enum + "_", "") if e is not None else str(int(value))


def _per_key_last(keys: np.ndarray, of: np.ndarray) -> np.ndarray:
    """Index into ``of`` of the last entry equal to each of ``keys`` (-1 where none)."""
    if of.shape[0] == 0:
        return np.full(keys.shape, -1)
    u, first_rev = np.unique(of[::-1], return_index=True)
    pos = np.minimum(np.searchsorted(u, keys), u.shape[0] - 1)
    return np.where(u[pos] == keys, of.shape[0] - 1 - first_rev[pos], -1)


def _keys(sysid, compid) -> np.ndarray:
    return np.asarray(sysid).astype(np.int64) * 256 + np.asarray(compid)


def vehicles(frames: TlogFrames) -> list[Vehicle]:
    """Every (system, component) in the log, with its HEARTBEAT identity (its last one)."""
    u, counts = np.unique(_keys(frames.sysid, frames.compid), return_counts=True)
    hb = decode(frames, "HEARTBEAT")
    last = _per_key_last(u, _keys(hb["_sysid"], hb["_compid"]))
    out = []
    for k, c, i in zip(u.tolist(), counts.tolist(), last.tolist()):
        t: str | None = None
        a: str | None = None
        if i >= 0:
            t, a = _enum_name("MAV_TYPE", hb["type"][i]), _enum_name("MAV_AUTOPILOT", hb["autopilot"][i])
        out.append(Vehicle(k // 256, k % 256, c, t, a))
    return out


def choose_vehicle(frames: TlogFrames, system=None, component=None) -> tuple[int, int, str]:
    """The (system, component) to read, and why it was chosen.

    The autopilot is the pair whose HEARTBEAT names a real autopilot
    (not MAV_AUTOPILOT_INVALID) and a vehicle type (not a ground station,
    gimbal, camera, ...), with the most frames; without such a HEARTBEAT,
    the pair with the most attitude frames. ``system`` / ``component``
    restrict the choice.

    Raises
    ------
    LogFormatError
        When no pair matches the given system / component.
    """
    hb = decode(frames, "HEARTBEAT")
    att_ids = [ids_by_name()[n] for n in ATTITUDE_MSGS]
    vs = vehicles(frames)
    if system is not None:
        vs = [v for v in vs if v.system == system]
    if component is not None:
        vs = [v for v in vs if v.component == component]
    if not vs:
        raise LogFormatError(f"{frames.name}: no frames from system {system} component {component}")
    real = (hb["autopilot"] != MAV_AUTOPILOT_INVALID) & ~np.isin(hb["type"], list(NOT_VEHICLES))
    ap_keys = set(np.unique(_keys(hb["_sysid"], hb["_compid"])[real]).tolist())
    ap = [v for v in vs if v.system * 256 + v.component in ap_keys]
    if ap:
        v = max(ap, key=lambda v: v.frames)
        why = f"HEARTBEAT autopilot {v.autopilot}, type {v.mav_type}"
    else:
        sel = np.isin(frames.msgid, att_ids)
        ku, kc = np.unique(_keys(frames.sysid[sel], frames.compid[sel]), return_counts=True)
        n_att = dict(zip(ku.tolist(), kc.tolist()))
        v = max(vs, key=lambda v: (n_att.get(v.system * 256 + v.component, 0), v.frames))
        why = "no autopilot HEARTBEAT; the source with the most attitude frames"
    return v.system, v.component, why


def _clock(cols: dict, name: str) -> tuple[np.ndarray, str]:
    lay = layouts()[ids_by_name()[name]]
    for f in CLOCK_FIELDS:
        if f in cols:
            return cols[f].astype(np.float64) * si_factor(lay.units[f], f"{name}.{f}"), f
    raise LogFormatError(f"{name} has no vehicle clock field")  # pragma: no cover


def _vec(cols: dict, name: str, fields) -> np.ndarray:
    lay = layouts()[ids_by_name()[name]]
    return np.column_stack(
        [cols[f].astype(np.float64) * si_factor(lay.units.get(f, ""), f"{name}.{f}") for f in fields]
    )


def _stream(cols, name, fields, what):
    t, clock_field = _clock(cols, name)
    return Stream(
        t_s=t,
        values=_vec(cols, name, fields),
        source=f"{name}.{','.join(fields)} ({what})",
        receive_s=cols["_stamp_us"].astype(np.float64) * 1e-6,
        clock_field=f"{name}.{clock_field}",
    )


def tlog_streams(frames: TlogFrames, system: int, component: int) -> dict:
    """The attitude, rate and specific-force streams of one vehicle.

    Returns
    -------
    streams : dict
        ``"attitude"``, ``"rates"``, ``"specific_force"`` -> Stream.

    Raises
    ------
    LogFormatError
        When the vehicle sent no attitude, or neither rates nor an IMU.
    """
    sel = (frames.sysid == system) & (frames.compid == component)
    cols = {n: decode(frames, n, sel) for n in ATTITUDE_MSGS + IMU_MSGS}
    att, rates, force = [], [], []
    c = cols["ATTITUDE"]
    if c["_index"].shape[0]:
        att.append((_stream(c, "ATTITUDE", ("roll", "pitch", "yaw"), "rad"), c["_index"].shape[0]))
        rates.append((_stream(c, "ATTITUDE", ("rollspeed", "pitchspeed", "yawspeed"), "rad/s"), c["_index"].shape[0]))
    c = cols["ATTITUDE_QUATERNION"]
    if c["_index"].shape[0]:
        s = _stream(c, "ATTITUDE_QUATERNION", ("q1", "q2", "q3", "q4"), "quaternion w,x,y,z")
        s = Stream(s.t_s, rpy_from_quaternions(s.values), s.source, s.receive_s, s.clock_field)
        att.append((s, c["_index"].shape[0]))
        rates.append(
            (_stream(c, "ATTITUDE_QUATERNION", ("rollspeed", "pitchspeed", "yawspeed"), "rad/s"), c["_index"].shape[0])
        )
    for name in IMU_MSGS:
        c = cols[name]
        n = c["_index"].shape[0]
        if n < 2:
            continue
        acc = _stream(
            c, name, ("xacc", "yacc", "zacc"), "accelerometer, " + layouts()[ids_by_name()[name]].units["xacc"]
        )
        if np.mean(np.linalg.norm(acc.values, axis=1) < 1.0) > 0.9:
            continue  # an absent sensor reports zeros
        force.append((acc, n))
        gyr = _stream(c, name, ("xgyro", "ygyro", "zgyro"), "gyro, " + layouts()[ids_by_name()[name]].units["xgyro"])
        rates.append((gyr, n))
    where = f"{frames.name}: system {system} component {component}"
    if not att:
        raise LogFormatError(f"{where} sent no attitude (ATTITUDE or ATTITUDE_QUATERNION)")
    if not rates:
        raise LogFormatError(f"{where} sent no body rates (ATTITUDE or an IMU gyro)")
    if not force:
        raise LogFormatError(f"{where} sent no accelerometer (HIGHRES_IMU, SCALED_IMU*, RAW_IMU)")
    return {"attitude": pick(att), "rates": pick(rates), "specific_force": pick(force)}
