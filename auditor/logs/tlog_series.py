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

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from auditor.core.errors import LogFormatError
from auditor.logs.mavlink_dialect import dialect, ids_by_name, layouts, si_factor
from auditor.logs.sanity import Dropped, plausible_records
from auditor.logs.streams import Stream, pick, rpy_from_quaternions
from auditor.logs.timebase import UINT32_MS_PERIOD_S
from auditor.logs.tlog import Columns, ScanStats, TlogFrames, decode, decode_fields

ATTITUDE_MSGS = ("ATTITUDE", "ATTITUDE_QUATERNION")
IMU_MSGS = ("HIGHRES_IMU", "SCALED_IMU", "RAW_IMU", "SCALED_IMU2", "SCALED_IMU3")
CLOCK_FIELDS = ("time_boot_ms", "time_usec")
_RPY_RATES = ("rollspeed", "pitchspeed", "yawspeed")
_IMU = ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro")
#: What the flight reads of each message: the vehicle choice and the sources.
FIELDS: dict[str, tuple[str, ...]] = {
    "HEARTBEAT": ("type", "autopilot"),
    "ATTITUDE": ("time_boot_ms", "roll", "pitch", "yaw", *_RPY_RATES),
    "ATTITUDE_QUATERNION": ("time_boot_ms", "q1", "q2", "q3", "q4", *_RPY_RATES),
    "HIGHRES_IMU": ("time_usec", *_IMU),
    "SCALED_IMU": ("time_boot_ms", *_IMU),
    "RAW_IMU": ("time_usec", *_IMU),
    "SCALED_IMU2": ("time_boot_ms", *_IMU),
    "SCALED_IMU3": ("time_boot_ms", *_IMU),
}
#: The kind of value (:data:`auditor.logs.sanity.PLAUSIBLE`) of each field of :data:`FIELDS` that is screened.
KINDS = {**dict.fromkeys(("roll", "pitch", "yaw"), "angle"), **dict.fromkeys(("q1", "q2", "q3", "q4"), "quaternion"),
         **dict.fromkeys((*_RPY_RATES, "xgyro", "ygyro", "zgyro"), "rate"),
         **dict.fromkeys(("xacc", "yacc", "zacc"), "force")}  # fmt: skip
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


def _keys(sysid: ArrayLike, compid: ArrayLike) -> np.ndarray:
    return np.asarray(sysid).astype(np.int64) * 256 + np.asarray(compid)


def vehicles(frames: TlogFrames) -> list[Vehicle]:
    """Every (system, component) in the log, with its HEARTBEAT identity (its last one)."""
    return _vehicles(frames.stats().sources, decode(frames, "HEARTBEAT"))


def _vehicles(sources: dict, hb: dict) -> list[Vehicle]:
    """Vehicles from the frames per source key and the HEARTBEAT columns."""
    u = np.array(sorted(sources), dtype=np.int64)
    last = _per_key_last(u, _keys(hb["_sysid"], hb["_compid"]))
    out = []
    for k, i in zip(u.tolist(), last.tolist()):
        t: str | None = None
        a: str | None = None
        if i >= 0:
            t, a = _enum_name("MAV_TYPE", hb["type"][i]), _enum_name("MAV_AUTOPILOT", hb["autopilot"][i])
        out.append(Vehicle(k // 256, k % 256, sources[k], t, a))
    return out


def _columns(frames: TlogFrames, names: Iterable[str]) -> Columns:
    """The :data:`FIELDS` of the messages ``names``, from every source."""
    return {n: decode_fields(frames, n, FIELDS[n]) for n in names}


def choose_vehicle(frames: TlogFrames, system: int | None = None, component: int | None = None) -> tuple[int, int, str]:
    """The (system, component) to read, and why it was chosen (:func:`choose_source` of the frames)."""
    return choose_source(frames.stats(), _columns(frames, ("HEARTBEAT", *ATTITUDE_MSGS)), system, component)


def choose_source(
    stats: ScanStats, cols: Columns, system: int | None = None, component: int | None = None
) -> tuple[int, int, str]:
    """The (system, component) to read, and why it was chosen.

    The autopilot is the pair whose HEARTBEAT names a real autopilot
    (not MAV_AUTOPILOT_INVALID) and a vehicle type (not a ground station,
    gimbal, camera, ...), with the most frames; without such a HEARTBEAT,
    the pair with the most attitude frames. ``system`` / ``component``
    restrict the choice.

    Parameters
    ----------
    stats : ScanStats
        The frames per source.
    cols : Columns
        HEARTBEAT and the :data:`ATTITUDE_MSGS`, with the fields of :data:`FIELDS`.

    Raises
    ------
    LogFormatError
        When no pair matches the given system / component.
    """
    hb = cols["HEARTBEAT"]
    vs = _vehicles(stats.sources, hb)
    if system is not None:
        vs = [v for v in vs if v.system == system]
    if component is not None:
        vs = [v for v in vs if v.component == component]
    if not vs:
        asked = " ".join(f"{k} {v}" for k, v in (("system", system), ("component", component)) if v is not None)
        have = ", ".join(f"{k // 256}/{k % 256}" for k in sorted(stats.sources))
        raise LogFormatError(f"{stats.name}: no frames from {asked}; the log's sources (system/component): {have}")
    real = (hb["autopilot"] != MAV_AUTOPILOT_INVALID) & ~np.isin(hb["type"], list(NOT_VEHICLES))
    ap_keys = set(np.unique(_keys(hb["_sysid"], hb["_compid"])[real]).tolist())
    ap = [v for v in vs if v.system * 256 + v.component in ap_keys]
    if ap:
        v = max(ap, key=lambda v: v.frames)
        why = f"HEARTBEAT autopilot {v.autopilot}, type {v.mav_type}"
    else:
        keys = np.concatenate([_keys(cols[n]["_sysid"], cols[n]["_compid"]) for n in ATTITUDE_MSGS])
        ku, kc = np.unique(keys, return_counts=True)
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


def _clocks(cols: dict, name: str) -> tuple[np.ndarray, str, np.ndarray]:
    """A message's vehicle clock (s), its field name and its receive clock (s)."""
    t, field = _clock(cols, name)
    return t, field, cols["_stamp_us"].astype(np.float64) * 1e-6


def _vec(cols: dict, name: str, fields: Sequence[str], dimensionless: bool = False) -> np.ndarray:
    """The fields as columns (n, k) in SI; ``dimensionless`` fields (a quaternion's, whose unit the
    dialect leaves empty) are taken as they are."""
    lay = layouts()[ids_by_name()[name]]
    out = np.empty((cols[fields[0]].shape[0], len(fields)))
    for j, f in enumerate(fields):  # column by column: no temporaries the size of the result
        k = 1.0 if dimensionless else si_factor(lay.units.get(f, ""), f"{name}.{f}")
        np.multiply(cols[f], k, out=out[:, j], dtype=np.float64)
    return out


def _stream(
    cols: dict, name: str, fields: Sequence[str], what: str, clocks: tuple[np.ndarray, str, np.ndarray] | None = None
) -> Stream:
    t, clock_field, receive = _clocks(cols, name) if clocks is None else clocks
    return Stream(
        t_s=t,
        values=_vec(cols, name, fields, dimensionless=what.startswith("quaternion")),
        source=f"{name}.{','.join(fields)} ({what})",
        receive_s=receive,
        clock_field=f"{name}.{clock_field}",
        clock_wrap_s=UINT32_MS_PERIOD_S if clock_field == "time_boot_ms" else None,  # uint32 ms; time_usec is uint64
    )


def tlog_streams(frames: TlogFrames, system: int, component: int) -> dict:
    """The attitude, rate and specific-force streams of one vehicle (:func:`source_streams` of the frames)."""
    return source_streams(_columns(frames, ATTITUDE_MSGS + IMU_MSGS), frames.name, system, component)


def _of_source(c: dict, system: int, component: int) -> dict:
    """The columns ``c`` of one source (the same arrays when it is the only one)."""
    sel = (c["_sysid"] == system) & (c["_compid"] == component)
    return c if sel.all() else {k: v[sel] for k, v in c.items()}


def _absent(c: dict, name: str) -> bool:
    """An accelerometer that reads (nearly) zero throughout is an absent sensor."""
    lay = layouts()[ids_by_name()[name]]
    sq = np.zeros(c["xacc"].shape[0])
    for f in ("xacc", "yacc", "zacc"):
        a = c[f] * np.float64(si_factor(lay.units.get(f, ""), f"{name}.{f}"))
        sq += a * a
    return bool(np.mean(sq < 1.0) > 0.9)


def _sound(c: dict, name: str, screened: dict) -> dict:
    """The columns ``c`` of message ``name`` without the messages holding a value no sensor can produce.

    Every field the flight reads is screened (:func:`auditor.logs.sanity.plausible_records`),
    and a message is dropped whole, for every quantity it carries; ``screened[name]`` receives the count.
    """
    lay, n = layouts()[ids_by_name()[name]], c["_stamp_us"].shape[0]
    blocks: dict[tuple[str, str], list] = {}  # (kind, unit) -> fields
    for f in FIELDS[name]:
        if f in KINDS:
            blocks.setdefault((KINDS[f], lay.units.get(f, "")), []).append(f)
    good = plausible_records(
        [([c[f] for f in fs], k, 1.0 if k == "quaternion" else si_factor(u, f"{name}.{fs[0]}"))
         for (k, u), fs in blocks.items()],
        n,
    )  # fmt: skip
    screened[name] = Dropped(name, n - int(np.count_nonzero(good)), n, "message")
    return c if good.all() else {k: v[good] for k, v in c.items()}


def source_streams(cols: Columns, name: str, system: int, component: int, dropped: dict | None = None) -> dict:
    """The attitude, rate and specific-force streams of one vehicle.

    Each quantity's sources are chosen by their sample counts (:func:`pick`)
    before any is converted, so only the chosen ones are built.

    Parameters
    ----------
    cols : Columns
        The :data:`ATTITUDE_MSGS` and :data:`IMU_MSGS` of every source, with
        the fields of :data:`FIELDS`. Their entries are removed as they are
        read, so each message's columns are freed once its streams are built
        (pass a copy of the dict to keep them).
    name : str
        The file's name, for messages.
    dropped : dict, optional
        Receives ``{quantity: auditor.logs.sanity.Dropped}``: the messages of
        each chosen source dropped as physically implausible (:func:`_sound`).

    Returns
    -------
    streams : dict
        ``"attitude"``, ``"rates"``, ``"specific_force"`` -> Stream. Streams
        built from one message share its clock arrays.

    Raises
    ------
    LogFormatError
        When the vehicle sent no attitude, or neither rates nor an IMU.
    """
    att, rates, force = [], [], []
    mine = {}
    screened: dict[str, Dropped] = {}
    for msg in ATTITUDE_MSGS:
        c = mine[msg] = _sound(_of_source(cols.pop(msg), system, component), msg, screened)
        n = c["_stamp_us"].shape[0]
        if n:
            att.append((msg, n))
            rates.append(((msg, "rates"), n))
    for msg in IMU_MSGS:
        c = mine[msg] = _sound(_of_source(cols.pop(msg), system, component), msg, screened)
        n = c["_stamp_us"].shape[0]
        if n < 2 or _absent(c, msg):
            continue
        force.append((msg, n))
        rates.append(((msg, "gyro"), n))
    where = f"{name}: system {system} component {component}"
    if not att:
        raise LogFormatError(f"{where} sent no attitude (ATTITUDE or ATTITUDE_QUATERNION)")
    if not rates:
        raise LogFormatError(f"{where} sent no body rates (ATTITUDE or an IMU gyro)")
    if not force:
        raise LogFormatError(f"{where} sent no accelerometer (HIGHRES_IMU, SCALED_IMU*, RAW_IMU)")
    chosen = {"attitude": (pick(att), None), "rates": pick(rates), "specific_force": (pick(force), None)}
    ({} if dropped is None else dropped).update({q: screened[msg] for q, (msg, _) in chosen.items()})
    for msg in [m for m in mine if m not in {c[0] for c in chosen.values()}]:
        del mine[msg]  # the sources not chosen, freed before the chosen ones are converted
    build: dict[str, Callable[..., Stream]] = {"attitude": _attitude, "rates": _rates, "specific_force": _force}
    clocks: dict[str, tuple] = {}
    out = {}
    for q, (msg, kind) in chosen.items():
        if msg not in clocks:
            clocks[msg] = _clocks(mine[msg], msg)
        out[q] = build[q](mine, msg, clocks[msg]) if kind is None else build[q](mine, msg, clocks[msg], kind)
        if all(m != msg for q2, (m, _) in chosen.items() if q2 not in out):
            del mine[msg]  # every stream of this message is built
    return out


def _attitude(mine: dict, msg: str, clocks: tuple[np.ndarray, str, np.ndarray] | None = None) -> Stream:
    if msg == "ATTITUDE":
        return _stream(mine[msg], msg, ("roll", "pitch", "yaw"), "rad", clocks)
    s = _stream(mine[msg], msg, ("q1", "q2", "q3", "q4"), "quaternion w,x,y,z", clocks)
    return Stream(s.t_s, rpy_from_quaternions(s.values), s.source, s.receive_s, s.clock_field, s.clock_wrap_s)


def _rates(
    mine: dict, msg: str, clocks: tuple[np.ndarray, str, np.ndarray] | None = None, kind: str = "rates"
) -> Stream:
    if kind == "rates":
        return _stream(mine[msg], msg, _RPY_RATES, "rad/s", clocks)
    unit = layouts()[ids_by_name()[msg]].units["xgyro"]
    return _stream(mine[msg], msg, ("xgyro", "ygyro", "zgyro"), "gyro, " + unit, clocks)


def _force(mine: dict, msg: str, clocks: tuple[np.ndarray, str, np.ndarray] | None = None) -> Stream:
    unit = layouts()[ids_by_name()[msg]].units["xacc"]
    return _stream(mine[msg], msg, ("xacc", "yacc", "zacc"), "accelerometer, " + unit, clocks)
