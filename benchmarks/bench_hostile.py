"""Hostile inputs at full size: `auditor check` and `auditor inspect` must stay bounded.

    python benchmarks/bench_hostile.py [--mb 50] [--only NAME ...] [--limit-gb G] [--timeout S]

Writes each pattern into a temporary folder (nothing is committed), then runs
``auditor check FILE --no-suggest`` and ``auditor inspect FILE`` on it, each in
its own process, and prints per run: exit code, peak resident memory (from
``os.wait4``'s rusage of that child), wall time, CPU time (user + system: less sensitive to a shared machine's
load) and the first stderr line.
The target (issue 13): any input up to 50 MB audited or refused within 1 GB
peak RSS and 15 s on a 2-core VM.

Patterns (``--mb`` scales the generated ones):

- ``fe.tlog``: every byte 0xFE (each one a candidate MAVLink 1 frame start);
- ``a39580.bin``: ``A3 95 80`` repeated (each one a candidate FMT record);
- ``random.tlog``, ``random.bin``: seeded random bytes;
- ``flipped.bin``: a DataFlash log with 1 % of its bytes set to random values
  (the real ArduCopter 3.2 log of another project when present, its corrupt
  ``TimeMS`` gives a 1e8 s span; else a synthetic one from
  :func:`dataflash_log`);
- ``zero``: ``/dev/zero`` (an endless stream, not a file);
- ``cut-third.ulg``, ``tiny.ulg``, ``flipped.ulg``: a ULog cut at a third of
  its length, its first 20 bytes, and 1 % of its data bytes flipped (only where
  the real logs of other projects lie beside the clone).

``--limit-gb`` puts an address-space limit (RLIMIT_AS) on each child, so that
measuring the old code cannot take the machine down (a run that exceeds it
shows as a MemoryError or a kill); ``--timeout`` ends a run that takes longer.
"""

import argparse
import os
import resource
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "logs"
MB = 1 << 20


def _fmt(typ: int, length: int, name: str, fmt: str, cols: str) -> bytes:
    """One DataFlash FMT record (89 bytes)."""
    return bytes((0xA3, 0x95, 0x80, typ, length)) + struct.pack("4s16s64s", name.encode(), fmt.encode(), cols.encode())


def dataflash_log(seconds: float = 60.0, rate_hz: float = 50.0) -> bytes:
    """A small valid modern DataFlash log: FMT, then ATT and IMU records at ``rate_hz``.

    ATT (TimeUS, Roll, Pitch, Yaw in deg) and IMU (TimeUS, I, GyrX..Z in
    rad/s, AccX..Z in m/s^2), a gentle roll/pitch sine; 106 bytes a sample.
    """
    n = int(seconds * rate_hz)
    t = np.arange(n) / rate_hz
    head = _fmt(0x80, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
    head += _fmt(1, 3 + 8 + 12, "ATT", "Qfff", "TimeUS,Roll,Pitch,Yaw")
    head += _fmt(2, 3 + 8 + 1 + 24, "IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    att = np.zeros(n, np.dtype([("h", "3u1"), ("t", "<u8"), ("r", "<f4"), ("p", "<f4"), ("y", "<f4")]))
    att["h"] = (0xA3, 0x95, 1)
    att["t"] = (1e6 * (10 + t)).astype(np.uint64)
    att["r"] = 10 * np.sin(0.5 * t)
    att["p"] = 5 * np.cos(0.3 * t)
    att["y"] = 20 * t % 360
    imu = np.zeros(n, np.dtype([("h", "3u1"), ("t", "<u8"), ("i", "u1"), ("g", "<f4", 3), ("a", "<f4", 3)]))
    imu["h"] = (0xA3, 0x95, 2)
    imu["t"] = att["t"] + 5000
    imu["g"][:, 0] = 0.1 * np.cos(0.5 * t)
    imu["a"][:, 2] = -9.80665
    rec = np.zeros(n, np.dtype([("att", att.dtype), ("imu", imu.dtype)]))
    rec["att"], rec["imu"] = att, imu
    return head + rec.tobytes()


def flip(data: bytes, fraction: float, seed: int = 13, start: int = 0) -> bytes:
    """``data`` with ``fraction`` of its bytes after ``start`` set to random values."""
    rng = np.random.default_rng(seed)
    a = np.frombuffer(data, np.uint8).copy()
    k = rng.choice(np.arange(start, a.shape[0]), size=int(fraction * (a.shape[0] - start)), replace=False)
    a[k] = rng.integers(0, 256, k.shape[0], dtype=np.uint8)
    return a.tobytes()


def write_patterns(folder: Path, mb: float = 50.0, names=None) -> dict:
    """Write the hostile patterns into ``folder``; name -> path (see the module docstring)."""
    folder = Path(folder)
    out = {}
    for name, data in _patterns(int(mb * MB), mb, lambda n: names is None or n in names):
        if isinstance(data, Path):  # a device, read where it is
            out[name] = data
            continue
        p = folder / name
        p.write_bytes(data)
        out[name] = p
    return out


def _patterns(size: int, mb: float, want):
    """``(name, bytes)`` of each wanted pattern, in a fixed order (the random ones share one generator).

    A device is given as its path instead of bytes (``zero``: ``/dev/zero``).
    """
    rng = np.random.default_rng(13)
    if want("fe.tlog"):
        yield "fe.tlog", b"\xfe" * size
    if want("a39580.bin"):
        yield "a39580.bin", b"\xa3\x95\x80" * int(size * 0.96 / 3)
    if want("random.tlog"):
        yield "random.tlog", rng.integers(0, 256, size, dtype=np.uint8).tobytes()
    if want("random.bin"):
        yield "random.bin", rng.integers(0, 256, size, dtype=np.uint8).tobytes()
    if want("flipped.bin"):
        real = SHARED / "copter_real_motorfail_ac321.BIN"
        clean = real.read_bytes() if real.is_file() else dataflash_log(seconds=max(10.0, mb * 6.0))
        yield "flipped.bin", flip(clean, 0.01)
    if want("zero"):
        yield "zero", Path("/dev/zero")
    yield from _ulog_patterns(want)


def _ulog_patterns(want):
    """Cuts and flips of the real PX4 log of another project, when it is present."""
    ulg = SHARED / "quad_real_auavx21_px4.ulg"
    if not ulg.is_file():
        return
    raw = ulg.read_bytes()
    if want("cut-third.ulg"):
        yield "cut-third.ulg", raw[: len(raw) // 3]
    if want("tiny.ulg"):
        yield "tiny.ulg", raw[:20]
    if want("flipped.ulg"):
        yield "flipped.ulg", flip(raw, 0.01, start=len(raw) // 4)


def run(cmd, limit_bytes=None, timeout=None, env=None, cwd=None):
    """Exit code (negative: killed by that signal), peak RSS (MB), wall and CPU time (s), stderr of a child."""

    def pre():
        if limit_bytes:
            resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, preexec_fn=pre, env=env, cwd=cwd)
        rc = rusage = None
        deadline = None if timeout is None else t0 + timeout
        while rc is None:
            pid, status, rusage = os.wait4(p.pid, os.WNOHANG)
            if pid:
                rc = os.waitstatus_to_exitcode(status)
                break
            if deadline is not None and time.perf_counter() > deadline:
                p.kill()
                _, status, rusage = os.wait4(p.pid, 0)
                rc = "timeout"
                break
            time.sleep(0.02)
        p.returncode = 0  # reaped above
        dt = time.perf_counter() - t0
        err.seek(0)
        stderr = err.read().decode("utf-8", "replace")
    return rc, rusage.ru_maxrss / 1024, dt, rusage.ru_utime + rusage.ru_stime, stderr


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=50.0, help="size of the generated patterns, MiB")
    ap.add_argument("--only", nargs="*", help="pattern names to run (default: all)")
    ap.add_argument("--commands", nargs="*", default=["check", "inspect"], choices=["check", "inspect"])
    ap.add_argument("--limit-gb", type=float, help="RLIMIT_AS of each run, GiB")
    ap.add_argument("--timeout", type=float, help="end a run after this many seconds")
    ap.add_argument("--src", type=Path, default=ROOT, help="the auditor source tree to run (default: this one)")
    args = ap.parse_args(argv)
    env = dict(os.environ, PYTHONPATH=str(args.src))
    limit = int(args.limit_gb * (1 << 30)) if args.limit_gb else None
    with tempfile.TemporaryDirectory(prefix="auditor_hostile_") as tmp:
        files = write_patterns(Path(tmp), args.mb, args.only)
        print(f"{'input':<14} {'command':<8} {'exit':>7} {'peak MB':>8} {'time s':>7} {'cpu s':>6}  first stderr line")
        for name, path in files.items():
            for c in args.commands:
                cmd = [sys.executable, "-m", "auditor", c, str(path)] + (["--no-suggest"] if c == "check" else [])
                rc, rss, dt, cpu, err = run(cmd, limit, args.timeout, env, cwd=args.src)  # -m puts the cwd first
                lines = err.strip().splitlines()
                first = lines[0] if lines else ""
                more = f" (+{len(lines) - 1} lines)" if len(lines) > 1 else ""
                print(f"{name:<14} {c:<8} {rc!s:>7} {rss:8.0f} {dt:7.1f} {cpu:6.1f}  {first[:150]}{more}", flush=True)


if __name__ == "__main__":
    main()
