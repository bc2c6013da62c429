"""A long tlog made of shifted copies of a shorter one: one continuous flight, not a replay.

Concatenating a log with itself does not make a longer flight: the copies
repeat the vehicle's stamps, so the reader drops them as stale (repeated
data) and audits one copy. Here copy ``i`` has every receive stamp and
every ``time_boot_ms`` / ``time_usec`` field moved on by ``i`` times the
source's length (whole seconds), and its CRCs recomputed, so the copies
follow one another on one clock, as one flight ``copies`` times as long.

Usage::

    python samples/long_log.py SRC OUT --copies 10
"""

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from auditor.logs.crc import frame_crcs
from auditor.logs.mavlink_dialect import id_tables, layouts
from auditor.logs.tlog import read_tlog_frames

#: time fields moved with the copy, and their units per second
CLOCKS = {"time_boot_ms": 1_000, "time_usec": 1_000_000}


def _add(data: np.ndarray, at: np.ndarray, dtype: str, delta: int) -> None:
    """Add ``delta`` to the integers of ``dtype`` (``"<u4"``, ``">u8"``, ...) at byte offsets ``at`` of ``data``."""
    width = np.dtype(dtype).itemsize
    cols = at[:, None] + np.arange(width)
    values = np.ascontiguousarray(data[cols]).view(dtype)[:, 0]
    moved = (values.astype(np.uint64) + np.uint64(delta)).astype(dtype)  # a 32-bit clock wraps, as it would
    data[cols] = moved.view(np.uint8).reshape(-1, width)


def shifted_copies(src: Path, out: Path, copies: int) -> Path:
    """Write ``copies`` copies of ``src`` one after the other on one clock; returns ``out``."""
    frames = read_tlog_frames(src)
    if frames.skipped_bytes:
        raise SystemExit(f"{src}: {frames.skipped_bytes} bytes are outside records; use an undamaged log")
    stamps = frames.stamp_us.astype(np.int64)
    length_s = int(np.ceil((stamps.max() - stamps.min()) / 1e6 + 0.01))  # the seam is one sample step, or a little more
    lay = layouts()
    ids, extras, _ = id_tables()
    extra = extras[np.searchsorted(ids, frames.msgid)]  # every accepted frame's id is in the dialect
    span = frames.hdr - 1 + frames.plen
    crc_at = frames.start + frames.hdr + frames.plen
    # (byte offset, dtype, units per second) of every clock field of every frame
    clocks = []
    for msgid in np.unique(frames.msgid).tolist():
        fields = lay[msgid].dtype.fields
        sel = np.flatnonzero(frames.msgid == msgid)
        for name, per_s in CLOCKS.items():
            if name in fields:
                dt, offset = fields[name][0], fields[name][1]
                fits = sel[frames.plen[sel] >= offset + dt.itemsize]
                clocks.append((frames.start[fits] + frames.hdr[fits] + offset, dt.str, per_s))
    tmp = Path(f"{out}.part")
    with open(tmp, "wb") as fh:
        for i in range(copies):
            data = np.concatenate([frames.data, np.zeros(16, np.uint8)])  # padded for the CRC's reads
            if i:
                shift = i * length_s
                _add(data, frames.start - 8, ">u8", shift * 1_000_000)  # the receive stamp before each frame
                for at, dtype, per_s in clocks:
                    _add(data, at, dtype, shift * per_s)
                crc = frame_crcs(data, frames.start + 1, span, extra)
                data[crc_at] = (crc & 0xFF).astype(np.uint8)
                data[crc_at + 1] = (crc >> 8).astype(np.uint8)
            fh.write(data[:-16].tobytes())
    os.replace(tmp, out)
    return out


def make(src: Path, out: Path, copies: int) -> Path:
    """:func:`shifted_copies` in a child process, so that the caller's memory stays small
    (a benchmark's children start with its peak RSS, which ``os.wait4`` reports as theirs)."""
    subprocess.run([sys.executable, __file__, str(src), str(out), "--copies", str(copies)], check=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--copies", type=int, default=10)
    args = ap.parse_args(argv)
    shifted_copies(args.src, args.out, args.copies)
    print(f"{args.out}: {args.copies} copies of {args.src}", file=sys.stderr)


if __name__ == "__main__":
    main()
