"""Cue + model + limits at given cue scales: the step the audit and its scale search repeat."""

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from auditor.audit import limits as lim
from auditor.audit.attribution import CHANNELS
from auditor.audit.fidelity import STAGE, platform_part
from auditor.core.chunks import Rows, map_chunks
from auditor.core.demand import PlatformDemand
from auditor.core.limits import Limit, utilisations
from auditor.core.recorder import Recorder
from auditor.core.series import FlightSeries
from auditor.platform import COMPILED_FROM_SAMPLES, Platform, inverse_dynamics
from cueing import CueingParams, CueResult
from cueing.blocks import BLOCK, CueBlocks, PrecomputedBlocks

#: Flights up to this many samples (4 cue blocks, 87 minutes at 50 Hz) keep
#: their cue channels from the reported run for the attribution (72 B a
#: sample, 19 MB at most); longer ones are cued again at the violations'
#: peaks, one cue run more, so their memory stays a block's.
KEEP_CHANNELS = 4 * BLOCK

#: The recorder stages an evaluator times (summed over every run).
CUEING = "cueing"
MODEL = "model (kinematics, dynamics, limits)"
FIDELITY = STAGE


@dataclass(frozen=True)
class Margins:
    """Per sample: the worst utilisation of any limit and leg, and the worst
    *excess* (utilisation above that limit's value at home), shape (n,)."""

    utilisation: NDArray
    excess: NDArray


@dataclass(frozen=True)
class Trial:
    """What one scale search trial found on the samples it ran on.

    Attributes
    ----------
    worst : float
        The worst utilisation of any limit, leg and sample.
    failing : ndarray of int
        Indices (into the flight) of the samples above a limit.
    excess : ndarray, shape (m,)
        Each sample's worst excess (:class:`Margins`), in the order of the
        samples the trial ran on.
    """

    worst: float
    failing: NDArray
    excess: NDArray


@dataclass(frozen=True)
class Reported:
    """What the reported run leaves, its model run block by block.

    Attributes
    ----------
    findings : Findings
        Violations and worst cases of every limit.
    singular : int
        Samples at a singular pose (unbounded forces).
    events : tuple of CueEvent
    warnings : tuple of str
        The cue's.
    margins : Margins or None
        Each sample's :class:`Margins`, if asked for.
    series : dict or None
        With ``keep``: "values" (:func:`~auditor.audit.limits.checked_values`),
        "p_base" and "rpy_platform" (the demand's pose, (n, 3)) and, with
        ``legs``, "leg_length", "leg_speed", "leg_force" (n, 6).
    channels : dict or None
        Each cue channel (:data:`~auditor.audit.attribution.CHANNELS`),
        (n, 3), for a flight of up to :data:`KEEP_CHANNELS` samples; None for
        a longer one, whose channels :meth:`Evaluator.channels_at` cues
        again where the attribution needs them.
    platform_input : ndarray or None
        With ``head_point``: the platform's six perception channels, (n, 6)
        (:func:`auditor.audit.fidelity.platform_part` of each block's demand).
    """

    findings: lim.Findings
    singular: int
    events: tuple
    warnings: tuple
    margins: Margins | None
    series: dict | None
    channels: dict | None
    platform_input: NDArray | None = None


class Evaluator:
    """Runs cue + model + limits at given cue scales.

    The cue always runs over the whole flight, every segment of it (its
    filters have memory; each segment restarts them from rest, see
    :mod:`cueing.segments`), so every trial of the scale search cues every
    segment; the model can run on a subset of samples, since it is
    evaluated sample by sample. A long flight is cued in blocks
    (:mod:`cueing.blocks`), each handed to the model and dropped, and the
    model runs chunk by chunk (:func:`map_chunks`); each keeps only what its
    caller needs: the full leg kinematics of a long flight would be about
    1 kB per sample, its cue about 400 B while it is made.

    Parameters
    ----------
    flight : FlightSeries
    platform : Platform
    params : CueingParams
    model : {"paper", "exact"}
    limits : Mapping of str to Limit
        :func:`~auditor.audit.limits.limit_values` of the platform.
    recorder : Recorder
        Times each cue and model run (:data:`CUEING`, :data:`MODEL`).
    block : int, optional
        Samples per cue block (default :data:`cueing.blocks.BLOCK`).
    cue : CueResult, optional
        A cue already made and checked (the optimal cueing,
        :mod:`auditor.audit.optimal`): handed out block by block instead of
        cueing, at the one scale it was made for.
    """

    def __init__(
        self,
        flight: FlightSeries,
        platform: Platform,
        params: CueingParams,
        model: str,
        limits: Mapping[str, Limit],
        recorder: Recorder,
        block: int | None = None,
        cue: CueResult | None = None,
    ):
        self.flight, self.platform, self.params, self.model = flight, platform, params, model
        self.cue = cue
        self.limits = limits
        self.recorder = recorder
        self.block = BLOCK if block is None else block
        #: pipeline runs (cues of the whole flight) so far
        self.runs = 0
        #: the model in compiled kernels: on long flights, where they repay loading them (the same numbers to
        #: round-off; decided by the flight alone, so an input gives the same report in every process)
        self.compiled = len(flight) >= COMPILED_FROM_SAMPLES
        #: the checked values at home, with no motion (n = 1)
        self.home_values = lim.checked_values(platform, inverse_dynamics(platform, platform.home_demand, model))
        self._home_util = {k: limits[k].utilisation(float(np.max(v))) for k, v in self.home_values.items()}

    def cue_blocks(
        self,
        k_translation: float,
        k_rotation: float,
        record_events: bool = True,
        rows: NDArray | None = None,
        label: str = "the audit",
    ) -> CueBlocks:
        """The cue of the whole flight with the channels' gains scaled
        (:meth:`CueingParams.scaled`), block by block: one pipeline run,
        listed as ``label`` among the recorder's runs (``check --profile``).
        ``rows`` (increasing sample indices): each block's demand at its rows
        among these only (``CueBlocks(rows=)``), for a run that needs the
        model there alone. Iterate :meth:`timed` of it, so the cueing is timed."""
        scaled = self.params.scaled(k_translation, k_rotation)
        pf = self.platform
        self.runs += 1
        self.recorder.say(f"cue and model, run {self.runs}")
        self.recorder.run(label, len(self.flight))
        if self.cue is not None:
            return PrecomputedBlocks(self.cue, self.block, rows)  # type: ignore[return-value]  # same protocol
        return CueBlocks(
            self.flight,
            scaled,
            home=pf.home,
            cg_platform=pf.payload.cg,
            record_events=record_events,
            block=self.block,
            rows=rows,
        )

    def timed(self, blocks: CueBlocks) -> Iterator[tuple[slice, CueResult]]:
        """``(rows, cue)`` of each block, the cueing timed as :data:`CUEING`."""
        it = iter(blocks)
        while True:
            with self.recorder.stage(CUEING):
                item = next(it, None)
            if item is None:
                if self.recorder.runs and blocks.rows is not None:
                    self.recorder.runs[-1][1] = blocks.cued  # it ended after the last row asked for
                return
            yield item

    def series(self, demand: PlatformDemand, legs: bool = True) -> dict[str, NDArray | dict[str, NDArray]]:
        """The model on a demand, for the reported run: checked values, exact
        condition numbers, and (``legs``) the per-leg series the reports
        plot: 152 B per sample for the values alone, 296 B with the legs'
        length, speed and force.

        The platform joints are not kept (144 B per sample): the recording
        recomputes them from the pose of the samples it shows.

        Returns
        -------
        dict
            "values" (:func:`~auditor.audit.limits.checked_values`) and, with
            ``legs``, "leg_length", "leg_speed", "leg_force" (n, 6).
        """
        pf, model = self.platform, self.model

        def chunk(sl: slice) -> dict:
            loads = inverse_dynamics(pf, demand.rows(sl), model, condition=True, compiled=self.compiled)
            values = lim.checked_values(pf, loads)
            if not legs:
                return {"values": values}
            kin = loads.kinematics
            return {"values": values, "leg_length": kin.length, "leg_speed": kin.speed, "leg_force": loads.force}

        with self.recorder.stage(MODEL):
            self.recorder.evaluated(len(demand))
            return map_chunks(chunk, len(demand))

    def report(
        self,
        k_translation: float,
        k_rotation: float,
        *,
        keep: bool,
        legs: bool,
        margins: bool,
        head_point: NDArray | None = None,
    ) -> Reported:
        """The reported run: the cue and the model on every sample, block by block.

        Each block's checked values are reduced to :class:`Findings` and
        dropped unless ``keep`` (the series the plots and the recording
        show, ``legs`` with the legs' length, speed and force); ``margins``
        keeps each sample's :class:`Margins` (16 B) for the scale search;
        ``head_point`` (m, in P) keeps the platform's perception channels
        (48 B a sample) for the fidelity, from the same demand.
        """
        blocks = self.cue_blocks(k_translation, k_rotation)
        n = len(self.flight)
        found = lim.Findings(self.flight.t_s, self.limits, segments=self.flight.segments)
        kept, parts = Rows(n), Rows(n)
        singular = 0
        channels = Rows(n) if n <= KEEP_CHANNELS else None
        felt = Rows(n) if head_point is not None else None
        for sl, cue in self.timed(blocks):
            run = self.series(cue.demand, legs and keep)
            values = cast(dict[str, NDArray], run["values"])
            with self.recorder.stage(MODEL):
                found.add(sl.start, values)
                singular += int(np.isinf(values["force"]).any(axis=1).sum())
                if margins:
                    m = self.margins_of((k, self.limits[k].utilisation(v)) for k, v in values.items())
                    parts.put({"utilisation": m.utilisation, "excess": m.excess}, sl)
            if keep:
                kept.put({**run, "p_base": cue.demand.p_base, "rpy_platform": cue.demand.rpy}, sl)
            if channels is not None:
                channels.put({c: getattr(cue, c) for c in CHANNELS}, sl)
            if felt is not None and head_point is not None:
                with self.recorder.stage(FIDELITY):
                    felt.put(platform_part(cue.demand, head_point), sl)
            del run, values, cue
        joined = parts.result() if margins else None
        return Reported(
            findings=found,
            singular=singular,
            events=blocks.events,
            warnings=blocks.warnings,
            margins=Margins(joined["utilisation"], joined["excess"]) if joined is not None else None,
            series=kept.result() if keep else None,
            channels=channels.result() if channels is not None else None,
            platform_input=felt.result() if felt is not None else None,
        )

    def channels_at(
        self, k_translation: float, k_rotation: float, idx: NDArray, kept: dict | None = None
    ) -> dict[str, NDArray]:
        """Each cue channel (:data:`~auditor.audit.attribution.CHANNELS`) at
        the samples ``idx`` (any shape), shape ``idx.shape + (3,)``: from
        ``kept`` (:attr:`Reported.channels`) if given, else cued again block
        by block, for the attribution of a long flight's violations, whose
        cue was not kept (timed as :data:`CUEING`; not a pipeline run)."""
        if kept is not None:
            return {c: kept[c][idx] for c in CHANNELS}
        if self.cue is not None:
            return {c: getattr(self.cue, c)[idx] for c in CHANNELS}
        flat = np.asarray(idx, dtype=np.int64).ravel()
        out = {c: np.empty((flat.size, 3)) for c in CHANNELS}
        scaled = self.params.scaled(k_translation, k_rotation)
        pf = self.platform
        blocks = CueBlocks(
            self.flight, scaled, home=pf.home, cg_platform=pf.payload.cg, record_events=False, block=self.block
        )
        for sl, cue in self.timed(blocks):
            mine = np.flatnonzero((flat >= sl.start) & (flat < sl.stop))
            for c in CHANNELS:
                out[c][mine] = getattr(cue, c)[flat[mine] - sl.start]
        return {c: a.reshape(np.shape(idx) + (3,)) for c, a in out.items()}

    def margins(self, demand: PlatformDemand) -> Margins:
        """:class:`Margins` of a demand. Condition numbers are certified
        against the singularity limit rather than computed everywhere
        (pass/fail is the same, see
        :func:`~auditor.platform.dynamics.inverse_dynamics`)."""
        pf, model, limits = self.platform, self.model, self.limits
        threshold = limits["singularity"].value

        def chunk(sl: slice) -> dict:
            loads = inverse_dynamics(pf, demand.rows(sl), model, certify_below=threshold, compiled=self.compiled)
            m = self.margins_of(utilisations(lim.checked_values(pf, loads), limits).items())
            return {"utilisation": m.utilisation, "excess": m.excess}

        with self.recorder.stage(MODEL):
            self.recorder.evaluated(len(demand))
            joined = map_chunks(chunk, len(demand))
        return Margins(joined["utilisation"], joined["excess"])

    def margins_of(self, utilisations: Iterable[tuple[str, NDArray]]) -> Margins:
        """:class:`Margins` from the utilisations of each limit (per sample
        and leg), as (name, array) pairs that may be made one at a time."""
        util = excess = None
        for name, v in utilisations:
            u = v if v.ndim == 1 else v.max(axis=1)
            x = u - self._home_util[name]
            util = u if util is None else np.maximum(util, u)
            excess = x if excess is None else np.maximum(excess, x)
        if util is None or excess is None:
            raise ValueError("margins of no limit")
        return Margins(util, excess)

    def worst(self, k_translation: float, k_rotation: float, label: str = "the audit") -> Trial:
        """The :class:`Trial` at these scales, on every sample (one pipeline run, listed as ``label``)."""
        rows = Rows(len(self.flight))
        for sl, cue in self.timed(self.cue_blocks(k_translation, k_rotation, record_events=False, label=label)):
            m = self.margins(cue.demand)
            rows.put({"utilisation": m.utilisation, "excess": m.excess}, sl)
        j = rows.result()
        return Trial(float(j["utilisation"].max()), np.flatnonzero(j["utilisation"] > 1.0), j["excess"])
