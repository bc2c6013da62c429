"""Packet layouts for motion platforms: one module a protocol, found by name.

Each module of this package defines ``PROTOCOL``, a :class:`Protocol`
subclass: adding a protocol is adding a file. A protocol turns a
:class:`Packet` (what replay means to send) into bytes and back (for the
emulator), and encodes and decodes the platform's feedback where it has one.

Poses are those of the model (docs/model.md): the position of the platform
frame P's origin in the base frame B (m, B's axes: x forward, y right, z
down) and the roll, pitch, yaw of P in B (rad). ``home`` is the platform's
neutral pose; a protocol that commands offsets from neutral subtracts it.

A protocol with :attr:`Protocol.handshake` (moog6dof) is a base with a state
machine: the host repeats each command at the protocol's rate until the base
reports the state it leads to (DOF_MODE until the answer has ``dof_mode``,
ENGAGE until "engaged", PARK until "idle"). One without (udp-json, csv) is
sent each command once. :func:`make_protocol` builds a protocol for a
platform, with the platform file's ``[replay]`` settings.
"""

import importlib
import math
import pkgutil
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import ConfigError
from auditor.core.validate import check_array, frozen

#: What a packet asks for: DOF mode (a protocol without a mode command sends nothing for it),
#: engage, a set-point, park.
KINDS = ("dof_mode", "engage", "pose", "park")

#: The states a platform reports (:attr:`Feedback.state`).
STATES = ("idle", "standby", "engaged", "parking", "fault", "disabled", "inhibited", "unknown")


@dataclass(frozen=True)
class Packet:
    """One set-point or command, checked when made (read-only).

    A decoder's bytes that make no valid packet (a kind not in :data:`KINDS`,
    a negative counter, a pose not six finite numbers) raise a ``ValueError``
    (:class:`~auditor.core.errors.ConfigError` or ``ShapeError``), which the
    emulator counts as unreadable.

    Attributes
    ----------
    kind : {"dof_mode", "engage", "pose", "park"}
    seq : int
        Sequence counter, one more each packet sent (0 first).
    pose : ndarray, shape (6,)
        x, y, z (m) of P in B and roll, pitch, yaw (rad) of P in B.
    t_s : float
        The frame's time on the replay's timeline, s (flight time; ramps before
        the flight are negative).
    """

    kind: str
    seq: int
    pose: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    t_s: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"`kind` of a packet must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if isinstance(self.seq, bool) or not isinstance(self.seq, int | np.integer) or self.seq < 0:
            raise ConfigError(f"`seq` of a packet must be an integer >= 0, got {self.seq!r}")
        object.__setattr__(self, "seq", int(self.seq))
        object.__setattr__(self, "pose", frozen(check_array(self.pose, "Packet.pose", (6,))))
        object.__setattr__(self, "t_s", _finite(self.t_s, "Packet.t_s"))


@dataclass(frozen=True)
class Feedback:
    """What a platform reports back, checked when made (read-only): a decoder turns what makes no
    valid feedback (a pose not six finite numbers) into None, never into a pose that no tolerance
    can catch.

    Attributes
    ----------
    state : str
        One of :data:`STATES`.
    pose : ndarray, shape (6,)
        Its measured pose, as :attr:`Packet.pose`.
    faults : int
        Latched fault bits (0: none).
    dof_mode : bool
        The base is in DOF mode (it takes poses as degrees of freedom).
    """

    state: str
    pose: NDArray[np.float64]
    faults: int = 0
    dof_mode: bool = False

    def __post_init__(self) -> None:
        if self.state not in STATES:
            raise ConfigError(f"`state` of feedback must be one of {', '.join(STATES)}, got {self.state!r}")
        object.__setattr__(self, "pose", frozen(check_array(self.pose, "Feedback.pose", (6,))))
        if isinstance(self.faults, bool) or not isinstance(self.faults, int | np.integer) or self.faults < 0:
            raise ConfigError(f"`faults` of feedback must be an integer >= 0, got {self.faults!r}")
        object.__setattr__(self, "faults", int(self.faults))
        if not isinstance(self.dof_mode, bool | np.bool_):
            raise ConfigError(f"`dof_mode` of feedback must be true or false, got {self.dof_mode!r}")
        object.__setattr__(self, "dof_mode", bool(self.dof_mode))


def _finite(value, name: str) -> float:
    """``value`` as a finite float (numpy scalars included); ConfigError naming ``name`` else."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ConfigError(f"`{name}` must be a finite number, got {value!r}")
    f = float(value)
    if not math.isfinite(f):
        raise ConfigError(f"`{name}` must be a finite number, got {value!r}")
    return f


class Protocol:
    """A packet layout. Subclasses set ``name`` and ``rate_hz`` (the rate the controller expects)
    and implement :meth:`encode` and :meth:`decode`; those with feedback also
    :meth:`encode_feedback` and :meth:`decode_feedback`."""

    name = ""
    rate_hz = 60.0
    has_feedback = False
    #: The platform always answers (replay waits for engaged and watches the answers); else it may.
    feedback_required = False
    #: Each command is repeated at the protocol's rate until the base reports the state it leads to.
    handshake = False

    def __init__(self, home, *, heave_zero_m: float = 0.0):
        """``home``: the platform's neutral pose (as :attr:`Packet.pose`); ``heave_zero_m``: the heave
        (m, up positive) a base that commands heave takes for that pose (the platform file's
        ``[replay] heave_zero_m``)."""
        self.home = np.asarray(home, dtype=float).reshape(6)
        self.heave_zero_m = float(heave_zero_m)

    def encode(self, packet: Packet) -> list[bytes]:
        """The datagrams (or lines) of exactly ``packet``, in the order they are sent (``[]`` for a
        kind the protocol has no command for)."""
        raise NotImplementedError

    def decode(self, data: bytes) -> Packet | None:
        """The packet of one datagram (a mode command is a "dof_mode" packet); None for a datagram
        the protocol ignores; ``ValueError`` for bytes that are not one."""
        raise NotImplementedError

    def encode_feedback(self, feedback: Feedback) -> bytes | None:
        return None

    def decode_feedback(self, data: bytes) -> Feedback | None:
        return None


def make_protocol(name: str, platform) -> Protocol:
    """The protocol ``name`` for ``platform``: its home pose and its file's ``[replay]`` settings
    (:class:`~auditor.core.errors.ConfigError` for a name no protocol has)."""
    found = protocols()
    if name not in found:
        raise ConfigError(f"protocol {name!r}: one of {', '.join(found)}")
    return found[name](platform.home, heave_zero_m=platform.replay_heave_zero_m)


def protocols() -> dict[str, type[Protocol]]:
    """Every protocol of this package, by name."""
    found = {}
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        cls = getattr(module, "PROTOCOL", None)
        if cls is not None:
            found[cls.name] = cls
    return dict(sorted(found.items()))
