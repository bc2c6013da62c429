"""The Markdown report: GitHub-flavoured, sized for a CI job summary.

Append it to ``$GITHUB_STEP_SUMMARY`` (or a merge-request note): a status
line, the limits table, the worst violations, the suggested scale and the
warnings. Long listings are capped so the summary stays far below the
1 MiB a job summary may hold.
"""

from auditor.audit.result import AuditResult, SuggestedScale
from reports import _felt as felt
from reports import formatting as f

_ICON = {"pass": "\u2705", "fail": "\u274c"}


def to_markdown(result, *, max_violations: int = 20, max_events: int = f.MAX_EVENTS, max_gaps: int = f.MAX_GAPS) -> str:
    """The Markdown report of an audit.

    Parameters
    ----------
    result : AuditResult or Mapping
        The audit, or its report dict (read back with
        :meth:`AuditResult.from_dict`, validated by the schema).
    max_violations : int, optional
        Violations listed (worst first); the rest are counted per limit.
    max_events : int, optional
        Cue events listed in a collapsed section; the rest are counted.
    max_gaps : int, optional
        Gaps in the log listed (in time order); the rest are counted.

    Returns
    -------
    text : str
        GitHub-flavoured Markdown, ending in a newline. The limits table's
        header is ``| limit | worst | limit | utilisation | leg | t [s] |``
        and each limit is one row, in report order.
    """
    r = f.result_of(result)
    verdict = r.verdict.value
    violations = r.violations
    counts = f.count_by_limit(violations)
    limits = f.ordered_limits(r)

    faith = f" (not faithful: {esc(', '.join(map(str, r.not_faithful)))})" if r.not_faithful else ""
    out = [f"## {_ICON[verdict]} auditor check: **{verdict.upper()}**{faith}".replace("  ", " "), ""]
    meta = [f"{k}: {_code(v) if k in ('log', 'platform', 'cueing') else esc(v)}" for k, v in f.source_line(r)]
    out += [" \u00b7 ".join(meta), ""]
    out += _gaps(r.gap_dicts(), max_gaps)

    out += [
        "### Limits",
        "",
        "| limit | worst | limit | utilisation | leg | t [s] |",
        "|:---|---:|---:|---:|---:|---:|",
    ]
    for k, s in limits:
        unit = f.unit_of(k, s)
        util = f.percent(f.reported(s.utilisation))
        if f.status(k, s, counts) == "FAIL":
            util = f"**{util}** \u274c"
        out.append(
            _row(
                [
                    k,
                    f.quantity(f.reported(s.worst), unit),
                    f.quantity(f.reported(s.limit), unit),
                    util,
                    f.leg(s.leg),
                    f.seconds(s.t),
                ]
            )
        )
    note = f.stroke_note(r)
    if note:
        out += ["", f"_{esc(note[0].upper() + note[1:])}._"]
    out.append("")

    if violations:
        shown, rest = f.capped(f.each_limit_first(violations), max_violations)
        per = ", ".join(f"{k} {n}" for k, n in counts.items())
        out += [
            f"### Violations ({len(violations)}: {per})",
            "",
            "| limit | leg | start [s] | end [s] | peak at [s] | peak | limit | utilisation | channel |",
            "|:---|---:|---:|---:|---:|---:|---:|---:|:---|",
        ]
        out += [_row(f.violation_row(v)) for v in shown]
        if rest:
            out += ["", f"_{esc(f.rest_note(rest))}_"]
        out.append("")
    else:
        out += ["No violations.", ""]

    out += ["### Suggested scale", ""] + _scale(r.suggested_scale) + [""]
    out += _fidelity(r)

    events = f.events_in_time(r.events)
    if events:
        shown, rest = f.capped(events, max_events)
        out += [
            f"<details><summary>Cue events ({len(events)})</summary>",
            "",
            "| " + " | ".join(f.EVENT_HEADERS) + " |",
            "|:---|:---|---:|---:|---:|---:|:---|",
        ]
        out += [_row(f.event_row(e)) for e in shown]
        if rest:
            out += ["", f"_{esc(f.rest_note(rest, 'events', key='kind'))}_"]
        out += ["", "</details>", ""]

    warnings = r.warnings
    out += ["### Warnings", ""]
    out += [f"- \u26a0\ufe0f {esc(str(w))}" for w in warnings] if warnings else ["None."]
    return "\n".join(out) + "\n"


def _gaps(gaps: list, cap: int) -> list[str]:
    """The gaps in the log, not audited: a line and a short table (none: nothing)."""
    if not gaps:
        return []
    shown, rest = f.capped(gaps, cap)
    total = f.gap_total(gaps)
    out = [
        f"**Not audited: {len(gaps)} gap{'s' * (len(gaps) != 1)} in the log** ({total:.1f} s). {esc(f.GAP_NOTE)}",
        "",
        "| " + " | ".join(f.GAP_HEADERS) + " |",
        "|---:|---:|---:|---|",
    ]
    out += [_row(f.gap_row(g)) for g in shown]
    if rest:
        out += ["", f"_... and {len(rest)} more gaps_"]
    return out + [""]


def _fidelity(r: AuditResult) -> list[str]:
    """The fidelity section: the sentence, what it means, and a table per scale (none in an older report)."""
    fid = r.fidelity
    if fid is None:
        return []
    out = ["### Fidelity", "", esc(felt.sentence(fid, r.scale)) + ".", "", f"_{esc(felt.meaning(fid))}._", ""]
    parts = [(f"At the scale audited, {f.scale(r.scale)}", fid.fidelity)]
    if fid.at_suggested is not None:
        parts.append((f"At the suggested scale, {f.scale(fid.suggested_scale)}", fid.at_suggested))
    for title, part in parts:
        out += [
            f"{title}: mean RMS error / threshold {f.num(part.total_thr, 3)}, cues felt {felt.pct(part.cues_felt_pct)}",
            "",
        ]
        out += ["| " + " | ".join(felt.HEADERS) + " |", "|:---|" + "---:|" * (len(felt.HEADERS) - 1)]
        out += [_row(felt.row(k, c)) for k, c in felt.channels(part)]
        out.append("")
    return out


def _scale(s: SuggestedScale) -> list[str]:
    sentence = f.scale_sentence(s)
    if sentence.option is None:
        lines = [f"**{sentence.value}**: {sentence.meaning}."]
    else:
        lines = [f"**{sentence.value}**: pass `{sentence.option}` {sentence.meaning}."]
    parts = [f"{name} {k}" for name, k in sentence.channels]
    if parts:
        lines.append(f"One channel alone: {', '.join(parts)}.")
    lines += [f"- {esc(str(n))}" for n in s.notes]
    return lines


def esc(text) -> str:
    """``text`` safe inside a Markdown paragraph or table cell.

    Escapes what GitHub would read as markup (``| * _ ` [ ] < >``) and
    joins lines, so a warning can never break a table or inject HTML.
    """
    text = str(text).replace("\r", " ").replace("\n", " ").replace("\\", "\\\\")
    for ch in "|*_`[]":
        text = text.replace(ch, "\\" + ch)
    return text.replace("<", "&lt;").replace(">", "&gt;")


def _code(text) -> str:
    """Inline code for names and paths (backticks cannot be escaped in it)."""
    text = str(text).replace("`", "'").replace("|", "\\|").replace("\n", " ")
    return f"`{text}`"


def _row(cells) -> str:
    return "| " + " | ".join(esc(c) if "**" not in str(c) else str(c) for c in cells) + " |"
