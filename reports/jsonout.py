"""The machine-readable report: ``auditor.report/1`` as JSON text."""

import json
import math
from collections.abc import Mapping

import numpy as np

from auditor.audit.result import AuditResult
from reports.formatting import result_of


def to_json(result, *, indent: int | None = 2) -> str:
    """The JSON report of an audit.

    Parameters
    ----------
    result : AuditResult or Mapping
        The audit, or its report dict: checked as
        :meth:`AuditResult.from_dict` reads it (the schema, then each part),
        and written as it is (an older report keeps its keys, and gains none).
    indent : int or None, optional
        Indentation; None writes one line.

    Returns
    -------
    text : str
        The report, ending in a newline. Keys keep the order of
        :meth:`AuditResult.to_dict` (schema first, verdict second), and
        with an ``indent`` every violation and event (any object inside a
        list) is one line, so two runs diff cleanly, line by line, and the
        text is written by json's C encoder (a long flight has thousands of
        them). No ``NaN`` or ``Infinity`` ever appears: any
        non-finite number is written as ``null`` (unbounded), as the
        schema says, and numpy scalars and arrays become plain JSON.

    See Also
    --------
    reports.load_schema : the JSON Schema the text validates against.
    """
    if isinstance(result, AuditResult):
        data = jsonable(result.to_dict())
    else:
        result_of(result)  # a dict that is not a report raises here, not in the JSON
        data = jsonable(result)
    if indent is None:
        return _one_line(data) + "\n"
    return _indented(data, indent, 0) + "\n"


#: One encoder for every line: ``json.dumps`` with these options builds a new encoder on every call,
#: and a long flight's report is tens of thousands of lines.
_ENCODER = json.JSONEncoder(allow_nan=False, ensure_ascii=False, separators=(", ", ": "))
_one_line = _ENCODER.encode


def _indented(x, indent: int, level: int) -> str:
    """Like ``json.dumps(x, indent=indent)``, but records (objects inside a
    list) and lists of plain values on one line each."""
    inner = " " * (indent * (level + 1))
    if isinstance(x, dict) and x:
        items = (f"{inner}{_one_line(k)}: {_indented(v, indent, level + 1)}" for k, v in x.items())
        return "{\n" + ",\n".join(items) + "\n" + " " * (indent * level) + "}"
    if isinstance(x, list) and any(isinstance(v, dict | list) for v in x):
        if all(type(v) is dict for v in x):  # records, a line each: the common long list
            sep = ",\n" + inner
            return "[\n" + inner + sep.join(map(_one_line, x)) + "\n" + " " * (indent * level) + "]"
        items = (inner + (_one_line(v) if isinstance(v, dict) else _indented(v, indent, level + 1)) for v in x)
        return "[\n" + ",\n".join(items) + "\n" + " " * (indent * level) + "]"
    return _one_line(x)


#: The types :func:`jsonable` returns as they are (a float is checked for being finite).
_PLAIN = frozenset((str, int, bool, type(None)))


def jsonable(x):
    """``x`` as plain JSON data: non-finite floats to None, numpy to Python.

    Parameters
    ----------
    x : object
        Nested dicts, lists, tuples, numbers, strings, numpy scalars or
        arrays.

    Returns
    -------
    data : object
        The same structure, made of dict, list, str, int, float, bool and
        None only.

    Raises
    ------
    TypeError
        For a value JSON cannot hold (the message names its type).
    """
    t = type(x)
    if t is float:  # the common case first: a report is mostly floats
        return x if math.isfinite(x) else None
    if x is None or t is str or t is bool or t is int:
        return x
    # a container's plain leaves are taken here, not by a call each: a long flight's report holds
    # tens of thousands of records, and the calls were half of writing it
    if t is dict or isinstance(x, Mapping):
        out = {}
        for k, v in x.items():
            key = k if type(k) is str else str(k)
            tv = type(v)
            if tv is float:
                out[key] = v if math.isfinite(v) else None
            elif tv in _PLAIN:
                out[key] = v
            else:
                out[key] = jsonable(v)
        return out
    if isinstance(x, list | tuple):
        return [
            (v if math.isfinite(v) else None) if type(v) is float else v if type(v) in _PLAIN else jsonable(v)
            for v in x
        ]
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    raise TypeError(f"cannot write a {type(x).__name__} into a JSON report")
