"""Figures of an audit, for the HTML report. The one module importing matplotlib.

Each figure plots series the result holds against limits the result (or
its platform) holds; nothing is computed but what drawing needs: long
series are decimated keeping each bucket's minimum and maximum (so no peak,
and so no violation, disappears), non-finite values are drawn at the edge
of the plotted range, violation intervals are shaded, and lines break at
each gap in the log (where there are no samples).

Figures are built with :class:`matplotlib.figure.Figure` directly, never
pyplot: no global state, no GUI backend, safe in threads and in CI.
"""

import io
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from reports import fidelity as fid

#: Points per line after decimation (two per bucket: its min and its max).
MAX_POINTS = 4000

#: Leg colours (matplotlib's tab10), leg i+1 is LEG_COLOURS[i].
LEG_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")

#: Values beyond this many times the limit are drawn at that edge.
CLIP_FACTOR = 4.0

#: The utilisation plot's floor (a fraction): its log axis starts at 1 %.
UTIL_FLOOR = 0.01

_VIOLATION = "#d62728"
_EVENT = "#ff7f0e"
_LIMIT = "#444444"
_RAD2DEG = 180.0 / np.pi


@dataclass(frozen=True)
class Plot:
    """One figure of the report.

    Attributes
    ----------
    key : str
        Stable identifier ("leg_length", "utilisation", ...), used as the
        HTML element id.
    title : str
    caption : str
        What is drawn and how (units, clipping, shading).
    figure : matplotlib.figure.Figure
    """

    key: str
    title: str
    caption: str
    figure: Figure


def decimate(t, y, max_points: int = MAX_POINTS):
    """Thin a series for plotting, keeping each bucket's min and max.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time, s.
    y : array_like, shape (n,)
        Values; NaN marks a gap and stays one.
    max_points : int, optional
        Most points returned (at least 4).

    Returns
    -------
    t_out, y_out : ndarray, shape (m,)
        A subsequence of the input in time order, ``m <= max_points``; the
        input itself when ``n <= max_points``. Every bucket of consecutive
        samples contributes its smallest and its largest value, so the
        envelope of the line, and with it every peak, is kept.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = y.shape[0]
    max_points = max(4, int(max_points))
    if n <= max_points:
        return t, y
    buckets = max_points // 2
    size = -(-n // buckets)  # ceil
    buckets = -(-n // size)
    pad = buckets * size - n
    yp = np.concatenate([y, np.full(pad, np.nan)]).reshape(buckets, size)
    nan = np.isnan(yp)
    lo = np.argmin(np.where(nan, np.inf, yp), axis=1)
    hi = np.argmax(np.where(nan, -np.inf, yp), axis=1)
    base = np.arange(buckets) * size
    idx = np.stack([np.minimum(lo, hi), np.maximum(lo, hi)], axis=1) + base[:, None]
    idx = np.unique(idx.ravel())
    idx = idx[idx < n]
    return t[idx], y[idx]


def figures(result, *, max_points: int = MAX_POINTS) -> list[Plot]:
    """The report's figures for whatever series the result holds.

    Parameters
    ----------
    result : AuditResult
        Its ``t_s``, ``series``, ``limits``, ``violations``, ``events``,
        ``fidelity`` and ``info.actuator`` are read. A missing series
        leaves its figure out; a missing limit leaves its line out.
    max_points : int, optional
        Points per line after :func:`decimate`.

    Returns
    -------
    plots : list of Plot
        In report order: leg length, leg speed, leg force, condition
        number, utilisation, rotational cue, translational cue, perceived
        motion (when the result holds its fidelity's perceived signals).
    """
    ctx = _Context(result, max_points)
    builders = (_leg_length, _leg_speed, _leg_force, _condition, _utilisation, _rotational_cue, _translational_cue,
                _perceived)  # fmt: skip
    return [p for p in (b(ctx) for b in builders) if p is not None]


def png(fig: Figure, dpi: int = 96) -> bytes:
    """The figure as PNG bytes (no timestamp metadata: same input, same bytes)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()


# --- shared context ---------------------------------------------------------


class _Context:
    """What every figure reads: time, series, the summaries, violations and events, the actuator."""

    def __init__(self, result, max_points):
        self.t = np.asarray(result.t_s, dtype=float)
        n = self.t.shape[0]
        series = result.series
        self.series = {k: np.asarray(v, dtype=float) for k, v in series.arrays().items() if _usable(v, n)}
        #: limit name -> utilisation over time, in report order
        self.utilisation = {k: np.asarray(v, dtype=float) for k, v in series.utilisation.items() if _usable(v, n)}
        self.actuator = result.info.actuator
        self.max_points = max_points
        self.limits = result.limits
        #: limit name -> the Limit the audit used (its bounds are the plotted limit lines)
        self.specs = {k: s.spec for k, s in result.limits.items()}
        self.violations = result.violations
        self.events = result.events
        #: the result's fidelity and the perceived signals behind it, (n, 6) each, or None
        self.fidelity = result.fidelity
        held = result.fidelity
        perceived = [getattr(held, k, None) for k in ("perceived_vehicle", "perceived_platform")]
        ok = all(a is not None and _usable(a, n) and np.ndim(a) == 2 and np.shape(a)[1] == 6 for a in perceived)
        self.perceived = tuple(np.asarray(a, dtype=float) for a in perceived) if ok else None
        #: first sample time after each gap in the log (lines break there)
        self.gap_ends = np.array([b for _, b in result.gaps], dtype=float)
        span = float(self.t[-1] - self.t[0]) if self.t.size > 1 else 1.0
        self.min_width = span / 1000.0  # shaded intervals stay visible

    def limit(self, name, actuator_key=None):
        """The limit value held against ``name``: the summary's, else the actuator's."""
        if name in self.limits and np.isfinite(self.limits[name].limit):
            return float(self.limits[name].limit)
        v = self.actuator.get(actuator_key) if actuator_key else None  # the actuator's record may lack it
        return float(v) if v is not None else None

    def line(self, ax, y, **kw):
        td, yd = decimate(self.t, y, self.max_points)
        if self.gap_ends.size:
            # a NaN at each gap in the log breaks the line: no samples lie there
            at = np.searchsorted(td, self.gap_ends)
            at = at[(at > 0) & (at < td.size)]
            td = np.insert(td, at, td[at - 1])
            yd = np.insert(yd, at, np.nan)
        ax.plot(td, yd, lw=0.9, **kw)

    def clipped(self, ax, y, lo, hi):
        """Mark the samples of ``y`` beyond [lo, hi] with a triangle at the edge they were drawn at
        (at most :attr:`max_points` of each): a clipped line is never a silent flat top.
        Returns the legend handle, or None when nothing is clipped."""
        y = np.asarray(y, dtype=float)
        above, below = y > hi, y < lo
        if y.ndim == 2:  # per leg: a sample where any leg is beyond
            above, below = above.any(axis=1), below.any(axis=1)
        handle = None
        for side, edge, marker in ((above, hi, "^"), (below, lo, "v")):
            idx = np.flatnonzero(side)
            if idx.size == 0:
                continue
            if idx.size > self.max_points:
                idx = idx[np.linspace(0, idx.size - 1, self.max_points).astype(int)]
            handle = ax.scatter(self.t[idx], np.full(idx.size, edge), marker=marker, s=14, color=_LIMIT,
                                zorder=5, clip_on=False, label="beyond the plot")  # fmt: skip
        return handle

    def shade(self, ax, intervals, colour, label):
        """Shade merged time intervals across the axes' height (one artist)."""
        spans = _merged(intervals, self.min_width)
        if not spans:
            return None
        ax.broken_barh(
            [(a, b - a) for a, b in spans],
            (0, 1),
            facecolors=colour,
            alpha=0.15,
            transform=ax.get_xaxis_transform(),
            zorder=0,
        )
        return Patch(facecolor=colour, alpha=0.3, label=label)

    def violation_spans(self, name):
        return [(v.t_start, v.t_end) for v in self.violations if v.limit == name]


def _usable(v, n):
    a = np.asarray(v)
    return a.ndim in (1, 2) and a.shape[0] == n and n > 0 and np.issubdtype(a.dtype, np.number)


def _merged(intervals, min_width):
    """Union of (start, end) intervals, each widened to ``min_width``."""
    spans: list[list[float]] = []
    for a, b in sorted((float(a), float(b)) for a, b in intervals):
        if b - a < min_width:
            mid = 0.5 * (a + b)
            a, b = mid - 0.5 * min_width, mid + 0.5 * min_width
        if spans and a <= spans[-1][1]:
            spans[-1][1] = max(spans[-1][1], b)
        else:
            spans.append([a, b])
    return spans


def _clip(y, lo, hi):
    """``y`` with values outside [lo, hi] (and +-inf) drawn at the edge."""
    y = np.array(y, dtype=float)
    y[np.isposinf(y)] = hi
    y[np.isneginf(y)] = lo
    return np.clip(y, lo, hi)


def _figure(rows=1, cols=1, height=3.4):
    fig = Figure(figsize=(10.0, height), layout="constrained")
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    return fig, axes


def _finish(fig, ax, handles, xlabel="t [s]"):
    ax.set_xlabel(xlabel)
    fig.legend(handles=handles, loc="outside right upper", fontsize="small", frameon=False)


# --- per-leg figures --------------------------------------------------------


def _per_leg(ctx, key, limit_name, ylabel, title, lines, window, caption):
    y = ctx.series.get(key)
    if y is None or y.ndim != 2 or y.shape[1] != 6:
        return None
    fig, axes = _figure()
    ax = axes[0, 0]
    lo, hi = window if window is not None else (-np.inf, np.inf)
    handles = []
    for j in range(6):
        ctx.line(ax, _clip(y[:, j], lo, hi), color=LEG_COLOURS[j], label=f"leg {j + 1}")
    handles += ax.get_lines()
    marks = ctx.clipped(ax, y, lo, hi) if window is not None else None
    for value, style, label in lines:
        h = ax.axhline(value, color=_LIMIT, ls=style, lw=1.0, label=label)
        if label not in [x.get_label() for x in handles]:
            handles.append(h)
    patch = ctx.shade(ax, ctx.violation_spans(limit_name), _VIOLATION, f"{limit_name} violation")
    if patch is not None:
        handles.append(patch)
    if marks is not None:
        handles.append(marks)
        caption += " Triangles at the top or bottom edge: samples beyond the plot's range, drawn there."
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    _finish(fig, ax, handles)
    return Plot(key, title, caption, fig)


def _leg_length(ctx):
    a = ctx.actuator
    lines, window = [], None
    caption = "Leg length of each actuator, m."
    if "min_length" in a and "max_length" in a:
        lo, hi = float(a["min_length"]), float(a["max_length"])
        lines += [(lo, "-", "end stops"), (hi, "-", "end stops")]
        spec = ctx.specs.get("stroke")
        if spec is not None:
            lines += [(spec.bounds[0], "--", "stroke limit"), (spec.bounds[1], "--", "stroke limit")]
        stroke = hi - lo
        window = (lo - CLIP_FACTOR / 2 * stroke, hi + CLIP_FACTOR / 2 * stroke)
        caption += (
            " Solid lines: the actuator's end stops; dashed: the stroke limit checked "
            "(mid-stroke +- the limit, margin included)."
        )
    caption += " Shaded: intervals where a leg exceeds the stroke limit."
    return _per_leg(ctx, "leg_length", "stroke", "leg length [m]", "Leg length", lines, window, caption)


def _symmetric(ctx, key, name, actuator_key, ylabel, title, what):
    v = ctx.limit(name, actuator_key)
    lines, window = [], None
    caption = f"{what} of each actuator."
    if v is not None and np.isfinite(v) and v > 0:
        lines = [(v, "--", f"{name} limit"), (-v, "--", f"{name} limit")]
        window = (-CLIP_FACTOR * v, CLIP_FACTOR * v)
        caption += (
            f" Dashed: +-{v:.4g}, the limit in both directions; values beyond "
            f"{CLIP_FACTOR:g} times the limit (and infinite ones) are drawn at that edge, marked."
        )
    caption += f" Shaded: intervals where a leg exceeds the {name} limit."
    return _per_leg(ctx, key, name, ylabel, title, lines, window, caption)


def _leg_speed(ctx):
    return _symmetric(
        ctx, "leg_speed", "speed", "max_speed", "leg speed [m/s]", "Leg speed", "Rate of change of leg length, m/s,"
    )


def _leg_force(ctx):
    return _symmetric(
        ctx,
        "leg_force",
        "force",
        "max_force",
        "actuator force [N]",
        "Actuator force",
        "Actuator force (positive pushes the platform away from the base), N,",
    )


def _condition(ctx):
    c = ctx.series.get("condition")
    if c is None or c.ndim != 1:
        return None
    fig, axes = _figure(height=3.0)
    ax = axes[0, 0]
    bound = ctx.limit("singularity")
    top = (
        bound * 100.0
        if bound is not None and np.isfinite(bound)
        else np.nanmax(np.where(np.isfinite(c), c, np.nan), initial=1.0)
    )
    ctx.line(ax, _clip(c, 1.0, top), color=LEG_COLOURS[0], label="condition number")
    handles = list(ax.get_lines())
    caption = "Condition number of the 6x6 force solve (Eq 15), log scale."
    if bound is not None and np.isfinite(bound):
        handles.append(ax.axhline(bound, color=_LIMIT, ls="--", lw=1.0, label="bound"))
        caption += f" Dashed: the bound {bound:.4g}; values beyond 100 times it are drawn there."
    patch = ctx.shade(ax, ctx.violation_spans("singularity"), _VIOLATION, "near singular")
    if patch is not None:
        handles.append(patch)
    ax.set_yscale("log")
    ax.set_ylabel("condition number")
    ax.grid(True, alpha=0.3, which="both")
    _finish(fig, ax, handles)
    return Plot("condition", "Nearness to a singular pose", caption, fig)


def _envelope(u):
    """The leg nearest its limit at each instant of a per-leg utilisation (n, 6); (n,) as it is."""
    if u.ndim != 2:
        return u
    with np.errstate(invalid="ignore"):
        finite = np.where(np.isnan(u), -np.inf, u)
        return np.where(np.all(np.isnan(u), axis=1), np.nan, finite.max(axis=1))


def _utilisation(ctx):
    if not ctx.utilisation:
        return None
    names = [n for n in dict.fromkeys([*ctx.limits, *ctx.utilisation]) if n in ctx.utilisation]
    fig, axes = _figure()
    ax = axes[0, 0]
    top, unbounded = 1.0, False
    colours = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
    for i, name in enumerate(names):
        u = _envelope(ctx.utilisation[name])
        ctx.line(ax, 100.0 * _clip(u, UTIL_FLOOR, np.inf), color=colours[i % len(colours)], label=name)
        top = max(top, float(np.nanmax(np.where(np.isfinite(u), u, np.nan), initial=0.0)))
        unbounded |= bool(np.any(np.isposinf(u)))
    handles = list(ax.get_lines())
    handles.append(ax.axhline(100.0, color=_VIOLATION, ls="--", lw=1.0, label="limit (100%)"))
    spans = [(v.t_start, v.t_end) for v in ctx.violations]
    patch = ctx.shade(ax, spans, _VIOLATION, "any violation")
    if patch is not None:
        handles.append(patch)
    ax.set_ylabel("utilisation [%]")
    ax.set_yscale("log")
    # the whole range on a log axis: nothing above is cut off; an infinite value (a singular
    # pose) is drawn at the top, and the caption says so
    ax.set_ylim(100.0 * UTIL_FLOOR, 100.0 * max(1.5, 1.3 * top))
    if unbounded:
        for name in names:
            ctx.clipped(ax, 100.0 * np.nan_to_num(_envelope(ctx.utilisation[name]), nan=0.0, posinf=np.inf),
                        -np.inf, 100.0 * max(1.5, 1.3 * top))  # fmt: skip
    ax.grid(True, alpha=0.3, which="both")
    _finish(fig, ax, handles)
    caption = (
        "Utilisation of each limit over time (value / limit; for stroke the excursion "
        "from mid-stroke over the limit), for per-leg limits the leg nearest its limit at "
        f"each instant, on a log scale from {100 * UTIL_FLOOR:g}% (lower values are drawn there) "
        "to above the largest: nothing is cut off at the top. Shaded: intervals where any limit is exceeded."
    )
    return Plot("utilisation", "Utilisation of the limits", caption, fig)


# --- cue input against platform output -------------------------------------

_AXIS_OF = {"roll": 0, "pitch": 1, "yaw": 2, "x": 0, "y": 1, "z": 2, "p": 0, "q": 1, "r": 2}


def _event_spans(ctx, prefixes, row):
    out = []
    for e in ctx.events:
        ch = str(e["channel"])
        if any(ch.startswith(p) for p in prefixes) and _AXIS_OF.get(ch.rsplit("_", 1)[-1]) == row:
            out.append((e["t_start"], e["t_end"]))
    return out


def _rotational_cue(ctx):
    rpy, rpy_p = ctx.series.get("rpy"), ctx.series.get("rpy_platform")
    if rpy is None and rpy_p is None:
        return None
    fig, axes = _figure(3, 1, height=6.0)
    handles = {}
    for row, name in enumerate(("roll", "pitch", "yaw")):
        ax = axes[row, 0]
        if rpy is not None and rpy.ndim == 2 and rpy.shape[1] == 3:
            ctx.line(ax, rpy[:, row] * _RAD2DEG, color="#1f77b4", label="flight attitude")
        if rpy_p is not None and rpy_p.ndim == 2 and rpy_p.shape[1] == 3:
            ctx.line(ax, rpy_p[:, row] * _RAD2DEG, color="#ff7f0e", label="platform attitude")
        patch = ctx.shade(ax, _event_spans(ctx, ("tilt_", "attitude_", "body_rate_"), row), _EVENT, "cue clipped")
        handles.update({h.get_label(): h for h in ax.get_lines()})
        if patch is not None:
            handles[patch.get_label()] = patch
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(True, alpha=0.3)
    _finish(fig, axes[-1, 0], list(handles.values()))
    caption = (
        "Rotational cue: the flight's attitude (roll, pitch, yaw, ZYX Euler w.r.t. NED) "
        "against the platform's attitude in the base frame, deg. Shaded: intervals "
        "where the cueing clipped a tilt, attitude or body-rate channel of that axis."
    )
    return Plot("rotational_cue", "Cue input against platform output: attitude", caption, fig)


def _translational_cue(ctx):
    f, p = ctx.series.get("f_body"), ctx.series.get("p_base")
    ok = [a is not None and a.ndim == 2 and a.shape[1] == 3 for a in (f, p)]
    if not any(ok):
        return None
    fig, axes = _figure(3, 2, height=6.0)
    handles = {}
    for row, name in enumerate("xyz"):
        axf, axp = axes[row, 0], axes[row, 1]
        if ok[0]:
            ctx.line(axf, f[:, row], color="#1f77b4", label="flight specific force (body)")
            patch = ctx.shade(axf, _event_spans(ctx, ("specific_force_",), row), _EVENT, "cue clipped")
            if patch is not None:
                handles[patch.get_label()] = patch
        if ok[1]:
            ctx.line(axp, p[:, row], color="#ff7f0e", label="platform position (base)")
        for ax in (axf, axp):
            handles.update({h.get_label(): h for h in ax.get_lines()})
            ax.grid(True, alpha=0.3)
        axf.set_ylabel(f"f_{name} [m/s^2]")
        axp.set_ylabel(f"p_{name} [m]")
    axes[-1, 0].set_xlabel("t [s]")
    _finish(fig, axes[-1, 1], list(handles.values()))
    caption = (
        "Translational cue: the flight's specific force in the body frame (left, m/s^2; "
        "at rest, level, f_z = -g) against the platform's position in the base frame "
        "(right, m; z down, so the platform sits at negative z). Shaded: intervals where "
        "the cueing clipped the specific-force channel of that axis."
    )
    return Plot("translational_cue", "Cue input against platform output: translation", caption, fig)


def _perceived(ctx):
    """Per channel, the perceived vehicle against the perceived platform, with the threshold band."""
    if ctx.fidelity is None or ctx.perceived is None:
        return None
    chans = fid.channels(ctx.fidelity.fidelity)
    if list(chans)[:6] != list(fid.CHANNELS):
        return None
    vehicle, platform = ctx.perceived
    fig, axes = _figure(3, 2, height=6.6)
    handles = {}
    for j, key in enumerate(fid.CHANNELS):
        ax = axes[j % 3, j // 3]
        name, unit, k = fid.CHANNELS[key]
        c = chans[key]
        centre, thr = fid.rest_value(ctx.fidelity, key), float(c.threshold)
        band = ax.axhspan((centre - thr) * k, (centre + thr) * k, color="#999999", alpha=0.25, lw=0,
                          label="below the perception threshold")  # fmt: skip
        ctx.line(ax, vehicle[:, j] * k, color="#1f77b4", label="perceived vehicle")
        ctx.line(ax, platform[:, j] * k, color="#ff7f0e", label="perceived platform")
        handles.update({h.get_label(): h for h in ax.get_lines()})
        handles[band.get_label()] = band
        ax.set_ylabel(f"{key} [{unit}]")
        ax.set_title(f"{name}: {c.rms_error_thr:.2f} x threshold rms", fontsize="small", loc="left")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    _finish(fig, axes[-1, 1], list(handles.values()))
    caption = (
        "Perceived motion at the scale audited: the flight's and the platform's motion through the same "
        "vestibular model (canals on the body rates, left, deg/s; otoliths on the specific force, right, m/s^2), "
        f"perception set {ctx.fidelity.params.name}. Grey band: within the perception "
        "threshold of what the model perceives at rest (0, and on f_z the otolith gain times -g), where a cue "
        "is not felt. Each title gives the channel's RMS perceived error over its threshold (rms_error_thr)."
    )
    return Plot("perceived", "Perceived motion: vehicle against platform", caption, fig)
