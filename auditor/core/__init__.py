"""The bottom layer: what every stage of the audit shares, and nothing else.

- :mod:`~auditor.core.errors`: the error family (each maps to an exit code);
- :mod:`~auditor.core.validate`: array checks and read-only copies;
- :mod:`~auditor.core.models`: the dynamics models' names (``--model``);
- :mod:`~auditor.core.frames`: frames, Euler angles and their rates;
- :mod:`~auditor.core.runs`: runs of a boolean mask (intervals, maxima);
- :mod:`~auditor.core.series`: :class:`FlightSeries`, a flight on one time base;
- :mod:`~auditor.core.demand`: :class:`PlatformDemand`, a pose trajectory of P in B;
- :mod:`~auditor.core.limits`: :class:`Limit`, what a checked quantity is held against;
- :mod:`~auditor.core.recorder`: :class:`Recorder`, a run's stage timings and progress.

The log readers, the cueing and the platform model each depend on this layer
only; importing it loads none of them (docs/design.md, "Layers").
"""
