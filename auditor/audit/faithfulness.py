"""Whether an audit saw the flight: the reasons it may not have.

An audit is *faithful* when the series it checked holds the motion the
platform would have to follow. It is not when:

- a quantity's source is slower than
  :data:`auditor.core.series.MIN_FAITHFUL_RATE_HZ` (motion above half its
  rate, which drives actuator speed and force, is not in the log);
- the vehicle rebooted (``clock.resets``: the flight is two flights, and
  the platform would have had to stop and start again between them);
- the log has gaps too long to bridge (what happened in them is unseen);
- the audited data lasts less than :data:`MIN_FAITHFUL_DURATION_S` (the
  washout's high-pass filters take seconds to settle: so short a log shows
  only how the cue starts);
- the reader found the series unfaithful for another reason (its warnings
  say which).

The reasons are short phrases for the verdict line (``PASS (not faithful:
attitude 9.8 Hz, 0.36 s of data)``); the warnings say the rest.
"""

import numpy as np

from auditor.core.series import MIN_FAITHFUL_RATE_HZ, FlightSeries

MIN_FAITHFUL_DURATION_S = 10.0
"""Audited data shorter than this, s, is not a faithful audit: the classical
washout's time constants are 1 to 10 s."""


def not_faithful(flight: FlightSeries) -> tuple[str, ...]:
    """Why an audit of ``flight`` is not faithful, in short phrases (empty: it is)."""
    reasons = [
        f"{q} {hz:.3g} Hz" for q, hz in flight.native_rate_hz.items() if 0 < hz < MIN_FAITHFUL_RATE_HZ
    ]  # fmt: skip
    resets = flight.clock.resets
    if resets:
        reasons.append(f"{resets} reboot{'s' * (resets != 1)}")
    gaps = flight.gaps
    if gaps:
        reasons.append(f"{len(gaps)} gap{'s' * (len(gaps) != 1)} in the log")
    t = np.asarray(flight.t_s)
    data_s = float(t[-1] - t[0]) - sum(b - a for a, b in gaps) if t.size > 1 else 0.0
    if data_s < MIN_FAITHFUL_DURATION_S:
        reasons.append(f"{data_s:.2g} s of data")
    if not reasons and not flight.faithful:
        reasons.append("see the warnings")
    return tuple(reasons)
