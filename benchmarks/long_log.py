"""A long tlog made of shifted copies of a shorter one: one continuous flight, not a replay.

Concatenating a log with itself does not make a longer flight: the copies
repeat the vehicle's stamps, so the reader drops them as stale (repeated
data) and audits one copy. Here copy ``i`` has every receive stamp and
every ``time_boot_ms`` / ``time_usec`` field moved on by ``i`` times the
source's length (whole seconds), and its CRCs recomputed, so the copies
follow one another on one clock, as one flight ``copies`` times as long.

Usage::

    python benchmarks/long_log.py SRC OUT --copies 10
"""

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from auditor.logs.crc import frame_crcs
from auditor.logs.mavlink_dialect import layouts
from auditor.logs.tlog import read_tlog_frames

#: time fields moved with the copy, and their units per second
CLOCKS = {"time_boot_ms": 1_000, "time_usec": 1_000_000}


def _add(data: np.ndarray, at: np.ndarray, dtype: str, delta: int) -> None:
    """Add ``delta`` to the little-endian integers of ``dtype`` at byte offsets ``at`` of ``data``."""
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
    tmp = Path(f"{out}.part")
    with open(tmp, "wb") as fh:
        for i in range(copies):
            data = frames.data.copy()
            if i:
                shift = i * length_s
                at = frames.start - 8  # the 8-byte big-endian receive stamp before each frame
                cols = at[:, None] + np.arange(8)
                big = np.ascontiguousarray(data[cols]).view(">u8")[:, 0] + np.uint64(shift * 1_000_000)
                data[cols] = big.astype(">u8").view(np.uint8).reshape(-1, 8)
                for msgid in np.unique(frames.msgid).tolist():
                    fields = lay[msgid].dtype.fields
                    sel = np.flatnonzero(frames.msgid == msgid)
                    for name, per_s in CLOCKS.items():
                        if name not in fields:
                            continue
                        dt, offset = fields[name][0], fields[name][1]
                        fits = sel[frames.plen[sel] >= offset + dt.itemsize]
                        at = frames.start[fits] + frames.hdr[fits] + offset
                        _add(data, at, dt.str, shift * per_s)
                extra = np.array([lay[m].crc_extra for m in frames.msgid.tolist()], dtype=np.uint8)
                span = frames.hdr - 1 + frames.plen
                padded = np.concatenate([data, np.zeros(16, np.uint8)])
                crc = frame_crcs(padded, frames.start + 1, span, extra)
                at = frames.start + frames.hdr + frames.plen
                data[at] = (crc & 0xFF).astype(np.uint8)
                data[at + 1] = (crc >> 8).astype(np.uint8)
            fh.write(data.tobytes())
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
