"""Forward kinematics per packet: the analytic Jacobian against the old finite-difference Newton.

    python benchmarks/bench_forward.py [--packets N] [--rate HZ]

A smooth, fast motion of Table 1 (every axis a sinusoid near the workspace's
edge) is sampled at ``--rate``; each packet solves the pose from its six leg
lengths starting from the pose of the packet before, as the emulator does.
Two solvers run in the same process on the same packets:

- ``old``: the emulator's former ``pose_from_lengths`` (Newton's method, one
  step a packet, the Jacobian from six extra leg-length evaluations of
  ``inverse_kinematics`` a step of 1e-6 away);
- ``new``: :func:`auditor.platform.pose_from_lengths` (the analytic leg
  Jacobian, iterated to 1e-12 m in the lengths).

It prints each one's cost a packet (median and 99th percentile, microseconds),
its worst pose error against the truth, and the ratio; then the emulator's
whole handling of one moog6dof packet (decode, actuators, fault checks,
forward kinematics, answer). The machines are shared: read the ratio and the
margin to the budget (1 ms a packet at 1 kHz), not the absolute numbers.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1]))

from auditor.core.demand import PlatformDemand  # noqa: E402
from auditor.platform import inverse_kinematics, leg_lengths, load_platform, pose_from_lengths  # noqa: E402


def old_pose_from_lengths(platform, lengths, guess, iterations: int = 1, tol_m: float = 1e-10):
    """The emulator's solver before issue 26, verbatim: a finite-difference Jacobian."""
    pose = np.asarray(guess, dtype=float).copy()
    target = np.asarray(lengths, dtype=float)
    for _ in range(iterations):
        probe = np.vstack([pose, pose + 1e-6 * np.eye(6)])
        demand = PlatformDemand.static(np.arange(7, dtype=float), probe[:, :3], probe[:, 3:])
        L = inverse_kinematics(platform, demand).length
        miss = target - L[0]
        if np.max(np.abs(miss)) < tol_m:
            break
        jac = (L[1:] - L[0]).T / 1e-6
        pose += np.linalg.solve(jac, miss)
    return pose


def motion(platform, n: int, rate: float) -> np.ndarray:
    t = np.arange(n) / rate
    amp = np.array([0.03, 0.03, 0.03, 0.12, 0.12, 0.2])
    freq = np.array([0.7, 0.9, 1.1, 0.8, 1.0, 0.6])
    return platform.home + amp * np.sin(2 * np.pi * freq * t[:, None])


def run(solver, platform, poses, lengths) -> tuple[np.ndarray, float]:
    cost = np.empty(len(poses) - 1)
    worst = 0.0
    pose = poses[0].copy()
    for k in range(1, len(poses)):
        t0 = time.perf_counter()
        pose = solver(platform, lengths[k], pose)
        cost[k - 1] = time.perf_counter() - t0
        worst = max(worst, float(np.max(np.abs(pose - poses[k]))))
    return cost * 1e6, worst


def emulator_packet(platform, poses) -> np.ndarray:
    from auditor.replay.emulator import Emulator
    from auditor.replay.protocols import Packet

    emu = Emulator(platform, "moog6dof", rate_hz=1000.0, engage_s=0.0, park_s=0.0)
    proto, sink = emu.protocol, ("127.0.0.1", 9)
    for kind in ("dof_mode", "engage", "engage"):
        emu._receive(proto.encode(Packet(kind, 0, platform.home))[0], sink)
    data = [proto.encode(Packet("pose", k, p))[0] for k, p in enumerate(poses)]
    cost = np.empty(len(data))
    for k, d in enumerate(data):
        t0 = time.perf_counter()
        emu._receive(d, sink)
        cost[k] = time.perf_counter() - t0
    emu.close()
    assert emu.state == "engaged", emu.fault
    return cost * 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--packets", type=int, default=2000)
    ap.add_argument("--rate", type=float, default=1000.0)
    args = ap.parse_args()
    pf = load_platform()
    poses = motion(pf, args.packets, args.rate)
    lengths = leg_lengths(pf, poses)
    rows = {}
    for name, solver in (("old", old_pose_from_lengths), ("new", pose_from_lengths)):
        cost, worst = run(solver, pf, poses, lengths)
        rows[name] = cost
        print(f"{name}: {np.median(cost):8.1f} us median, {np.percentile(cost, 99):8.1f} us p99 a packet; "
              f"worst pose error {worst:.2e} (m, rad)")  # fmt: skip
    print(f"new / old (median): {np.median(rows['new']) / np.median(rows['old']):.3f}")
    cost = emulator_packet(pf, _within_speed(pf, args.packets))
    print(f"emulator, one moog6dof packet at 1 kHz: {np.median(cost):.1f} us median, "
          f"{np.percentile(cost, 99):.1f} us p99 (budget 1000 us)")  # fmt: skip


def _within_speed(platform, n: int) -> np.ndarray:
    """A slow motion (Table 1's actuators move 0.02 m/s at most): 1 mm heave and 10 mrad roll at 0.5 Hz."""
    t = np.arange(n) / 1000.0
    return platform.home + np.array([0, 0, 0.001, 0.01, 0, 0]) * np.sin(2 * np.pi * 0.5 * t[:, None])


if __name__ == "__main__":
    main()
