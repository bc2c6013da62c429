"""Every auditor.*/1 JSON output the docs name has a schema, and validates against it
(and a broken document does not: the tests can fail)."""

import json

import jsonschema
import pytest

from auditor.cli import main
from reports import SCHEMAS, load_schema, schema_validator

SAMPLE = "samples/flight.tlog"


def _stdout_json(capsys, argv):
    main(argv)
    return json.loads(capsys.readouterr().out)


def _file_json(tmp_path, argv, name):
    path = tmp_path / name
    main([a.replace("{out}", str(path)) for a in argv])
    return json.loads(path.read_text())


@pytest.mark.parametrize(
    "schema, produce",
    [
        (
            "auditor.report/1",
            lambda c, t: _file_json(t, ["check", SAMPLE, "--no-suggest", "-q", "--json", "{out}"], "r.json"),
        ),
        ("auditor.inspect/1", lambda c, t: _stdout_json(c, ["inspect", SAMPLE, "--json"])),
        (
            "auditor.envelope/1",
            lambda c, t: _file_json(t, ["envelope", "--points", "8", "-q", "--json", "{out}"], "e.json"),
        ),
        (
            "auditor.payload/1",
            lambda c, t: _file_json(
                t,
                ["envelope", "--payload", "surge", "--amplitude", "0.05", "--points", "8", "-q", "--json", "{out}"],
                "p.json",
            ),
        ),
        ("auditor.cueing/1", lambda c, t: _stdout_json(c, ["cueing", "show", "--json"])),
        (
            "auditor.flight-envelope/1",
            lambda c, t: _file_json(t, ["check", SAMPLE, "--no-suggest", "-q", "--envelope", "{out}"], "f.json"),
        ),
    ],
)
def test_output_validates_against_its_schema(schema, produce, capsys, tmp_path):
    doc = produce(capsys, tmp_path)
    assert doc["schema"] == schema
    validator = schema_validator(schema)
    validator.validate(doc)
    broken = {**doc, "schema": schema.replace("/1", "/0")}
    assert not validator.is_valid(broken)


def test_every_schema_named_in_the_docs_has_a_file():
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text() + "".join(p.read_text() for p in (root / "docs").glob("*.md"))
    named = set(re.findall(r"auditor\.[a-z_-]+/1", text))
    assert named <= set(SCHEMAS), named - set(SCHEMAS)
    for name in SCHEMAS:
        jsonschema.Draft202012Validator.check_schema(load_schema(name))
