"""auditor: can this flight be replayed on this Stewart motion platform?

The pipeline (README, "What it does"): flight log -> :mod:`auditor.logs` ->
:mod:`cueing` -> :mod:`auditor.platform` (inverse kinematics and dynamics
of Yomchinda's paper) -> limits and verdict -> :mod:`reports`.
Each stage is a plain function of plain data; any can be used alone.
"""

__version__ = "0.1.0"


def check(log, platform=None, cueing=None, **options):
    """Audit a flight log; see :func:`auditor.audit.pipeline.check`.

    Returns the :class:`~auditor.audit.result.AuditResult` whose
    ``to_dict()`` is the JSON report of ``auditor check``.
    """
    from auditor.audit.pipeline import check as _check

    return _check(log, platform, cueing, **options)
