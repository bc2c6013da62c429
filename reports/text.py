"""The terminal summary: verdict, a row per limit, violations, scale, warnings.

Plain ASCII, no line longer than :data:`WIDTH` columns, so it reads the same
in a terminal, a CI log and an email.
"""

import textwrap

from auditor.audit.result import SuggestedScale
from reports import _felt as felt
from reports import formatting as f

#: Longest line the summary writes.
WIDTH = 100


def to_text(result, *, max_violations: int = f.MAX_VIOLATIONS, max_events: int = f.MAX_EVENTS) -> str:
    """The terminal summary of an audit.

    Parameters
    ----------
    result : AuditResult or Mapping
        The audit, or its report dict (read back with
        :meth:`AuditResult.from_dict`, validated by the schema).
    max_violations : int, optional
        Violations listed (worst first); the rest are counted per limit.
    max_events : int, optional
        Cue events listed (in time order); the rest are counted per kind.

    Returns
    -------
    text : str
        Plain ASCII, lines of at most :data:`WIDTH` characters, ending in a
        newline.
    """
    r = f.result_of(result)
    counts = f.count_by_limit(r.violations)
    limits = f.ordered_limits(r)
    failed = [k for k, s in limits if f.status(k, s, counts) == "FAIL"]
    n_viol = len(r.violations)

    head = f"auditor check: {f.verdict(r)}"
    if failed:
        head += f" - {', '.join(failed)} exceeded, {n_viol} violation{'s' * (n_viol != 1)}"
    elif r.passed:
        head += " - every limit holds"
    lines = [head]
    pairs = f.source_line(r)
    width = max((len(k) for k, _ in pairs), default=0)
    lines += [f"  {k.ljust(width)}  {v}" for k, v in pairs]

    lines += ["", "Limits"]
    rows = [
        [
            k,
            f.status(k, s, counts),
            f.quantity(f.reported(s.worst), f.unit_of(k, s)),
            f.quantity(f.reported(s.limit), f.unit_of(k, s)),
            f.percent(f.reported(s.utilisation)),
            f.leg(s.leg),
            f.seconds(s.t),
            str(counts.get(k, 0)),
        ]
        for k, s in limits
    ]
    lines += _table(
        ["limit", "status", "worst", "limit", "utilisation", "leg", "t [s]", "violations"], rows, right={4, 5, 6, 7}
    )
    note = f.stroke_note(r)
    if note:
        lines += textwrap.wrap(note, WIDTH, initial_indent="  ", subsequent_indent="  ")

    violations = f.each_limit_first(r.violations)
    if violations:
        shown, rest = f.capped(violations, max_violations)
        lines += ["", f"Violations ({n_viol}: the worst of each limit, then worst first)"]
        rows = [f.violation_row(v) for v in shown]
        lines += _table(f.VIOLATION_HEADERS, rows, right={1, 2, 3, 4, 7})
        if rest:
            lines.append("  " + f.rest_note(rest))

    lines += [""] + _scale_lines(r.suggested_scale)

    fid = r.fidelity
    if fid is not None:
        lines.append("")
        lines += textwrap.wrap(felt.sentence(fid, r.scale), WIDTH, subsequent_indent="  ")
        lines += textwrap.wrap(felt.meaning(fid), WIDTH, initial_indent="  ", subsequent_indent="  ")

    events = f.events_in_time(r.events)
    if events:
        shown, rest = f.capped(events, max_events)
        lines += ["", f"Cue events ({len(events)})"]
        rows = [f.event_row(e) for e in shown]
        lines += _table(f.EVENT_HEADERS, rows, right={2, 3, 4, 5})
        if rest:
            lines.append("  " + f.rest_note(rest, "events", key="kind"))
        lines.append("  cue: held at its limit, or bent below it by a soft limiter's knee")

    warnings = r.warnings
    lines += ["", f"Warnings ({len(warnings)})" if warnings else "Warnings: none"]
    for w in warnings:
        lines += textwrap.wrap(
            f.to_ascii(str(w)), WIDTH, initial_indent="  ! ", subsequent_indent="    ", break_long_words=True
        )

    out = [_clip(f.to_ascii(line)) for line in lines]
    return "\n".join(out) + "\n"


def _scale_lines(s: SuggestedScale) -> list[str]:
    """The suggested-scale paragraph."""
    sentence = f.scale_sentence(s)
    if sentence.option is None:
        line = f"Suggested scale: {sentence.value} - {sentence.meaning}"
    else:
        line = f"Suggested scale: {sentence.value} (pass {sentence.option})"
    parts = [f"{name} {k}" for name, k in sentence.channels]
    out = [line]
    if parts:
        out.append("  one channel alone: " + ", ".join(parts))
    if s.evaluations:
        n = s.evaluations
        out.append(
            f"  found in {n} run{'s' * (n != 1)} of the cueing over the whole flight (and the model where it can bind)"
        )
    for note in s.notes:
        out += textwrap.wrap(str(note), WIDTH, initial_indent="  - ", subsequent_indent="    ")
    return out


def _table(headers: list[str], rows: list[list[str]], right=frozenset(), indent: int = 2) -> list[str]:
    """Columns padded to their widest cell; ``right`` holds right-aligned indices.

    The last column is cut (with "~") if a row would exceed :data:`WIDTH`.
    """
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(headers)]
    fixed = indent + sum(widths[:-1]) + 2 * (len(widths) - 1)
    widths[-1] = max(4, min(widths[-1], WIDTH - fixed))

    def line(cells):
        out = []
        for i, c in enumerate(cells):
            w = widths[i]
            if len(c) > w:
                c = c[: w - 1] + "~"
            out.append(c.rjust(w) if i in right else c.ljust(w))
        return (" " * indent + "  ".join(out)).rstrip()

    return [line(headers), line(["-" * w for w in widths])] + [line(r) for r in rows]


def _clip(line: str) -> str:
    """A header line cut to :data:`WIDTH` (paths can be long)."""
    return line if len(line) <= WIDTH else line[: WIDTH - 3] + "..."
