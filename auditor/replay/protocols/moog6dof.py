"""``moog6dof``: the Ethernet interface of the Moog 6DOF2000E motion base, in DOF mode.

Commands are UDP datagrams of 32 bytes, big-endian: the motion command word
(MCW, uint32) and seven float32s::

    offset  0  MCW        uint32   DOF_MODE 170, ENGAGE 180, NEW_POSITION 130, PARK 210
    offset  4  roll       float32  rad
    offset  8  pitch      float32  rad
    offset 12  heave      float32  m, up positive, heave_zero_m at neutral
    offset 16  surge      float32  m, forward positive
    offset 20  yaw        float32  rad
    offset 24  lateral    float32  m, right positive
    offset 28  spare      uint32   unused by the base: replay's sequence counter

Positions are offsets from the base's neutral pose, except heave: the base
takes ``heave_zero_m`` (the platform file's ``[replay] heave_zero_m``,
default 0; one open host offsets neutral by -0.2286 m on older firmware) for
the platform's home pose, so heave = heave_zero_m + (home_z - z). The base
answers each command with 40 bytes: latched faults, discrete I/O and machine state
(uint32 each), the six feedback DOFs in the order above (float32), and a
spare word. The low four bits of the machine state encode the state (IDLE 1,
STANDBY 2, ENGAGED 3, PARKING 7, FAULT 8-10, DISABLED 11, INHIBITED 12); bit
5 set (0x20) means DOF mode. The base runs at 60 Hz.

The base has a state machine the host follows (:attr:`Moog6Dof.handshake`):
the host repeats DOF_MODE at the base's rate until the answer has the DOF-mode
bit, ENGAGE until the base reports ENGAGED (it goes through STANDBY for
several seconds), NEW_POSITION each frame, and PARK until it reports IDLE
(through PARKING); each command is one datagram. Replay never sends DISABLE
(220), the command that drops the base under battery power: a normal stop
ramps to neutral and parks. Before pointing replay at a real base, check every
axis's sign at a small amplitude and the heave zero (docs/replay.md).
"""

import struct

import numpy as np

from auditor.replay.protocols import Feedback, Packet, Protocol

MCW = {"dof_mode": 170, "engage": 180, "pose": 130, "park": 210}
_KIND = {v: k for k, v in MCW.items()}
STATES = {1: "idle", 2: "standby", 3: "engaged", 7: "parking", 8: "fault", 9: "fault", 10: "fault",
          11: "disabled", 12: "inhibited"}  # fmt: skip
_STATE_CODE = {"idle": 1, "standby": 2, "engaged": 3, "parking": 7, "fault": 8, "disabled": 11, "inhibited": 12}
#: The machine state's DOF-mode bit.
DOF_MODE_BIT = 0x20
COMMAND = struct.Struct(">I6fI")
RESPONSE = struct.Struct(">III6fI")


class Moog6Dof(Protocol):
    name = "moog6dof"
    rate_hz = 60.0
    has_feedback = True
    feedback_required = True
    handshake = True

    def _dofs(self, pose) -> tuple:
        d = np.asarray(pose, dtype=float) - self.home
        # roll, pitch, heave (up: -z of B, from the base's zero), surge (x), yaw, lateral (y)
        return (d[3], d[4], self.heave_zero_m - d[2], d[0], d[5], d[1])

    def _pose(self, roll, pitch, heave, surge, yaw, lateral):
        return self.home + np.array([surge, lateral, self.heave_zero_m - heave, roll, pitch, yaw])

    def encode(self, packet: Packet) -> list[bytes]:
        # the mode and engage commands carry the neutral pose: the host holds it until engaged
        pose = packet.pose if packet.kind == "pose" else self.home
        return [COMMAND.pack(MCW[packet.kind], *self._dofs(pose), packet.seq & 0xFFFFFFFF)]

    def decode(self, data: bytes) -> Packet | None:
        if len(data) != COMMAND.size:
            raise ValueError(f"a 6DOF2000E command is {COMMAND.size} bytes, got {len(data)}")
        mcw, *dofs, seq = COMMAND.unpack(data)
        if mcw not in _KIND:
            raise ValueError(f"MCW {mcw} is not one replay sends")
        return Packet(_KIND[mcw], seq, self._pose(*dofs))

    def encode_feedback(self, feedback: Feedback) -> bytes:
        state = _STATE_CODE.get(feedback.state, 8) | (DOF_MODE_BIT if feedback.dof_mode else 0)
        return RESPONSE.pack(feedback.faults, 0, state, *self._dofs(feedback.pose), 0)

    def decode_feedback(self, data: bytes) -> Feedback | None:
        if len(data) != RESPONSE.size:
            return None
        faults, _io, state, *dofs, _spare = RESPONSE.unpack(data)
        try:
            return Feedback(STATES.get(state & 0x0F, "unknown"), self._pose(*dofs), faults, bool(state & DOF_MODE_BIT))
        except ValueError:  # a pose that is not six finite numbers: no feedback (the watchdog counts the silence)
            return None


PROTOCOL = Moog6Dof
