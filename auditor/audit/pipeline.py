"""The audit, a pure function: flight, platform and cueing in, result out.

flight -> cue -> legs -> limits -> verdict (and the suggested scale). The
log is read by the caller (:func:`auditor.check` reads a path, then calls
:func:`audit`); this module does no I/O.
"""

import dataclasses
import functools
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from auditor.audit import limits as lim
from auditor.audit.attribution import ChannelsAt, SharedChannels, attribute_at, leg_lengths_at, windows
from auditor.audit.evaluator import FIDELITY, Evaluator
from auditor.audit.events import event_warning, merged_events
from auditor.audit.faithfulness import not_faithful
from auditor.audit.fidelity import (
    AuditFidelity,
    Perceived,
    head_point,
    platform_input,
    platform_part,
    score,
    vehicle_columns,
)
from auditor.audit.result import (
    AuditInfo,
    AuditResult,
    AuditSeries,
    LimitName,
    LimitSummary,
    ScaleStatus,
    SuggestedScale,
    Verdict,
)
from auditor.audit.scale import suggest_scale
from auditor.core.errors import ConfigError
from auditor.core.limits import utilisations
from auditor.core.recorder import Recorder
from auditor.core.series import FlightSeries
from auditor.platform import Platform
from auditor.platform.dynamics import check_model
from auditor.version import __version__
from cueing import CueingParams, load_cueing
from perception import Fidelity, PerceptionParams, load_perception

if TYPE_CHECKING:  # the solver (scipy.sparse, osqp) is imported only by an audit that solves
    from auditor.audit.optimal import OptimalCue, OptimalInfo

__all__ = ["audit"]

#: The recorder stage the optimal cueing's solve is timed as (``check --profile``).
OPTIMAL_STAGE = "optimal cueing (solve and full-model check)"


def audit(
    flight: FlightSeries,
    platform: Platform,
    cueing: CueingParams,
    *,
    scale: float = 1.0,
    model: str = "paper",
    suggest: bool = True,
    series: bool = True,
    recorder: Recorder | None = None,
    log_name: str | None = None,
    log_sha256: str | None = None,
    perception: PerceptionParams | None = None,
    with_optimal: bool = False,
) -> AuditResult:
    """Audit a flight against a platform: what ``auditor check`` reports.

    Parameters
    ----------
    flight : FlightSeries
        The flight, read by the caller (:func:`auditor.logs.read_flight`).
    platform : Platform
        The platform it is audited on: geometry, actuators, payload and limits.
    cueing : CueingParams
        How the flight is cued into a platform demand (:func:`cueing.load_cueing`).
    scale : float
        Multiplies every cue gain (``--scale``), > 0.
    model : {"paper", "exact"}
    suggest : bool
        Search the largest passing scale (costs a few pipeline runs).
    series : bool
        Keep the per-sample series the HTML plots and the recording show
        (``result.series``, about 500 B per sample). False keeps none: the
        verdict, limits, violations and suggested scale are the same, bit for
        bit, and a long flight needs far less memory (the JSON, Markdown,
        JUnit and text reports read no series).
    recorder : Recorder, optional
        Told each stage as it starts, and keeps the wall time per stage
        ("cueing", "model ...", "suggested scale (total)", ...; cueing and
        model times sum over every pipeline run: ``--profile``).
    log_name : str, optional
        The report's log name when the flight has none (``flight.name``):
        the path it was read from.
    log_sha256 : str, optional
        The log file's SHA-256, hex, for the report.
    perception : PerceptionParams, optional
        The perception set the cue's fidelity is scored with
        (:func:`perception.load_perception`); default the default set.
    with_optimal : bool
        Also score the optimal cueing on the same flight, platform, scale
        and perception set (the ``optimal`` preset, with this cueing's
        reference point; this cueing itself when its mode is "optimal"):
        ``fidelity.optimal``, the reference (``check --with-optimal``).

    Returns
    -------
    AuditResult
        ``result.to_dict()`` is the JSON report.

    Notes
    -----
    A flight with gaps (several ``segments``) is audited segment by
    segment: each is cued from rest, no violation interval spans a gap, and
    ``result.gaps`` lists the gaps, time that is not audited.

    For ``mode = "optimal"`` the demand is solved first
    (:func:`auditor.audit.optimal.optimal_cue`, checked on the full model
    there) at the scale given, then audited as any cue; the scale search
    is skipped (the demand passes at the scale given).
    """
    check_model(model)
    if not (isinstance(scale, int | float) and np.isfinite(scale) and scale > 0):
        raise ConfigError(f"--scale must be a number > 0, got {scale!r}")
    rec = recorder if recorder is not None else Recorder()
    felt_params = perception if perception is not None else load_perception()
    head = head_point(platform)
    limits = lim.limit_values(platform)
    optimal = None
    if cueing.mode == "optimal":
        from auditor.audit.optimal import optimal_cue

        with rec.stage(OPTIMAL_STAGE, announce="optimal cueing"):
            optimal = optimal_cue(flight, platform, cueing, scale=scale, model=model, felt=felt_params, head_point=head)
        suggest = False
    ev = Evaluator(flight, platform, cueing, model, limits, rec, cue=None if optimal is None else optimal.result)
    rec.say(f"cueing and model: {len(flight)} samples")
    # the search needs only each sample's margins (16 B) from this run; the
    # checked values (152 B a sample) are kept only for the series
    run = ev.report(scale, scale, keep=series, legs=series, margins=suggest and scale == 1.0, head_point=head)
    t = np.asarray(flight.t_s)

    with rec.stage("violations and attribution", announce="limits and attribution"):
        violations = run.findings.violations()
        events = merged_events(run.events, flight.gaps)
        warnings = [*flight.warnings, *run.warnings, *_cue_warnings(events, run.singular)]
        summaries = run.findings.summaries()
        kept = _series(flight, run.series, utilisations(run.series["values"], limits)) if run.series else AuditSeries()
        main_margins = run.margins
        # condition numbers are compared only for singularity violations
        exact = any(v.limit is LimitName.SINGULARITY for v in violations)
        kept_channels = run.channels  # None for a long flight: cued again at the violations' peaks
        channels_at: Callable = functools.partial(ev.channels_at, scale, scale, kept=kept_channels)
        stroke_k = _worst_sample(summaries.get("stroke"), t)
        if stroke_k is not None:  # one cue again serves the attribution and the stroke's leg length
            channels_at = SharedChannels(channels_at, windows(t, flight.segments, [stroke_k])[1])
        violations = attribute_at(
            platform,
            t,
            flight.segments,
            channels_at,
            model,
            violations,
            certify_below=None if exact else limits["singularity"].value,
            compiled=ev.compiled,
        )
        if stroke_k is not None:
            summaries = _with_stroke_length(summaries, platform, t, flight.segments, channels_at, stroke_k)
    # the search holds cue runs of its own: drop this run's first, so the
    # peak memory is not the sum of both
    platform_in = run.platform_input
    if platform_in is None:  # asked for with the head point above
        raise RuntimeError("the reported run kept no platform motion for the fidelity")
    del run, kept_channels
    with rec.stage(FIDELITY, announce="fidelity"):
        vehicle = vehicle_columns(flight, cueing)
        felt = score(flight, vehicle, platform_in, felt_params, keep=series)
    del platform_in
    if suggest:
        with rec.stage("suggested scale (total)"):
            suggested, platform_at = suggest_scale(ev, scale, main_margins, head)
        if suggested.overall is None:
            warnings += suggested.notes
    else:
        suggested, platform_at = SuggestedScale(None, status=ScaleStatus.NOT_SEARCHED), None
    at_suggested, at_scale = _at_suggested(
        ev, flight, vehicle, felt, scale, suggested.overall, head, felt_params, platform_at
    )
    del platform_at
    reference, reference_solver = None, None
    solved = None if optimal is None else optimal.info  # the optimal cue this audit reports, warned of once
    if with_optimal:
        reference, reference_info = _optimal_reference(
            flight, platform, cueing, optimal, scale, model, felt_params, head, vehicle, felt, rec
        )
        reference_solver = reference_info.to_dict()
        solved = reference_info  # the audited optimal cue itself, when there is one
    grid = None if solved is None else solved.grid_warning()
    if grid is not None:
        warnings.append(grid)
    fidelity = AuditFidelity(
        felt_params,
        head,
        felt.fidelity,
        at_suggested,
        at_scale,
        perceived_vehicle=felt.vehicle,
        perceived_platform=felt.platform,
        optimal=reference,
        optimal_solver=reference_solver,
    )
    del felt, vehicle
    return AuditResult(
        verdict=Verdict.FAIL if violations else Verdict.PASS,
        model=model,
        scale=float(scale),
        limits=summaries,
        violations=tuple(violations),
        suggested_scale=suggested,
        warnings=tuple(warnings),
        info=AuditInfo.from_dict(
            _info(flight, platform, cueing, log_name, log_sha256, None if optimal is None else optimal.info)
        ),
        events=tuple(events),
        t_s=t,
        series=kept,
        gaps=flight.gaps,
        not_faithful=not_faithful(flight),
        gap_causes=tuple(c.to_dict() for c in flight.clock.gap_causes or ()),
        boots=tuple(b.to_dict() for b in flight.clock.boots or ()),
        fidelity=fidelity,
    )


def _optimal_reference(
    flight: FlightSeries,
    platform: Platform,
    cueing: CueingParams,
    optimal: "OptimalCue | None",
    scale: float,
    model: str,
    felt_params: PerceptionParams,
    head: NDArray,
    vehicle: tuple[NDArray, NDArray],
    felt: Perceived,
    rec: Recorder,
) -> "tuple[Fidelity, OptimalInfo]":
    """``(fidelity, how it was solved)`` of the optimal cueing on this audit's flight, platform, scale and
    perception set: this audit's own optimal cue, or one solved with the ``optimal`` preset and this
    cueing's reference point."""
    if optimal is None:
        from auditor.audit.optimal import optimal_cue

        params = dataclasses.replace(load_cueing("optimal"), reference=cueing.reference)
        with rec.stage(OPTIMAL_STAGE, announce="the optimal reference"):
            optimal = optimal_cue(flight, platform, params, scale=scale, model=model, felt=felt_params, head_point=head)
    with rec.stage(FIDELITY):
        p_in = platform_part(optimal.result.demand, head)
        at = score(flight, vehicle, p_in, felt_params, felt_vehicle=felt.vehicle)
    return at.fidelity, optimal.info


def _at_suggested(
    ev: Evaluator,
    flight: FlightSeries,
    vehicle: tuple[NDArray, NDArray],
    felt: Perceived,
    scale: float,
    suggested: float | None,
    head: NDArray,
    params: PerceptionParams,
    platform: NDArray | None,
) -> tuple[Fidelity | None, float | None]:
    """``(fidelity, scale)`` at the suggested scale: the perception model on the platform motion of
    the search's verifying run at that scale (``platform``), or, when it kept none (a second search),
    of one cue run more; the audit's own when the suggested scale is the one audited, ``(None,
    None)`` when there is none. ``vehicle``: its channels
    (:func:`~auditor.audit.fidelity.vehicle_columns`); its perceived motion,
    which no scale changes, is reused when the audit kept it."""
    if suggested is None:
        return None, None
    if suggested == scale:
        return felt.fidelity, float(suggested)
    rec = ev.recorder
    if platform is None:
        label = "the fidelity at the suggested scale"
        blocks = ev.cue_blocks(suggested, suggested, record_events=False, label=label)
        demands = ((sl, cue.demand) for sl, cue in ev.timed(blocks))
        platform = platform_input(demands, len(flight), head, rec)
    with rec.stage(FIDELITY):
        at = score(flight, vehicle, platform, params, felt_vehicle=felt.vehicle)
    return at.fidelity, float(suggested)


def _worst_sample(summary: LimitSummary | None, t: NDArray) -> int | None:
    """The sample of a limit's worst case (None without one)."""
    if summary is None or summary.leg is None or t.size == 0:
        return None
    return int(np.clip(np.searchsorted(t, summary.t), 0, t.size - 1))


def _with_stroke_length(
    summaries: dict,
    platform: Platform,
    t: NDArray,
    segments: Sequence[tuple[int, int]],
    channels_at: ChannelsAt,
    k: int,
) -> dict:
    """The stroke summary with the leg's length at its worst case, sample ``k`` (which end the leg went to)."""
    s = summaries["stroke"]
    length = float(leg_lengths_at(platform, t, segments, channels_at, [k])[0, s.leg - 1])
    if not np.isfinite(length):
        return summaries
    return {**summaries, "stroke": dataclasses.replace(s, leg_length=length)}


def _cue_warnings(events: list[dict], singular: int) -> list[str]:
    """What the report warns about the cue: limited intervals, singular samples."""
    out = []
    line = event_warning(events)
    if line:
        out.append(line)
    if singular:
        out.append(f"{singular} samples are at a singular pose: their forces are unbounded")
    return out


def _series(flight: FlightSeries, run: Mapping, util: Mapping[str, NDArray]) -> AuditSeries:
    """The series the plots and the recording show."""
    return AuditSeries(
        leg_length=run["leg_length"],
        leg_speed=run["leg_speed"],
        leg_force=run["leg_force"],
        condition=run["values"]["singularity"],  # Eq 15's condition number, exact
        utilisation=util,
        rpy=np.asarray(flight.rpy),
        omega_body=np.asarray(flight.omega_body),
        f_body=np.asarray(flight.f_body),
        p_base=run["p_base"],
        rpy_platform=run["rpy_platform"],
    )


def _info(
    flight: FlightSeries,
    platform: Platform,
    params: CueingParams,
    log_name: str | None,
    log_sha256: str | None,
    optimal: "OptimalInfo | None" = None,
) -> dict:
    """The report's record of what was audited, with what."""
    log: dict = {"name": flight.name or log_name or "", "sources": dict(flight.sources)}
    if log_sha256 is not None:
        log["sha256"] = log_sha256
    t = np.asarray(flight.t_s)
    if t.size > 1:
        # the rate within segments: the time across a gap holds no samples
        steps = t.size - len(flight.segments)
        span = t[-1] - t[0] - sum(b - a for a, b in flight.gaps)
        if steps > 0 and span > 0:
            log["sample_rate_hz"] = float(steps / span)
    cue: dict = {"name": params.name, "source": params.source, "mode": params.mode}
    if optimal is not None:
        cue["optimal"] = optimal.to_dict()
    return {
        "log": log,
        "platform": platform.to_dict(),
        "cueing": cue,
        "auditor_version": __version__,
    }
