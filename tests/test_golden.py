"""The CLI's outputs on fixed inputs stay what they were (tests/golden/).

Like pyulog's ``test/sample_*.txt``: the JSON and text reports of
``check samples/flight.tlog``, ``platform show --json`` and ``sine`` on the
embedded platform are kept as files. JSON floats are compared to 1e-11
relative, text floats after rounding to 12 significant digits, so a refactor
(or a numpy release) that changes only the last bits of round-off passes
and one that changes anything a user can see fails.
Regenerate with ``python tests/golden/regenerate.py`` when a change is meant.
"""

import json
import math
import re
from pathlib import Path

import pytest

from tests.golden.regenerate import CASES, run_case

GOLDEN = Path(__file__).parent / "golden"
_FLOAT = re.compile(r"-?\d+\.\d+(?:[eE][-+]?\d+)?|-?\d+[eE][-+]?\d+")


class _Close(float):
    """A float that equals another within 1e-11 relative: the same to a user,
    whatever the last bits of round-off (rounding both to 12 digits instead
    would part two values that straddle a rounding boundary)."""

    __hash__ = float.__hash__

    def __eq__(self, other):
        return isinstance(other, float) and math.isclose(self, other, rel_tol=1e-11, abs_tol=1e-300)

    def __ne__(self, other):
        return not self.__eq__(other)


def _round(value):
    if isinstance(value, float):
        return _Close(value)
    if isinstance(value, dict):
        return {k: _round(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_round(v) for v in value]
    return value


def normalise(name: str, text: str):
    """JSON as data whose floats compare to 1e-11; text with every float literal rounded to 12 digits."""
    if name.endswith(".json"):
        return _round(json.loads(text))
    return _FLOAT.sub(lambda m: f"{float(m.group()):.12g}", text).splitlines()


def test_normalise_ignores_only_round_off():
    assert normalise("a.json", "[0.1234567890123]") == normalise("a.json", "[0.1234567890124]")
    # either side of a 12-digit rounding boundary (numpy 2.4.6 against the release the golden files were made with)
    assert normalise("a.json", "[4.096824159345032]") == normalise("a.json", "[4.09682415934496]")
    assert normalise("a.json", "[0.12345678901]") != normalise("a.json", "[0.12345678902]")
    assert normalise("a.txt", "x 1.00000000000001 y") == ["x 1 y"]


@pytest.mark.parametrize("name", sorted(CASES))
def test_output_matches_golden(name):
    expected_code = json.loads((GOLDEN / "exit_codes.json").read_text())[name]
    code, text = run_case(name)
    assert code == expected_code
    assert normalise(name, text) == normalise(name, (GOLDEN / name).read_text())
