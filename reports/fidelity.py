"""Reading a result's fidelity for the HTML report, the plots, the recording, batch and serve.

Nothing here scores anything: the numbers are the result's
:class:`~auditor.audit.result.AuditFidelity` (the report's ``fidelity``,
docs/perception.md). Plain Python, no numpy: ``auditor batch``'s workers
read it too (from the report's ``fidelity`` record: :func:`worst_channel`
takes either). The labels, units and the worst channel are
:mod:`reports._felt`'s (the terminal's and Markdown's), so every report
names the same channel the same way.
"""

from collections.abc import Mapping
from typing import TYPE_CHECKING

from auditor.audit.result import AuditFidelity
from reports import _felt

if TYPE_CHECKING:
    from perception import ChannelFidelity, Fidelity

#: Channel key -> (label, display unit, factor from SI to the display unit): the text and Markdown reports'.
CHANNELS = _felt.CHANNELS

#: Standard gravity, m/s^2: at rest, level, the specific force is (0, 0, -G) in a z-down frame.
G = 9.80665


def channels(part: "Fidelity") -> "dict[str, ChannelFidelity]":
    """A fidelity's channels (key -> its numbers) in :data:`CHANNELS` order."""
    return dict(_felt.channels(part))


def worst_channel(fidelity: AuditFidelity | Mapping | None) -> str:
    """The channel of largest ``rms_error_thr`` at the scale audited (the one that adds most to
    ``total_thr``), as the terminal line names it (:func:`reports._felt.worst`); "" when there is none.

    ``fidelity`` is a result's, or a report's ``fidelity`` record (the tables of ``auditor batch``
    and of the service are made from the report; an empty one, a report without fidelity, has none)."""
    if fidelity is None:
        return ""
    if isinstance(fidelity, Mapping):
        got = fidelity["channels"] if fidelity else {}
        scored = [(got[k]["rms_error_thr"] or 0.0, k) for k in CHANNELS if k in got]
        return max(scored)[1] if scored else ""
    return _felt.worst(fidelity.fidelity) or ""


def label(channel: str) -> str:
    """``"pitch rate"`` for ``"pitch_rate"``; the key itself for a channel not in :data:`CHANNELS`."""
    return CHANNELS.get(channel, (channel,))[0]


def rest_value(fidelity: AuditFidelity | None, channel: str) -> float:
    """What the model perceives at rest, level, on a channel (SI): the centre of its threshold band.

    Zero on the rates and on fx, fy; on fz the otolith's DC gain, the
    set's ``otolith.gain``, times the rest specific force -G (the same
    ``rest`` the metrics judge a cue against, docs/perception.md).
    """
    if channel != "fz" or fidelity is None:
        return 0.0
    return -G * float(fidelity.params.otolith.gain[-1])  # per axis (x, y, z): z's
