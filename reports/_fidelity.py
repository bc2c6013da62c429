"""Reading a report's ``fidelity`` for the renderers: channel labels, units, bands, the worst channel.

Nothing here scores anything: the numbers are the report's
(:meth:`AuditResult.to_dict` ``["fidelity"]``, docs/perception.md). Plain
Python, no numpy: ``auditor batch``'s workers read it too.
"""

from collections.abc import Mapping

#: Channel key -> (label, SI unit, display unit, factor from SI to display).
CHANNELS = {
    "roll_rate": ("roll rate", "rad/s", "deg/s", 57.29577951308232),
    "pitch_rate": ("pitch rate", "rad/s", "deg/s", 57.29577951308232),
    "yaw_rate": ("yaw rate", "rad/s", "deg/s", 57.29577951308232),
    "fx": ("specific force x", "m/s^2", "m/s^2", 1.0),
    "fy": ("specific force y", "m/s^2", "m/s^2", 1.0),
    "fz": ("specific force z", "m/s^2", "m/s^2", 1.0),
}

#: Standard gravity, m/s^2: at rest, level, the specific force is (0, 0, -G) in a z-down frame.
G = 9.80665


def channels(fidelity: Mapping | None) -> dict:
    """The report's channels (key -> its numbers) in :data:`CHANNELS` order, then any others."""
    got = dict((fidelity or {}).get("channels") or {})
    return {k: got[k] for k in [*CHANNELS, *got] if k in got}


def worst_channel(fidelity: Mapping | None) -> str:
    """The channel of largest ``rms_error_thr`` (the one that adds most to ``total_thr``); "" when none."""
    scored = {k: c["rms_error_thr"] for k, c in channels(fidelity).items() if c.get("rms_error_thr") is not None}
    return max(scored, key=lambda k: scored[k]) if scored else ""


def label(channel: str) -> str:
    """``"pitch rate"`` for ``"pitch_rate"``; the key itself for a channel not in :data:`CHANNELS`."""
    return CHANNELS.get(channel, (channel,))[0]


def rest_value(fidelity: Mapping | None, channel: str) -> float:
    """What the model perceives at rest, level, on a channel (SI): the centre of its threshold band.

    Zero on the rates and on fx, fy; on fz the otolith's DC gain, the
    set's ``otolith.gain``, times the rest specific force -G (the same
    ``rest`` the metrics judge a cue against, docs/perception.md).
    """
    if channel != "fz":
        return 0.0
    gain = (((fidelity or {}).get("perception") or {}).get("otolith") or {}).get("gain") or {}
    value = gain.get("value") if isinstance(gain, Mapping) else gain
    if isinstance(value, list | tuple):
        value = value[-1]  # per axis (x, y, z): z's
    return -G * float(value) if value is not None else 0.0
