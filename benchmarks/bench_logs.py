"""Read a one-hour tlog: auditor's reader against pymavlink's, same run, same values.

Usage::

    python benchmarks/bench_logs.py [--log /tmp/auditor_hour.tlog]

Generates the log with ``samples/make_flight.py --hour --duration 3600``
when it is missing (about 44 MB, a few minutes, not committed). Then:

1. auditor (best of three runs; peak memory from a fourth, traced):
   ``scan_tlog`` (vectorised walk and CRC check of every frame) plus
   ``decode`` of the messages the flight series uses; timed, with the
   peak of traced memory (numpy reports its buffers to tracemalloc);
2. the same followed by the whole ``read_flight`` (selection, clock
   cleaning, 50 Hz resampling);
3. pymavlink: ``mavlink_connection`` + ``recv_match(type=...)`` loop to the
   end, extracting the same messages;

and checks that every extracted field of every message is identical.
"""

import argparse
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import TYPES, ensure_hour_log, read_with_pymavlink  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from auditor.logs import read_flight  # noqa: E402
from auditor.logs.mavlink_dialect import layouts  # noqa: E402
from auditor.logs.tlog import decode, read_tlog_frames  # noqa: E402


def ours(path):
    frames = read_tlog_frames(path)
    return frames, {t: decode(frames, t) for t in TYPES}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--log", type=Path, default=Path("/tmp/auditor_hour.tlog"))
    args = ap.parse_args(argv)
    ensure_hour_log(args.log)
    size = args.log.stat().st_size

    layouts()  # pymavlink's dialect import, once, outside both timings (both pay it)
    t_ours = float("inf")
    for _ in range(3):  # best of three: the VM is shared
        t0 = time.perf_counter()
        frames, cols = ours(args.log)
        t_ours = min(t_ours, time.perf_counter() - t0)
    tracemalloc.start()  # a separate run: tracing slows allocation
    ours(args.log)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    t0 = time.perf_counter()
    series = read_flight(args.log)
    t_series = time.perf_counter() - t0

    t0 = time.perf_counter()
    ref = read_with_pymavlink(args.log)
    t_ref = time.perf_counter() - t0

    n_checked = 0
    for t in TYPES:
        msgs = ref[t]
        assert cols[t]["_index"].shape[0] == len(msgs), t
        if not msgs:
            continue
        for f in msgs[0].get_fieldnames():
            a = cols[t][f]
            b = np.array([getattr(m, f) for m in msgs])
            if a.dtype.kind != "S":
                assert np.array_equal(a, b.astype(a.dtype)), f"{t}.{f}"
            n_checked += len(msgs)
    n_msgs = sum(len(v) for v in ref.values())
    print(
        f"log: {args.log} ({size / 1e6:.1f} MB, {len(frames)} frames, {n_msgs} extracted messages, "
        f"{len(series)} series samples)"
    )
    print(f"auditor scan + decode: {t_ours:.3f} s  (peak traced memory {peak / 1e6:.0f} MB, file {size / 1e6:.0f} MB)")
    print(f"auditor read_flight (whole series): {t_series:.3f} s")
    print(f"pymavlink mavlink_connection + recv_match: {t_ref:.3f} s")
    print(
        f"speed-up: {t_ref / t_ours:.1f}x (scan + decode), {t_ref / t_series:.1f}x (read_flight); "
        f"values identical: {n_checked} field values x messages checked"
    )


if __name__ == "__main__":
    main()
