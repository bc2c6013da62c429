"""Benchmark: size and write time of the Rerun recording of a one-hour audit.

Run: ``/work/venv/bin/python benchmarks/bench_recording.py [LOG]`` from the
repository root. LOG defaults to ``/tmp/auditor_hour.tlog`` when it exists,
otherwise a synthetic one-hour 50 Hz flight (as ``bench_cueing.py``). Prints

- the audit's wall time (the baseline, measured in the same run) and the
  best of 3 write times of :func:`reports.recording.write_recording`, also
  as a fraction of the audit;
- the file size, against the raw float64 bytes of the series it holds
  (``np.save`` of the same arrays, the other baseline);
- the size at 3D display rates of 5, 10 (default) and 25 Hz;
- the largest entities, uncompressed, read back with ``rerun.chunk``.
"""

import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from auditor import check  # noqa: E402
from reports.recording import DISPLAY_RATE_HZ, write_recording  # noqa: E402

HOUR_LOG = Path("/tmp/auditor_hour.tlog")


def best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv):
    if argv:
        log = argv[0]
    elif HOUR_LOG.is_file():
        log = str(HOUR_LOG)
    else:
        from bench_cueing import flight

        log = flight()
    t0 = time.perf_counter()
    result = check(log, suggest=False)
    t_audit = time.perf_counter() - t0
    name = log if isinstance(log, str) else "synthetic one-hour flight"
    print(
        f"{name}: {result.samples} samples, {result.duration_s / 3600:.2f} h, "
        f"{len(result.violations)} violations; audit {t_audit:.2f} s (baseline)"
    )

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "hour.rrd"
        t_write = best(lambda: write_recording(result, out))
        size = out.stat().st_size
        raw = Path(tmp) / "raw.npy"
        keys = ("rpy", "omega_body", "f_body", "p_base", "rpy_platform", "leg_length", "leg_speed", "leg_force")
        np.save(raw, np.hstack([result.t_s[:, None]] + [getattr(result.series, k) for k in keys]))
        print(f"write (best of 3): {t_write:.2f} s = {t_write / t_audit:.2f} x the audit")
        print(
            f"file: {size / 2**20:.1f} MiB = {size / raw.stat().st_size:.2f} x the raw float64 series "
            f"({raw.stat().st_size / 2**20:.1f} MiB), {size / result.samples:.0f} B per sample"
        )
        for rate in (5.0, DISPLAY_RATE_HZ, 25.0):
            write_recording(result, out, display_rate_hz=rate)
            print(f"  3D at {rate:4.0f} Hz: {out.stat().st_size / 2**20:.1f} MiB")

        import rerun as rr

        write_recording(result, out)
        sizes = Counter()
        for chunk in rr.chunk.RrdReader(out).stream():
            path = chunk.entity_path
            key = path.split("/violations/")[0] + "/violations/*" if "/violations/" in path else path
            sizes[key] += chunk.to_record_batch().nbytes
        print("largest entities (uncompressed, incl. row ids and time):")
        for key, n in sizes.most_common(8):
            print(f"  {key:38s} {n / 2**20:6.1f} MiB")


if __name__ == "__main__":
    main(sys.argv[1:])
