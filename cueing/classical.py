"""The classical washout (Reid & Nahon form) and the attitude-replay mode.

Classical washout, per sample (vectorised over samples):

1. Cue at the reference point: ``f_ref`` (specific force moved from the IMU
   to the reference point), ``omega`` (body rates, the same everywhere).
2. Scale and limit: ``f_s = f_1g + L(K_f (f_ref - f_1g))`` with
   ``f_1g = (0, 0, -g)`` in the body frame, ``omega_s = L(K_w omega)``;
   ``L`` is the smooth limiter (:func:`cueing.limiters.soft_limit`).
3. Tilt coordination: pitch command ``asin(f_s,x / g)``, roll command
   ``-asin(f_s,y / g)`` (at rest, a body pitched nose-up by theta reads
   ``f_x = g sin theta``; rolled right by phi, ``f_y = -g sin phi``), smoothly
   limited to the tilt-angle limit, then the rate-limited second-order
   low-pass (:mod:`cueing.tilt`). A sustained forward specific force thus
   pitches the platform nose-up and gravity supplies the sustained cue.
4. Rotational channel: Euler rates from the scaled body rates (Eq 9, with
   the vehicle's attitude), high-passed (first or second order), integrated
   to angles and added to the tilt.
5. Translational channel: ``a = R(beta_sim) f_s + g_B`` with ``beta_sim`` the
   platform's attitude in B, so the tilt's gravity component cancels the
   sustained specific force it stands in for; third-order high-pass per base
   axis and two integrations, all as one filter each for position,
   velocity and acceleration.
6. The motion of the reference point c and the attitude become the demand
   of P's origin (:func:`auditor.core.demand.demand_about_point`).

High-pass channels start in their steady state (no start-up transient);
the tilt starts level. The rotational angle is referred to its first
sample, so the platform starts at home. A flight with gaps restarts all of
this at the first sample after each gap (:mod:`cueing.segments`).
"""

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.demand import PlatformDemand, demand_about_point
from auditor.core.frames import euler_rates_from_body_rates, point_in_base
from auditor.core.series import FlightSeries
from cueing import _fast, filters
from cueing.carry import Carry
from cueing.layout import Layout, gradient, unwrap, unwrap_carried
from cueing.limiters import EventLog, soft_limit, soft_limited
from cueing.params import CueingParams
from cueing.result import (
    G_BASE,
    CueResult,
    G,
    check_cutoffs,
    check_pose_inputs,
    moved_specific_force,
    sample_rate,
)
from cueing.segments import MIN_SEGMENT_SAMPLES, per_segment
from cueing.tilt import limited_lowpass2

_XYZ = "xyz"
_PQR = "pqr"
_RPY = ("roll", "pitch", "yaw")


def translational_filters(
    params: CueingParams, axis: int
) -> tuple[filters.ContinuousFilter, filters.ContinuousFilter, filters.ContinuousFilter]:
    """Position, velocity and acceleration filters of one base axis.

    Returns
    -------
    tuple of ContinuousFilter
        ``(HP3 / s^2, HP3 / s, HP3)`` for axis 0, 1, 2 (x, y, z of B).
    """
    tp = params.translation
    hp3 = filters.highpass3(tp.hp_cutoff_hz[axis], tp.hp_damping[axis], tp.return_cutoff_hz[axis])
    return hp3.integrated(2), hp3.integrated(1), hp3


def rotational_filter(params: CueingParams, axis: int) -> filters.ContinuousFilter:
    """The rotational high-pass of one Euler axis (0 roll, 1 pitch, 2 yaw)."""
    rp = params.rotation
    if rp.order == 1:
        return filters.highpass1(rp.hp_cutoff_hz[axis])
    return filters.highpass2(rp.hp_cutoff_hz[axis], rp.hp_damping[axis])


def replay_filter(params: CueingParams, axis: int) -> filters.ContinuousFilter:
    """The attitude-replay high-pass of one Euler axis (identity at 0 Hz)."""
    rp = params.replay
    if rp.hp_order == 1:
        return filters.highpass1(rp.hp_cutoff_hz[axis])
    return filters.highpass2(rp.hp_cutoff_hz[axis], rp.hp_damping[axis])


def _translation(
    params: CueingParams, a_in: NDArray, fs: float, layout: Layout | None, carry: Carry | None
) -> tuple[NDArray, ...]:
    """Run the three translational filters per axis; returns p, v, a (n, 3)."""
    designs = [translational_filters(params, i) for i in range(3)]
    return tuple(
        filters.apply_per_column(
            [d[k].sos(fs) for d in designs], a_in, steady=True, layout=layout, carry=carry, key=f"translation{k}"
        )
        for k in range(3)
    )


def _layout(flight: FlightSeries) -> Layout | str | None:
    """The flight's segments as a :class:`Layout`, None for one segment, or
    "short" when some segment is too short to cue (:func:`per_segment` holds it)."""
    if len(flight.segments) == 1:
        return None
    layout = Layout(flight.segments, len(flight))
    return "short" if np.any(layout.lengths < MIN_SEGMENT_SAMPLES) else layout


def _first(x: NDArray, layout: Layout | None, carry: Carry | None = None, key: str = "") -> NDArray:
    """Each sample's segment's first row of ``x`` (the first row, for one
    segment; the first block's first row, carried, for a later block)."""
    if layout is not None:
        return layout.first(x)
    if carry is None:
        return x[0]
    return carry.states.setdefault(key, x[0].copy())


def _scaled_specific_force(
    flight: FlightSeries,
    params: CueingParams,
    fs: float,
    events: EventLog,
    layout: Layout | None,
    keep: slice,
    t: NDArray,
) -> NDArray:
    """Steps 1-2 for the specific force: f_s (n, 3), body frame, at the rows ``keep``."""
    f_ref = moved_specific_force(flight, params.reference.offset_body_m, fs, layout)[keep]
    f_1g = np.array([0.0, 0.0, -G])
    dev = np.asarray(params.scale.specific_force) * (f_ref - f_1g)
    lim = np.asarray(params.limits.specific_force_m_s2)
    dev_l, active = soft_limited(dev, lim, params.limits.linear_fraction)
    for i in range(3):
        events.add("limiter", f"specific_force_{_XYZ[i]}", t, active[:, i], dev[:, i], lim[i])
    return f_1g + dev_l


@dataclass(frozen=True)
class _Channel:
    """One channel's motion, (n, 3) each: angle or position, its rate and acceleration."""

    x: NDArray
    rate: NDArray
    acc: NDArray


def _finish(
    t: NDArray,
    home: NDArray,
    c: NDArray,
    channels: dict[str, _Channel],
    *,
    events: EventLog,
    loop_steps: int,
    mode: str,
    layout: Layout | None,
    segments: tuple = (),
    rows: NDArray | None = None,
) -> CueResult:
    """The demand of P's origin from the three channels, and the result.

    ``channels`` ("translation", "tilt", "rotation") is emptied: the result
    keeps only the channels' positions, so their rates and accelerations
    (144 B a sample) are freed before the demand is made, as long as the
    caller holds no other reference to them. ``rows``: the result at these
    samples only (the demand is made only there).
    """
    tr, ti, ro = channels.pop("translation"), channels.pop("tilt"), channels.pop("rotation")
    if rows is not None:
        t = t[rows]
        # take: the same rows as fancy indexing, 2-3 times faster on (n, 3) arrays
        tr, ti, ro = (_Channel(*(a.take(rows, axis=0) for a in (ch.x, ch.rate, ch.acc))) for ch in (tr, ti, ro))
        segments = ()
    x_tr, x_ti, x_ro = tr.x, ti.x, ro.x
    # the cue is for the reference point c; the platform model wants P's origin
    parts = (
        point_in_base(home, c) + x_tr,
        home[3:] + x_ti + x_ro,
        tr.rate,
        ti.rate + ro.rate,
        tr.acc,
        ti.acc + ro.acc,
    )
    del tr, ti, ro
    demand = demand_about_point(PlatformDemand(t, *parts), c)
    del parts
    return CueResult(
        demand=demand,
        events=tuple(events.events),
        translation=x_tr,
        tilt=x_ti,
        rotation=x_ro,
        mode=mode,
        loop_steps=loop_steps,
        warnings=(),
        segments=() if layout is None else segments,
    )


def at_rows(res: CueResult, rows: NDArray) -> CueResult:
    """``res`` at the samples ``rows`` only (increasing indices): its demand and channels there, its
    events and warnings whole."""
    return dataclasses.replace(
        res,
        demand=res.demand.rows(rows),
        translation=res.translation[rows],
        tilt=res.tilt[rows],
        rotation=res.rotation[rows],
        segments=(),
    )


def classical_washout(
    flight: FlightSeries,
    params: CueingParams,
    *,
    home: ArrayLike,
    cg_platform: ArrayLike,
    record_events: bool = True,
    carry: Carry | None = None,
    fs: float | None = None,
    rows: NDArray | None = None,
) -> CueResult:
    """Classical washout of a flight into a platform demand.

    Parameters
    ----------
    flight : FlightSeries
        Uniformly sampled attitude (rad), body rates (rad/s) and specific
        force (m/s^2, body frame).
    params : CueingParams
        Already scaled (see :meth:`CueingParams.scaled`).
    home : array_like, shape (6,)
        Home pose of P in B: x, y, z (m), roll, pitch, yaw (rad).
    cg_platform : array_like, shape (3,)
        Cueing reference point in P coordinates, m.
    record_events : bool
        False: skip the cue events (``events`` is empty), for runs that only
        need the demand.
    carry : cueing.carry.Carry, optional
        ``flight`` is a block of one segment of a longer flight, with
        ``carry.before`` and ``carry.after`` context samples around it: cue
        the block on from the state ``carry`` holds and leave its state
        there for the next (:mod:`cueing.blocks`). The result covers the
        block's own samples.
    fs : float, optional
        The sample rate, Hz, when ``flight`` is a block of a longer flight
        (that flight's, so every block's filters are the same design; a
        block's own steps could give a rate that differs in the last bit).
        Default: measured from ``flight``.
    rows : ndarray of int, optional
        Increasing indices into the result's samples (the block's own, with
        ``carry``): the result at these samples only. The filters still run
        over every sample (they have memory); the demand is made only at
        these, for a run that needs the motion at a few samples (the scale
        search's candidates, :mod:`auditor.audit.scale`).

    Returns
    -------
    CueResult
        The demand of P in B (its origin, from the motion of the reference
        point ``cg_platform``), the three channels' positions, the cue
        events and the tilt limiter's loop steps.

    Notes
    -----
    A flight with gaps (several ``segments``) is cued segment by segment,
    each restarted from rest as a flight's start is (:mod:`cueing.segments`),
    all segments in one pass.
    """
    home, c = check_pose_inputs(home, cg_platform)
    layout = _layout(flight)
    if carry is not None and layout is not None:
        raise ValueError("a block to cue on from a carried state lies within one segment")
    if isinstance(layout, str):  # "short": some segment too short to cue
        whole = per_segment(
            classical_washout, "classical", flight, params, home=home, cg_platform=c, record_events=record_events, fs=fs
        )
        return whole if rows is None else at_rows(whole, rows)
    fs = sample_rate(flight) if fs is None else fs
    check_cutoffs(
        fs,
        {
            "translation.hp_cutoff_hz": params.translation.hp_cutoff_hz,
            "translation.return_cutoff_hz": params.translation.return_cutoff_hz,
            "tilt.lp_cutoff_hz": params.tilt.lp_cutoff_hz,
            "rotation.hp_cutoff_hz": params.rotation.hp_cutoff_hz,
        },
    )
    # differences see the context samples; everything else the block's own ("keep")
    keep = slice(None) if carry is None else carry.kept(len(flight))
    t = flight.t_s[keep]
    n = t.shape[0]
    events = EventLog(record_events, None if layout is None else layout.breaks)
    f_s = _scaled_specific_force(flight, params, fs, events, layout, keep, t)

    w_s = np.asarray(params.scale.body_rate) * flight.omega_body
    w_lim = np.radians(params.limits.body_rate_deg_s)
    w_l, w_act = soft_limited(w_s, w_lim, params.limits.linear_fraction)
    for i in range(3):
        events.add("limiter", f"body_rate_{_PQR[i]}", t, w_act[keep, i], w_s[keep, i], w_lim[i])

    # tilt coordination
    tilt, tilt_r, tilt_a = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    loop_steps = 0
    tp = params.tilt
    if tp.enabled:
        cmd = np.stack(
            [-np.arcsin(np.clip(f_s[:, 1] / G, -1.0, 1.0)), np.arcsin(np.clip(f_s[:, 0] / G, -1.0, 1.0))], axis=1
        )
        cmd_l, cmd_act = soft_limited(cmd, tp.angle_limit, params.limits.linear_fraction)
        for i in range(2):
            res = limited_lowpass2(
                cmd_l[:, i],
                fs,
                tp.lp_cutoff_hz,
                tp.lp_damping,
                tp.rate_limit,
                tp.angle_limit,
                layout=layout,
                carry=carry,
                key=f"tilt{i}",
            )
            loop_steps += res.loop_steps
            tilt[:, i], tilt_r[:, i], tilt_a[:, i] = res.angle, res.rate, res.acc
            events.add("tilt_rate", f"tilt_{_RPY[i]}", t, res.rate_active, res.rate_demanded, tp.rate_limit)
            events.add("tilt_angle", f"tilt_{_RPY[i]}", t, cmd_act[:, i] | res.angle_active, cmd[:, i], tp.angle_limit)
        del cmd, cmd_l, cmd_act, res

    # rotational channel
    e_rate = euler_rates_from_body_rates(flight.rpy, w_l)
    del w_s, w_l, w_act  # intermediates are freed as they go: on a long flight each (n, 3) is 24 B a sample
    e_acc = gradient(e_rate, 1.0 / fs, layout)[keep]
    e_rate = e_rate[keep]
    hps = [rotational_filter(params, i) for i in range(3)]
    rot_sos = [hp.integrated(1).sos(fs) for hp in hps]
    rot = filters.apply_per_column(rot_sos, e_rate, steady=True, layout=layout, carry=carry, key="rotation")
    sos = [hp.sos(fs) for hp in hps]
    rot_r = filters.apply_per_column(sos, e_rate, steady=True, layout=layout, carry=carry, key="rotation_rate")
    # the rate was steady before t0, so its derivative was zero: start at rest
    rot_a = filters.apply_per_column(sos, e_acc, steady=False, layout=layout, carry=carry, key="rotation_acc")
    # first-order washout holds rate/w in a steady turn: start at home
    rot -= _first(rot, layout, carry, "rotation_first")
    del e_rate, e_acc

    # translational channel, with the simulator attitude
    att = home[3:] + tilt + rot
    a_in = _fast.rotated(att, f_s) + G_BASE
    del att, f_s
    tr, tr_v, tr_a = _translation(params, a_in, fs, layout, carry)
    del a_in

    channels = {
        "translation": _Channel(tr, tr_v, tr_a),
        "tilt": _Channel(tilt, tilt_r, tilt_a),
        "rotation": _Channel(rot, rot_r, rot_a),
    }
    del tr, tr_v, tr_a, tilt, tilt_r, tilt_a, rot, rot_r, rot_a  # _finish frees what the result does not keep
    return _finish(
        t,
        home,
        c,
        channels,
        events=events,
        loop_steps=loop_steps,
        mode="classical",
        layout=layout,
        segments=flight.segments,
        rows=rows,
    )


def attitude_replay(
    flight: FlightSeries,
    params: CueingParams,
    *,
    home: ArrayLike,
    cg_platform: ArrayLike,
    record_events: bool = True,
    carry: Carry | None = None,
    fs: float | None = None,
    rows: NDArray | None = None,
) -> CueResult:
    """Attitude replay for device testing: the platform follows the attitude.

    Roll, pitch and yaw (yaw referred to its first sample, all unwrapped)
    are scaled by ``scale.attitude``; axes whose ``replay.hp_cutoff_hz`` is
    0 are passed through (the platform holds them), the others (those it
    cannot hold) high-passed like the rotational channel: the attitude's rate
    through ``HP``, integrated, starting at 0. Then everything is smoothly
    limited to ``replay.angle_limit_deg``. Rates and accelerations are the
    derivatives of the scaled attitude (central differences of the input)
    through the same filters and the limiter's chain rule. Translations: the
    vehicle's acceleration in its heading frame, ``R(roll, pitch, 0) f_ref + g``,
    scaled, limited and washed out by the translational high-pass. No tilt
    coordination.

    A flight with gaps is replayed segment by segment, as
    :func:`classical_washout` cues it.

    Parameters
    ----------
    flight : FlightSeries
        Uniformly sampled attitude (rad), body rates (rad/s) and specific
        force (m/s^2, body frame).
    params : CueingParams
        Already scaled (see :meth:`CueingParams.scaled`); ``replay`` sets
        the attitude's high-passes and angle limits.
    home : array_like, shape (6,)
        Home pose of P in B: x, y, z (m), roll, pitch, yaw (rad).
    cg_platform : array_like, shape (3,)
        Cueing reference point in P coordinates, m.
    record_events : bool
        False: skip the cue events (``events`` is empty), for runs that only
        need the demand.
    carry : cueing.carry.Carry, optional
        ``flight`` is a block of one segment of a longer flight, with context
        samples around it: replay the block on from the state ``carry``
        holds and leave its state there for the next, as
        :func:`classical_washout` does.
    fs : float, optional
        The sample rate, Hz, of the longer flight a block is of; default
        measured from ``flight``.
    rows : ndarray of int, optional
        Increasing indices into the result's samples: the result at these
        samples only (the filters still run over every sample).

    Returns
    -------
    CueResult
        The demand of P in B (its origin, from the motion of the reference
        point ``cg_platform``), the translation and the rotation channels'
        positions (the tilt channel is zero) and the cue events.
    """
    home, c = check_pose_inputs(home, cg_platform)
    layout = _layout(flight)
    if carry is not None and layout is not None:
        raise ValueError("a block to cue on from a carried state lies within one segment")
    if isinstance(layout, str):  # "short": some segment too short to cue
        whole = per_segment(
            attitude_replay,
            "attitude_replay",
            flight,
            params,
            home=home,
            cg_platform=c,
            record_events=record_events,
            fs=fs,
        )
        return whole if rows is None else at_rows(whole, rows)
    fs = sample_rate(flight) if fs is None else fs
    rp = params.replay
    check_cutoffs(
        fs,
        {
            "translation.hp_cutoff_hz": params.translation.hp_cutoff_hz,
            "translation.return_cutoff_hz": params.translation.return_cutoff_hz,
            "replay.hp_cutoff_hz": rp.hp_cutoff_hz,
        },
    )
    keep = slice(None) if carry is None else carry.kept(len(flight))
    t = flight.t_s[keep]
    n = t.shape[0]
    h = 1.0 / fs
    events = EventLog(record_events, None if layout is None else layout.breaks)

    att = unwrap(flight.rpy, layout) if carry is None else unwrap_carried(flight.rpy, carry)
    att[:, 2] -= _first(att[:, 2], layout, carry, "replay_yaw")
    att *= np.asarray(params.scale.attitude)
    att_r = gradient(att, h, layout, edge_order=2)
    att_a = gradient(att_r, h, layout, edge_order=2)[keep]
    att, att_r = att[keep], att_r[keep]
    x, xr, xa = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    for i in range(3):
        if rp.hp_cutoff_hz[i] == 0:
            x[:, i], xr[:, i], xa[:, i] = att[:, i], att_r[:, i], att_a[:, i]
            continue
        # as the rotational channel: high-pass the rate, integrate it, start
        # at zero; the rate was steady before t0, so its derivative starts at rest
        hp = replay_filter(params, i)
        key = f"replay{i}"
        x[:, i] = filters.apply(hp.integrated(1).sos(fs), att_r[:, i], steady=True, layout=layout, carry=carry, key=key)
        x[:, i] -= _first(x[:, i], layout, carry, f"{key}_first")
        sos = hp.sos(fs)
        xr[:, i] = filters.apply(sos, att_r[:, i], steady=True, layout=layout, carry=carry, key=f"{key}_rate")
        xa[:, i] = filters.apply(sos, att_a[:, i], steady=False, layout=layout, carry=carry, key=f"{key}_acc")
    lim = np.radians(rp.angle_limit_deg)
    y, dy, d2y, act = soft_limit(x, lim, params.limits.linear_fraction)
    rot, rot_r, rot_a = y, dy * xr, d2y * xr * xr + dy * xa
    for i in range(3):
        events.add("limiter", f"attitude_{_RPY[i]}", t, act[:, i], x[:, i], lim[i])

    f_ref = moved_specific_force(flight, params.reference.offset_body_m, fs, layout)[keep]
    level = flight.rpy[keep].copy()
    level[:, 2] = 0.0
    a_h = _fast.rotated(level, f_ref) + G_BASE
    a_s = np.asarray(params.scale.specific_force) * a_h
    a_lim = np.asarray(params.limits.specific_force_m_s2)
    a_l, a_act = soft_limited(a_s, a_lim, params.limits.linear_fraction)
    for i in range(3):
        events.add("limiter", f"specific_force_{_XYZ[i]}", t, a_act[:, i], a_s[:, i], a_lim[i])
    tr, tr_v, tr_a = _translation(params, a_l, fs, layout, carry)
    z = np.zeros((n, 3))
    channels = {
        "translation": _Channel(tr, tr_v, tr_a),
        "tilt": _Channel(z, z, z),
        "rotation": _Channel(rot, rot_r, rot_a),
    }
    del tr, tr_v, tr_a, rot, rot_r, rot_a, y, dy, d2y, x, xr, xa, att, att_r, att_a
    return _finish(
        t,
        home,
        c,
        channels,
        events=events,
        loop_steps=0,
        mode="attitude_replay",
        layout=layout,
        segments=flight.segments,
        rows=rows,
    )
