"""The fidelity in words and tables, for the text, Markdown and JUnit reports.

Nothing here scores anything: every number is the report's ``fidelity``
(:meth:`AuditResult.to_dict`, docs/reports.md). A *cue* is a sample where
the flight's motion, as the perception model perceives it, is above the
channel's perception threshold; ``cues_felt_pct`` is the % of those the
platform's motion is felt at too, the same way.
"""

from collections.abc import Mapping

from reports import formatting as f

#: Channel key -> (label, display unit, factor from SI to the display unit).
CHANNELS = {
    "roll_rate": ("roll rate", "deg/s", 57.29577951308232),
    "pitch_rate": ("pitch rate", "deg/s", 57.29577951308232),
    "yaw_rate": ("yaw rate", "deg/s", 57.29577951308232),
    "fx": ("specific force x", "m/s^2", 1.0),
    "fy": ("specific force y", "m/s^2", 1.0),
    "fz": ("specific force z", "m/s^2", 1.0),
}

#: Per-channel keys, in the report's order (docs/reports.md).
METRICS = (
    "rms_error",
    "threshold",
    "rms_error_thr",
    "peak_error",
    "correlation",
    "error_above_thr_pct",
    "false_cue_pct",
    "missing_cue_pct",
    "cues_felt_pct",
)

#: The Markdown table's header cells.
HEADERS = (
    "channel",
    "RMS error",
    "threshold",
    "RMS error / thr",
    "peak error",
    "correlation",
    "error > thr",
    "false cue",
    "missing cue",
    "cues felt",
)


def pct(x) -> str:
    """A percentage already in %: 46.2 -> "46 %", 3.704 -> "3.7 %", None -> "-"."""
    if x is None:
        return "-"
    x = float(x)
    return f"{x:.0f} %" if x >= 10 or x == 0 else f"{x:.2g} %"


def channels(fid: Mapping) -> list[tuple[str, Mapping]]:
    """The channels in :data:`CHANNELS` order."""
    got = fid.get("channels") or {}
    return [(k, got[k]) for k in CHANNELS if k in got]


def worst(fid: Mapping) -> str | None:
    """The channel that adds most to ``total_thr`` (largest ``rms_error_thr``); None without channels."""
    scored = [(c.get("rms_error_thr") or 0.0, k) for k, c in channels(fid)]
    return max(scored)[1] if scored else None


def _worst_words(k: str, c: Mapping) -> str:
    """What goes wrong on the worst channel, in words."""
    label = CHANNELS[k][0]
    if c.get("cues_felt_pct") is not None:
        what = f"{pct(100.0 - c['cues_felt_pct'])} of its cues not felt"
    else:
        what = "no cue in the flight"
    if c.get("false_cue_pct"):
        what += f", a false cue {pct(c['false_cue_pct'])} of the time"
    return f"{label}, {what}, RMS error {f.num(c.get('rms_error_thr'), 3)} x its threshold"


def sentence(fid: Mapping, scale=None) -> str:
    """The terminal's line: cues felt at this scale (``scale``, the one audited) and at the suggested one,
    and the worst channel."""
    at = fid.get("at_suggested")
    felt = fid.get("cues_felt_pct")
    head = "the flight has no motion cue above the perception thresholds"
    if felt is not None:
        head = f"the pilot feels {pct(felt)} of the flight's motion cues at this scale"
    if at is not None:
        if scale is not None and at.get("scale") == scale:
            head += " (the suggested scale is this one)"
        else:
            head += f", {pct(at.get('cues_felt_pct'))} at the suggested {f.scale(at.get('scale'))}"
    k = worst(fid)
    if k is not None:
        head += f"; worst: {_worst_words(k, dict(channels(fid))[k])}"
    return f"Fidelity: {head}"


def meaning(fid: Mapping) -> str:
    """What the line's numbers mean, and the overall score."""
    name = (fid.get("perception") or {}).get("name", "?")
    return (
        "a cue is a sample where the flight's motion, as perceived by the model "
        f"({name}), is above the perception threshold; felt: the platform's is too, the same way. "
        f"Mean RMS error over the six channels: {f.num(fid.get('total_thr'), 3)} x threshold (total_thr)"
    )


def row(k: str, c: Mapping) -> list[str]:
    """A channel's cells under :data:`HEADERS`, in display units (deg/s, m/s^2)."""
    label, unit, factor = CHANNELS[k]

    def q(x) -> str:
        return "-" if x is None else f.quantity(float(x) * factor, unit, 3)

    corr = c.get("correlation")
    return [
        label,
        q(c.get("rms_error")),
        q(c.get("threshold")),
        f.num(c.get("rms_error_thr"), 3),
        q(c.get("peak_error")),
        "-" if corr is None else f"{float(corr):.2f}",
        pct(c.get("error_above_thr_pct")),
        pct(c.get("false_cue_pct")),
        pct(c.get("missing_cue_pct")),
        pct(c.get("cues_felt_pct")),
    ]


def properties(fid: Mapping) -> list[tuple[str, object]]:
    """``(name, value)`` pairs for JUnit: the set, the head point, the totals and every channel's numbers (SI,
    ``"null"`` where the JSON has null), then the same at the suggested scale; none for a report without
    fidelity."""
    if not fid:
        return []
    out: list[tuple[str, object]] = [
        ("fidelity.perception", (fid.get("perception") or {}).get("name")),
        ("fidelity.head_point_m", " ".join(f.num(x, 6) for x in fid.get("head_point") or [])),
    ]

    def numbers(prefix: str, part: Mapping) -> list[tuple[str, object]]:
        got: list[tuple[str, object]] = [
            (f"{prefix}.total_thr", part.get("total_thr")),
            (f"{prefix}.cues_felt_pct", part.get("cues_felt_pct")),
        ]
        for k, c in channels(part):
            got += [(f"{prefix}.{k}.{m}", c.get(m)) for m in METRICS]
        return [(name, "null" if v is None else v) for name, v in got]

    out += numbers("fidelity", fid)
    at = fid.get("at_suggested")
    if at is not None:
        out += [("fidelity.at_suggested.scale", at.get("scale")), *numbers("fidelity.at_suggested", at)]
    return out
