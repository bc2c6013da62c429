"""The default layout of an audit recording in the Rerun viewer.

:func:`build_blueprint` is a pure function of the audit: it reads the
entity paths of :mod:`reports.recording` and the worst violation, and
returns an ``rrb.Blueprint`` that :func:`reports.recording.write_recording`
embeds in the ``.rrd``. Nothing here sends data.

Layout (left to right)::

    +------------------------+------------------------------+
    | 3D: base, plate, legs  | tabs: legs | utilisation |   |
    |  (coloured by          |       flight | cue output    |
    |   utilisation)         |  legs: length, speed, force  |
    +------------------------+   each against its limits    |
    | tabs: violations |     |  perceived: per channel, the |
    |       cue events       |  perceived vehicle against   |
    |                        |  the platform, threshold band|
    +------------------------+------------------------------+

Every plot shows the whole flight (an infinite visible time range and an
x axis spanning the recording), the time panel is on ``flight_time``,
paused, with the worst violation interval selected.
"""

import rerun as rr
import rerun.blueprint as rrb

#: The timeline every series is on: seconds from the start of the log.
TIMELINE = "flight_time"

#: Entity paths shared with :mod:`reports.recording`.
WORLD = "/world"
LEG_PLOTS = {
    "stroke": ("/platform/leg_length", "leg length [m]"),
    "speed": ("/platform/leg_speed", "leg speed dL/dt [m/s]"),
    "force": ("/platform/leg_force", "actuator force [N]"),
}
#: The leg plots' y axes span this many times the speed limit (zoom out for larger speeds).
Y_LIMITS = 5.0
#: The leg colours, named in the leg plots' titles instead of a legend over the data.
LEG_KEY = "legs 1-6 blue, orange, green, red, purple, brown; white: limits"
UTILISATION = "/verdict/utilisation"
VIOLATION_LOG = "/verdict/violations"
EVENT_LOG = "/cueing/events"
GAP_LOG = "/flight/gaps"
FLIGHT = ("/flight/rpy_deg", "/flight/omega_body_deg_s", "/flight/f_body")
CUE = ("/cueing/rpy_platform_deg", "/cueing/p_base")
#: The perceived motion: ``/fidelity/<channel>`` holds ``vehicle``, ``platform`` and ``threshold``
#: (the band's two edges), one plot per channel.
FIDELITY = "/fidelity"
FIDELITY_CHANNELS = ("roll_rate", "pitch_rate", "yaw_rate", "fx", "fy", "fz")
FIDELITY_UNITS = {"roll_rate": "deg/s", "pitch_rate": "deg/s", "yaw_rate": "deg/s",
                  "fx": "m/s^2", "fy": "m/s^2", "fz": "m/s^2"}  # fmt: skip


def has_perceived(result) -> bool:
    """Whether the result holds its fidelity's perceived signals (the recording's ``/fidelity`` then)."""
    held = getattr(result, "fidelity", None)
    return all(getattr(held, k, None) is not None for k in ("perceived_vehicle", "perceived_platform"))


#: Camera of the 3D view, in B (m): front right of and above the platform.
EYE_POSITION = (0.7, 0.55, -0.65)
EYE_TARGET = (0.0, 0.0, -0.22)


def focus(result) -> tuple[float, float, float]:
    """Where the recording should open: the worst violation.

    Parameters
    ----------
    result : AuditResult

    Returns
    -------
    t_focus, t_start, t_end : float
        The peak time of the violation with the largest utilisation and
        its interval, s from the log start. Without violations: the time
        of the largest utilisation of any limit, as a zero-length interval.
    """
    if result.violations:
        v = max(result.violations, key=lambda v: v.utilisation)
        return float(v.t_peak), float(v.t_start), float(v.t_end)
    if result.limits:
        s = max(result.limits.values(), key=lambda s: s.utilisation)
        return float(s.t), float(s.t), float(s.t)
    t0 = float(result.t_s[0]) if result.samples else 0.0
    return t0, t0, t0


def _whole_flight():
    return rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())


def _plot(
    origin: str, name: str, t_span: tuple[float, float], y_range: tuple[float, float] | None = None, legend=True
) -> rrb.TimeSeriesView:
    # The data shown is the whole flight (infinite visible range) and so is
    # the x axis: without view_range the viewer opens zoomed on part of it.
    axis = rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=t_span[0]),
            end=rrb.TimeRangeBoundary.absolute(seconds=t_span[1]),
        ),
    )
    return rrb.TimeSeriesView(
        origin=origin,
        name=name,
        time_ranges=[_whole_flight()],
        axis_x=axis,
        # a range that shows the limits (zoom out for what lies beyond); None: fit the data
        axis_y=rrb.ScalarAxis(range=y_range, zoom_lock=False) if y_range is not None else None,
        # the legend of six legs and their limit lines covered a third of a plot: in the corner, or off
        plot_legend=rrb.PlotLegend(rrb.components.Corner2D.RightTop, visible=legend),
    )


def _leg_ranges(result) -> dict[str, tuple[float, float] | None]:
    """The y range of each leg plot: the limits with room around them (the speed limit of
    0.02 m/s vanished on an axis fitted to 0.4 m/s peaks; the force plot had one tick)."""
    a = result.info.actuator
    out: dict[str, tuple[float, float] | None] = dict.fromkeys(LEG_PLOTS)
    try:
        lo, hi = float(a["min_length"]), float(a["max_length"])
        out["stroke"] = (lo - 0.25 * (hi - lo), hi + 0.25 * (hi - lo))
        out["speed"] = (-Y_LIMITS * float(a["max_speed"]), Y_LIMITS * float(a["max_speed"]))
        out["force"] = (-1.25 * float(a["max_force"]), 1.25 * float(a["max_force"]))
    except (KeyError, TypeError, ValueError):  # a result without its platform: fit the data
        pass
    return out


def build_blueprint(result) -> rrb.Blueprint:
    """The default blueprint of an audit recording.

    Parameters
    ----------
    result : AuditResult
        Only its limits, violations and time span are read.

    Returns
    -------
    rrb.Blueprint
        The 3D platform view, the leg length, speed and force plots against
        their limits, the violation log (and, in tabs, utilisation, flight
        input, cue output, the perceived motion when the result holds it,
        cue events, and the gaps when the log has some);
        the time panel on ``flight_time``,
        paused, the worst violation's interval selected.

    Notes
    -----
    Rerun 0.41's blueprint has no field for the position of the time
    cursor; ``auditor view`` moves it to :func:`focus` after opening the
    file, and the selected interval marks the place for any other viewer.
    """
    t_focus, t0, t1 = focus(result)
    span = (float(result.t_s[0]), float(result.t_s[-1])) if result.samples else (0.0, 1.0)
    pad = 1.0  # s either side, so a one-sample violation is still visible
    ranges = _leg_ranges(result)
    legs = rrb.Vertical(
        *(_plot(path, f"{title}: {LEG_KEY}", span, ranges[k], legend=False) for k, (path, title) in LEG_PLOTS.items()),
        name="legs",
    )
    util = _plot(UTILISATION, "utilisation (1 = at the limit)", span)
    flight = rrb.Vertical(
        _plot(FLIGHT[0], "flight attitude [deg]", span),
        _plot(FLIGHT[1], "flight body rates [deg/s]", span),
        _plot(FLIGHT[2], "flight specific force, body [m/s^2]", span),
        name="flight input",
    )
    cue = rrb.Vertical(
        _plot(CUE[0], "platform attitude in B [deg]", span),
        _plot(CUE[1], "platform position in B [m]", span),
        name="cue output",
    )
    left = rrb.Vertical(
        rrb.Spatial3DView(
            origin=WORLD,
            name="platform (legs coloured by utilisation; red and thick: over a limit)",
            # B is z down: look from front right, above the platform
            eye_controls=rrb.EyeControls3D(
                kind="Orbital", position=EYE_POSITION, look_target=EYE_TARGET, eye_up=(0.0, 0.0, -1.0)
            ),
        ),
        rrb.Tabs(
            rrb.TextLogView(origin=VIOLATION_LOG, name="violations"),
            rrb.TextLogView(origin=EVENT_LOG, name="cue events"),
            # only a log with gaps has this tab: a flight without is unchanged
            *([rrb.TextLogView(origin=GAP_LOG, name="gaps (not audited)")] if getattr(result, "gaps", ()) else []),
        ),
        row_shares=[3, 2],
    )
    tabs: list[rrb.Container | rrb.View] = [legs, util, flight, cue]
    if has_perceived(result):
        tabs.append(
            rrb.Grid(
                *(
                    _plot(
                        f"{FIDELITY}/{k}",
                        f"perceived {k} [{FIDELITY_UNITS[k]}]: vehicle, platform, threshold band",
                        span,
                    )  # fmt: skip
                    for k in FIDELITY_CHANNELS
                ),
                grid_columns=2,
                name="perceived",
            )
        )
    right = rrb.Tabs(*tabs, name="series")
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=[2, 3]),
        rrb.TimePanel(
            timeline=TIMELINE,
            play_state="paused",
            state="collapsed",
            time_selection=rrb.components.AbsoluteTimeRange(
                _ns(max(t0 - pad, float(result.t_s[0]) if result.samples else 0.0)), _ns(t1 + pad)
            ),
        ),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        auto_views=False,
    )


def _ns(t_s: float) -> int:
    return int(round(t_s * 1e9))
