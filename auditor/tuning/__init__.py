"""``auditor tune``: choose a classical washout's values for the flights at hand.

The search (docs/tune.md) looks for the cueing with the lowest perceived
error (``total_thr``, :mod:`perception`) among those that pass every limit
at scale 1 on every given flight; with several flights, the lowest largest
``total_thr``. It takes flights that are already read, like
:mod:`auditor.audit`, and uses the audit, the cueing and the perception
model; it reads no file and writes none.

- :mod:`~auditor.tuning.space`: the knobs, their bounds, and the map between
  a search vector and a :class:`~cueing.params.CueingParams`;
- :mod:`~auditor.tuning.objective`: the cheap evaluation the search repeats;
- :mod:`~auditor.tuning.search`: :func:`tune`, the search and the full check of its winner;
- :mod:`~auditor.tuning.checks`: a cueing on the full pipeline, for the
  tables (at scale 1, at the suggested scale).
"""

from auditor.tuning.checks import FlightCheck, at_scale, at_suggested
from auditor.tuning.search import Tuned, rotation_threshold_deg_s, tune
from auditor.tuning.space import Knob, knobs

__all__ = ["FlightCheck", "Knob", "Tuned", "at_scale", "at_suggested", "knobs", "rotation_threshold_deg_s", "tune"]
