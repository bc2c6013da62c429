"""The Rerun recording of an audit (``auditor check LOG --rrd out.rrd``).

This is the one module that sends data with ``rerun`` (the blueprint, a
pure function, is :mod:`reports.blueprint`). Everything in the recording
is a number the :class:`~auditor.audit.result.AuditResult` holds; the only
things computed here are presentation: degrees for angles, the colour of a
leg from its utilisation, and the thinning of the 3D view.

Every signal goes in one ``send_columns`` call on the ``flight_time``
timeline (a duration, s from the log start); nothing is logged sample by
sample. Entity paths are ``/stage/signal``:

==================================  ===========================================
``/flight/rpy_deg``                 flight attitude, ZYX Euler of body in NED, deg
``/flight/omega_body_deg_s``        body rates p, q, r, deg/s
``/flight/f_body``                  specific force, body frame, m/s^2
``/cueing/p_base``                  platform position in B, m
``/cueing/rpy_platform_deg``        platform attitude in B, deg
``/cueing/events``                  text log, one entry per cue clipping interval
``/flight/gaps``                    text log, one entry per gap in the log (not audited), if any
``/platform/leg_length``            (n, 6) m; ``/limits``: usable min and max
``/platform/leg_speed``             (n, 6) m/s; ``/limits``: -max and +max speed
``/platform/leg_force``             (n, 6) N; ``/limits``: -max and +max force
``/platform/<q>/violations/leg<i>`` markers at the samples where leg i exceeds it
``/verdict/utilisation``            per limit, of the worst leg (1 = at the limit); ``/limit``
``/verdict/violations``             text log, one entry per violation interval
``/fidelity/<channel>/vehicle``     perceived vehicle motion (deg/s on the rates, m/s^2 on fx, fy, fz)
``/fidelity/<channel>/platform``    perceived platform motion, same units
``/fidelity/<channel>/threshold``   the threshold band's lower and upper edges
``/world``                          3D: ``base``, ``plate`` and ``legs``, in B
==================================  ===========================================

The verdict, the platform and the log's name are recording properties
(``/__properties/audit``); so is ``gaps``, their count, when the log has
gaps, and the fidelity's ``total_thr``, ``cues_felt_pct`` and worst channel
when the result has one. ``/fidelity`` is there when the result holds its
perceived signals (an audit that keeps its series); the threshold band is
centred on what the model perceives at rest (0; on fz the otolith gain
times -9.80665 m/s^2). No samples lie in a gap: the viewer draws each series' line straight
across one, and the ``/flight/gaps`` entry at its start says it is not
audited.
"""

import contextlib
import functools
import importlib.abc
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

os.environ.setdefault("RUST_LOG", "off")  # rerun's own log lines would break "one line on stderr"

import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
import rerun as rr  # noqa: E402

from auditor.audit.result import LIMIT_UNITS, AuditFidelity, AuditResult, Record, Verdict  # noqa: E402
from auditor.core import frames, indexsets  # noqa: E402
from auditor.core.errors import ShapeError  # noqa: E402
from auditor.outputs import Output, OutputSet  # noqa: E402
from reports import blueprint as bp  # noqa: E402
from reports import fidelity as fid  # noqa: E402

#: Rate of the 3D view, Hz. The scalar series keep the full rate (50 Hz).
#: One 3D frame costs about as much as one sample of all scalar series, so
#: 50 Hz would add ~40 MiB per hour of flight (~1 MiB per hour per Hz);
#: at 10 Hz the pose shown is at most 0.1 s old while the washout's output
#: has little content above 2 Hz. Every violation's peak sample is added to
#: the displayed ones, so the 3D view at a peak is exact.
DISPLAY_RATE_HZ = 10.0

#: Text-log level of a violation by its utilisation (peak / limit): up to
#: the first bound WARN, up to the second ERROR, beyond it CRITICAL.
SEVERITY = ((1.25, "WARN"), (2.0, "ERROR"), (np.inf, "CRITICAL"))

#: Leg colours in the plots (matplotlib's tab10, as the HTML report).
LEG_COLOURS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))

#: Utilisation -> leg colour in the 3D view: green at rest, amber at the
#: limit, and a leg over its limit solid red and thicker.
_UTIL_STOPS = np.array([0.0, 0.7, 1.0])
_UTIL_RGB = np.array([[60, 170, 80], [240, 200, 40], [255, 140, 0]], dtype=float)
OVER_LIMIT_RGB = (230, 0, 30)
LEG_RADIUS = 0.005  # m
OVER_LIMIT_RADIUS = 0.010  # m
#: Limit lines in the plots: light grey, readable on the dark theme.
LIMIT_RGB = (220, 220, 220)

#: The perceived vehicle and platform (as the HTML plot's blue and orange) and the threshold band's edges.
VEHICLE_RGB = (31, 119, 180)
PLATFORM_RGB = (255, 127, 14)
THRESHOLD_RGB = (150, 150, 150)


def _leg_series(result: AuditResult, limit: str) -> np.ndarray:
    """The per-leg quantity a limit of the leg plots holds: leg length, speed or force, (n, 6)."""
    s = result.series
    arr = {"stroke": s.leg_length, "speed": s.leg_speed, "force": s.leg_force}[limit]
    if arr is None:
        raise ValueError(f"the result holds no series for the {limit} plot (audited with series=False)")
    return np.asarray(arr, dtype=float)


def _kept(a: np.ndarray | None, name: str) -> np.ndarray:
    if a is None:
        raise ValueError(f"the result holds no {name} series (audited with series=False)")
    return np.asarray(a)


def severity(utilisation: float) -> str:
    """Text-log level of a violation with this peak utilisation."""
    for bound, level in SEVERITY:
        if utilisation <= bound:
            return level
    return SEVERITY[-1][1]


def display_indices(t_s, rate_hz: float, keep=()) -> np.ndarray:
    """Samples shown in the 3D view: one per 1/rate_hz s, plus ``keep``.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Sample times, s, increasing.
    rate_hz : float
        Display rate, Hz; at or above the data rate every sample is kept.
    keep : iterable of float
        Times (s) whose nearest sample is always shown (violation peaks).

    Returns
    -------
    idx : ndarray of int, shape (m,)
        Sorted, unique sample indices.
    """
    t = np.asarray(t_s, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=int)
    bins = np.floor((t - t[0]) * rate_hz + 1e-9).astype(np.int64)
    first = np.flatnonzero(np.r_[True, np.diff(bins) > 0])
    extra = np.searchsorted(t, np.asarray(list(keep), dtype=float)).clip(0, t.size - 1)
    return indexsets.unique(np.r_[first, extra, t.size - 1])


def leg_colours(utilisation) -> np.ndarray:
    """RGB colour of each leg from its utilisation.

    Parameters
    ----------
    utilisation : ndarray, shape (m, 6)
        Largest utilisation of any per-leg limit (NaN: unknown).

    Returns
    -------
    rgb : ndarray of uint8, shape (m, 6, 3)
    """
    u = np.asarray(utilisation, dtype=float)
    rgb = np.stack([np.interp(np.nan_to_num(u, nan=0.0), _UTIL_STOPS, _UTIL_RGB[:, c]) for c in range(3)], -1)
    rgb[u > 1.0] = OVER_LIMIT_RGB
    rgb[np.isnan(u)] = (128, 128, 128)
    return rgb.round().astype(np.uint8)


def leg_utilisation(result, idx=None) -> np.ndarray:
    """Largest utilisation of every per-leg limit, shape (n, 6), or (m, 6) at samples ``idx``.

    The per-leg utilisation series of the result (stroke, speed, force, the
    joint angles when checked), their maximum per sample and leg.
    """
    per_leg = [v if idx is None else np.asarray(v)[idx] for v in result.series.utilisation.values() if v.ndim == 2]
    return np.max(np.stack(per_leg), axis=0)


class _NoPandas(importlib.abc.MetaPathFinder):
    """A finder that says pandas is not installed (:func:`pandas_unseen`)."""

    def find_spec(self, name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r} (auditor: not needed by this recording)", name=name)
        return None


@contextlib.contextmanager
def pandas_unseen() -> Iterator[None]:
    """pyarrow converts as on a machine without pandas, which it does not import then.

    pyarrow imports pandas (an optional dependency of it, and not one of rerun's) on its first
    conversion of a Python list, to ask whether the list is a pandas object: 0.5 s, a third of the
    sample's ``check --rrd`` on top of its audit. Inside this block an import of pandas fails as it
    does where pandas is not installed, so pyarrow takes its pandas-free path, which gives the same
    arrays (the tests compare the recordings). pyarrow remembers the failed import for the rest of
    the process, so this is for a process with no later use of pandas through pyarrow: the command
    line's ``check``, which ends once its files are written (:data:`auditor.startup.WHOLE_PROCESS`).
    Where pandas is imported already, nothing changes.
    """
    if "pandas" in sys.modules:
        yield
        return
    finder = _NoPandas()
    sys.meta_path.insert(0, finder)
    try:
        yield
    finally:
        sys.meta_path.remove(finder)


def write_recording(
    result,
    path,
    *,
    display_rate_hz: float = DISPLAY_RATE_HZ,
    recording_id: str | None = None,
    activate: bool = False,
    without_pandas: bool = False,
) -> Path:
    """Write the audit as a Rerun recording with its default blueprint.

    Parameters
    ----------
    result : AuditResult
        The audit (its ``series``, ``limits``, ``violations``, ``events``
        and ``info``); nothing is recomputed.
    path : str, path-like or auditor.outputs.Output
        The ``.rrd`` file to write (overwritten). Its folder must exist.
        Rerun writes it under a temporary name in that folder, renamed when
        it is complete: a failure (a full disk) leaves no partial file.
    display_rate_hz : float, optional
        Rate of the 3D view, Hz (:data:`DISPLAY_RATE_HZ`).
    recording_id : str, optional
        Rerun recording id; default a fresh one.
    activate : bool, optional
        Make the blueprint the active one as well as the default. The native
        viewer shows the default blueprint when it has no active one (and
        keeps a layout the user chose); rerun 0.41's web viewer shows a
        default blueprint only once it is made active (rerun issue 8741), so
        the service's recordings, opened in the web viewer, set this.
    without_pandas : bool, optional
        Convert without letting pyarrow import pandas (:func:`pandas_unseen`; only for a process
        that has no later use of pandas through pyarrow).

    Returns
    -------
    path : Path

    Notes
    -----
    One ``send_columns`` call per signal on the ``flight_time`` timeline;
    static styling (series names, colours, limits' look) is logged once.
    """
    unseen = pandas_unseen() if without_pandas else contextlib.nullcontext()
    if isinstance(path, Output):  # part of the caller's set: its temporary name, its commit
        with path.writing() as tmp, unseen:
            _save(result, tmp, display_rate_hz, recording_id, activate)
        return path.target
    with OutputSet() as out:  # a temporary name, renamed when rerun has written all
        o = out.add(path, None)
        with o.writing() as tmp, unseen:
            _save(result, tmp, display_rate_hz, recording_id, activate)
        out.commit()
    return o.target


def _save(result, path: Path, display_rate_hz, recording_id, activate: bool = False) -> None:
    """Encode the recording with rerun and write its bytes to ``path``.

    Rerun encodes into memory (a binary stream) and this function writes
    the file, so a full disk or an unwritable place is an ``OSError``
    naming ``path``: rerun's own file writer, on a full disk, logs the
    error on stderr and can block the process on exit.
    """
    rec = rr.RecordingStream("auditor", recording_id=recording_id, send_properties=True)
    stream = rr.binary_stream(rec)
    try:
        rec.send_blueprint(bp.build_blueprint(result), make_active=activate, make_default=True)
        with open(path, "wb") as f:
            _send_all(rec, result, display_rate_hz)
            data = stream.read(flush=True)
            if data:
                f.write(data)
    finally:
        rec.disconnect()


def _send_all(rec, result, display_rate_hz):
    t = np.asarray(result.t_s, dtype=float)
    time = [rr.TimeColumn(bp.TIMELINE, duration=t)]
    # Limits are constant: a line from the first to the last sample is two rows.
    ends = np.unique(t[[0, -1]]) if t.size else t
    span = [rr.TimeColumn(bp.TIMELINE, duration=ends)]
    const = np.ones(ends.size)
    s = result.series
    info = result.info
    log_name = (info.log.name if info.log is not None else None) or ""
    t_focus, _, _ = bp.focus(result)
    shown = display_indices(t, display_rate_hz, keep=[v.t_peak for v in result.violations])
    fidelity = result.fidelity

    verdict = Verdict(result.verdict).value
    gaps: dict[str, Any] = {"gaps": len(result.gaps)} if result.gaps else {}
    rec.send_recording_name(f"{log_name}: {verdict.upper()}" if log_name else verdict.upper())
    rec.send_property(
        "audit",
        rr.AnyValues(
            verdict=verdict,
            platform=_platform(result).name or "",
            log=log_name,
            model=result.model,
            scale=float(result.scale),
            samples=int(result.samples),
            duration_s=float(result.duration_s),
            violations=len(result.violations),
            suggested_scale=float("nan")
            if result.suggested_scale.overall is None
            else float(result.suggested_scale.overall),
            focus_t_s=float(t_focus),
            display_rate_hz=float(display_rate_hz),
            auditor_version=info.auditor_version or "",
            **gaps,
            **_fidelity_properties(fidelity),
        ),
    )

    # Flight input and cue output, full rate. Angles in deg for reading.
    def vector(entity, values, names, scale=1.0):
        rec.log(entity, rr.SeriesLines(names=names), static=True)
        rec.send_columns(entity, indexes=time, columns=rr.Scalars.columns(scalars=np.asarray(values) * scale))

    deg = 180.0 / np.pi
    vector(bp.FLIGHT[0], _kept(s.rpy, "rpy"), ["roll", "pitch", "yaw"], deg)
    vector(bp.FLIGHT[1], _kept(s.omega_body, "omega_body"), ["p", "q", "r"], deg)
    vector(bp.FLIGHT[2], _kept(s.f_body, "f_body"), ["f_x", "f_y", "f_z"])
    vector(bp.CUE[0], _kept(s.rpy_platform, "rpy_platform"), ["roll", "pitch", "yaw"], deg)
    vector(bp.CUE[1], _kept(s.p_base, "p_base"), ["x", "y", "z"])

    # Per leg: the quantity, its limits (Limit.bounds) as two-point lines, violation markers.
    legs = [f"leg {i + 1}" for i in range(6)]
    for limit, (entity, _) in bp.LEG_PLOTS.items():
        values = _leg_series(result, limit)
        rec.log(entity, rr.SeriesLines(names=legs, colors=LEG_COLOURS), static=True)
        rec.send_columns(entity, indexes=time, columns=rr.Scalars.columns(scalars=values))
        lo, hi = result.limits[limit].spec.bounds
        rec.log(
            f"{entity}/limits",
            rr.SeriesLines(names=["limit min", "limit max"], colors=[LIMIT_RGB] * 2, widths=[2.0, 2.0]),
            static=True,
        )
        rec.send_columns(
            f"{entity}/limits", indexes=span, columns=rr.Scalars.columns(scalars=const[:, None] * [lo, hi])
        )
        for leg, k in violation_markers(result, limit, shown).items():
            marker = f"{entity}/violations/leg{leg}"
            rec.log(
                marker,
                rr.SeriesPoints(
                    names=[f"leg {leg} over its {limit} limit"],
                    colors=[OVER_LIMIT_RGB],
                    markers=["cross"],
                    marker_sizes=[1.5],
                ),
                static=True,
            )
            rec.send_columns(
                marker,
                indexes=[rr.TimeColumn(bp.TIMELINE, duration=t[k])],
                columns=rr.Scalars.columns(scalars=values[k, leg - 1]),
            )

    # Utilisation of every limit, of its worst leg per sample, as one signal
    # (the 3D view colours each leg by its own). The condition number is
    # there as its utilisation: condition / limits.max_condition.
    names = list(s.utilisation)
    worst = np.stack([_worst_leg(u) for u in s.utilisation.values()], axis=1)
    rec.log(bp.UTILISATION, rr.SeriesLines(names=names), static=True)
    rec.send_columns(
        bp.UTILISATION, indexes=time, columns=rr.Scalars.columns(scalars=np.where(np.isfinite(worst), worst, np.nan))
    )
    rec.log(
        f"{bp.UTILISATION}/limit",
        rr.SeriesLines(names=["limit (1)"], colors=[OVER_LIMIT_RGB], widths=[2.0]),
        static=True,
    )
    rec.send_columns(f"{bp.UTILISATION}/limit", indexes=span, columns=rr.Scalars.columns(scalars=const))

    _send_fidelity(rec, result, fidelity, time, span, const)
    _send_text_logs(rec, result)
    _send_world(rec, result, shown)


def _platform(result: AuditResult) -> Record:
    """The platform the result records (its joints draw the world view)."""
    if result.info.platform is None:
        raise ShapeError("a recording needs the platform the audit used, and the result records none (info.platform)")
    return result.info.platform


def _fidelity_properties(fidelity: AuditFidelity | None) -> dict:
    """The fidelity's headline numbers as recording properties (none without a fidelity)."""
    if fidelity is None:
        return {}
    felt = fidelity.fidelity.cues_felt_pct
    return {
        "perception": fidelity.params.name,
        "total_thr": float(fidelity.fidelity.total_thr),
        "cues_felt_pct": float("nan") if felt is None else float(felt),
        "worst_channel": fid.worst_channel(fidelity),
    }


def _send_fidelity(rec, result, d: AuditFidelity | None, time, span, const) -> None:
    """Per channel, the perceived vehicle and platform (full rate) and the threshold band (two edges)."""
    if d is None or not bp.has_perceived(result):
        return
    chans = fid.channels(d.fidelity)
    vehicle = np.asarray(result.fidelity.perceived_vehicle, dtype=float)
    platform = np.asarray(result.fidelity.perceived_platform, dtype=float)
    for j, key in enumerate(bp.FIDELITY_CHANNELS):
        k = fid.CHANNELS[key][2]
        entity = f"{bp.FIDELITY}/{key}"
        for name, values, colour in (("vehicle", vehicle, VEHICLE_RGB), ("platform", platform, PLATFORM_RGB)):
            rec.log(f"{entity}/{name}", rr.SeriesLines(names=[f"perceived {name}"], colors=[colour]), static=True)
            rec.send_columns(f"{entity}/{name}", indexes=time, columns=rr.Scalars.columns(scalars=values[:, j] * k))
        centre, thr = fid.rest_value(d, key), float(chans[key].threshold)
        rec.log(
            f"{entity}/threshold",
            rr.SeriesLines(names=["threshold -", "threshold +"], colors=[THRESHOLD_RGB] * 2, widths=[1.5, 1.5]),
            static=True,
        )
        edges = np.array([centre - thr, centre + thr]) * k
        band = rr.Scalars.columns(scalars=const[:, None] * edges)
        rec.send_columns(f"{entity}/threshold", indexes=span, columns=band)


def _worst_leg(u) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    return np.max(u, axis=1) if u.ndim == 2 else u


def violation_markers(result, limit: str, shown) -> dict:
    """Samples that get a violation marker, per leg.

    A marker at every violating sample doubles the size of a badly failing
    recording, so markers sit on the violating samples among the displayed
    ones (:func:`display_indices`) plus each interval's first, peak and last
    sample: every interval is marked, at least at the display rate.

    Parameters
    ----------
    result : AuditResult
    limit : {"stroke", "speed", "force"}
    shown : ndarray of int
        The displayed sample indices.

    Returns
    -------
    dict
        Leg (1..6) -> sorted sample indices, only legs with violations.
    """
    t = np.asarray(result.t_s, dtype=float)
    over = np.asarray(result.series.utilisation[limit]) > 1.0
    ends: dict[int, list] = {}  # leg -> its intervals' first, peak and last times
    for v in result.violations:
        if v.limit == limit and v.leg is not None:
            ends.setdefault(v.leg, []).extend((v.t_start, v.t_peak, v.t_end))
    candidate = np.zeros(t.size, dtype=bool)
    out = {}
    for leg in np.flatnonzero(over.any(axis=0)):
        # (shown or an interval's end) and over the limit, as a mask: sorted and unique
        candidate[:] = False
        candidate[shown] = True
        candidate[np.searchsorted(t, ends.get(int(leg) + 1, [])).clip(0, t.size - 1)] = True
        out[int(leg) + 1] = np.flatnonzero(candidate & over[:, leg])
    return out


def _send_text_logs(rec, result):
    vs = sorted(result.violations, key=lambda v: (v.t_peak, v.limit, v.leg or 0))
    if vs:
        rec.send_columns(
            bp.VIOLATION_LOG,
            indexes=[_times(v.t_peak for v in vs)],
            columns=rr.TextLog.columns(
                text=[violation_text(v) for v in vs], level=[severity(v.utilisation) for v in vs]
            ),
        )
    ev = sorted(result.events, key=lambda e: e["t_start"])
    if ev:
        rec.send_columns(
            bp.EVENT_LOG,
            indexes=[_times(e["t_start"] for e in ev)],
            columns=rr.TextLog.columns(text=[event_text(e) for e in ev], level=["INFO"] * len(ev)),
        )
    gaps = getattr(result, "gaps", ())
    if gaps:
        rec.send_columns(
            bp.GAP_LOG,
            indexes=[_times(a for a, _ in gaps)],
            columns=rr.TextLog.columns(text=[gap_text(a, b) for a, b in gaps], level=["WARN"] * len(gaps)),
        )


def _times(t_s) -> rr.TimeColumn:
    """A ``flight_time`` column of these times (s), as rerun makes one from a list of floats.

    Rerun turns a list into ns one float at a time, ``round(1e9 * t)``; this
    does the same for the whole array (``np.rint`` rounds half to even, as
    ``round``), so a text log's entries sit on the same ns as before.
    """
    ns = np.rint(np.fromiter(t_s, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(bp.TIMELINE, duration=ns.astype("timedelta64[ns]"))


def violation_text(v) -> str:
    """One line per violation interval, as the text log shows it."""
    unit = LIMIT_UNITS[v.limit]
    who = f"leg {v.leg}" if v.leg is not None else "platform"
    why = f"; driven by {v.channel}" if v.channel else ""
    return (
        f"{who} {v.limit} {v.utilisation:.2f}x: {v.peak:.4g} {unit} against {v.limit_value:.4g} {unit} "
        f"at {v.t_peak:.2f} s ({v.t_start:.2f}-{v.t_end:.2f} s){why}"
    )


def gap_text(t_last: float, t_next: float) -> str:
    """One line per gap in the log, at its start."""
    return (
        f"gap {t_last:.2f}-{t_next:.2f} s ({t_next - t_last:.2f} s): no samples, not audited; "
        f"the cue restarts from rest at {t_next:.2f} s"
    )


def event_text(e: dict) -> str:
    """One line per cue clipping event."""
    peak, limit = (float("nan") if e[k] is None else e[k] for k in ("peak", "limit"))
    return f"{e['kind']} on {e['channel']}: peak {peak:.4g} against {limit:.4g}, {e['t_start']:.2f}-{e['t_end']:.2f} s"


def platform_joints_base(result, idx) -> np.ndarray:
    """The platform joints in B at samples ``idx``, m, shape (m, 6, 3).

    Computed from the platform pose of those samples only (``p_base``,
    ``rpy_platform``) as the kinematics does, so a long flight does not hold
    them for every sample; a result whose series holds ``platform_joints_base``
    gives those.
    """
    s = result.series
    if s.platform_joints_base is not None:
        return np.asarray(s.platform_joints_base, dtype=float)[idx]
    rpy = np.asarray(_kept(s.rpy_platform, "rpy_platform"), dtype=float)[idx]
    R = frames.matrices_from_rpy(rpy)
    r = np.asarray(_platform(result).details["platform_joints"], dtype=float)  # (6, 3) in P
    return np.einsum("mij,kj->mki", R, r) + np.asarray(_kept(s.p_base, "p_base"), dtype=float)[idx][:, None, :]


def line_strips(points) -> pa.Array:
    """Line strips of equal length as rerun's ``LineStrip3D`` arrow array.

    Parameters
    ----------
    points : ndarray, shape (k, p, 3)
        k strips of p points each, m in B; stored as float32, as rerun does.

    Returns
    -------
    pyarrow.Array
        The array ``rr.LineStrips3D.columns(strips=points)`` builds, offsets
        made in one numpy call: rerun 0.41's converter loops over the strips
        in Python (0.4 s for an hour's 3D view at 10 Hz).
    """
    pts = np.ascontiguousarray(points, dtype=np.float32)
    k, p = pts.shape[:2]
    kind = _strip_type()
    xyz = pa.FixedSizeListArray.from_arrays(pa.array(pts.reshape(-1)), type=kind.value_type)
    return pa.ListArray.from_arrays(pa.array(np.arange(k + 1, dtype=np.int32) * p), xyz, type=kind)


@functools.cache
def _strip_type() -> pa.DataType:
    """The arrow type rerun gives a batch of ``LineStrip3D`` (a strip of float32 points)."""
    return rr.components.LineStrip3DBatch(np.zeros((1, 2, 3), dtype=np.float32)).as_arrow_array().type


def _send_world(rec, result, idx):
    t = np.asarray(result.t_s, dtype=float)
    base = np.asarray(_platform(result).details["base_joints"], dtype=np.float32)  # (6, 3) in B
    rec.log(bp.WORLD, rr.ViewCoordinates.FRD, static=True)  # B: x forward, y right, z down
    rec.log(
        f"{bp.WORLD}/base", rr.LineStrips3D([np.r_[base, base[:1]]], colors=[(90, 90, 90)], radii=[0.004]), static=True
    )
    m = idx.size
    if m == 0:
        return
    time = [rr.TimeColumn(bp.TIMELINE, duration=t[idx])]
    top = platform_joints_base(result, idx).astype(np.float32)  # (m, 6, 3) in B
    plate = np.concatenate([top, top[:, :1]], axis=1)  # closed hexagon, (m, 7, 3)
    rec.log(f"{bp.WORLD}/plate", rr.LineStrips3D.from_fields(colors=[(40, 90, 200)], radii=[0.004]), static=True)
    rec.send_columns(
        f"{bp.WORLD}/plate",
        indexes=time,
        columns=rr.LineStrips3D.columns(strips=line_strips(plate)).partition(np.ones(m, dtype=int)),
    )
    segments = np.stack([np.broadcast_to(base, top.shape), top], axis=2)  # (m, 6, 2, 3)
    u = leg_utilisation(result, idx)
    radii = np.where(u > 1.0, OVER_LIMIT_RADIUS, LEG_RADIUS).astype(np.float32)
    rec.log(
        f"{bp.WORLD}/legs",
        rr.LineStrips3D.from_fields(labels=[str(i + 1) for i in range(6)], show_labels=True),
        static=True,
    )
    lengths = np.full(m, 6, dtype=int)
    rec.send_columns(
        f"{bp.WORLD}/legs",
        indexes=time,
        columns=rr.LineStrips3D.columns(
            strips=line_strips(segments.reshape(m * 6, 2, 3)),
            colors=leg_colours(u).reshape(m * 6, 3),
            radii=radii.reshape(-1),
        ).partition(lengths),
    )


# --- reading a recording back ---------------------------------------------
# (opening it in the viewer, which starts a process, is the `view` command's: auditor.commands.view)


def read_properties(path) -> dict:
    """The ``audit`` recording properties of an auditor ``.rrd``.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    dict
        Property name -> value (``verdict``, ``log``, ``platform``,
        ``focus_t_s``, ...); empty when the file has none (not written by
        auditor).
    """
    reader = rr.chunk.RrdReader(str(path))
    out = {}
    for chunk in reader.stream().filter(content="/__properties/audit"):
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.startswith("rerun."):
                continue
            cell = batch.column(name)[0].as_py()
            out[name] = cell[0] if isinstance(cell, list) and len(cell) == 1 else cell
    return out
