"""auditor: can this flight be replayed on this Stewart motion platform?

The pipeline (README, "What it does"): flight log -> :mod:`auditor.logs` ->
:mod:`cueing` -> :mod:`auditor.platform` (inverse kinematics and dynamics
of Yomchinda's paper) -> limits and verdict (:func:`auditor.audit.audit`)
-> :mod:`reports`. Each stage is a plain function of plain data; any can be
used alone.
"""

__version__ = "0.1.0"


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
        ``scale``, ``model``, ``suggest``, ``series``: see
        :func:`~auditor.audit.audit`.

    Returns
    -------
    AuditResult
        ``result.to_dict()`` is the JSON report of ``auditor check``.
    """
    # Imported here, not at the top: every `import auditor.<module>` runs this file first,
    # and `import cueing` or `import auditor.core` must not load the log readers and the model.
    import hashlib
    from pathlib import Path

    from auditor.audit import Recorder, audit
    from auditor.core.series import FlightSeries
    from auditor.logs import read_flight
    from auditor.platform import Platform, load_platform
    from cueing import CueingParams, load_cueing
    from perception import PerceptionParams, load_perception

    rec = recorder if recorder is not None else Recorder()
    pf = platform if isinstance(platform, Platform) else load_platform(platform)
    params = cueing if isinstance(cueing, CueingParams) else load_cueing(cueing)
    felt = perception if isinstance(perception, PerceptionParams) else load_perception(perception)
    options["perception"] = felt
    if isinstance(log, FlightSeries):
        return audit(log, pf, params, recorder=rec, **options)
    with rec.stage("reading the log", announce="reading the log"):
        flight = read_flight(log, system=system, component=component)
    path = Path(log)
    sha256 = None
    if path.is_file():
        with open(path, "rb") as fh:  # in blocks: a long log is not read into memory a second time
            sha256 = hashlib.file_digest(fh, "sha256").hexdigest()
    return audit(flight, pf, params, recorder=rec, log_name=str(log), log_sha256=sha256, **options)
