"""Formatting shared by every report: numbers, units, ordering, caps.

Every renderer reads the typed result (:class:`~auditor.audit.result.AuditResult`);
a saved JSON report is read back with :meth:`AuditResult.from_dict` (validated
by the schema) and renders the same. Every number a renderer shows is one the
JSON report holds: :func:`reported` turns a non-finite value into the null
the report writes ("inf" in the tables). Nothing here computes a new
quantity: it orders, counts and formats what the result holds.
"""

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from decimal import ROUND_FLOOR, Decimal
from enum import Enum

from auditor.audit.result import (
    LIMIT_NAMES,
    LIMIT_UNITS,
    OLDER_REPORT_DEFAULTS,
    AuditResult,
    LimitSummary,
    ScaleStatus,
    SuggestedScale,
    Violation,
)

#: Violations listed in full in the text and Markdown reports; the rest
#: are counted.
MAX_VIOLATIONS = 10

#: Cue events listed in full; the rest are counted.
MAX_EVENTS = 10

#: Gaps in the log listed in the Markdown and HTML tables; the rest are counted.
MAX_GAPS = 50

# Non-ASCII characters that warnings or names may carry, spelt in ASCII.
_ASCII = {
    "\u00b0": " deg",
    "\u00b2": "^2",
    "\u00b3": "^3",
    "\u00b5": "u",
    "\u03bc": "u",
    "\u2013": "-",
    "\u2014": "-",
    "\u2212": "-",
    "\u2018": "'",
    "\u2019": "'",
    "\u201c": '"',
    "\u201d": '"',
    "\u2026": "...",
    "\u00d7": "x",
    "\u2264": "<=",
    "\u2265": ">=",
    "\u00b1": "+/-",
}


def result_of(result) -> AuditResult:
    """The typed result a renderer reads: an audit's result, or a report dict read back.

    Parameters
    ----------
    result : AuditResult or Mapping
        An audit result, or a report already turned into a dict (for
        example a JSON report read back).

    Returns
    -------
    AuditResult
        ``result`` itself, or :meth:`AuditResult.from_dict` of the dict.

    Raises
    ------
    auditor.core.errors.ShapeError
        A dict that is not an ``auditor.report/1`` report (its schema, and
        the checks of the result's parts).
    TypeError
        If ``result`` is neither.
    """
    if isinstance(result, AuditResult):
        return result
    if isinstance(result, Mapping):
        return AuditResult.from_dict(result)
    raise TypeError(f"expected an AuditResult or a report dict, got {type(result).__name__}")


def reported(x: float) -> float | None:
    """A value as the JSON report holds it: a non-finite one is null (unbounded), shown as "inf"."""
    x = float(x)
    return x if math.isfinite(x) else None


def ordered_limits(result: AuditResult) -> list[tuple[str, LimitSummary]]:
    """The result's limit summaries in :data:`LIMIT_NAMES` order."""
    return [(k, result.limits[k]) for k in LIMIT_NAMES if k in result.limits]


def limit_names_with_violations(result: AuditResult) -> list[str]:
    """Every limit that is summarised or violated, in report order."""
    names = [k for k, _ in ordered_limits(result)]
    for v in result.violations:
        if v.limit.value not in names:
            names.append(v.limit.value)
    return names


def count_by_limit(items: Iterable, key: str = "limit") -> dict[str, int]:
    """How many items there are per value of ``key``, in first-seen order.

    ``items`` are records (a violation, an event: the attribute ``key``) or
    report dicts (the key ``key``, as a service's page reads them); an enum
    counts under its string.
    """
    counts: dict[str, int] = {}
    for it in items:
        k = it[key] if isinstance(it, Mapping) else getattr(it, key)
        k = k.value if isinstance(k, Enum) else k
        counts[k] = counts.get(k, 0) + 1
    return counts


def _severity(v: Violation) -> float:
    u = reported(v.utilisation)
    return math.inf if u is None else u


def worst_first(violations: Iterable[Violation]) -> list[Violation]:
    """Violations by utilisation, largest first (unbounded first of all).

    Ties keep time order, so the listing is stable.
    """
    return sorted(violations, key=lambda v: (-_severity(v), v.t_start))


def each_limit_first(violations: Iterable[Violation], by: tuple[str, ...] = ("limit",)) -> list[Violation]:
    """The worst violation of each limit (or of each value of the keys ``by``) first, worst
    of them first, then the rest, worst first.

    A listing cut at its first rows then shows every limit that failed: the
    20 worst of the sample are all speed, and its stroke failure would not show.
    """
    ranked = worst_first(violations)
    seen: set = set()
    heads = []
    for i, v in enumerate(ranked):
        key = tuple(getattr(v, k) for k in by)
        if key not in seen:
            seen.add(key)
            heads.append(i)
    first = set(heads)
    return [ranked[i] for i in heads] + [v for i, v in enumerate(ranked) if i not in first]


def capped(items, cap: int) -> tuple[list, list]:
    """Split ``items`` into the first ``cap`` and the rest."""
    items = list(items)
    if cap is None or cap < 0:
        return items, []
    return items[:cap], items[cap:]


def rest_note(rest, what="violations", key="limit") -> str:
    """ "... and 12 more violations (speed 10, force 2)", or "" if none."""
    if not rest:
        return ""
    counts = ", ".join(f"{k} {n}" for k, n in count_by_limit(rest, key).items())
    return f"... and {len(rest)} more {what} ({counts})"


def num(x, digits: int = 4) -> str:
    """A value to ``digits`` significant figures; None (unbounded) is "inf"."""
    if x is None:
        return "inf"
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def quantity(x, unit: str, digits: int = 4) -> str:
    """A value with its unit: "0.1523 m", "inf N", "12.3" (no unit)."""
    s = num(x, digits)
    return f"{s} {unit}" if unit else s


def unit_of(name: str, summary: LimitSummary | None = None) -> str:
    """The unit of a limit: the summary's own, else :data:`LIMIT_UNITS`."""
    return summary.spec.unit if summary is not None else LIMIT_UNITS[name]


def percent(u) -> str:
    """A utilisation as a percentage: 0.873 -> "87.3%", None -> "inf"."""
    if u is None:
        return "inf"
    u = float(u)
    if not math.isfinite(u):
        return num(u)
    pct = 100.0 * u
    return f"{pct:.1f}%" if abs(pct) < 1e4 else f"{pct:.3g}%"


def seconds(t) -> str:
    """A time in s to the millisecond; None is "-"."""
    return "-" if t is None else f"{float(t):.3f}"


def leg(leg_no) -> str:
    """A 1-based leg, or "-" where no leg applies."""
    return "-" if leg_no is None else str(leg_no)


def scale(k) -> str:
    """A suggested scale to 3 significant figures, rounded down.

    The value shown is one a user passes to ``--scale``; rounding it up
    could turn a passing scale into a failing one, so it is cut, never
    rounded up (0.41796875 -> "0.417", 2/3 -> "0.666"). The scale is
    found to 1%, so 3 figures lose nothing. None is "none".
    """
    if k is None:
        return "none"
    k = float(k)
    if not math.isfinite(k) or k <= 0:
        return num(k)
    d = Decimal(repr(k))
    e = d.adjusted() - 2  # exponent of the third significant figure
    cut = d.scaleb(-e).to_integral_value(rounding=ROUND_FLOOR).scaleb(e)
    return format(cut.normalize(), "f")


@dataclass(frozen=True)
class ScaleSentence:
    """What every report says about the suggested scale, before markup.

    Attributes
    ----------
    value : str
        "none" (no scale passes), "not searched" (``--no-suggest``), "1"
        (full scale passes) or the scale to pass (:func:`scale`).
    meaning : str
        What the value means: "no cue scale in (0, 1] passes" (and why, when
        the report says), "the search was not run (--no-suggest)", "the cue
        passes at full scale", or, for a scale to pass, "for a run that passes".
    option : str or None
        The option to pass, ``--scale 0.417``; None for "none" and "1".
    channels : list of (str, str)
        ``("translational", "0.6")``, ``("rotational", ...)``: each channel
        scaled alone, where the search found one.
    """

    value: str
    meaning: str
    option: str | None
    channels: list[tuple[str, str]]


def stroke_note(result: AuditResult) -> str | None:
    """What the stroke row's numbers are: an excursion, and the leg length it means."""
    s = result.limits.get("stroke")  # summarised unless a result made in Python leaves it out
    if s is None or reported(s.worst) is None:
        return None
    act = result.info.actuator
    text = f"stroke is the excursion from mid-stroke: worst {num(s.worst)} m"
    if s.leg_length is not None:
        text += f", leg {s.leg} at {num(s.leg_length)} m long"
    if "min_length" in act and "max_length" in act:
        lo, hi = float(act["min_length"]), float(act["max_length"])
        text += f" (legs {num(lo)}..{num(hi)} m, mid-stroke {num(0.5 * (lo + hi))} m)"
    return text + f", against {num(reported(s.limit))} m"


def verdict(result: AuditResult | Mapping) -> str:
    """The verdict as the first line shows it: ``PASS``, ``FAIL``, or with why the audit
    may not have seen the flight, ``PASS (not faithful: attitude 9.8 Hz, 0.36 s of data)``.

    A report dict is read as it is (a service's page shows a stored report's verdict without
    reading the whole report back)."""
    if isinstance(result, Mapping):
        word = str(result["verdict"]).upper()
        reasons = result.get("not_faithful", OLDER_REPORT_DEFAULTS["not_faithful"])
    else:
        word, reasons = result.verdict.value.upper(), result.not_faithful
    return f"{word} (not faithful: {', '.join(map(str, reasons))})" if reasons else word


def scale_sentence(suggested: SuggestedScale | Mapping) -> ScaleSentence:
    """The suggested-scale sentence of a result's suggested scale (or a report's ``suggested_scale``
    record, :meth:`SuggestedScale.from_dict`)."""
    if isinstance(suggested, Mapping):
        suggested = SuggestedScale.from_dict(suggested)
    k = suggested.overall
    status = suggested.status  # None: a report written before it was added
    if status is ScaleStatus.NOT_SEARCHED:
        value, meaning, option = "not searched", "the search was not run (--no-suggest)", None
    elif k is None:
        why = {
            ScaleStatus.FAILS_AT_HOME: ": the platform exceeds a limit at home, with no motion",
            ScaleStatus.NONE_ABOVE_FLOOR: ", down to the lowest scale searched",
        }.get(status, "") if status is not None else ""  # fmt: skip
        value, meaning, option = "none", "no cue scale in (0, 1] passes" + why, None
    elif float(k) >= 1.0:
        value, meaning, option = "1", "the cue passes at full scale", None
    else:
        value = scale(k)
        meaning, option = "for a run that passes", f"--scale {value}"
    pairs = (("translational", suggested.translational), ("rotational", suggested.rotational))
    channels = [(name, scale(x)) for name, x in pairs if x is not None]
    return ScaleSentence(value, meaning, option, channels)


def status(name: str, summary: LimitSummary, counts: Mapping[str, int]) -> str:
    """ "FAIL" if the limit has violations or a utilisation above 1 (or unbounded), else "ok"."""
    u = reported(summary.utilisation)
    over = u is None or u > 1.0
    return "FAIL" if counts.get(name, 0) or over else "ok"


def channel(v: Violation) -> str:
    """The cue channel blamed for a violation, "-" if none."""
    return "-" if v.channel is None else v.channel.value


def source_line(result: AuditResult) -> list[tuple[str, str]]:
    """(label, value) pairs naming what was audited, for report headers."""
    out = []
    info = result.info
    for key, rec in (("log", info.log), ("platform", info.platform), ("cueing", info.cueing)):
        if rec is not None:
            path = rec.details.get("path")  # a free-form key of the record, in no schema
            name = rec.name or rec.source or path
            src = rec.source or path
            if name and src and src != name:
                out.append((key, f"{name} ({src})"))
            elif name:
                out.append((key, str(name)))
    out.append(("model", str(result.model)))
    out.append(("cue scale", num(result.scale, 6)))
    out.append(("samples", str(result.samples)))
    out.append(("duration", f"{result.duration_s:.3f} s"))
    if result.gaps:
        out.append(("gaps", gap_summary(result.gap_dicts())))
    if len(result.boots) > 1:
        out.append(("boots", boot_summary(result.boots)))
    if info.auditor_version:
        out.append(("auditor", str(info.auditor_version)))
    return out


#: Gaps spelt out in the one-line summary; the rest are counted.
GAPS_LISTED = 2


def gap_span(g: Mapping) -> str:
    """ "12.300-45.600 s": one gap's times (:meth:`AuditResult.gap_dicts`), and "(reboot)" after
    them when a reboot made it."""
    return f"{seconds(g['t_start'])}-{seconds(g['t_end'])} s" + (" (reboot)" * (g.get("cause") == "reboot"))


def gap_cause(g: Mapping) -> str:
    """ "reboot", "no samples of attitude, rates", or "-" for a gap whose flight does not say (``cause``
    and ``quantities`` are optional)."""
    cause = g.get("cause")
    if cause == "reboot":
        return "reboot"
    if cause == "no_samples":
        quantities = g.get("quantities")
        return "no samples" + (f" of {', '.join(quantities)}" if quantities else "")
    return "-"


#: How a boot was placed (a boot's ``placed_by``), as the reports say it.
PLACED = {
    "log start": "the log's start",
    "receive clock": "placed by the receive clock",
    "one interval after the previous boot": "placed one interval after the previous boot (the pause is unknown)",
}


def boot_summary(boots) -> str:
    """One line for a report's boots when the vehicle rebooted: how many, and where each later one starts
    with what placed it ("2: boot 2 at 8.480 s, placed by the receive clock (lag jump 3.5 s, step back 0.5 s)")."""
    parts = []
    for b in list(boots)[1:]:
        ev = b["evidence"]  # its keys are optional: a first boot's is empty
        lag, step = ev.get("lag_jump_s"), ev.get("step_s")
        signs = [f"lag jump {lag:.3g} s" if x == "lag jump" and lag is not None
                 else f"step back {-step:.3g} s" if x == "step back" and step is not None
                 else x for x in ev.get("signs", ())]  # fmt: skip
        at = f"at {seconds(b['t_start_s'])} s" if b["t_start_s"] is not None else "(no sample audited)"
        how = PLACED.get(str(b["placed_by"]), f"placed by {b['placed_by']}")
        parts.append(f"boot {b['boot']} {at}, {how}" + (f" ({', '.join(signs)})" if signs else ""))
    return f"{len(boots)}: " + "; ".join(parts)


def gap_summary(gaps, listed: int = GAPS_LISTED) -> str:
    """One line for the gaps of a report: how many, how long, where.

    "2 not audited (48.8 s): 12.300-45.600 s, 80.000-95.500 s": the time in
    all of them, then each; beyond ``listed`` the rest are counted
    ("... and 4 more"), so the line fits the text summary's 100 columns.
    """
    gaps = list(gaps)
    total = gap_total(gaps)
    shown, rest = capped(gaps, listed)
    spans = ", ".join(gap_span(g) for g in shown) + (f", ... and {len(rest)} more" if rest else "")
    return f"{len(gaps)} not audited ({total:.1f} s): {spans}"


def gap_total(gaps) -> float:
    """The time in all the gaps (:meth:`AuditResult.gap_dicts`), s."""
    return sum(float(g["duration_s"]) for g in gaps)


#: What a gap means for the audit, one sentence every format shows beside the gaps.
GAP_NOTE = (
    "No samples lie in a gap, so the flight there is not audited, nor is how a replay would park or ramp "
    "the platform across it; the cue restarts from rest after each gap, as at the start of a flight."
)


#: Column headers of :func:`gap_row`.
GAP_HEADERS = ["start [s]", "end [s]", "duration [s]", "cause"]


def gap_row(g: Mapping) -> list[str]:
    """One gap as table cells (GAP_HEADERS)."""
    return [seconds(g["t_start"]), seconds(g["t_end"]), seconds(g["duration_s"]), gap_cause(g)]


def to_ascii(text: str) -> str:
    """``text`` in plain ASCII: common symbols spelt out, the rest as "?"."""
    for k, v in _ASCII.items():
        text = text.replace(k, v)
    return text.encode("ascii", "replace").decode("ascii")


#: Column headers of :func:`violation_row` and :func:`event_row`.
VIOLATION_HEADERS = ["limit", "leg", "start [s]", "end [s]", "peak at [s]", "peak", "limit", "utilisation", "channel"]
EVENT_HEADERS = ["kind", "channel", "start [s]", "end [s]", "peak", "limit", "cue"]


def violation_row(v: Violation) -> list[str]:
    """One violation as the cells every table format shows (VIOLATION_HEADERS)."""
    unit = unit_of(v.limit)
    return [
        v.limit.value,
        leg(v.leg),
        seconds(v.t_start),
        seconds(v.t_end),
        seconds(v.t_peak),
        quantity(reported(v.peak), unit),
        quantity(reported(v.limit_value), unit),
        percent(reported(v.utilisation)),
        channel(v),
    ]


def events_in_time(events: Iterable[Mapping]) -> list[Mapping]:
    """The cue events (the report's records: ``kind``, ``channel``, ``t_start``, ...) in time order."""
    return sorted(events, key=lambda e: e["t_start"])


def event_unit(e: Mapping) -> tuple[float, str]:
    """(factor, unit) a cue event's peak and limit are shown in: angles in deg, rates in
    deg/s, specific force in m/s^2 (the report's values are SI: rad, rad/s, m/s^2)."""
    kind, channel = str(e["kind"]), str(e["channel"])
    if channel.startswith("specific_force"):
        return 1.0, "m/s\u00b2"
    if channel.startswith("body_rate") or kind == "tilt_rate":
        return math.degrees(1.0), "deg/s"
    if channel.startswith(("tilt", "attitude")):
        return math.degrees(1.0), "deg"
    return 1.0, ""


def event_action(e: Mapping) -> str:
    """ "held" at its limit, "knee" (bent below it by a soft limiter), or "" (a report without it)."""
    held = e.get("held")
    return "" if held is None else "held" if held else "knee"


def event_row(e: Mapping) -> list[str]:
    """One cue event as table cells (EVENT_HEADERS), in deg, deg/s or m/s^2 with the unit."""
    k, unit = event_unit(e)
    peak, limit = e["peak"], e["limit"]
    return [
        e["kind"],
        e["channel"],
        seconds(e["t_start"]),
        seconds(e["t_end"]),
        quantity(None if peak is None else k * float(peak), unit),
        quantity(None if limit is None else k * float(limit), unit),
        event_action(e),
    ]
