"""Reading a report's ``fidelity`` for the HTML report, the recording, batch and serve.

Nothing here scores anything: the numbers are the report's
(:meth:`AuditResult.to_dict` ``["fidelity"]``, docs/perception.md). Plain
Python, no numpy: ``auditor batch``'s workers read it too. The labels,
units and the worst channel are :mod:`reports._felt`'s (the terminal's and
Markdown's), so every report names the same channel the same way.
"""

from collections.abc import Mapping

from reports import _felt

#: Channel key -> (label, display unit, factor from SI to the display unit): the text and Markdown reports'.
CHANNELS = _felt.CHANNELS

#: Standard gravity, m/s^2: at rest, level, the specific force is (0, 0, -G) in a z-down frame.
G = 9.80665


def channels(fidelity: Mapping | None) -> dict:
    """The report's channels (key -> its numbers) in :data:`CHANNELS` order."""
    return dict(_felt.channels(fidelity or {}))


def worst_channel(fidelity: Mapping | None) -> str:
    """The channel of largest ``rms_error_thr`` (the one that adds most to ``total_thr``), as the
    terminal line names it (:func:`reports._felt.worst`); "" when there is none."""
    return _felt.worst(fidelity or {}) or ""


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
