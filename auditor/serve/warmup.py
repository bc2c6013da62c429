"""Imported once by the fork server the service's workers are forked from: one small audit there,
so that every worker starts with numba loaded, the cueing's kernels compiled and the pipeline's lazy
imports done.

A short flight's audit needs no numba (:mod:`cueing.tilt`), but a long one's does (the reader, the
model, the tilt loop), and numba's import and first kernel take about 0.6 s and, with llvmlite's
library, more address space than a worker's memory limit leaves an audit
(:mod:`auditor.serve.pool`): so numba is loaded here, before any limit, and the warm-up audit takes
the compiled tilt loop. A worker replaced after a drawing or a limit would otherwise pay it on its
next job. A fork copies what the fork server has, so the cost is paid once, when the
service starts. Nothing here reaches a result: a warm-up that fails is reported and skipped.
"""

import sys

import numpy as np


def warm() -> None:
    """Audit (with the scale search) 20 s of gentle synthetic motion on the embedded platform and
    render its JSON, Markdown and JUnit reports, then drop everything."""
    import numba  # noqa: F401  (loaded before the workers' limits; the audit below then takes its kernels)

    import reports
    from auditor.audit import audit
    from auditor.core.series import FlightSeries
    from auditor.platform import load_platform
    from cueing import load_cueing

    t = np.arange(0.0, 20.0, 0.02)
    wave = np.sin(2 * np.pi * 0.5 * t)[:, None]
    rpy = 0.05 * wave * np.array([1.0, 0.5, 0.2])
    omega = 0.05 * np.pi * np.cos(2 * np.pi * 0.5 * t)[:, None] * np.array([1.0, 0.5, 0.2])
    f_body = np.column_stack([0.5 * wave[:, 0], 0.2 * wave[:, 0], np.full(t.size, -9.80665)])
    flight = FlightSeries(t, rpy, omega, f_body, name="warm-up")
    result = audit(flight, load_platform(), load_cueing(), series=False)
    reports.to_json(result), reports.to_markdown(result), reports.to_junit(result)


try:
    warm()
except Exception as e:  # only speed is at stake: say so, and let the workers start cold
    print(f"auditor serve: the workers' warm-up failed ({type(e).__name__}: {e}); they start cold", file=sys.stderr)
