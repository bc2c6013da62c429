"""``csv``: a file sink for offline use: one line a packet, ``seq,kind,t,x,y,z,roll,pitch,yaw``.

Poses are P in B, absolute (m, rad), as :class:`~auditor.replay.protocols.Packet`
holds them; ``t`` is the frame's time on the replay's timeline (s). The file
starts with that header line (written by the link, :mod:`auditor.replay.link`).
There is no mode command: a "dof_mode" packet writes nothing.
"""

import numpy as np

from auditor.replay.protocols import KINDS, Packet, Protocol

HEADER = "seq,kind,t,x,y,z,roll,pitch,yaw"


class Csv(Protocol):
    name = "csv"
    rate_hz = 60.0

    def encode(self, packet: Packet) -> list[bytes]:
        if packet.kind == "dof_mode":
            return []
        values = ",".join(f"{v:.9g}" for v in packet.pose)
        return [f"{packet.seq},{packet.kind},{packet.t_s:.6f},{values}\n".encode()]

    def decode(self, data: bytes) -> Packet | None:
        parts = data.decode("utf-8", "replace").strip().split(",")
        if len(parts) != 9 or parts[1] not in KINDS[1:]:
            raise ValueError(f"not a line of {HEADER}")
        return Packet(parts[1], int(parts[0]), np.array([float(p) for p in parts[3:]]), float(parts[2]))


PROTOCOL = Csv
