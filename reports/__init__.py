"""Renderers of an audit result: terminal, JSON, Markdown, HTML, JUnit XML.

Reports consume an :class:`~auditor.audit.result.AuditResult`, or a report
dict (:meth:`~auditor.audit.result.AuditResult.to_dict`, a JSON report read
back), which they read back with
:meth:`~auditor.audit.result.AuditResult.from_dict` (validated by the schema),
and compute nothing new: every number they show is one the result holds. All
formats carry the audit's warnings.

=====================  ==================================================
:func:`to_text`        terminal summary, plain ASCII, 100 columns
:func:`to_json`        ``auditor.report/1``, validated by :func:`load_schema`
:func:`to_markdown`    GitHub-flavoured, fits a CI job summary
:func:`to_html`        one self-contained file with the tables and plots
:func:`to_junit`       JUnit XML, one test case per limit
:func:`write_recording` Rerun ``.rrd`` with its blueprint (:mod:`reports.recording`)
=====================  ==================================================

The other commands' outputs sit beside them, each in its own module and
imported only by its command: :mod:`reports.envelope` (``auditor envelope``
and ``check --envelope``: JSON and CSV), :mod:`reports.envelope_plot` (their
plots), :mod:`reports.sine_plot` (``auditor sine --plot``),
:mod:`reports.batch` (``auditor batch``'s summaries) and
:mod:`reports.plots` (the HTML report's figures).
"""

import json as _json
from importlib import resources
from pathlib import Path

from auditor.outputs import Output, OutputSet, is_step_summary
from reports.html import to_html
from reports.jsonout import to_json
from reports.junit import to_junit
from reports.markdown import to_markdown
from reports.text import to_text

#: The terminal summary under the name ``auditor check`` calls it by.
text_summary = to_text

SCHEMA_FILE = "report-1.schema.json"

__all__ = [
    "load_schema",
    "text_summary",
    "schema_path",
    "to_html",
    "to_json",
    "to_junit",
    "to_markdown",
    "to_text",
    "write_recording",
    "write_reports",
]


def write_recording(result, path, **kwargs):
    """The Rerun recording; see :func:`reports.recording.write_recording`.

    Imported on first use, so the other formats never load rerun.

    Parameters
    ----------
    result : AuditResult
        The audit, with its series (a report read back has none).
    path : str, path-like or auditor.outputs.Output
        The ``.rrd`` file to write.
    **kwargs
        Passed on to :func:`reports.recording.write_recording`.

    Returns
    -------
    path : Path
        The recording written.
    """
    from reports.recording import write_recording as _write  # rerun: about 0.3 s, only for a recording

    return _write(result, path, **kwargs)


def schema_path() -> Path:
    """Path of the JSON Schema of ``auditor.report/1`` (package data).

    Returns
    -------
    Path
        ``reports/schema/report-1.schema.json`` where the package is installed.
    """
    return _schema_file("auditor.report/1")


#: The JSON outputs named in the docs, and their schema files (package data, reports/schema/).
SCHEMAS = {
    "auditor.report/1": SCHEMA_FILE,
    "auditor.inspect/1": "inspect-1.schema.json",
    "auditor.envelope/1": "envelope-1.schema.json",
    "auditor.payload/1": "payload-1.schema.json",
    "auditor.cueing/1": "cueing-1.schema.json",
    "auditor.flight-envelope/1": "flight-envelope-1.schema.json",
    "auditor.replay/1": "replay-1.schema.json",
    "auditor.emulate/1": "emulate-1.schema.json",
}


def load_schema(name: str = "auditor.report/1") -> dict:
    """The JSON Schema (draft 2020-12) of an auditor JSON output (:data:`SCHEMAS`).

    Parameters
    ----------
    name : str, optional
        The output's schema name, a key of :data:`SCHEMAS`.

    Returns
    -------
    schema : dict
        For example ``jsonschema.validate(report, load_schema())``, or
        ``load_schema("auditor.inspect/1")`` for ``inspect --json``.
    """
    if name not in SCHEMAS:
        raise KeyError(f"no schema {name!r}; the outputs with one: {', '.join(SCHEMAS)}")
    return _json.loads(_schema_file(name).read_text(encoding="utf-8"))


def _schema_file(name: str) -> Path:
    return Path(str(resources.files("reports") / "schema" / SCHEMAS[name]))


def schema_validator(name: str = "auditor.report/1"):
    """A ``jsonschema`` validator of an output, with the other schemas it refers to
    (``auditor.flight-envelope/1`` holds an ``auditor.envelope/1``) registered."""
    import jsonschema  # type: ignore[import-untyped]  # the test extra; a user validating reports has it
    from referencing import Registry, Resource

    resources_ = [(s["$id"], Resource.from_contents(s)) for s in (load_schema(n) for n in SCHEMAS)]
    return jsonschema.Draft202012Validator(load_schema(name), registry=Registry().with_resources(resources_))


def write_reports(result, *, json=None, markdown=None, html=None, junit=None) -> list[Path]:
    """Write each report whose path is given, all or nothing.

    Parameters
    ----------
    result : AuditResult
        The audit. Markdown, JSON and JUnit also accept its report dict;
        HTML needs the result for its plots (a dict gives tables only).
    json, markdown, html, junit : str, path-like or auditor.outputs.Output, optional
        Where to write that format; None skips it. A path's folder must
        exist. Files are UTF-8. Paths are checked before anything is
        rendered, every report is rendered before any is written, and
        each is written to a temporary name in its folder and renamed
        only when all are written: a failure (a renderer that raises, a
        full disk) leaves none of this call's files behind. An ``Output``
        of the caller's :class:`~auditor.outputs.OutputSet` is written to
        its temporary name and left for the caller's commit, so that the
        reports and the caller's other files land together.

    Returns
    -------
    written : list of Path
        The target paths, in the order json, markdown, html, junit.

    Raises
    ------
    auditor.core.errors.OutputError
        A path that cannot be written, naming the option and the file.
    """
    jobs = (("--json", json, to_json), ("--markdown", markdown, to_markdown), ("--html", html, to_html),
            ("--junit", junit, to_junit))  # fmt: skip
    with OutputSet() as own:
        outs = [(o if isinstance(o, Output) else own.add(o, opt), render) for opt, o, render in jobs if o is not None]
        texts = [(o, render(result)) for o, render in outs]
        for o, text in texts:
            o.write_text(text, append=o.option == "--markdown" and is_step_summary(o.target))
        own.commit()
    return [o.target for o, _ in texts]
