"""The public API's docstrings are numpydoc and agree with the signatures (CONTRIBUTING.md, "Docstrings").

The public API is the names in each package's ``__all__`` (a package without one: its public
functions and classes). For each function and class among them, :func:`numpydoc.validate.validate`
must report none of :data:`CODES`: every object has a docstring whose summary starts with a capital
letter (GL08, SS01); every parameter of the signature is documented, with a type and a description,
and nothing that is not in the signature is (PR01, PR02, PR04, PR07); a function that returns a value
has a Returns section that says what the value is (RT01, RT03). The same rule as python-control's
``control/tests/docstrings_test.py``.

numpydoc reads a class's parameters from the ``Parameters`` section only, and takes ``__init__``'s
signature; a dataclass documents its fields under ``Parameters`` or ``Attributes``, so for a
dataclass this test checks the fields itself (:func:`dataclass_findings`, with numpydoc's parser):
every field documented, with a type and a description, and no documented name that is neither a
field nor an attribute of the class. An enum's "parameters" are ``EnumType.__call__``'s (``value``,
``names``, ``module`` ...), which no member list documents: enums are held to GL08 and SS01 only.
"""

import dataclasses
import enum
import importlib
import inspect

import pytest
from numpydoc.docscrape import NumpyDocString
from numpydoc.validate import validate

#: The packages whose ``__all__`` is the public API.
PACKAGES = (
    "auditor",
    "auditor.core",
    "auditor.audit",
    "auditor.platform",
    "auditor.logs",
    "auditor.batch",
    "auditor.tuning",
    "cueing",
    "perception",
    "reports",
)
#: numpydoc's codes that must not occur (numpydoc.validate.ERROR_MSGS has the messages).
CODES = frozenset({"GL08", "SS01", "PR01", "PR02", "PR04", "PR07", "RT01", "RT03"})
#: The codes about a class's parameters, which a dataclass's own check replaces.
PARAMETER_CODES = frozenset({"PR01", "PR02", "PR04", "PR07"})
#: What an enum is held to.
ENUM_CODES = frozenset({"GL08", "SS01"})


def public(package: str) -> list[tuple[str, object]]:
    """The functions and classes a package makes public: ``(name, object)``, each object once."""
    module = importlib.import_module(package)
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n in vars(module) if not n.startswith("_")]
    out, seen = [], set()
    for name in names:
        obj = getattr(module, name)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and id(obj) not in seen:
            seen.add(id(obj))
            out.append((name, obj))
    return out


def _documented(doc: NumpyDocString, section: str) -> dict[str, tuple[str, list[str]]]:
    """A section's entries by name (``a, b : int`` documents both): name -> (type, description)."""
    out = {}
    for p in doc[section]:
        for name in p.name.split(","):
            out[name.strip()] = (p.type, p.desc)
    return out


def dataclass_findings(cls: type) -> list[str]:
    """What a dataclass's docstring misses or invents about its fields: ``code message`` lines, with
    numpydoc's codes for the same faults (PR01 undocumented, PR02 unknown, PR04 no type, PR07 no
    description)."""
    doc = NumpyDocString(inspect.getdoc(cls) or "")
    params, attrs = _documented(doc, "Parameters"), _documented(doc, "Attributes")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    out = []
    missing = [name for name in fields if name not in params and name not in attrs]
    if missing:
        out.append(f"PR01 fields {missing} documented under neither Parameters nor Attributes")
    unknown = [n for n in params if n not in fields or not fields[n].init]
    unknown += [n for n in attrs if n not in fields and not hasattr(cls, n)]
    if unknown:
        out.append(f"PR02 documented {unknown}, which are not fields (or attributes) of the class")
    for name, (type_, desc) in {**attrs, **params}.items():
        if name in fields and not type_:
            out.append(f"PR04 field {name!r} has no type")
        if name in fields and not "".join(desc).strip():
            out.append(f"PR07 field {name!r} has no description")
    return out


def findings(obj: object) -> list[str]:
    """The faults of one public object's docstring: ``code message`` lines (empty when it is sound)."""
    if isinstance(obj, type) and issubclass(obj, enum.Enum):
        codes = ENUM_CODES
    elif dataclasses.is_dataclass(obj):
        codes = CODES - PARAMETER_CODES
    else:
        codes = CODES
    report = validate(f"{obj.__module__}.{obj.__qualname__}")  # type: ignore[attr-defined]
    out = [f"{code} {message}" for code, message in report["errors"] if code in codes]
    if dataclasses.is_dataclass(obj) and "GL08" not in {c for c, _ in report["errors"]}:
        out += dataclass_findings(obj)  # type: ignore[arg-type]
    return out


@pytest.mark.parametrize("package", PACKAGES)
def test_public_docstrings_agree_with_the_signatures(package):
    bad = [f"{package}.{name}: {f}" for name, obj in public(package) for f in findings(obj)]
    assert not bad, f"{len(bad)} docstring faults:\n" + "\n".join(bad)


def test_the_public_api_is_seen():
    """What is checked is the API the docs name: the audit, the model, the readers, the cueing."""
    names = {(p, n) for p in PACKAGES for n, _ in public(p)}
    for expected in [
        ("auditor", "check"),
        ("auditor.audit", "audit"),
        ("auditor.audit", "AuditResult"),
        ("auditor.platform", "Platform"),
        ("auditor.platform", "inverse_kinematics"),
        ("auditor.logs", "read_flight"),
        ("cueing", "classical_washout"),
        ("perception", "score"),
        ("reports", "write_reports"),
    ]:
        assert expected in names


# ---- the check can fail ---------------------------------------------------------------------


def undocumented(a, b=1):
    """Add two numbers.

    Parameters
    ----------
    a : int
        The first.
    c : int
        Not in the signature.

    Returns
    -------
    int
    """
    return a + b


def no_returns(x):
    """Double a number.

    Parameters
    ----------
    x : float
        The number.
    """
    return 2 * x


@dataclasses.dataclass(frozen=True)
class Partly:
    """A dataclass that documents one field and invents another.

    Attributes
    ----------
    x : float
        Documented, m.
    z : float
        Not a field.
    y
    """

    x: float
    y: float
    w: float = 0.0


class Kind(enum.StrEnum):
    """An enum, whose call signature no docstring documents."""

    A = "a"


@pytest.mark.parametrize(
    ("obj", "codes"),
    [(undocumented, {"PR01", "PR02", "RT03"}), (no_returns, {"RT01"}), (Partly, {"PR01", "PR02", "PR04", "PR07"})],
)
def test_the_check_finds_faults(obj, codes):
    """Each fault is found, by the code numpydoc gives it: b undocumented and c invented (PR01, PR02),
    a return value without a description (RT03) or a Returns section (RT01); a dataclass's field w in
    neither section, z not a field, y with neither type nor description."""
    assert {f.split()[0] for f in findings(obj)} == codes


def test_a_sound_enum_and_dataclass_pass():
    """An enum is not asked for its call signature's parameters; this module's own checker passes."""

    @dataclasses.dataclass
    class Sound:
        """A point.

        Parameters
        ----------
        x : float
            Abscissa, m.

        Attributes
        ----------
        y : float
            Ordinate, m (computed).
        """

        x: float
        y: float = dataclasses.field(init=False, default=0.0)

    assert findings(Kind) == []
    assert dataclass_findings(Sound) == []
