"""The replay's junctions: how big a one-frame velocity step the ramps and the stops give.

    python benchmarks/bench_replay_junctions.py [--seconds S] [--rate HZ] [--plan FILE.py]

Audits the first S seconds (default 10) of the sample (tests/_hostile.py) at
its suggested scale, plans the frames, and prints, per junction, the largest
one-frame velocity change there over the flight's largest between
consecutive frames (per axis, the worst axis; 1.0 is no larger than the
flight's), and the worst utilisation of any limit over the frames as sent:

- ramp in / flight and flight / ramp out;
- a stop after the fastest frame of the flight (the largest velocity on any
  axis relative to that axis's largest);
- the worst stop over every frame of the replay.

Everything is measured from the frames alone, with one-sided differences
(the velocity of frame i is ``(pose[i] - pose[i-1]) * rate``), independently
of the plan's own checks. ``--plan`` measures another version of
``auditor/replay/plan.py`` (``git show REV:auditor/replay/plan.py > f.py``),
for a before/after.
"""

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1]))
sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

import _hostile as H  # noqa: E402

import auditor  # noqa: E402
from auditor.core.demand import PlatformDemand  # noqa: E402
from auditor.platform import load_platform  # noqa: E402
from cueing import load_cueing  # noqa: E402


def steps(pose, rate):
    """One-frame velocity changes (k - 2, 6): entry i is at frame i + 1 (between its backward
    difference and the next frame's)."""
    return np.abs(np.diff(np.diff(pose, axis=0) * rate, axis=0))


def worst(plan, platform, pose, rate):
    """The worst utilisation of any limit over ``pose``, one-sided differences, at rest before."""
    v = np.vstack([np.zeros(6), np.diff(pose, axis=0) * rate])
    a = np.vstack([np.zeros(6), np.diff(v, axis=0) * rate])
    t = np.arange(len(pose)) / rate
    d = PlatformDemand(t, pose[:, :3], pose[:, 3:], v[:, :3], v[:, 3:], a[:, :3], a[:, 3:])
    return max(plan.utilisation_by_limit(platform, d).values())


def stop_poses(plan, platform, frames, last):
    if hasattr(plan, "stop_after"):
        return plan.stop_after(platform, frames, last).pose
    return plan.stop_ramp(platform, frames.pose[: last + 1], frames.rate_hz)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--plan", help="another plan.py to measure")
    ap.add_argument("--every", type=int, default=3, help="stop after every Nth frame (default 3)")
    args = ap.parse_args(argv)
    if args.plan:
        spec = importlib.util.spec_from_file_location("other_plan", args.plan)
        plan = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(plan)
    else:
        from auditor.replay import plan
    corpus = H.tlog_corpus(args.seconds)
    log = Path("/tmp/bench_replay_junctions.tlog")
    log.write_bytes(corpus.prefix + b"".join(corpus.records))
    pf, params = load_platform(), load_cueing(None)
    scale = min(auditor.check(log, pf, params, scale=1.0, suggest=True).suggested_scale.overall, 1.0)
    result = auditor.check(log, pf, params, scale=scale, suggest=False)
    frames = plan.plan_frames(result, pf, args.rate)
    rate = args.rate
    fl = np.flatnonzero(frames.phase == plan.FLIGHT)
    ref = steps(frames.pose[fl], rate).max(axis=0)
    ref = np.where(ref > 0, ref, np.inf)  # an axis the flight never moves: any step there is noted as inf
    ref_safe = np.where(np.isfinite(ref), ref, 1.0)

    def ratio(s):
        return float(np.max(np.where(np.isfinite(ref), s / ref_safe, np.where(s > 1e-12, np.inf, 0.0))))

    all_steps = steps(frames.pose, rate)
    print(f"{args.seconds:g} s of the sample at scale {scale:.4g}, {rate:g} Hz: {len(frames)} frames, "
          f"flight {fl[0]}..{fl[-1]}")  # fmt: skip
    print(f"  frames as sent: worst utilisation {worst(plan, pf, frames.pose, rate):.3f}")
    print(f"  ramp in / flight: step {ratio(all_steps[fl[0] - 1 : fl[0] + 1].max(axis=0)):.2f}x the flight's largest")
    print(f"  flight / ramp out: step {ratio(all_steps[fl[-1] - 1 : fl[-1] + 1].max(axis=0)):.2f}x")
    v = np.abs(np.diff(frames.pose[fl], axis=0))
    fastest = fl[1] + int(np.argmax(np.max(v / np.maximum(v.max(axis=0), 1e-300), axis=1)))
    rows = []
    for last in sorted(set(range(2, len(frames) - 1, args.every)) | {fastest}):
        seq = np.concatenate([frames.pose[: last + 1], stop_poses(plan, pf, frames, last)])
        junction = steps(seq, rate)[last - 1 : last + 1].max(axis=0)
        rows.append((last, ratio(junction), worst(plan, pf, seq, rate)))
    at = {r[0]: r for r in rows}
    print(f"  stop after the fastest frame ({fastest}): step {at[fastest][1]:.2f}x, "
          f"worst utilisation {at[fastest][2]:.3f}")  # fmt: skip
    big = max(rows, key=lambda r: r[1])
    hot = max(rows, key=lambda r: r[2])
    print(f"  stops after {len(rows)} frames: largest step {big[1]:.2f}x (after frame {big[0]}), "
          f"worst utilisation {hot[2]:.3f} (after frame {hot[0]})")  # fmt: skip


if __name__ == "__main__":
    main()
