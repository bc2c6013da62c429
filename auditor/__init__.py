"""auditor: can this flight be replayed on this Stewart motion platform?

The pipeline (README, "What it does"): flight log -> :mod:`auditor.logs` ->
:mod:`cueing` -> :mod:`auditor.platform` (inverse kinematics and dynamics
of Yomchinda's paper) -> limits and verdict (:func:`auditor.audit.audit`)
-> :mod:`reports`. Each stage is a plain function of plain data; any can be
used alone.
"""

from auditor.version import __version__ as __version__


def check(
    log,
    platform=None,
    cueing=None,
    *,
    perception=None,
    system: int | None = None,
    component: int | None = None,
    recorder=None,
    **options,
):
    """Read a flight log and audit it: :func:`auditor.audit.audit` on a path.

    :func:`auditor.run.run_check` with a :class:`~auditor.run.RunConfig` of
    these arguments; its result, the Python warnings it recorded issued again.

    Parameters
    ----------
    log : str, Path or FlightSeries
        A .tlog, .bin, .ulg or export-format .csv file, or a flight series.
    platform : str, Path or Platform, optional
        Platform file or object; default the embedded Table 1 platform.
    cueing : str, Path or CueingParams, optional
        Cueing file, preset name or parameters; default the built-in tuning.
    perception : str, Path or PerceptionParams, optional
        Perception set (name or TOML file) or parameters the fidelity is
        scored with; default the default set (:mod:`perception`).
    system, component : int, optional
        MAVLink source to read from a tlog with several.
    recorder : auditor.audit.Recorder, optional
        Told each stage ("reading the log" first) and keeps their times.
    **options
        ``scale``, ``model``, ``suggest``, ``series``, ``with_optimal``: see
        :func:`~auditor.audit.audit`.

    Returns
    -------
    AuditResult
        ``result.to_dict()`` is the JSON report of ``auditor check``.
    """
    # Imported here, not at the top: every `import auditor.<module>` runs this file first,
    # and `import cueing` or `import auditor.core` must not load the log readers and the model.
    from auditor.run import RunConfig, run_check

    config = RunConfig(platform, cueing, perception, system=system, component=component, **options)
    outcome = run_check(log, config, recorder=recorder)
    outcome.rewarn()  # run_check recorded them; the caller's filters decide, as for any call
    return outcome.result
