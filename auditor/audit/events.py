"""Cue events as the reports show them: merged like violations, held or bent.

The washout marks every sample where a limiter acts (:class:`cueing.CueEvent`,
one per run of such samples). A report merges the runs of one kind and
channel that lie :data:`~auditor.audit.limits.MERGE_GAP_S` (0.1 s) or less
apart, never across a gap in the log, as violations are merged, and says of
each whether the cue was **held** at its limit (the unlimited quantity's
peak is beyond the limit) or only **bent** by a soft limiter's knee (the
limiter already rounds the cue off below its limit: the peak is under it).
"""

from collections import Counter
from collections.abc import Sequence

from auditor.audit.limits import MERGE_GAP_S
from cueing import CueEvent


def merged_events(events: Sequence[CueEvent], gaps: Sequence[tuple[float, float]] = ()) -> list[dict]:
    """The events as JSON records, merged per (kind, channel), in time order.

    Parameters
    ----------
    events : sequence of CueEvent
    gaps : sequence of (float, float)
        The log's gaps, (last sample before, first after), s: no event is merged across one.

    Returns
    -------
    list of dict
        ``CueEvent.to_dict()`` of each merged event (the largest peak of its
        runs), plus ``"held"``: True when the peak is beyond the limit.
    """
    by_key: dict[tuple[str, str], list[CueEvent]] = {}
    for e in events:
        by_key.setdefault((e.kind, e.channel), []).append(e)
    out = []
    for group in by_key.values():
        group.sort(key=lambda e: e.t_start)
        cur = group[0]
        for e in group[1:]:
            # a gap of exactly MERGE_GAP_S merges, whatever the rounding of t
            close = e.t_start - cur.t_end <= MERGE_GAP_S + 1e-9
            if close and not any(cur.t_end <= a and b <= e.t_start for a, b in gaps):
                cur = CueEvent(cur.kind, cur.channel, cur.t_start, max(cur.t_end, e.t_end),
                               max(cur.peak, e.peak), cur.limit)  # fmt: skip
            else:
                out.append(cur)
                cur = e
        out.append(cur)
    out.sort(key=lambda e: (e.t_start, e.kind, e.channel))
    return [{**e.to_dict(), "held": bool(e.peak > e.limit)} for e in out]


def event_warning(events: Sequence[dict]) -> str | None:
    """The report's warning about the limited cue (None when it never was)."""
    if not events:
        return None
    counts = dict(sorted(Counter(e["kind"] for e in events).items()))
    what = ", ".join(f"{k} {n}" for k, n in counts.items())
    held = sum(bool(e["held"]) for e in events)
    bent = len(events) - held
    parts = [
        f"held at its limit in {held}" if held else "",
        f"bent below it by a soft limiter's knee in {bent}" if bent else "",
    ]
    how = " and ".join(p for p in parts if p)
    return (
        f"the cue was limited in {len(events)} intervals ({what}): {how}; there the platform does not follow "
        "the scaled flight (see the cue events)"
    )
