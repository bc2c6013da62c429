"""``udp-json``: one JSON object a datagram, for custom rigs.

A command is a UTF-8 JSON object::

    {"proto": "auditor-pose/1", "seq": 12, "kind": "pose", "t": 3.5,
     "pose": [x, y, z, roll, pitch, yaw], "home": [x, y, z, roll, pitch, yaw]}

``kind`` is "engage", "pose" or "park"; ``pose`` is P in B (m, rad; B's x
forward, y right, z down), absolute, not an offset; ``home`` is the neutral
pose (in every packet, so a receiver needs no configuration); ``t`` is the
frame's time on the replay's timeline, s. There is no mode command (a
"dof_mode" packet encodes to nothing) and no handshake: each command is sent
once. A rig may answer each command with
``{"proto": "auditor-feedback/1", "state": "engaged", "pose": [...]}``.
"""

import json

import numpy as np

from auditor.replay.protocols import KINDS, STATES, Feedback, Packet, Protocol


class UdpJson(Protocol):
    name = "udp-json"
    rate_hz = 60.0
    has_feedback = True

    def encode(self, packet: Packet) -> list[bytes]:
        if packet.kind == "dof_mode":
            return []
        body = {"proto": "auditor-pose/1", "seq": packet.seq, "kind": packet.kind, "t": round(packet.t_s, 6),
                "pose": [float(x) for x in packet.pose], "home": [float(x) for x in self.home]}  # fmt: skip
        return [json.dumps(body, separators=(",", ":")).encode()]

    def decode(self, data: bytes) -> Packet | None:
        try:
            body = json.loads(data)
            if body.get("proto") != "auditor-pose/1" or body.get("kind") not in KINDS[1:]:
                raise ValueError("not an auditor-pose/1 packet")
            pose = np.asarray(body["pose"], dtype=float).reshape(6)
            return Packet(body["kind"], int(body["seq"]), pose, float(body.get("t", 0.0)))
        except (KeyError, TypeError, json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"not an auditor-pose/1 packet ({e})") from None

    def encode_feedback(self, feedback: Feedback) -> bytes:
        body = {"proto": "auditor-feedback/1", "state": feedback.state, "pose": [float(x) for x in feedback.pose],
                "faults": feedback.faults}  # fmt: skip
        return json.dumps(body, separators=(",", ":")).encode()

    def decode_feedback(self, data: bytes) -> Feedback | None:
        try:
            body = json.loads(data)
            if body.get("proto") != "auditor-feedback/1":
                return None
            state = str(body["state"])  # a state no platform reports is "unknown": it stops a flight as before
            return Feedback(state if state in STATES else "unknown", np.asarray(body["pose"], dtype=float).reshape(6),
                            int(body.get("faults", 0)))  # fmt: skip
        except (KeyError, TypeError, ValueError, UnicodeDecodeError):  # a pose of NaN or infinity included
            return None


PROTOCOL = UdpJson
