"""The packages type-check: mypy (settings in pyproject.toml [tool.mypy]) finds nothing.

mypy runs in-process through ``mypy.api`` on auditor, cueing and reports, so a
wrong annotation fails the suite the way a wrong number does. The first run on
a fresh clone takes about 40 s of CPU; later runs use ``.mypy_cache``.
"""

from pathlib import Path

from mypy import api

ROOT = Path(__file__).resolve().parent.parent


def test_mypy_is_clean():
    out, err, status = api.run(["--config-file", str(ROOT / "pyproject.toml"), "--no-error-summary"])
    errors = [line for line in out.splitlines() if ": error:" in line]
    assert status == 0 and not errors, "\n".join(errors[:40] + [err]) + f"\n{len(errors)} mypy errors"
