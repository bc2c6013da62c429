"""The audit: actuator loads against limits, verdict and suggested scale.

- :mod:`~auditor.audit.pipeline`: :func:`audit`, the whole job, a pure
  function of a flight, a platform and a cueing (no log reading:
  :func:`auditor.check` reads a path, then calls it);
- :mod:`~auditor.audit.limits`: utilisation per limit, violation intervals
  (the limits themselves: :class:`~auditor.core.limits.Limit`);
- :mod:`~auditor.audit.attribution`: which cue channel drives a violation;
- :mod:`~auditor.audit.evaluator`: cue + model + limits at given cue scales;
- :mod:`~auditor.audit.scale`: the largest passing cue scale;
- :mod:`~auditor.audit.result`: the result types (the JSON report).

A run's stage timings and progress go through :class:`~auditor.core.recorder.Recorder`.
"""

from typing import TYPE_CHECKING

from auditor.audit.result import (
    AuditResult,
    AuditSeries,
    Channel,
    LimitName,
    LimitSummary,
    ScaleStatus,
    SuggestedScale,
    Verdict,
    Violation,
)
from auditor.core.limits import Limit
from auditor.core.recorder import ProgressLine, Recorder, Update

__all__ = [
    "AuditResult",
    "AuditSeries",
    "Channel",
    "Limit",
    "LimitName",
    "LimitSummary",
    "ProgressLine",
    "Recorder",
    "ScaleStatus",
    "SuggestedScale",
    "Update",
    "Verdict",
    "Violation",
    "audit",
]

if TYPE_CHECKING:
    from auditor.audit.pipeline import audit


def __getattr__(name: str) -> object:
    # `audit` loads the cueing and the model; the reports import this package
    # for the result types alone, so it is loaded on first use (PEP 562).
    if name == "audit":
        from auditor.audit.pipeline import audit

        return audit
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
