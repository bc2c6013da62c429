"""The HTML report: one self-contained file with the tables and the plots.

Verdict first: the first screen holds the verdict (with faithfulness), the
suggested scale in one sentence, the utilisation of every limit over time
with the violation bands, and a legs x limits grid of the worst
utilisations, coloured; the header also says how much of the flight's cue
the pilot would still feel (the report's ``fidelity``). The per-quantity
plots follow (the perceived vehicle against the perceived platform among
them), then the tables (limits, fidelity, violations with the worst of each
limit and leg first, cue events, gaps), each folded in a ``<details>``.

Everything is inline (CSS, and each figure as a base64 PNG ``<img>``), so
the file can be archived as a CI artifact, mailed or opened offline. Every
piece of text from the result is escaped with :func:`html.escape`.
"""

import base64
import html as _html
from typing import TYPE_CHECKING

from auditor.audit.result import SCHEMA, AuditFidelity, AuditResult, SuggestedScale
from reports import fidelity as fid
from reports import formatting as f

if TYPE_CHECKING:
    from perception import Fidelity

#: Violations listed in the HTML table (worst first); the rest are counted.
MAX_VIOLATIONS = 500

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto;
       max-width: 1320px; padding: 1em 2em; color: #222; line-height: 1.4; }
h1 { margin: 0; font-size: 1.6em; }
header { padding: 0.8em 1.2em; border-radius: 6px; margin-bottom: 1em; }
header.pass { background: #e6f4ea; border-left: 8px solid #1e8e3e; }
header.fail { background: #fce8e6; border-left: 8px solid #d93025; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; }
th { background: #f3f3f3; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.fail td { background: #fdf0ef; }
table.kv th { background: none; border: none; padding-right: 1.5em; }
table.kv td { border: none; }
ul.warnings li { background: #fff8e1; border-left: 4px solid #f9a825; margin: 0.3em 0;
                 padding: 0.3em 0.6em; list-style: none; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; height: auto; }
#overview { display: flex; gap: 1.2em; align-items: flex-start; }
#overview figure { margin: 0; flex: 1 1 auto; min-width: 0; }
#overview figure h3 { display: none; }
#overview figcaption { font-size: 0.8em; }
#overview div.grid { flex: 0 0 auto; font-size: 0.9em; }
#overview div.grid p { margin: 0; max-width: 22em; }
p.scale { font-size: 1.1em; margin: 0.4em 0 0.2em; }
table.grid td { text-align: right; font-variant-numeric: tabular-nums; min-width: 5em; }
table.grid td.ok { background: #e6f4ea; }
table.grid td.near { background: #fff4ce; }
table.grid td.over { background: #f8c9c4; font-weight: 600; }
details { margin: 0.6em 0; }
details > summary { cursor: pointer; font-weight: 600; font-size: 1.1em; }
figcaption { font-size: 0.9em; color: #555; }
footer { margin-top: 2em; font-size: 0.85em; color: #777; }
"""


def to_html(result, *, max_violations: int = MAX_VIOLATIONS, plots: bool = True, max_points: int | None = None) -> str:
    """The HTML report of an audit.

    Parameters
    ----------
    result : AuditResult or Mapping
        The audit. A report dict (read back with
        :meth:`AuditResult.from_dict`, validated by the schema) gives the
        tables only: the plots need the result's series.
    max_violations : int, optional
        Violations listed (worst first); the rest are counted per limit.
    plots : bool, optional
        Include the figures (:func:`reports.plots.figures`).
    max_points : int, optional
        Points per plotted line after decimation (default
        :data:`reports.plots.MAX_POINTS`).

    Returns
    -------
    text : str
        One HTML5 document with sections ``run``, ``gaps`` (only when the
        log has gaps), ``warnings``, ``limits``, ``fidelity`` (only when the
        report has one), ``scale``, ``violations``, ``events`` and
        ``figures``; each figure
        is a ``<figure>`` holding one ``<img>`` with a data URI.
    """
    r = f.result_of(result)
    verdict = r.verdict.value
    counts = f.count_by_limit(r.violations)
    log = r.info.log
    title = f"auditor check: {f.verdict(r)}"
    if log is not None and log.name:
        title += f" \u2013 {log.name}"

    figs = _plots(r, plots, max_points)
    over = figs.pop("utilisation", None)
    body = [
        f'<header id="verdict" class="{_e(verdict)}"><h1>{_e(title)}</h1>'
        f"<p>{_e(_headline(r, counts))}</p>{_scale_line(r.suggested_scale)}"
        f"{_fidelity_line(r.fidelity)}</header>"
    ]
    body.append(_overview(r, over))
    body.append(_section("run", "Run", _kv(f.source_line(r))))
    body.append(_warnings(r.warnings))
    body.append(_figures(r, plots, figs))
    body.append(_folded("limits", "Limits", _limits(r, counts), open_=True))
    if r.fidelity is not None:
        body.append(_folded("fidelity", "Fidelity: what the pilot still feels", _fidelity(r.fidelity), open_=True))
    body.append(_folded("scale", "Suggested scale", _scale(r.suggested_scale)))
    n_v = len(r.violations)
    body.append(_folded("violations", f"Violations ({n_v})", _violations(r, max_violations)))
    n_e = len(r.events)
    body.append(_folded("events", f"Cue events ({n_e})", _events(r.events)))
    if r.gaps:
        body.append(_folded("gaps", "Gaps in the log (not audited)", _gaps(r.gap_dicts()), open_=True))
    body.append(f"<footer>Schema {_e(SCHEMA)} \u00b7 auditor {_e(r.info.auditor_version)}</footer>")
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{_e(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


def _e(text) -> str:
    return _html.escape("" if text is None else str(text), quote=True)


def _section(key, title, content) -> str:
    return f'<section id="{key}">\n<h2>{_e(title)}</h2>\n{content}\n</section>'


def _folded(key, title, content, open_=False) -> str:
    """A section folded in a ``<details>`` (open when ``open_``)."""
    return (
        f'<section id="{key}">\n<details{" open" if open_ else ""}><summary>{_e(title)}</summary>\n'
        f"{content}\n</details>\n</section>"
    )


def _scale_line(s: SuggestedScale) -> str:
    """The suggested scale in one sentence, for the header."""
    sentence = f.scale_sentence(s)
    if sentence.option is None:
        value, meaning = _e(sentence.value), _e(sentence.meaning)
        return f'<p class="scale">Suggested scale: <strong>{value}</strong> \u2013 {meaning}.</p>'
    return (
        f'<p class="scale">Suggested scale: <strong>{_e(sentence.value)}</strong> \u2013 pass '
        f"<code>{_e(sentence.option)}</code>: it multiplies every cue gain (translational and rotational), "
        "and is the largest scale at which every limit holds.</p>"
    )


def _felt(pct) -> str:
    return "no cue to feel" if pct is None else f"{pct:.0f} % of the flight's cues felt"


def _fidelity_line(fidelity: AuditFidelity | None) -> str:
    """The fidelity in one sentence, for the header ("" when the report has none)."""
    if fidelity is None:
        return ""
    here = fidelity.fidelity
    text = f"Fidelity at this scale: {_felt(here.cues_felt_pct)}, total_thr {here.total_thr:.2f}"
    at = fidelity.at_suggested
    if at is not None:
        text += f"; at the suggested {f.scale(fidelity.suggested_scale)}: {_felt(at.cues_felt_pct)}, "
        text += f"total_thr {at.total_thr:.2f}"
    worst = fid.worst_channel(fidelity)
    if worst:
        c = fid.channels(here)[worst]
        text += f"; worst: {fid.label(worst)} ({c.rms_error_thr:.2f} x threshold rms"
        text += f", cue missed {c.missing_cue_pct:.0f} % of the time)"
    return f'<p class="fidelity">{_e(text)}.</p>'


#: The fidelity table's columns: header, key, whether the value is in the channel's unit.
_FIDELITY_COLUMNS = (
    ("threshold", "threshold", True),
    ("rms error", "rms_error", True),
    ("rms error / thr", "rms_error_thr", False),
    ("peak error", "peak_error", True),
    ("correlation", "correlation", False),
    ("error > thr [%]", "error_above_thr_pct", False),
    ("false cue [%]", "false_cue_pct", False),
    ("missing cue [%]", "missing_cue_pct", False),
    ("cues felt [%]", "cues_felt_pct", False),
)


def _fidelity_table(table_id: str, part: "Fidelity") -> str:
    rows = []
    for key, c in fid.channels(part).items():
        _, unit, k = fid.CHANNELS[key]
        cells = [fid.label(key), unit]
        for _, name, scaled in _FIDELITY_COLUMNS:
            x = getattr(c, name)
            cells.append("-" if x is None else f.num(x * k if scaled else x))
        rows.append(cells)
    rows.append(["all six", "", "", "", f.num(part.total_thr), "", "", "", "", "",
                 "-" if part.cues_felt_pct is None else f.num(part.cues_felt_pct)])  # fmt: skip
    headers = ["channel", "unit", *(h for h, _, _ in _FIDELITY_COLUMNS)]
    return _table(table_id, headers, rows, set(range(2, len(headers))))


def _fidelity(fidelity: AuditFidelity) -> str:
    """The fidelity tables: at the scale audited, and at the suggested scale when there is one."""
    head = fidelity.head_point
    out = (
        f"<p>The flight's and the platform's motion through the same vestibular model, perception set "
        f"<strong>{_e(fidelity.params.name)}</strong>, the pilot's head at "
        f"({', '.join(f.num(x) for x in head)}) m in P. The error is perceived vehicle minus perceived platform; "
        "total_thr (last row) is the mean of the six rms error / thr (0 is a perfect cue; above 1 the error is "
        "felt on average), and cues felt the share of the flight's perceptible cue samples the platform cues "
        "perceptibly with the same sign.</p>"
    )
    out += "<h3>At the scale audited</h3>" + _fidelity_table("fidelity-table", fidelity.fidelity)
    at = fidelity.at_suggested
    if at is not None:
        out += f"<h3>At the suggested scale {_e(f.scale(fidelity.suggested_scale))}</h3>"
        out += _fidelity_table("fidelity-suggested-table", at)
    else:
        out += "<p>No suggested scale: no fidelity at a suggested scale.</p>"
    return out


def _overview(result: AuditResult, figure_html) -> str:
    """The first screen below the header: utilisation over time and the legs x limits grid."""
    parts = [figure_html] if figure_html else []
    grid = _grid(result)
    if grid:
        parts.append(grid)
    if not parts:
        parts.append("<p>No utilisation series: this report holds the tables only.</p>")
    return '<section id="overview">\n' + "\n".join(parts) + "\n</section>"


def _grid(result: AuditResult) -> str:
    """Worst utilisation of each leg under each per-leg limit, coloured, and the platform-wide ones."""
    util = result.series.utilisation
    if not util:
        return ""
    import numpy as np  # here: a report without series needs none of it

    per_leg = {k: np.asarray(v, dtype=float) for k, v in util.items() if np.ndim(v) == 2}
    whole = {k: np.asarray(v, dtype=float) for k, v in util.items() if np.ndim(v) == 1}

    def cell(u) -> str:
        u = float(u)
        cls = "over" if u > 1.0 else "near" if u > 0.8 else "ok"
        return f'<td class="{cls}">{_e(f.percent(None if np.isinf(u) else u))}</td>'

    head = "".join(f'<th scope="col">{_e(k)}</th>' for k in per_leg)
    rows = []
    worst = {k: np.nanmax(np.where(np.isnan(v), -np.inf, v), axis=0) for k, v in per_leg.items()}
    for leg in range(6):
        cells = "".join(cell(worst[k][leg]) for k in per_leg)
        rows.append(f'<tr><th scope="row">leg {leg + 1}</th>{cells}</tr>')
    table = (
        f'<table id="grid" class="grid"><thead><tr><th></th>{head}</tr></thead><tbody>{"".join(rows)}</tbody></table>'
    )
    if whole:
        pairs = "".join(
            f'<tr><th scope="row">{_e(k)}</th>{cell(np.nanmax(np.where(np.isnan(v), -np.inf, v)))}</tr>'
            for k, v in whole.items()
        )
        table += f'<table class="grid"><tbody>{pairs}</tbody></table>'
    return (
        '<div class="grid"><p>Worst utilisation of each leg over the flight (green under 80 %, '
        "amber to 100 %, red beyond: the limit is exceeded).</p>" + table + "</div>"
    )


def _headline(r: AuditResult, counts) -> str:
    if not counts:
        return "Every limit holds." if r.passed else "No violations listed."
    n = sum(counts.values())
    per = ", ".join(f"{k} {c}" for k, c in counts.items())
    return f"{n} violation{'s' * (n != 1)} ({per})."


def _kv(pairs) -> str:
    rows = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in pairs)
    return f'<table class="kv">{rows}</table>'


def _table(table_id, headers, rows, numeric=frozenset(), row_class=None) -> str:
    head = "".join(f'<th scope="col">{_e(h)}</th>' for h in headers)
    out = [f'<table id="{table_id}">', f"<thead><tr>{head}</tr></thead>", "<tbody>"]
    for i, row in enumerate(rows):
        cls = row_class[i] if row_class else ""
        cells = "".join(
            f'<td class="num">{_e(c)}</td>' if j in numeric else f"<td>{_e(c)}</td>" for j, c in enumerate(row)
        )
        out.append(f'<tr class="{cls}">{cells}</tr>' if cls else f"<tr>{cells}</tr>")
    out += ["</tbody>", "</table>"]
    return "\n".join(out)


def _warnings(warnings) -> str:
    if not warnings:
        return _section("warnings", "Warnings", "<p>None.</p>")
    items = "\n".join(f"<li>\u26a0 {_e(w)}</li>" for w in warnings)
    return _section("warnings", f"Warnings ({len(warnings)})", f'<ul class="warnings">\n{items}\n</ul>')


def _limits(r, counts) -> str:
    rows, classes = [], []
    for k, s in f.ordered_limits(r):
        unit = f.unit_of(k, s)
        st = f.status(k, s, counts)
        rows.append(
            [
                k,
                st,
                f.quantity(f.reported(s.worst), unit),
                f.quantity(f.reported(s.limit), unit),
                f.percent(f.reported(s.utilisation)),
                f.leg(s.leg),
                f.seconds(s.t),
                counts.get(k, 0),
            ]
        )
        classes.append("fail" if st == "FAIL" else "")
    note = f.stroke_note(r)
    return _table(
        "limits-table",
        ["limit", "status", "worst", "limit", "utilisation", "leg", "t [s]", "violations"],
        rows,
        {2, 3, 4, 5, 6, 7},
        classes,
    ) + (f"<p>{_e(note[0].upper() + note[1:])}.</p>" if note else "")


def _gaps(gaps) -> str:
    total = f.gap_total(gaps)
    shown, rest = f.capped(gaps, f.MAX_GAPS)
    out = f"<p>{len(gaps)} gap{'s' * (len(gaps) != 1)}, {total:.1f} s in all. {_e(f.GAP_NOTE)}</p>"
    out += _table("gaps-table", f.GAP_HEADERS, [f.gap_row(g) for g in shown], {0, 1, 2})
    if rest:
        out += f"<p>... and {len(rest)} more gaps</p>"
    return out


def _scale(s: SuggestedScale) -> str:
    sentence = f.scale_sentence(s)
    value = _e(sentence.value.capitalize())  # "None" starts the paragraph
    if sentence.option is None:
        text = f"<p><strong>{value}</strong>: {_e(sentence.meaning)}.</p>"
    else:
        text = f"<p><strong>{value}</strong>: pass <code>{_e(sentence.option)}</code> {_e(sentence.meaning)}.</p>"
    pairs: list = [("translational", f.scale(s.translational)), ("rotational", f.scale(s.rotational))]
    pairs.append(("evaluations", s.evaluations))
    notes = "".join(f"<li>{_e(n)}</li>" for n in s.notes)
    return text + _kv(pairs) + (f"<ul>{notes}</ul>" if notes else "")


def _violations(r: AuditResult, cap) -> str:
    vs = f.each_limit_first(r.violations, by=("limit", "leg"))
    if not vs:
        return "<p>No violations.</p>"
    shown, rest = f.capped(vs, cap)
    rows = []
    for v in shown:
        share = ", ".join(f"{c.value} {f.percent(x)}" for c, x in v.channel_shares.items())
        rows.append(f.violation_row(v) + [share or "-"])
    out = f"<p>{len(vs)} interval{'s' * (len(vs) != 1)}: the worst of each limit and leg first, then worst first.</p>"
    out += _table(
        "violations-table",
        f.VIOLATION_HEADERS + ["shares"],
        rows,
        {1, 2, 3, 4, 5, 6, 7},
    )
    if rest:
        out += f"<p>{_e(f.rest_note(rest))}</p>"
    return out


def _events(events) -> str:
    if not events:
        return "<p>The cue was never limited.</p>"
    rows = [f.event_row(e) for e in f.events_in_time(events)]
    return _table("events-table", f.EVENT_HEADERS, rows, {2, 3, 4, 5})


def _plots(result: AuditResult, plots, max_points) -> dict:
    """Each figure's ``<figure>`` HTML, by key, in report order (empty without series or plots)."""
    if not plots or result.from_report:
        return {}
    from reports import plots as p  # matplotlib: about 0.4 s, only for a report with plots

    kw = {} if max_points is None else {"max_points": max_points}
    out = {}
    for plot in p.figures(result, **kw):
        data = base64.b64encode(p.png(plot.figure)).decode("ascii")
        out[plot.key] = (
            f'<figure id="fig-{_e(plot.key)}">\n<h3>{_e(plot.title)}</h3>\n'
            f'<img alt="{_e(plot.title)}" src="data:image/png;base64,{data}">\n'
            f"<figcaption>{_e(plot.caption)}</figcaption>\n</figure>"
        )
    return out


def _figures(result: AuditResult, plots, figs: dict) -> str:
    if not plots:
        return ""
    if result.from_report:
        return _section(
            "figures",
            "Plots",
            "<p>No plots: this report was rendered from a report dict, which holds no time series.</p>",
        )
    if not figs:
        return _section("figures", "Plots", "<p>No plots: the result holds no series.</p>")
    return _section("figures", "Plots", "\n".join(figs.values()))
