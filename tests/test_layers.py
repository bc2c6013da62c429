"""The import graph keeps one direction (docs/design.md, "Layers").

Bottom to top: ``auditor.core``; then ``cueing``, ``perception``, ``auditor.platform`` (the
model) and ``auditor.logs`` (the readers), each on core alone; then
``auditor.audit`` on core, cueing, perception and platform; the reports on the audit's
result (and core, and the atomic file writes of ``auditor.outputs``). Each case imports one
package in a fresh interpreter and lists, from its ``sys.modules``, the
project modules it loaded that its layer may not depend on.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The project's top-level packages: a loaded module belongs to the project when its root is one of these.
PROJECT = ("auditor", "cueing", "perception", "reports")

_PROBE = """
import json, sys
import {target}
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in {project!r})))
"""


def _loaded(target: str) -> list[str]:
    """The project modules that ``import target`` loads, in a fresh interpreter."""
    code = _PROBE.format(target=target, project=PROJECT)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"import {target} failed:\n{r.stderr}"
    return json.loads(r.stdout.strip().splitlines()[-1])


def _within(module: str, allowed: tuple[str, ...]) -> bool:
    """Whether ``module`` is one of ``allowed``, inside one, or a package holding one (its __init__
    runs on the way); ``auditor`` itself always is, with its version (its __init__ imports it)."""
    return module in ("auditor", "auditor.version") or any(
        module == a or module.startswith(a + ".") or a.startswith(module + ".") for a in allowed
    )


def _offenders(target: str, allowed: tuple[str, ...]) -> list[str]:
    return [m for m in _loaded(target) if not _within(m, allowed)]


# target -> the project packages it may load (itself included).
CASES = {
    "cueing": ("cueing", "auditor.core"),
    "perception": ("perception", "auditor.core"),
    "auditor.platform": ("auditor.platform", "auditor.core"),
    "auditor.logs": ("auditor.logs", "auditor.core"),
    "auditor.core": ("auditor.core",),
    "auditor.audit": ("auditor.audit", "auditor.core", "auditor.platform", "cueing", "perception"),
    # the search takes flights already read, like the audit: it loads no reader
    "auditor.tuning": ("auditor.tuning", "auditor.audit", "auditor.core", "auditor.platform", "cueing", "perception"),
    # the renderers see the audit's result only; they write through the atomic outputs (on core)
    "reports": ("reports", "auditor.audit.result", "auditor.core", "auditor.outputs"),
    "reports.recording": ("reports", "auditor.audit.result", "auditor.core", "auditor.outputs"),
    "reports.plots": ("reports", "auditor.audit.result", "auditor.core", "auditor.outputs"),
    "auditor.outputs": ("auditor.outputs", "auditor.core"),
}


@pytest.mark.parametrize("target", sorted(CASES))
def test_layer_loads_only_what_it_depends_on(target):
    bad = _offenders(target, CASES[target])
    assert not bad, f"import {target} loads modules outside its layer: {', '.join(bad)}"


def test_the_probe_sees_what_an_import_loads():
    """The check can fail: the readers do load core (their errors), and the probe sees it."""
    loaded = _loaded("auditor.logs")
    assert "auditor.core.errors" in loaded and "auditor.logs.tlog" in loaded
    assert _offenders("auditor.logs", ("auditor.logs",))  # core is outside the logs layer itself
