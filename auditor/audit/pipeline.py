"""The audit end to end: log -> flight -> cue -> legs -> limits -> verdict."""

import dataclasses
import hashlib
import importlib
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from auditor.audit import limits as lim
from auditor.audit.attribution import attribute
from auditor.audit.result import AuditResult, SuggestedScale
from auditor.audit.scale import search_scale
from auditor.core._chunks import map_chunks
from auditor.platform import inverse_dynamics
from auditor.platform.dynamics import check_model


def _load_inputs(log, platform, cueing, system, component):
    from auditor.core.series import FlightSeries
    from auditor.platform import Platform, load_platform
    from cueing import CueingParams, load_cueing

    if isinstance(log, FlightSeries):
        flight = log
    else:
        from auditor.logs import read_flight

        flight = read_flight(log, system=system, component=component)
    pf = platform if isinstance(platform, Platform) else load_platform(platform)
    params = cueing if isinstance(cueing, CueingParams) else load_cueing(cueing)
    return flight, pf, params


@contextmanager
def _timed(timings, stage: str):
    """Add the wall time of the block to ``timings[stage]`` (s), if timings is a dict."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        if timings is not None:
            timings[stage] = timings.get(stage, 0.0) + time.perf_counter() - t0


class _Evaluator:
    """Runs cue + model + limits at given cue scales.

    The cue always runs over the whole flight, every segment of it (its
    filters have memory; each segment restarts them from rest, see
    :mod:`cueing.segments`), so every trial of the scale search cues every
    segment; the model can run on a subset of samples, since it is
    evaluated sample by sample. The model runs chunk by chunk (:func:`map_chunks`) and each
    chunk keeps only what its caller needs: the full leg kinematics of a
    long flight would be about 1 kB per sample.
    """

    def __init__(self, flight, platform, params, model, limit_values, progress=None, timings=None):
        self.flight, self.platform, self.params, self.model = flight, platform, params, model
        self.limits = limit_values
        self.progress = progress
        self.timings = timings
        self.runs = 0
        self._passing = None  # (scales, demand) of the last passing trial on a subset
        #: the checked values at home, with no motion (n = 1)
        self.home_values = lim.checked_values(platform, inverse_dynamics(platform, platform.home_demand, model))
        self._home_util = {k: float(np.max(v)) / limit_values[k] for k, v in self.home_values.items()}

    def cue(self, k_translation: float, k_rotation: float, record_events: bool = True):
        from cueing import washout

        p = self.params
        s = p.scale
        scaled = dataclasses.replace(
            p,
            scale=dataclasses.replace(
                s,
                specific_force=tuple(k_translation * g for g in s.specific_force),
                body_rate=tuple(k_rotation * g for g in s.body_rate),
                attitude=tuple(k_rotation * g for g in s.attitude),
            ),
        )
        pf = self.platform
        self.runs += 1
        if self.progress:
            self.progress(f"cue and model, run {self.runs}")
        with _timed(self.timings, "cueing"):
            return washout(self.flight, scaled, home=pf.home, cg_platform=pf.payload.cg, record_events=record_events)

    def _model(self, demand, condition, keep):
        """``keep(demand_chunk, loads_chunk, values_chunk) -> dict`` over the
        demand's samples, joined."""
        pf, model = self.platform, self.model

        def chunk(sl):
            d = demand.rows(sl)
            loads = inverse_dynamics(pf, d, model, certify_below=None if condition is True else condition)
            return keep(d, loads, lim.checked_values(pf, loads))

        with _timed(self.timings, "model (kinematics, dynamics, limits)"):
            return map_chunks(chunk, len(demand))

    def series(self, demand, legs: bool = True):
        """The reported run: checked values, exact condition numbers, and
        (``legs``) the per-leg series the reports plot: 152 B per sample for
        the values alone, 296 B with the legs' length, speed and force.

        The platform joints are not kept (144 B per sample): the recording
        recomputes them from the pose of the samples it shows."""

        def keep(d, loads, values):
            if not legs:
                return {"values": values}
            kin = loads.kinematics
            return {
                "values": values,
                "leg_length": kin.length,
                "leg_speed": kin.speed,
                "leg_force": loads.force,
            }

        return self._model(demand, True, keep)

    def margins(self, demand):
        """Per sample: the worst utilisation of any limit and leg, and the
        worst *excess* (utilisation above its limit's home value). Condition
        numbers are certified against the singularity limit rather than
        computed everywhere (pass/fail is the same, see
        :func:`~auditor.platform.dynamics.inverse_dynamics`)."""

        def keep(d, loads, values):
            return self.margins_of(lim.utilisations(values, self.limits))

        return self._model(demand, self.limits["singularity"], keep)

    def margins_of(self, utilisations) -> dict:
        """:meth:`margins` from the utilisations of each limit (per sample and
        leg): a dict, or (name, array) pairs made one at a time."""
        util = excess = None
        pairs = utilisations.items() if isinstance(utilisations, dict) else utilisations
        for name, v in pairs:
            u = v if v.ndim == 1 else v.max(axis=1)
            x = u - self._home_util[name]
            util = u if util is None else np.maximum(util, u)
            excess = x if excess is None else np.maximum(excess, x)
        return {"utilisation": util, "excess": excess}

    def run(self, k_translation: float, k_rotation: float, legs: bool = True):
        """The whole pipeline on every sample: the cue and :meth:`series`."""
        cue = self.cue(k_translation, k_rotation)
        return cue, self.series(cue.demand, legs)

    def worst(self, k_translation: float, k_rotation: float, samples=None):
        """Worst utilisation on ``samples`` (indices; None: all), the failing
        samples (indices), and each of ``samples``' excess (see :meth:`margins`)."""
        key = (k_translation, k_rotation)
        if self._passing is not None and self._passing[0] == key:
            full = self._passing[1]
        else:
            full = self.cue(k_translation, k_rotation, record_events=False).demand
        demand = full if samples is None else full.rows(samples)
        m = self.margins(demand)
        w = float(m["utilisation"].max())
        failing = np.flatnonzero(m["utilisation"] > 1.0)
        if samples is not None:
            failing = np.asarray(samples)[failing]
            if w <= 1.0:
                # the search's new passing end: its verification on every
                # sample comes next (or after a failing trial) and reuses this cue
                self._passing = (key, full)
        return w, failing, m["excess"]


def _candidates(excess, fraction: float) -> np.ndarray:
    """Samples that can bind at cue scales near the one ``excess`` came from.

    ``excess`` is each sample's worst utilisation above its limit's home
    value (:meth:`_Evaluator.margins`). A sample whose excess is under
    ``fraction`` of the largest can become the worst one only if the scale
    changes the motion's shape a great deal, so the search runs the model
    on the others only. Every answer is verified on all samples (adding any
    that fail), so a wrong guess costs time, never correctness.

    Returns
    -------
    ndarray of int
        Indices into ``excess``.
    """
    top = float(np.max(excess))
    if not top > 0:
        return np.arange(excess.shape[0])
    return np.flatnonzero(excess >= fraction * top)


#: Candidates from the full-cue run, where the limiters reorder samples most.
FRACTION_FROM_FULL = 0.25
#: Candidates from a trial run, whose neighbours in the bracket are close in scale.
FRACTION_FROM_TRIAL = 0.5
#: Search rounds on candidate samples before searching on all of them.
MAX_GUESSES = 3


def _largest_scale(ev: _Evaluator, pair, w_full: float, w_zero, candidates):
    """Guided search on the candidate samples, verified on all of them.

    After each trial the candidates are narrowed to the samples that can
    bind near that trial's scale (:func:`_candidates`): the trials close in
    on the crossing, so the model runs on ever fewer samples. A verification
    that fails tells three things, all used by the next round: the scale
    fails on the whole flight (the new top of the bracket), which samples
    fail (never narrowed away again, so each round holds more of them), and
    which bind there (the new candidates). After :data:`MAX_GUESSES` missed
    rounds the search runs on every sample, which its verification cannot
    contradict.
    """
    pinned = np.zeros(0, dtype=np.int64)
    every = np.arange(len(ev.flight))
    k_top, w_top = 1.0, w_full
    for guess in range(MAX_GUESSES + 1):
        memo = {}
        if guess == MAX_GUESSES:
            candidates = pinned = every
        state = {"samples": np.union1d(candidates, pinned)}

        def worst(k, memo=memo, state=state, pinned=pinned):
            if k not in memo:
                sub = state["samples"]
                w, _, excess = ev.worst(*pair(k), samples=sub)
                memo[k] = w
                keep = sub[_candidates(excess, FRACTION_FROM_TRIAL)]
                state["samples"] = np.union1d(keep, pinned)
            return memo[k]

        w0 = w_zero if w_zero is not None else worst(0.0)
        k = search_scale(worst, w_top, w0, k_full=k_top)
        if k is None or k == 1.0:
            return k
        w_all, failing, excess = ev.worst(*pair(k))
        if w_all <= 1.0:
            return k
        # The guess missed these samples: search again with them, below k,
        # which is now known to fail on the whole flight, on the samples
        # that bind there.
        pinned = np.union1d(pinned, failing)
        k_top, w_top = k, w_all
        candidates = _candidates(excess, FRACTION_FROM_FULL)
    raise AssertionError("unreachable: the last round searches every sample")


def suggest_scale(evaluator: _Evaluator, base_scale: float, main_margins: dict | None) -> SuggestedScale:
    """Overall, translational-only and rotational-only scales (see module doc).

    Scales are absolute: a value to pass to ``--scale``, whatever
    ``base_scale`` this run used (``main_margins``, that run's
    :meth:`_Evaluator.margins_of`, used when ``base_scale`` is 1).
    """
    ev = evaluator
    notes = []
    runs0 = ev.runs
    home_values = ev.home_values
    w_home = lim.worst_utilisation(home_values, ev.limits)
    if w_home > 1.0:
        worst = max(home_values, key=lambda k: float(np.max(home_values[k])) / ev.limits[k])
        notes.append(
            f"no cue scale passes: the platform exceeds its {worst} limit at home, with no motion "
            f"({float(np.max(home_values[worst])):.4g} against {ev.limits[worst]:.4g})"
        )
        return SuggestedScale(None, None, None, 0, tuple(notes))
    if base_scale == 1.0:
        at_1 = main_margins
        w_full, excess_1 = float(at_1["utilisation"].max()), at_1["excess"]
    else:
        w_full, _, excess_1 = ev.worst(1.0, 1.0)
    cand = _candidates(excess_1, FRACTION_FROM_FULL)
    overall = _largest_scale(ev, lambda k: (k, k), w_full, w_home, cand)
    if overall is None:
        notes.append("no cue scale passes")
    trans = rot = None
    if overall is not None and overall < 1.0:
        trans = _largest_scale(ev, lambda k: (k, 1.0), w_full, None, cand)
        rot = _largest_scale(ev, lambda k: (1.0, k), w_full, None, cand)
        if trans is None:
            notes.append("scaling the specific-force (translational and tilt) cues alone cannot pass")
        if rot is None:
            notes.append("scaling the body-rate (rotational) cues alone cannot pass")
    return SuggestedScale(overall, trans, rot, ev.runs - runs0, tuple(notes))


def check(
    log,
    platform=None,
    cueing=None,
    *,
    scale: float = 1.0,
    model: str = "paper",
    suggest: bool = True,
    system=None,
    component=None,
    progress=None,
    timings: dict | None = None,
    series: bool = True,
) -> AuditResult:
    """Audit a flight log against a platform: the ``auditor check`` command.

    Parameters
    ----------
    log : str, Path or FlightSeries
        A .tlog, .bin, .ulg or export-format .csv file, or a flight series.
    platform : str, Path or Platform, optional
        Platform file or object; default the embedded Table 1 platform.
    cueing : str, Path or CueingParams, optional
        Cueing file or parameters; default the default tuning.
    scale : float
        Multiplies every cue gain (``--scale``).
    model : {"paper", "exact"}
    suggest : bool
        Search the largest passing scale (costs a few pipeline runs).
    system, component : int, optional
        MAVLink source to read from a tlog with several.
    progress : callable, optional
        ``progress(stage: str)`` is called as each stage starts (the command
        line draws it on a terminal).
    timings : dict, optional
        Filled with the wall time (s) spent per stage ("reading the log",
        "cueing", "model ...", "suggested scale", ...); cueing and model
        times sum over every pipeline run (``--profile``).
    series : bool
        Keep the per-sample series the HTML plots and the recording show
        (``result.series``, about 500 B per sample). False keeps none: the
        verdict, limits, violations and suggested scale are the same, bit for
        bit, and a long flight needs far less memory (the JSON, Markdown,
        JUnit and text reports read no series).

    Returns
    -------
    AuditResult
        ``result.to_dict()`` is the JSON report.

    Notes
    -----
    A flight with gaps (several ``segments``) is audited segment by
    segment: each is cued from rest, no violation interval spans a gap, and
    ``result.gaps`` lists the gaps, time that is not audited.
    """
    check_model(model)
    if not (isinstance(scale, int | float) and np.isfinite(scale) and scale > 0):
        from auditor.core.errors import ConfigError

        raise ConfigError(f"--scale must be a number > 0, got {scale!r}")
    say = progress or (lambda stage: None)
    with _timed(timings, "importing the cueing (scipy.signal)"):
        importlib.import_module("cueing")  # on its own line: ~0.6 s, not part of reading
    say("reading the log")
    with _timed(timings, "reading the log"):
        flight, pf, params = _load_inputs(log, platform, cueing, system, component)
    limits = lim.limit_values(pf)
    ev = _Evaluator(flight, pf, params, model, limits, progress, timings)
    say(f"cueing and model: {len(flight)} samples")
    cue, run = ev.run(scale, scale, legs=series)
    values = run.pop("values")
    t = np.asarray(cue.demand.t_s)

    say("limits and attribution")
    with _timed(timings, "violations and attribution"):
        violations = lim.violation_intervals(t, values, limits, segments=flight.segments)
        # condition numbers are compared only for singularity violations
        exact = any(v.limit == "singularity" for v in violations)
        violations = attribute(pf, cue, model, violations, condition=True if exact else limits["singularity"])
    passed = not violations
    warnings = list(flight.warnings) + list(cue.warnings)
    if cue.events:
        kinds = {}
        for e in cue.events:
            kinds[e.kind] = kinds.get(e.kind, 0) + 1
        what = ", ".join(f"{k} {n}" for k, n in sorted(kinds.items()))
        warnings.append(
            f"the cue was clipped in {len(cue.events)} intervals ({what}): there the platform "
            "does not follow the scaled flight (see the cue events)"
        )
    singular = int(np.isinf(values["force"]).any(axis=1).sum())
    if singular:
        warnings.append(f"{singular} samples are at a singular pose: their forces are unbounded")
    summaries = lim.summaries(t, values, limits)
    kept = {}
    if series:
        util = lim.utilisations(values, limits)
        kept = {
            **run,
            "condition": values["singularity"],  # Eq 15's condition number, exact
            **{f"utilisation_{k}": v for k, v in util.items()},
            "rpy": np.asarray(flight.rpy),
            "omega_body": np.asarray(flight.omega_body),
            "f_body": np.asarray(flight.f_body),
            "p_base": np.asarray(cue.demand.p_base),
            "rpy_platform": np.asarray(cue.demand.rpy),
        }
    # the search needs only each sample's margins (16 B) from this run; each
    # limit's utilisations are made and dropped in turn
    main_margins = None
    if suggest and scale == 1.0:
        main_margins = ev.margins_of(util if series else ((k, v / limits[k]) for k, v in values.items()))
    del values, run
    events = tuple(e.to_dict() for e in cue.events)
    # The search holds cue runs of its own: free this run's cue channels
    # first, so the peak memory is not the sum of both.
    del cue
    if suggest:
        with _timed(timings, "suggested scale (total)"):
            suggested = suggest_scale(ev, scale, main_margins)
    else:
        suggested = SuggestedScale(None, notes=("not searched (--no-suggest)",))
    warnings += list(suggested.notes) if suggested.overall is None and suggest else []

    from auditor import __version__

    info = {
        "log": _log_info(log, flight),
        "platform": pf.to_dict(),
        "cueing": {"name": params.name, "source": params.source, "mode": params.mode},
        "auditor_version": __version__,
    }
    return AuditResult(
        verdict="pass" if passed else "fail",
        model=model,
        scale=float(scale),
        limits=summaries,
        violations=tuple(violations),
        suggested_scale=suggested,
        warnings=tuple(warnings),
        info=info,
        events=events,
        t_s=t,
        series=kept,
        gaps=flight.gaps,
    )


def _log_info(log, flight) -> dict:
    out = {"name": flight.name or str(log), "sources": dict(flight.sources)}
    if isinstance(log, str | Path) and Path(log).is_file():
        out["sha256"] = hashlib.sha256(Path(log).read_bytes()).hexdigest()
    t = np.asarray(flight.t_s)
    if t.size > 1:
        # the rate within segments: the time across a gap holds no samples
        steps = t.size - len(flight.segments)
        span = t[-1] - t[0] - sum(b - a for a, b in flight.gaps)
        if steps > 0 and span > 0:
            out["sample_rate_hz"] = float(steps / span)
    return out
