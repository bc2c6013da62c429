"""Read a one-hour tlog: auditor's reader against pymavlink's, same run, same values.

Usage::

    python benchmarks/bench_logs.py [--log /tmp/auditor_hour.tlog] [--mav-seconds S]
    python benchmarks/bench_logs.py --corpus [--runs 5]

``--corpus`` reads every one-hour corpus flight (``benchmarks/corpus.py``,
cached under ``$TMPDIR/auditor_corpus/``) and the shared real tlogs
concatenated (where present), and prints, per flight, the median of
``--runs`` runs (wall and CPU time, in this process, kernels warm) of each
stage between the bytes and the FlightSeries against the floor, reading
the file's bytes (``np.fromfile``): the walk (frames found, CRC-checked,
in windows as ``read_flight`` reads them), the walk and the decoding of
the messages the series uses (``read_tlog_columns``), the choice of the
source and the streams (sanity screening, clock analysis), and the series
(time base, resampling); then MB/s of the walk and decode and of the whole
``read_flight``, judged by the worst flight (CPU time: one core's work,
whatever else runs on the shared machine).

Generates the log with ``samples/make_flight.py --hour --duration 3600``
when it is missing (about 44 MB, a few minutes, not committed). Then, in
the same run:

1. in this process (numba loaded and the kernels warm), best of three,
   for the vectorised numpy reference (``compiled=False``) and the numba
   kernels (``compiled=True``): ``read_tlog_frames`` (the walk and CRC
   check of every frame), the same plus ``decode`` of the messages the
   flight series uses, and the whole ``read_flight``, split into its
   stages (scan, decode and source choice, clocks and resampling);
2. fresh processes: ``read_tlog_frames`` with each path (the kernels' time
   now includes numba's import and first call), and ``auditor export``
   (default path choice, :data:`auditor.logs.tlog.COMPILED_FROM_BYTES`),
   with the CSV writing split out;
3. numba's first call with an empty cache (compilation) and a cached one;
4. pymavlink: ``mavlink_connection`` + ``recv_match(type=...)`` to the end
   (or for ``--mav-seconds`` and extrapolated by the fraction of the file
   read, said so), and checks that every field of every message it
   returned is identical to auditor's decode.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import TYPES, ensure_hour_log  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from auditor.logs import read_flight, write_csv  # noqa: E402
from auditor.logs.mavlink_dialect import layouts  # noqa: E402
from auditor.logs.streams import assemble_series  # noqa: E402
from auditor.logs.tlog import decode, read_tlog_frames  # noqa: E402
from auditor.logs.tlog_reader import damage_warnings  # noqa: E402
from auditor.logs.tlog_series import choose_vehicle, tlog_streams  # noqa: E402

FRESH = (
    "import sys, time, resource; from auditor.logs.mavlink_dialect import layouts; layouts(); "
    "from auditor.logs.tlog import read_tlog_frames; t0 = time.perf_counter(); "
    "c0 = sum(resource.getrusage(resource.RUSAGE_SELF)[:2]); "
    "f = read_tlog_frames(sys.argv[1], compiled=sys.argv[2] == '1'); "
    "print(time.perf_counter() - t0, sum(resource.getrusage(resource.RUSAGE_SELF)[:2]) - c0)"
)
FIRST_CALL = (
    "import time; t0 = time.perf_counter(); import numpy as np; from auditor.logs import _fast, tlog; "
    "t1 = time.perf_counter(); tlog.scan_tlog(np.fromfile('samples/flight.tlog', np.uint8), compiled=True); "
    "print(t1 - t0, time.perf_counter() - t1)"
)


def best(fn, n=3):
    """Best wall time of ``n`` calls (s) and the last result: the VM is shared."""
    t, out = float("inf"), None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def stages(path, compiled):
    """Wall times (s) of read_flight's stages, and the series."""
    t0 = time.perf_counter()
    frames = read_tlog_frames(path, compiled=compiled)
    t1 = time.perf_counter()
    sysid, compid, _ = choose_vehicle(frames)
    streams = tlog_streams(frames, sysid, compid)
    t2 = time.perf_counter()
    series = assemble_series(streams, name=frames.name, rate_hz=None, warnings=damage_warnings(frames))
    t3 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        write_csv(series, Path(d) / "f.csv")
    t4 = time.perf_counter()
    return {"scan": t1 - t0, "decode+choose": t2 - t1, "clocks+resample": t3 - t2, "csv": t4 - t3}, series


def child(code, *args, env=None):
    """stdout numbers of a python -c child run from the repository root."""
    e = dict(os.environ, PYTHONPATH=str(ROOT), **(env or {}))
    p = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, env=e, cwd=ROOT)
    if p.returncode:
        raise RuntimeError(p.stderr)
    return [float(x) for x in p.stdout.split()]


def pymavlink_read(path, cap_s):
    """pymavlink's messages of TYPES, its time (s), the fraction of the file it read."""
    os.environ["MAVLINK20"] = "1"  # before the dialect loads, so ids above 255 decode
    from pymavlink import mavutil  # here: only this benchmark's reference needs it

    t0 = time.perf_counter()
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    out = {t: [] for t in TYPES}
    n = 0
    while (m := conn.recv_match(type=TYPES)) is not None:
        out[m.get_type()].append(m)
        n += 1
        if cap_s and n % 1000 == 0 and time.perf_counter() - t0 > cap_s:
            return out, time.perf_counter() - t0, conn.f.tell() / path.stat().st_size
    return out, time.perf_counter() - t0, 1.0


def check_values(cols, ref) -> int:
    """Every field of pymavlink's messages equals auditor's (its first messages, when capped)."""
    n_checked = 0
    for t in TYPES:
        msgs = ref[t]
        assert cols[t]["_index"].shape[0] >= len(msgs), t
        if not msgs:
            continue
        for f in msgs[0].get_fieldnames():
            a = cols[t][f][: len(msgs)]
            b = np.array([getattr(m, f) for m in msgs])
            if a.dtype.kind != "S":
                assert np.array_equal(a, b.astype(a.dtype)), f"{t}.{f}"
            n_checked += len(msgs)
    return n_checked


def timed(fn):
    """Wall and CPU time (s, this process's threads summed) of one call, and its result."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def corpus_stages(path, runs):
    """Median wall and CPU times (s) of the stages of ``read_flight`` on one tlog (kernels warm).

    Returns
    -------
    dict
        Stage -> (wall, cpu): ``bytes`` (``np.fromfile``, the floor), ``walk``
        (the windowed walk, no message decoded), ``walk+decode``
        (``read_tlog_columns`` of :data:`auditor.logs.tlog_series.FIELDS`),
        ``source+streams`` (source choice, sanity screening, streams and their
        clocks), ``series`` (time base, resampling) and ``read_flight`` (whole).
    """
    from auditor.core.memory import release_freed
    from auditor.logs.tlog import read_tlog_columns
    from auditor.logs.tlog_series import FIELDS, choose_source, source_streams

    read_flight(path)  # the page cache and the kernels, outside every timing
    rows: dict[str, list] = {}
    for _ in range(runs):
        got = {"bytes": timed(lambda: np.fromfile(path, np.uint8))[:2]}
        got["walk"] = timed(lambda: read_tlog_columns(path, {}, compiled=True))[:2]
        wall, cpu, (stats, cols) = timed(lambda: read_tlog_columns(path, FIELDS, compiled=True))
        got["walk+decode"] = wall, cpu
        release_freed()

        def streams(stats=stats, cols=cols):
            sysid, compid, _ = choose_source(stats, cols, None, None)
            return source_streams(cols, stats.name, sysid, compid, {})

        wall, cpu, made = timed(streams)
        got["source+streams"] = wall, cpu
        del cols
        got["series"] = timed(lambda m=made, n=stats.name: assemble_series(m, name=n, rate_hz=None, warnings=[]))[:2]
        del made
        got["read_flight"] = timed(lambda: read_flight(path))[:2]
        for k, v in got.items():
            rows.setdefault(k, []).append(v)
    return {k: tuple(float(x) for x in np.median(np.array(v), axis=0)) for k, v in rows.items()}


def corpus_main(runs):
    """``--corpus``: every one-hour corpus flight's stages, MB/s, and the worst flight."""
    import corpus

    layouts()
    import auditor.logs._fast  # noqa: F401  numba loaded: the kernels' path, as in a warm process

    flights = [f for f in corpus.FLIGHTS if f != "real" or corpus.real_logs()]
    print(
        f"numpy {np.__version__}, numba {sys.modules['numba'].__version__}; medians of {runs} runs; "
        "CPU s (wall s) per stage; MB/s from CPU time"
    )
    worst = {}
    for name in flights:
        path = corpus.flight_path(name)
        mb = path.stat().st_size / 1e6
        st = corpus_stages(path, runs)
        cells = "  ".join(f"{k} {c:.3f} ({w:.3f})" for k, (w, c) in st.items())
        wd, rf = mb / st["walk+decode"][1], mb / st["read_flight"][1]
        print(f"{name:10s} {mb:5.1f} MB  {cells}")
        print(
            f"{'':10s} walk+decode {wd:5.0f} MB/s, read_flight {rf:5.0f} MB/s, bytes {mb / st['bytes'][1]:5.0f} MB/s; "
            "x bytes: " + ", ".join(f"{k} {c / st['bytes'][1]:.1f}" for k, (w, c) in st.items() if k != "bytes")
        )
        worst[name] = (wd, rf)
    name = min(worst, key=lambda n: worst[n][0])
    print(
        f"worst flight (walk+decode): {name}, {worst[name][0]:.0f} MB/s (target 200); "
        f"whole read worst: {min(v[1] for v in worst.values()):.0f} MB/s"
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--log", type=Path, default=Path("/tmp/auditor_hour.tlog"))
    ap.add_argument(
        "--mav-seconds", type=float, default=0.0, help="stop pymavlink after this long and extrapolate (0: read all)"
    )
    ap.add_argument("--corpus", action="store_true", help="the stages and MB/s of every one-hour corpus flight")
    ap.add_argument("--runs", type=int, default=5, help="runs per flight with --corpus (medians)")
    args = ap.parse_args(argv)
    if args.corpus:
        return corpus_main(args.runs)
    ensure_hour_log(args.log)
    size = args.log.stat().st_size

    layouts()  # pymavlink's dialect import, once, outside every timing (both readers pay it)
    t_scan, t_dec, t_flight, st = {}, {}, {}, {}
    cols: dict = {}
    for c in (False, True):
        read_tlog_frames(args.log, compiled=c)  # the kernels' first call is measured in step 3
        t_scan[c], frames = best(lambda c=c: read_tlog_frames(args.log, compiled=c))
        t_dec[c], (frames, cols) = best(
            lambda c=c: (f := read_tlog_frames(args.log, compiled=c), {t: decode(f, t) for t in TYPES})
        )
        t_flight[c], _ = best(lambda c=c: read_flight(args.log) if c else _numpy_flight(args.log))
        st[c], series = min((stages(args.log, c) for _ in range(3)), key=lambda s: sum(s[0].values()))
    fresh = {c: min((child(FRESH, args.log, int(c)) for _ in range(2)), key=lambda x: x[0]) for c in (False, True)}
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "auditor", "export", str(args.log), "--out", str(Path(d) / "f.csv")],
            env=dict(os.environ, PYTHONPATH=str(ROOT)),
            check=True,
            capture_output=True,
        )
        t_export = time.perf_counter() - t0
        empty = child(FIRST_CALL, env={"NUMBA_CACHE_DIR": d})
        cached = child(FIRST_CALL, env={"NUMBA_CACHE_DIR": d})

    ref, t_mav, frac = pymavlink_read(args.log, args.mav_seconds)
    n_checked = check_values(cols, ref)
    t_ref = t_mav / frac
    est = f" (read {frac:.1%} of the file in {t_mav:.1f} s, extrapolated)" if frac < 1 else ""

    n_msgs = sum(len(v) for v in ref.values())
    print(f"log: {args.log} ({size / 1e6:.1f} MB, {len(frames)} frames, {len(series)} series samples)")
    print(f"pymavlink mavlink_connection + recv_match: {t_ref:.2f} s{est}")
    print("in process, warm (best of 3):        numpy reference   numba kernels   ratio")
    for label, t in (("read_tlog_frames", t_scan), ("scan + decode", t_dec), ("read_flight", t_flight)):
        print(
            f"  {label:34s} {t[False]:8.3f} s      {t[True]:8.3f} s    {t[False] / t[True]:5.1f}x   "
            f"({t_ref / t[False]:.0f}x / {t_ref / t[True]:.0f}x pymavlink)"
        )
    for k in st[False]:
        print(f"    stage {k:28s} {st[False][k]:8.3f} s      {st[True][k]:8.3f} s")
    print(
        f"fresh process, read_tlog_frames (wall, cpu): numpy {fresh[False][0]:.2f} s, {fresh[False][1]:.2f} s; "
        f"numba {fresh[True][0]:.2f} s, {fresh[True][1]:.2f} s (numba's import and first call included)"
    )
    print(f"auditor export (a process, default path): {t_export:.2f} s = {t_ref / t_export:.1f}x faster than pymavlink")
    print(
        f"numba: import {empty[0]:.2f} s; first scan of the sample with an empty cache {empty[1]:.2f} s "
        f"(compilation), cached {cached[1]:.2f} s"
    )
    print(f"values identical: {n_checked} field values x messages checked ({n_msgs} pymavlink messages)")


def _numpy_flight(path):
    """read_flight on the numpy reference path (as for a file under the size threshold)."""
    from auditor.logs import tlog

    saved = tlog.COMPILED_FROM_BYTES, tlog.COMPILED_WARM_FROM_BYTES
    tlog.COMPILED_FROM_BYTES = tlog.COMPILED_WARM_FROM_BYTES = 1 << 62
    mod = sys.modules.pop("auditor.logs._fast", None)  # decode's gather too
    try:
        return read_flight(path)
    finally:
        tlog.COMPILED_FROM_BYTES, tlog.COMPILED_WARM_FROM_BYTES = saved
        if mod is not None:
            sys.modules["auditor.logs._fast"] = mod


if __name__ == "__main__":
    main()
