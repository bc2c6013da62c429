"""Hostile and odd flight logs, made from the project's own valid files.

Each valid log is held as a :class:`Corpus`: a ``prefix`` (the part every
reader needs first: DataFlash FMT records, the ULog header and definitions,
the CSV header line; empty for a tlog) and a list of ``records`` (tlog:
8-byte stamp + MAVLink frame; DataFlash: ``A3 95 <type> <payload>``; ULog:
one data message; CSV: one row). The file is ``prefix + records``, so the
record boundaries are known exactly and a mutation can say whether it
damaged a record (and so whether the reader owes a warning).

The valid logs:

- tlog: the first seconds of ``samples/flight.tlog``, split at frame
  boundaries by walking the 0xFE / 0xFD headers (independent of the
  product's reader; the walk must consume the sample exactly);
- DataFlash: ATT (10 Hz) and IMU (50 Hz) records in the modern format
  (``TimeUS``), written here from the sample's own flight series;
- ULog: vehicle_attitude, vehicle_angular_velocity and vehicle_acceleration
  written here from the same series (pyulog reads them back);
- CSV: ``auditor.logs.write_csv`` of the same series.

The pattern builders (``ff_run``, ``fmt_run``, ...) make the scaled-down
versions of the hostile files of issue 13, section 2.

This module also runs as a fork server (``python tests/_hostile.py serve``)
for the memory-bounded CLI runs of ``tests/test_fuzz.py``: it imports the
command line once, then runs each case in a forked child under
``resource.setrlimit(RLIMIT_AS)`` and reports exit code, stderr, peak RSS
and wall time as one JSON line per case.
"""

import io
import struct
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from auditor.logs import read_flight, write_csv

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
SHARED_LOGS = ROOT / ".." / "shared" / "logs"

STAMP_LEN = 8
# MAVLink messages of the sample that carry a vehicle clock: msgid -> (payload offset, struct, s per unit)
CLOCKED = {30: (0, "<I", 1e-3), 27: (0, "<Q", 1e-6), 116: (0, "<I", 1e-3), 33: (0, "<I", 1e-3), 2: (8, "<I", 1e-3)}
ATTITUDE, RAW_IMU, SCALED_IMU2 = 30, 27, 116


@dataclass(frozen=True)
class Corpus:
    """A valid log as prefix + records (see the module docstring).

    Attributes
    ----------
    kind : str
        ``"tlog"``, ``"bin"``, ``"ulg"`` or ``"csv"`` (also the file suffix).
    prefix : bytes
    records : tuple of bytes
    duration_s : float
        Span of the flight series read from the clean file, s.
    samples : int
        Samples of that series.
    record_info : tuple
        Per record, a small dict (tlog: ``msgid``; bin: ``type``; csv: ``t``).
    """

    kind: str
    prefix: bytes
    records: tuple
    duration_s: float = 0.0
    samples: int = 0
    record_info: tuple = field(default_factory=tuple)

    def data(self) -> bytes:
        return self.prefix + b"".join(self.records)

    def write(self, path):
        """The clean file at ``path``; returns ``path``."""
        path.write_bytes(self.data())
        return path

    def boundaries(self) -> np.ndarray:
        """Offsets where a record (or the prefix) ends, 0 included."""
        lens = np.array([len(self.prefix)] + [len(r) for r in self.records], dtype=np.int64)
        return np.concatenate(([0], np.cumsum(lens)))

    def with_records(self, records) -> bytes:
        return self.prefix + b"".join(records)


# --------------------------------------------------------------------------- tlog


def split_tlog(data: bytes) -> list[bytes]:
    """Split a clean tlog into records (stamp + frame) by walking frame headers.

    Raises
    ------
    ValueError
        When the walk does not consume the file exactly (the input is not clean).
    """
    out, i, n = [], 0, len(data)
    while i < n:
        j = i + STAMP_LEN
        if j + 2 > n:
            raise ValueError(f"dangling bytes at {i}")
        magic, plen = data[j], data[j + 1]
        if magic == 0xFE:
            end = j + 6 + plen + 2
        elif magic == 0xFD:
            end = j + 10 + plen + 2 + (13 if data[j + 2] & 1 else 0)
        else:
            raise ValueError(f"no MAVLink magic at {j}")
        if end > n:
            raise ValueError(f"frame at {j} runs past the end")
        out.append(data[i:end])
        i = end
    return out


def tlog_msgid(rec: bytes) -> int:
    f = rec[STAMP_LEN:]
    return f[5] if f[0] == 0xFE else f[7] | (f[8] << 8) | (f[9] << 16)


def _payload_span(rec: bytes) -> tuple[int, int]:
    f0 = STAMP_LEN
    hdr = 6 if rec[f0] == 0xFE else 10
    return f0 + hdr, f0 + hdr + rec[f0 + 1]


def _recrc(rec: bytearray) -> bytes:
    from pymavlink.dialects.v20 import ardupilotmega as mavlink
    from pymavlink.generator.mavcrc import x25crc

    a, b = _payload_span(rec)
    crc = x25crc(bytes(rec[STAMP_LEN + 1 : b]))
    crc.accumulate(struct.pack("B", mavlink.mavlink_map[tlog_msgid(rec)].crc_extra))
    rec[b : b + 2] = struct.pack("<H", crc.crc)
    return bytes(rec)


def tlog_boot_s(rec: bytes) -> float | None:
    """Vehicle time of a record of a clocked message, s (None for others)."""
    mid = tlog_msgid(rec)
    if mid not in CLOCKED:
        return None
    off, fmt, unit = CLOCKED[mid]
    a, b = _payload_span(rec)
    payload = rec[a:b] + bytes(16)  # MAVLink 2 trims trailing zeros
    return struct.unpack_from(fmt, payload, off)[0] * unit


def tlog_restamp(rec: bytes, boot_s: float) -> bytes:
    """The record with its vehicle time set to ``boot_s`` (CRC recomputed; a trimmed payload is re-extended)."""
    mid = tlog_msgid(rec)
    off, fmt, unit = CLOCKED[mid]
    a, b = _payload_span(rec)
    size = struct.calcsize(fmt)
    r = bytearray(rec)
    if a + off + size > b:  # MAVLink 2 trimmed trailing zeros: put them back and fix the length byte
        pad = a + off + size - b
        r[b:b] = bytes(pad)
        r[STAMP_LEN + 1] += pad
    v = int(round(boot_s / unit))
    r[a + off : a + off + size] = struct.pack(fmt, v % (1 << (8 * size)))
    return _recrc(r)


def receive_s(rec: bytes) -> float:
    return int.from_bytes(rec[:STAMP_LEN], "big") * 1e-6


@cache
def sample_records() -> tuple:
    recs = split_tlog(SAMPLE.read_bytes())
    return tuple(recs)


def _series_span(path) -> tuple[float, int]:
    s = read_flight(path)
    return float(s.t_s[-1]), len(s)


@cache
def _sample_series_head(seconds: float):
    """The flight series of the sample's first ``seconds`` (from the tlog reader)."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "head.tlog"
        p.write_bytes(b"".join(tlog_head_records(seconds)))
        return read_flight(p)


def tlog_head_records(seconds: float) -> list[bytes]:
    recs = sample_records()
    t0 = receive_s(recs[0])
    return [r for r in recs if receive_s(r) - t0 < seconds]


@cache
def tlog_corpus(seconds: float = 8.0) -> Corpus:
    recs = tlog_head_records(seconds)
    s = _sample_series_head(seconds)
    info = tuple({"msgid": tlog_msgid(r)} for r in recs)
    return Corpus("tlog", b"", tuple(recs), float(s.t_s[-1]), len(s), info)


# --------------------------------------------------------------------------- DataFlash

DF_HEAD = b"\xa3\x95"
# (type, name, format, columns): the modern ArduCopter layouts of ATT and IMU, plus PARM and MSG
DF_FORMATS = (
    (128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"),
    (64, "PARM", "QNf", "TimeUS,Name,Value"),
    (91, "MSG", "QZ", "TimeUS,Message"),
    (35, "ATT", "QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF"),
    (36, "IMU", "QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz"),
)
_DF_STRUCT = {"Q": "Q", "B": "B", "c": "h", "C": "H", "f": "f", "I": "I", "H": "H", "n": "4s", "N": "16s", "Z": "64s"}


def _df_struct(fmt: str) -> struct.Struct:
    return struct.Struct("<" + "".join(_DF_STRUCT[c] for c in fmt))


def _df_fmt_record(typ, name, fmt, cols) -> bytes:
    length = 3 + _df_struct(fmt).size
    body = struct.pack("<BB4s16s64s", typ, length, name.encode(), fmt.encode(), cols.encode())
    return DF_HEAD + bytes([128]) + body


def _df_record(typ: int, fmt: str, *values) -> bytes:
    return DF_HEAD + bytes([typ]) + _df_struct(fmt).pack(*values)


@cache
def bin_corpus(seconds: float = 8.0) -> Corpus:
    """A modern-format DataFlash log of the sample's first seconds (ATT 10 Hz, IMU 50 Hz)."""
    s = _sample_series_head(seconds)
    boot_us = 31_000_000
    prefix = b"".join(_df_fmt_record(*f) for f in DF_FORMATS)
    prefix += _df_record(64, "QNf", boot_us - 1000, b"INS_ACCEL_FILTER", 20.0)
    prefix += _df_record(91, "QZ", boot_us - 500, b"ArduCopter V4.5.5 (fuzz corpus)")
    recs, info = [], []
    deg = np.degrees(s.rpy)
    for k in range(len(s)):
        us = boot_us + int(round(s.t_s[k] * 1e6))
        w, f = s.omega_body[k], s.f_body[k]
        imu = (us, 0, *map(float, w), *map(float, f), 0, 0, 35.0, 1, 1, 1000, 1000)
        recs.append(_df_record(36, "QBffffffIIfBBHH", *imu))
        info.append({"type": 36})
        if k % 5 == 0:
            r, p, y = deg[k]
            cd = [int(round(x * 100)) for x in (r, r, p, p)]
            yaw = int(round((y % 360) * 100)) % 36000
            recs.append(_df_record(35, "QccccCCCCB", us + 300, cd[0], cd[1], cd[2], cd[3], yaw, yaw, 2, 3, 1))
            info.append({"type": 35})
    return Corpus("bin", prefix, tuple(recs), float(s.t_s[-1]), len(s), tuple(info))


# --------------------------------------------------------------------------- ULog

ULOG_MAGIC = b"ULog\x01\x12\x35"
ULOG_TOPICS = (
    ("vehicle_attitude", "uint64_t timestamp;float[4] q;"),
    ("vehicle_angular_velocity", "uint64_t timestamp;float[3] xyz;"),
    ("vehicle_acceleration", "uint64_t timestamp;float[3] xyz;"),
)


def _ulog_msg(kind: bytes, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), kind[0]) + payload


def _quaternions(rpy: np.ndarray) -> np.ndarray:
    cr, sr = np.cos(rpy[:, 0] / 2), np.sin(rpy[:, 0] / 2)
    cp, sp = np.cos(rpy[:, 1] / 2), np.sin(rpy[:, 1] / 2)
    cy, sy = np.cos(rpy[:, 2] / 2), np.sin(rpy[:, 2] / 2)
    return np.column_stack((cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy))  # fmt: skip


@cache
def ulg_corpus(seconds: float = 8.0) -> Corpus:
    """A ULog of the sample's first seconds: attitude (quaternion), rates and acceleration at 50 Hz."""
    s = _sample_series_head(seconds)
    t0_us = 31_000_000
    prefix = ULOG_MAGIC + b"\x01" + struct.pack("<Q", t0_us)
    prefix += _ulog_msg(b"B", bytes(16) + bytes(24))  # flag bits: no compat/incompat flags, no appended data
    key = b"char[14] sys_name"
    prefix += _ulog_msg(b"I", bytes([len(key)]) + key + b"fuzz-px4-quad!")
    for name, fields in ULOG_TOPICS:
        prefix += _ulog_msg(b"F", f"{name}:{fields}".encode())
    for msg_id, (name, _) in enumerate(ULOG_TOPICS):
        prefix += _ulog_msg(b"A", struct.pack("<BH", 0, msg_id) + name.encode())
    q = _quaternions(s.rpy)
    recs = []
    for k in range(len(s)):
        us = t0_us + int(round(s.t_s[k] * 1e6))
        recs.append(_ulog_msg(b"D", struct.pack("<HQ4f", 0, us, *map(float, q[k]))))
        recs.append(_ulog_msg(b"D", struct.pack("<HQ3f", 1, us + 100, *map(float, s.omega_body[k]))))
        recs.append(_ulog_msg(b"D", struct.pack("<HQ3f", 2, us + 200, *map(float, s.f_body[k]))))
    return Corpus("ulg", prefix, tuple(recs), float(s.t_s[-1]), len(s))


def shared_ulogs() -> list[Path]:
    """The real ULogs of ../shared/logs (empty when that folder is absent)."""
    return sorted(SHARED_LOGS.glob("*.ulg")) if SHARED_LOGS.is_dir() else []


# --------------------------------------------------------------------------- CSV


@cache
def csv_corpus(seconds: float = 8.0) -> Corpus:
    """``write_csv`` of the sample's first seconds: one header line, one row per 50 Hz sample."""
    import tempfile

    s = _sample_series_head(seconds)
    with tempfile.TemporaryDirectory() as d:
        text = write_csv(s, Path(d) / "a.csv").read_bytes()
    lines = text.splitlines(keepends=True)
    info = tuple({"t": float(ln.split(b",", 1)[0])} for ln in lines[1:])
    return Corpus("csv", lines[0], tuple(lines[1:]), float(s.t_s[-1]), len(s), info)


CORPORA = {"tlog": tlog_corpus, "bin": bin_corpus, "ulg": ulg_corpus, "csv": csv_corpus}


def corpus(kind: str) -> Corpus:
    return CORPORA[kind]()


def csv_text(t, *, columns="t,roll,pitch,yaw,p,q,r,fx,fy,fz", values=None) -> bytes:
    """A CSV in the export format at times ``t`` (level hover unless ``values`` gives the other 9 columns)."""
    t = np.asarray(t, dtype=np.float64)
    if values is None:
        values = np.zeros((t.shape[0], 9))
        values[:, 8] = -9.80665
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack((t, values)), delimiter=",", header=columns, comments="", fmt="%.12g")
    return buf.getvalue().encode()


# --------------------------------------------------------------------------- section 2 patterns


def ff_run(n: int) -> bytes:
    """``n`` bytes of 0xFE (a MAVLink 1 magic at every offset)."""
    return b"\xfe" * n


def fmt_run(n: int) -> bytes:
    """``A3 95 80`` repeated to ``n`` bytes (a FMT header at every third byte)."""
    return (b"\xa3\x95\x80" * (n // 3 + 1))[:n]


def random_bytes(n: int, seed: int = 21) -> bytes:
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


def flipped(data: bytes, fraction: float, seed: int = 1) -> bytes:
    """``data`` with ``fraction`` of its bytes XOR-ed with a random non-zero value."""
    rng = np.random.default_rng(seed)
    a = np.frombuffer(data, dtype=np.uint8).copy()
    pos = rng.choice(a.size, max(1, int(fraction * a.size)), replace=False)
    a[pos] ^= rng.integers(1, 256, pos.size).astype(np.uint8)
    return a.tobytes()


def long_bin(seconds: float) -> bytes:
    """The DataFlash corpus repeated (with advancing TimeUS) to about ``seconds`` of flight."""
    c = bin_corpus()
    reps = max(1, int(np.ceil(seconds / max(c.duration_s, 1e-3))))
    span_us = int(round((c.duration_s + 0.02) * 1e6))
    out = [c.prefix]
    base = b"".join(c.records)
    for k in range(reps):
        a = bytearray(base)
        if k:
            i = 0
            while i < len(a):  # every record starts A3 95 <type> with TimeUS first
                typ = a[i + 2]
                length = 3 + _df_struct(next(f[2] for f in DF_FORMATS if f[0] == typ)).size
                (us,) = struct.unpack_from("<Q", a, i + 3)
                struct.pack_into("<Q", a, i + 3, us + k * span_us)
                i += length
        out.append(bytes(a))
    return b"".join(out)


def long_csv_rows(n: int, rate_hz: float = 50.0) -> bytes:
    """A uniform level-hover CSV of ``n`` rows at ``rate_hz`` (built in blocks, not per row)."""
    return csv_text(np.arange(n) / rate_hz)


def platform_toml(**over) -> str:
    """The embedded default platform's TOML with top-level-table keys replaced, e.g. ``{"payload.mass": 1e20}``."""
    text = (ROOT / "auditor" / "platform" / "table1.toml").read_text()
    for dotted, value in over.items():
        table, key = dotted.rsplit(".", 1)
        lines, out, cur, done = text.splitlines(), [], None, False
        for ln in lines:
            s = ln.strip()
            if s.startswith("[") and s.endswith("]"):
                cur = s.strip("[]").strip()
            if cur == table and s.split("=", 1)[0].strip() == key and "=" in s:
                ln = f"{key} = {value}"
                done = True
            out.append(ln)
        if not done:
            raise KeyError(dotted)
        text = "\n".join(out) + "\n"
    return text


# --------------------------------------------------------------------------- fork server


def _peak_vm_kb() -> int:
    for ln in Path("/proc/self/status").read_text().splitlines():
        if ln.startswith("VmPeak:"):
            return int(ln.split()[1])
    return 0


def _run_child(argv, as_limit, out_path, err_path, vm_path):
    """In a forked child: run ``auditor.cli.main(argv)`` as the console script would."""
    import os
    import resource
    import sys
    import traceback

    fo = os.open(out_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    fe = os.open(err_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fo, 1)
    os.dup2(fe, 2)
    sys.stdout = io.TextIOWrapper(os.fdopen(1, "wb", buffering=0), write_through=True)
    sys.stderr = io.TextIOWrapper(os.fdopen(2, "wb", buffering=0), write_through=True)
    if as_limit:
        resource.setrlimit(resource.RLIMIT_AS, (as_limit, as_limit))
    code = 1
    try:
        from auditor.cli import main

        code = int(main(argv) or 0)
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    except BaseException:  # what the console script does with an uncaught exception
        traceback.print_exc()
        code = 1
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        Path(vm_path).write_text(str(_peak_vm_kb()))
    finally:
        os._exit(code)


def serve(stdin, stdout):
    """Run cases read as JSON lines ``{"argv": [...], "as_limit": bytes, "timeout": s}``; answer one JSON line each.

    The answer: ``code`` (exit status, or ``-signal``), ``stdout``, ``stderr``, ``maxrss_kb`` (the child's
    peak RSS), ``vmpeak_kb`` (its peak address space, when it exited by itself), ``wall_s``, ``cpu_s`` (user +
    system CPU time of the child), ``timed_out``.
    """
    import json
    import os
    import signal
    import tempfile
    import time

    # imported once, shared by every forked case: a case then costs its own work, not the start-up
    import auditor.audit  # noqa: F401
    import auditor.cli  # noqa: F401
    import auditor.commands.check  # noqa: F401
    import auditor.commands.export  # noqa: F401
    import auditor.commands.inspect  # noqa: F401
    import auditor.logs.dataflash  # noqa: F401
    import auditor.logs.tlog_reader  # noqa: F401
    import auditor.logs.ulog  # noqa: F401
    import cueing  # noqa: F401
    import reports  # noqa: F401
    import reports.recording  # noqa: F401

    tmp = Path(tempfile.mkdtemp(prefix="auditor-fuzz-"))
    for line in stdin:
        if not line.strip():
            continue
        case = json.loads(line)
        out_p, err_p, vm_p = tmp / "out", tmp / "err", tmp / "vm"
        vm_p.unlink(missing_ok=True)
        t0 = time.monotonic()
        pid = os.fork()
        if pid == 0:
            _run_child(case["argv"], case.get("as_limit"), str(out_p), str(err_p), str(vm_p))
        deadline = t0 + case.get("timeout", 60)
        timed_out = False
        while True:
            wpid, status, ru = os.wait4(pid, os.WNOHANG)
            if wpid:
                break
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                timed_out = True
                wpid, status, ru = os.wait4(pid, 0)
                break
            time.sleep(0.01)
        wall = time.monotonic() - t0
        code = os.waitstatus_to_exitcode(status)
        res = {
            "code": code, "timed_out": timed_out, "wall_s": round(wall, 3), "maxrss_kb": ru.ru_maxrss,
            "cpu_s": round(ru.ru_utime + ru.ru_stime, 3),
            "vmpeak_kb": int(vm_p.read_text()) if vm_p.exists() else None,
            "stdout": out_p.read_text(errors="replace")[:20000], "stderr": err_p.read_text(errors="replace")[:20000],
        }  # fmt: skip
        stdout.write(json.dumps(res) + "\n")
        stdout.flush()


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(ROOT))
    if sys.argv[1:2] == ["serve"]:
        serve(sys.stdin, sys.stdout)
