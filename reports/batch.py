"""The summary of a batch: pass rate, worst scenarios, binding limits.

:func:`batch_summary` reduces a results table (``auditor batch``'s, see
:data:`auditor.batch.table.COLUMNS`) to a plain dict; :func:`summary_markdown`
and :func:`summary_html` render that dict, so both show the same numbers.
Like the other renderers, nothing here audits: it counts and orders what
the table holds.

"Binding limit" is the limit of highest utilisation in a row (the one that
would fail first if the cue grew); "violated" counts the failing rows in
which a limit is exceeded (a row may exceed several).
"""

import math

from auditor.audit.result import LIMIT_NAMES
from reports import fidelity as fid
from reports import formatting as f
from reports import html as _h
from reports.markdown import _code, esc

#: Scenarios listed in the worst-scenario tables.
MAX_WORST = 10

#: Error rows listed; the rest are counted.
MAX_ERRORS = 20

#: What the fidelity columns mean, under the tables that show them.
FIDELITY_NOTE = (
    "Fidelity at the scale audited: total_thr is the mean over the six channels of the RMS perceived error "
    "over the perception threshold (0 is a perfect cue; above 1 the error is felt on average); cues felt is "
    "the share of the flight's perceptible cue samples that the platform cues perceptibly and with the same "
    "sign; the worst channel has the largest RMS error over threshold."
)


def batch_summary(table, *, max_worst: int = MAX_WORST, max_errors: int = MAX_ERRORS) -> dict:
    """Counts, pass rates, binding limits, worst scenarios and errors.

    Parameters
    ----------
    table : pandas.DataFrame
        A results table of ``auditor batch``.
    max_worst, max_errors : int
        How many worst scenarios and error rows to list.

    Returns
    -------
    summary : dict
        ``rows``, ``pass``, ``fail``, ``error`` (counts); ``pass_rate``
        (pass / rows, None for an empty table) and ``audited_pass_rate``
        (pass / (pass + fail)); ``binding`` and ``violated`` (limit -> rows,
        most frequent first); ``configs`` (per platform x cueing: counts,
        pass rate, most frequent binding limit, ``total_thr``: the largest
        of its audited rows, None when none was scored); ``worst`` (rows by
        worst utilisation, largest first: log, platform, cueing, verdict,
        binding_limit, worst_utilisation, suggest, suggested_scale, and the
        fidelity: total_thr, cues_felt_pct, worst_channel); ``errors``
        (log, platform, cueing, error_type, error) and ``errors_not_listed``;
        ``versions`` (auditor versions that audited the rows); ``perceptions``
        (the perception sets the rows' fidelity was scored with, by name).
    """
    v = table["verdict"]
    n = len(table)
    counts = {k: int((v == k).sum()) for k in ("pass", "fail", "error")}
    audited = counts["pass"] + counts["fail"]
    ok = table[v != "error"]
    binding = _ranked(ok["binding_limit"][ok["binding_limit"] != ""])
    violated: dict[str, int] = {}
    for text in ok["violated_limits"]:
        for k in filter(None, str(text).split(",")):
            violated[k] = violated.get(k, 0) + 1
    violated = dict(sorted(violated.items(), key=lambda kv: (-kv[1], _order(kv[0]))))

    configs = []
    for (pl, cu), g in table.groupby(["platform", "cueing"], sort=True):
        gv = g["verdict"]
        gb = _ranked(g["binding_limit"][(gv != "error") & (g["binding_limit"] != "")])
        configs.append(
            {
                "platform": pl,
                "cueing": cu,
                "rows": len(g),
                **{k: int((gv == k).sum()) for k in ("pass", "fail", "error")},
                "pass_rate": float((gv == "pass").mean()),
                "binding_limit": next(iter(gb), ""),
                "total_thr": _max(g["total_thr"][gv != "error"]),
            }
        )

    cols = ["log", "platform", "cueing", "verdict", "binding_limit", "worst_utilisation", "suggest", "suggested_scale",
            "total_thr", "cues_felt_pct", "worst_channel"]  # fmt: skip
    worst = ok.sort_values(["worst_utilisation", "log"], ascending=[False, True], kind="stable")
    errors = table[v == "error"]
    return {
        "rows": n,
        **counts,
        "pass_rate": counts["pass"] / n if n else None,
        "audited_pass_rate": counts["pass"] / audited if audited else None,
        "binding": binding,
        "violated": violated,
        "configs": configs,
        "worst": [_plain(r) for r in worst[cols].head(max_worst).to_dict("records")],
        "errors": [
            _plain(r)
            for r in errors[["log", "platform", "cueing", "error_type", "error"]].head(max_errors).to_dict("records")
        ],
        "errors_not_listed": max(0, len(errors) - max_errors),
        "versions": sorted(set(table["auditor_version"]) - {""}),
        "perceptions": sorted(set(ok["perception_name"]) - {""}),
    }


def _order(name) -> int:
    return LIMIT_NAMES.index(name) if name in LIMIT_NAMES else len(LIMIT_NAMES)


def _ranked(series) -> dict:
    counts = series.value_counts()
    return dict(sorted(((str(k), int(c)) for k, c in counts.items()), key=lambda kv: (-kv[1], _order(kv[0]))))


def _fidelity_note(s) -> str:
    sets = ", ".join(s["perceptions"])
    return FIDELITY_NOTE + (f" Perception set: {sets}." if sets else "")


def _max(values):
    """The largest non-NaN value, None when there is none."""
    values = values.dropna()
    return float(values.max()) if len(values) else None


def _thr(x) -> str:
    """A fidelity ratio (rms perceived error over threshold), "-" when not scored."""
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.2f}"


def _felt(x) -> str:
    """``cues_felt_pct``, already a percentage; "-" when not scored or the flight has no cue."""
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.0f}%"


def _plain(row: dict) -> dict:
    out = {}
    for k, x in row.items():
        if isinstance(x, float) and math.isnan(x):
            x = None
        out[k] = x
    return out


def _rate(x) -> str:
    return "-" if x is None else f"{100.0 * x:.1f}%"


def _scale(row) -> str:
    """The suggested scale, "none" if no scale passes, "-" if not searched."""
    return f.scale(row["suggested_scale"]) if row["suggest"] else "-"


def _headline(s) -> str:
    return (
        f"{s['rows']} combination{'s' * (s['rows'] != 1)}: {s['pass']} pass, "
        f"{s['fail']} fail, {s['error']} error; pass rate {_rate(s['pass_rate'])}"
    )


def _verdict(s) -> str:
    if s["rows"] and s["pass"] == s["rows"]:
        return "pass"
    return "error" if s["error"] == s["rows"] else "fail"


def summary_markdown(table, **options) -> str:
    """The batch summary as GitHub-flavoured Markdown (fits a CI job summary).

    Parameters
    ----------
    table : pandas.DataFrame
        A results table of ``auditor batch``.
    **options
        Passed to :func:`batch_summary`.

    Returns
    -------
    text : str
        Sections: status line with the pass rate, per-configuration table,
        binding limits, worst scenarios, errors.
    """
    s = batch_summary(table, **options)
    icon = {"pass": "\u2705", "fail": "\u274c", "error": "\u26a0\ufe0f"}[_verdict(s)]
    out = [f"## {icon} auditor batch: **{_verdict(s).upper()}**", "", esc(_headline(s)) + ".", ""]
    if s["audited_pass_rate"] is not None and s["error"]:
        out += [f"Pass rate of the audited combinations: {_rate(s['audited_pass_rate'])}.", ""]

    out += [
        "### Configurations",
        "",
        "| platform | cueing | rows | pass | fail | error | pass rate | binds most | worst total_thr |",
        "|:---|:---|---:|---:|---:|---:|---:|:---|---:|",
    ]
    for c in s["configs"]:
        out.append(
            f"| {_code(c['platform'])} | {_code(c['cueing'])} | {c['rows']} | {c['pass']} "
            f"| {c['fail']} | {c['error']} | {_rate(c['pass_rate'])} "
            f"| {esc(c['binding_limit'] or '-')} | {_thr(c['total_thr'])} |"
        )
    out.append("")

    out += [
        "### Binding limits",
        "",
        "| limit | binds (highest utilisation) | violated (failing rows) |",
        "|:---|---:|---:|",
    ]
    for k in _limit_rows(s):
        out.append(f"| {esc(k)} | {s['binding'].get(k, 0)} | {s['violated'].get(k, 0)} |")
    out.append("")

    if s["worst"]:
        out += [
            f"### Worst scenarios (top {len(s['worst'])} by utilisation)",
            "",
            "| log | platform | cueing | verdict | binding limit | utilisation | suggested scale "
            "| total_thr | cues felt | worst channel |",
            "|:---|:---|:---|:---|:---|---:|---:|---:|---:|:---|",
        ]
        for r in s["worst"]:
            out.append(
                f"| {_code(r['log'])} | {_code(r['platform'])} | {_code(r['cueing'])} "
                f"| {esc(r['verdict'])} | {esc(r['binding_limit'] or '-')} "
                f"| {f.percent(r['worst_utilisation'])} "
                f"| {_scale(r)} | {_thr(r['total_thr'])} | {_felt(r['cues_felt_pct'])} "
                f"| {esc(fid.label(r['worst_channel']) if r['worst_channel'] else '-')} |"
            )
        out.append("")

    if s["errors"]:
        out += [f"### Errors ({s['error']})", "", "| log | platform | cueing | error |", "|:---|:---|:---|:---|"]
        for r in s["errors"]:
            out.append(
                f"| {_code(r['log'])} | {_code(r['platform'])} | {_code(r['cueing'])} "
                f"| {esc(r['error_type'])}: {esc(r['error'])} |"
            )
        if s["errors_not_listed"]:
            out.append("")
            out.append(f"... and {s['errors_not_listed']} more error rows.")
        out.append("")
    if s["worst"]:
        out += [_fidelity_note(s), ""]
    out.append(f"auditor {esc(', '.join(s['versions']) or '?')}")
    return "\n".join(out) + "\n"


def _limit_rows(s) -> list[str]:
    names = list(dict.fromkeys([*s["binding"], *s["violated"]]))
    b, v = s["binding"], s["violated"]
    return sorted(names, key=lambda k: (-b.get(k, 0), -v.get(k, 0), _order(k)))


_CSS = (
    _h._CSS
    + """
header.error { background: #fff8e1; border-left: 8px solid #f9a825; }
td.pre { font-family: ui-monospace, monospace; font-size: 0.9em; }
"""
)


def summary_html(table, **options) -> str:
    """The batch summary as one self-contained HTML page.

    Parameters
    ----------
    table : pandas.DataFrame
        A results table of ``auditor batch``.
    **options
        Passed to :func:`batch_summary`.

    Returns
    -------
    text : str
        One HTML5 document with sections ``counts``, ``configs``,
        ``binding``, ``worst`` and ``errors``; every text from the table is
        escaped.
    """
    s = batch_summary(table, **options)
    e = _h._e
    verdict = _verdict(s)
    title = f"auditor batch: {verdict.upper()}"
    body = [f'<header class="{verdict}"><h1>{e(title)}</h1><p>{e(_headline(s))}.</p></header>']
    body.append(
        _h._section(
            "counts",
            "Counts",
            _h._kv(
                [
                    ("combinations", s["rows"]),
                    ("pass", s["pass"]),
                    ("fail", s["fail"]),
                    ("error", s["error"]),
                    ("pass rate", _rate(s["pass_rate"])),
                    ("pass rate of the audited", _rate(s["audited_pass_rate"])),
                ]
            ),
        )
    )
    rows = [
        [
            c["platform"],
            c["cueing"],
            c["rows"],
            c["pass"],
            c["fail"],
            c["error"],
            _rate(c["pass_rate"]),
            c["binding_limit"] or "-",
            _thr(c["total_thr"]),
        ]
        for c in s["configs"]
    ]
    body.append(
        _h._section(
            "configs",
            "Configurations",
            _h._table(
                "configs-table",
                ["platform", "cueing", "rows", "pass", "fail", "error", "pass rate", "binds most", "worst total_thr"],
                rows,
                {2, 3, 4, 5, 6, 8},
                ["fail" if c["pass"] < c["rows"] else "" for c in s["configs"]],
            ),
        )
    )
    rows = [[k, s["binding"].get(k, 0), s["violated"].get(k, 0)] for k in _limit_rows(s)]
    body.append(
        _h._section(
            "binding",
            "Binding limits",
            _h._table(
                "binding-table", ["limit", "binds (highest utilisation)", "violated (failing rows)"], rows, {1, 2}
            ),
        )
    )
    rows = [
        [
            r["log"],
            r["platform"],
            r["cueing"],
            r["verdict"],
            r["binding_limit"] or "-",
            f.percent(r["worst_utilisation"]),
            _scale(r),
            _thr(r["total_thr"]),
            _felt(r["cues_felt_pct"]),
            fid.label(r["worst_channel"]) if r["worst_channel"] else "-",
        ]
        for r in s["worst"]
    ]
    body.append(
        _h._section(
            "worst",
            "Worst scenarios",
            _h._table(
                "worst-table",
                [
                    "log",
                    "platform",
                    "cueing",
                    "verdict",
                    "binding limit",
                    "utilisation",
                    "suggested scale",
                    "total_thr",
                    "cues felt",
                    "worst channel",
                ],
                rows,
                {5, 6, 7, 8},
                ["fail" if r["verdict"] == "fail" else "" for r in s["worst"]],
            )
            + f"<p>{e(_fidelity_note(s))}</p>"
            if rows
            else "<p>No scenario was audited.</p>",
        )
    )
    rows = [[r["log"], r["platform"], r["cueing"], r["error_type"], r["error"]] for r in s["errors"]]
    more = f"<p>... and {s['errors_not_listed']} more error rows.</p>" if s["errors_not_listed"] else ""
    body.append(
        _h._section(
            "errors",
            f"Errors ({s['error']})",
            _h._table("errors-table", ["log", "platform", "cueing", "error type", "error"], rows) + more
            if rows
            else "<p>None.</p>",
        )
    )
    body.append(f"<footer>auditor {e(', '.join(s['versions']) or '?')}</footer>")
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{e(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )
