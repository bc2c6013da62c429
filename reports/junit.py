"""The JUnit XML report: one test case per limit, for CI systems.

CI systems (GitLab, Jenkins, GitHub test reporters) read JUnit XML; here
each limit the audit checks is a test case, failing exactly when the
result holds violations of that limit, with the violations in the failure
text. The warnings go to ``<system-out>``, where CI systems show them
beside the test, with one line per gap in the log (time not audited;
the ``gaps`` property counts them).
"""

import re
import xml.etree.ElementTree as ET

from auditor.audit.result import SCHEMA, Violation
from reports import _felt as felt
from reports import formatting as f

# Characters XML 1.0 cannot hold, even escaped.
_BAD_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")

#: Violations written into one failure's text; the rest are counted.
MAX_LISTED = 200


def to_junit(result, *, suite: str = "auditor") -> str:
    """The JUnit XML report of an audit.

    Parameters
    ----------
    result : AuditResult or Mapping
        The audit, or its report dict (read back with
        :meth:`AuditResult.from_dict`, validated by the schema).
    suite : str, optional
        The test suite's name.

    Returns
    -------
    text : str
        An XML document: ``<testsuites>`` holding one ``<testsuite>`` with
        one ``<testcase name="<limit>" classname="auditor.limits">`` per
        limit summarised (and any other limit a violation names). A case
        fails (``<failure type="LimitExceeded">``) exactly when the result
        has violations of its limit; the message names the legs, the count
        and the worst violation.
    """
    r = f.result_of(result)
    summaries = dict(f.ordered_limits(r))
    names = f.limit_names_with_violations(r)
    by_limit = {k: [v for v in r.violations if v.limit == k] for k in names}
    n_fail = sum(1 for k in names if by_limit[k])

    root = ET.Element("testsuites", name=suite, tests=str(len(names)), failures=str(n_fail), errors="0", time="0")
    ts = ET.SubElement(
        root, "testsuite", name=suite, tests=str(len(names)), failures=str(n_fail), errors="0", skipped="0", time="0"
    )
    props = ET.SubElement(ts, "properties")
    scale = r.suggested_scale.overall
    for key, value in [
        ("verdict", r.verdict.value),
        ("schema", SCHEMA),
        *f.source_line(r),
        ("suggested_scale", f.scale(scale)),
        ("warnings", len(r.warnings)),
        *felt.properties(r.fidelity),
    ]:
        ET.SubElement(props, "property", name=str(key), value=_clean(value))

    for k in names:
        s = summaries.get(k)  # None: a limit violated but not summarised
        case = ET.SubElement(ts, "testcase", name=k, classname=f"{suite}.limits", time="0")
        if by_limit[k]:
            fail = ET.SubElement(case, "failure", type="LimitExceeded", message=_clean(_message(k, by_limit[k])))
            fail.text = _clean(_listing(k, by_limit[k]))
        if s is not None:
            unit = f.unit_of(k, s)
            out = ET.SubElement(case, "system-out")
            out.text = _clean(
                f"worst {f.quantity(f.reported(s.worst), unit)} against "
                f"{f.quantity(f.reported(s.limit), unit)} "
                f"(utilisation {f.percent(f.reported(s.utilisation))}), "
                f"leg {f.leg(s.leg)}, t = {f.seconds(s.t)} s"
            )

    lines = [f"verdict: {r.verdict.value}", f"suggested scale: {f.scale(scale)}"]
    gaps = r.gap_dicts()
    lines += [f"gap not audited: {f.gap_span(g)} ({f.seconds(g['duration_s'])} s)" for g in gaps]
    if gaps:
        lines.append(f"gaps: {f.GAP_NOTE}")
    lines += [f"warning: {w}" for w in r.warnings]
    ET.SubElement(ts, "system-out").text = _clean("\n".join(lines))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def _message(limit: str, vs: list[Violation]) -> str:
    """One line: "speed exceeded on legs 2, 3 (4 violations); worst ..."."""
    legs = sorted({v.leg for v in vs if v.leg is not None})
    where = f" on leg{'s' * (len(legs) > 1)} {', '.join(map(str, legs))}" if legs else ""
    w = f.worst_first(vs)[0]
    unit = f.unit_of(limit)
    return (
        f"{limit} exceeded{where} ({len(vs)} violation{'s' * (len(vs) != 1)}); worst "
        f"{f.quantity(f.reported(w.peak), unit)} against {f.quantity(f.reported(w.limit_value), unit)}"
        f" ({f.percent(f.reported(w.utilisation))}) on leg {f.leg(w.leg)} at "
        f"t = {f.seconds(w.t_peak)} s"
    )


def _listing(limit: str, vs: list[Violation]) -> str:
    """The violations of one limit in time order, one per line."""
    unit = f.unit_of(limit)
    ordered = sorted(vs, key=lambda v: v.t_start)
    shown, rest = f.capped(ordered, MAX_LISTED)
    lines = [
        f"leg {f.leg(v.leg)}: {f.seconds(v.t_start)} to "
        f"{f.seconds(v.t_end)} s, peak {f.quantity(f.reported(v.peak), unit)} at "
        f"{f.seconds(v.t_peak)} s against {f.quantity(f.reported(v.limit_value), unit)}"
        f" ({f.percent(f.reported(v.utilisation))}), channel {f.channel(v)}"
        for v in shown
    ]
    if rest:
        lines.append(f.rest_note(rest))
    return "\n".join(lines)


def _clean(value) -> str:
    return _BAD_XML.sub("?", "" if value is None else str(value))
