"""Cue + model + limits at given cue scales: the step the audit and its scale search repeat."""

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auditor.audit import limits as lim
from auditor.core._chunks import map_chunks
from auditor.core.demand import PlatformDemand
from auditor.core.limits import Limit, utilisations
from auditor.core.recorder import Recorder
from auditor.core.series import FlightSeries
from auditor.platform import Platform, inverse_dynamics
from auditor.platform._fast import COMPILED_FROM_SAMPLES
from cueing import CueingParams, CueResult, washout

#: The recorder stages an evaluator times (summed over every run).
CUEING = "cueing"
MODEL = "model (kinematics, dynamics, limits)"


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


class Evaluator:
    """Runs cue + model + limits at given cue scales.

    The cue always runs over the whole flight, every segment of it (its
    filters have memory; each segment restarts them from rest, see
    :mod:`cueing.segments`), so every trial of the scale search cues every
    segment; the model can run on a subset of samples, since it is
    evaluated sample by sample. The model runs chunk by chunk (:func:`map_chunks`) and each
    chunk keeps only what its caller needs: the full leg kinematics of a
    long flight would be about 1 kB per sample.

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
    """

    def __init__(
        self,
        flight: FlightSeries,
        platform: Platform,
        params: CueingParams,
        model: str,
        limits: Mapping[str, Limit],
        recorder: Recorder,
    ):
        self.flight, self.platform, self.params, self.model = flight, platform, params, model
        self.limits = limits
        self.recorder = recorder
        #: pipeline runs (cues of the whole flight) so far
        self.runs = 0
        #: the model in compiled kernels: on long flights, where they repay loading them (the same numbers to
        #: round-off; decided by the flight alone, so an input gives the same report in every process)
        self.compiled = len(flight) >= COMPILED_FROM_SAMPLES
        #: the checked values at home, with no motion (n = 1)
        self.home_values = lim.checked_values(platform, inverse_dynamics(platform, platform.home_demand, model))
        self._home_util = {k: limits[k].utilisation(float(np.max(v))) for k, v in self.home_values.items()}

    def cue(self, k_translation: float, k_rotation: float, record_events: bool = True) -> CueResult:
        """The cue of the whole flight with the channels' gains scaled (:meth:`CueingParams.scaled`)."""
        scaled = self.params.scaled(k_translation, k_rotation)
        pf = self.platform
        self.runs += 1
        self.recorder.say(f"cue and model, run {self.runs}")
        with self.recorder.stage(CUEING):
            return washout(self.flight, scaled, home=pf.home, cg_platform=pf.payload.cg, record_events=record_events)

    def series(self, demand: PlatformDemand, legs: bool = True) -> dict[str, NDArray | dict[str, NDArray]]:
        """The reported run: checked values, exact condition numbers, and
        (``legs``) the per-leg series the reports plot: 152 B per sample for
        the values alone, 296 B with the legs' length, speed and force.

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
            return map_chunks(chunk, len(demand))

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

    def run(self, k_translation: float, k_rotation: float, legs: bool = True) -> tuple[CueResult, dict]:
        """The whole pipeline on every sample: the cue and :meth:`series`."""
        cue = self.cue(k_translation, k_rotation)
        return cue, self.series(cue.demand, legs)

    def worst(self, k_translation: float, k_rotation: float) -> Trial:
        """The :class:`Trial` at these scales, on every sample (one pipeline run)."""
        m = self.margins(self.cue(k_translation, k_rotation, record_events=False).demand)
        return Trial(float(m.utilisation.max()), np.flatnonzero(m.utilisation > 1.0), m.excess)
