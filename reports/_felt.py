"""The fidelity in words and tables, for the text, Markdown and JUnit reports.

Nothing here scores anything: every number is the result's
:class:`~auditor.audit.result.AuditFidelity` (the report's ``fidelity``,
docs/reports.md). A *cue* is a sample where
the flight's motion, as the perception model perceives it, is above the
channel's perception threshold; ``cues_felt_pct`` is the % of those the
platform's motion is felt at too, the same way.
"""

from typing import TYPE_CHECKING

from auditor.audit.result import AuditFidelity
from reports import formatting as f

if TYPE_CHECKING:
    from perception import ChannelFidelity, Fidelity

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


def channels(part: "Fidelity") -> list[tuple[str, "ChannelFidelity"]]:
    """The channels of a fidelity (at one scale) in :data:`CHANNELS` order."""
    got = dict(part.channels)
    return [(k, got[k]) for k in CHANNELS if k in got]


def worst(part: "Fidelity") -> str | None:
    """The channel that adds most to ``total_thr`` (largest ``rms_error_thr``); None without channels."""
    scored = [(c.rms_error_thr or 0.0, k) for k, c in channels(part)]
    return max(scored)[1] if scored else None


def _worst_words(k: str, c: "ChannelFidelity") -> str:
    """What goes wrong on the worst channel, in words."""
    label = CHANNELS[k][0]
    if c.cues_felt_pct is not None:
        what = f"{pct(100.0 - c.cues_felt_pct)} of its cues not felt"
    else:
        what = "no cue in the flight"
    if c.false_cue_pct:
        what += f", a false cue {pct(c.false_cue_pct)} of the time"
    return f"{label}, {what}, RMS error {f.num(c.rms_error_thr, 3)} x its threshold"


def sentence(fid: AuditFidelity, scale=None) -> str:
    """The terminal's line: cues felt at this scale (``scale``, the one audited) and at the suggested one,
    and the worst channel."""
    at = fid.at_suggested
    felt = fid.fidelity.cues_felt_pct
    head = "the flight has no motion cue above the perception thresholds"
    if felt is not None:
        head = f"the pilot feels {pct(felt)} of the flight's motion cues at this scale"
    if at is not None:
        if scale is not None and fid.suggested_scale == scale:
            head += " (the suggested scale is this one)"
        else:
            head += f", {pct(at.cues_felt_pct)} at the suggested {f.scale(fid.suggested_scale)}"
    k = worst(fid.fidelity)
    if k is not None:
        head += f"; worst: {_worst_words(k, dict(channels(fid.fidelity))[k])}"
    return f"Fidelity: {head}"


def meaning(fid: AuditFidelity) -> str:
    """What the line's numbers mean, and the overall score."""
    return (
        "a cue is a sample where the flight's motion, as perceived by the model "
        f"({fid.params.name}), is above the perception threshold; felt: the platform's is too, the same way. "
        f"Mean RMS error over the six channels: {f.num(fid.fidelity.total_thr, 3)} x threshold (total_thr)"
    )


def row(k: str, c: "ChannelFidelity") -> list[str]:
    """A channel's cells under :data:`HEADERS`, in display units (deg/s, m/s^2)."""
    label, unit, factor = CHANNELS[k]

    def q(x) -> str:
        return "-" if x is None else f.quantity(float(x) * factor, unit, 3)

    corr = c.correlation
    return [
        label,
        q(c.rms_error),
        q(c.threshold),
        f.num(c.rms_error_thr, 3),
        q(c.peak_error),
        "-" if corr is None else f"{float(corr):.2f}",
        pct(c.error_above_thr_pct),
        pct(c.false_cue_pct),
        pct(c.missing_cue_pct),
        pct(c.cues_felt_pct),
    ]


def properties(fid: AuditFidelity | None) -> list[tuple[str, object]]:
    """``(name, value)`` pairs for JUnit: the set, the head point, the totals and every channel's numbers (SI,
    ``"null"`` where the JSON has null), then the same at the suggested scale; none for a result without
    fidelity."""
    if fid is None:
        return []
    out: list[tuple[str, object]] = [
        ("fidelity.perception", fid.params.name),
        ("fidelity.head_point_m", " ".join(f.num(x, 6) for x in fid.head_point)),
    ]

    def numbers(prefix: str, part: "Fidelity") -> list[tuple[str, object]]:
        got: list[tuple[str, object]] = [
            (f"{prefix}.total_thr", part.total_thr),
            (f"{prefix}.cues_felt_pct", part.cues_felt_pct),
        ]
        for k, c in channels(part):
            got += [(f"{prefix}.{k}.{m}", getattr(c, m)) for m in METRICS]
        return [(name, "null" if v is None else v) for name, v in got]

    out += numbers("fidelity", fid.fidelity)
    if fid.at_suggested is not None:
        out.append(("fidelity.at_suggested.scale", fid.suggested_scale))
        out += numbers("fidelity.at_suggested", fid.at_suggested)
    return out
