"""Every odd or hostile input the tool must answer honestly, one CLI run each.

For each case: exit code, wall time, peak RSS (``/usr/bin/time``), the
number of stderr lines, whether a traceback appeared, and the first error
(or warning) line, as a Markdown table. The files are made in a temporary
folder from the project's sample (scaled-down patterns: 5 MB and 10^6 CSV
rows; ``--big`` for 50 MB and 10^7 rows); real logs of other projects are
used where a folder of them lies beside the clone.

    python benchmarks/bench_cases.py [--tree TREE] [--out OUT.md] [--big]

``--tree`` is the source tree to run (default: this one), so that two
checkouts can be compared in one session on the same machine.
"""

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "logs"
AS_LIMIT = 8 << 30  # a run that would take the machine down fails instead


def _flip(data: bytes, fraction: float, rng) -> bytes:
    b = np.frombuffer(data, dtype=np.uint8).copy()
    i = rng.choice(b.size, size=int(b.size * fraction), replace=False)
    b[i] ^= (1 << rng.integers(0, 8, size=i.size)).astype(np.uint8)
    return b.tobytes()


def make_cases(tree: Path, d: Path, big: bool) -> list:
    """``(section, what, argv)`` for every case; writes the inputs into ``d``."""
    rng = np.random.default_rng(7)

    def w(name, data):
        p = d / name
        p.write_bytes(data if isinstance(data, bytes) else data.encode())
        return str(p)

    sample = str(tree / "samples" / "flight.tlog")
    csv = d / "flight.csv"
    env = {**os.environ, "PYTHONPATH": str(tree)}
    subprocess.run([sys.executable, "-m", "auditor", "export", sample, "--out", str(csv)], env=env, check=True)
    header, *rows = csv.read_text().splitlines()

    def csv_with_t(scale):
        out = [header] + [",".join([repr(float(r.split(",", 1)[0]) * scale), r.split(",", 1)[1]]) for r in rows]
        return "\n".join(out) + "\n"

    toml = (tree / "auditor" / "platform" / "table1.toml").read_text()
    cases = []
    if SHARED.is_dir():
        ubc, bin_ = SHARED / "copter_real_ubc_m2_ac357.tlog", SHARED / "copter_real_motorfail_ac321.BIN"
        ulg = (SHARED / "quad_real_auavx21_px4.ulg").read_bytes()
        cases += [
            ("1", "real tlog, 1-2 Hz telemetry (ubc)", ["check", str(ubc), "--no-suggest"]),
            ("1", "real DataFlash with an 8 s pause (motorfail)", ["check", str(bin_), "--no-suggest"]),
            ("2", "DataFlash with 1% of bytes flipped",
             ["check", w("flipped.bin", _flip(bin_.read_bytes(), 0.01, rng)), "--no-suggest"]),
            ("3", "ULog cut at a third", ["check", w("third.ulg", ulg[: len(ulg) // 3]), "--no-suggest"]),
            ("3", "inspect --json ULog with flipped bytes",
             ["inspect", w("flipped.ulg", ulg[: len(ulg) // 2] + _flip(ulg[len(ulg) // 2 :], 0.002, rng)), "--json"]),
            ("3", "20-byte ULog", ["check", w("tiny.ulg", ulg[:20])]),
        ]  # fmt: skip
    size = 50_000_000 if big else 5_000_000
    n = 10**7 if big else 10**6
    long_csv = d / "long.csv"
    with open(long_csv, "w") as f:
        f.write(header + "\n")
        body = np.column_stack([np.arange(n) / 50, np.zeros((n, 8)), np.full(n, -9.80665)])
        np.savetxt(f, body, fmt=["%.10g"] + ["%.6g"] * 9, delimiter=",")
    shuffled = list(rows)
    rng.shuffle(shuffled)
    dup = ",".join(header.split(",") + ["roll"])
    (d / "folder.rrd").mkdir()
    cases += [
        ("2", f"{size // 10**6} MB of 0xFE (.tlog)", ["check", w("fe.tlog", b"\xfe" * size), "--no-suggest"]),
        ("2", f"{size // 10**6} MB of A3 95 80 (.bin)",
         ["check", w("a3.bin", b"\xa3\x95\x80" * (size // 3)), "--no-suggest"]),
        ("3", f"{size // 10**6} MB of random bytes (.tlog)",
         ["check", w("random.tlog", rng.bytes(size)), "--no-suggest"]),
        ("2", f"CSV of {n:.0e} rows", ["check", str(long_csv), "--no-suggest"]),
        ("1", "CSV with shuffled rows",
         ["check", w("shuffled.csv", "\n".join([header, *shuffled]) + "\n"), "--no-suggest"]),
        ("3", "CSV with a time step of 1e-9 s", ["check", w("dt1e-9.csv", csv_with_t(5e-8)), "--no-suggest"]),
        ("3", "CSV with t x 1e6", ["check", w("t1e6.csv", csv_with_t(1e6)), "--no-suggest"]),
        ("3", "header-only CSV", ["check", w("header.csv", header + "\n")]),
        ("3", "2-row CSV", ["check", w("two.csv", "\n".join([header, *rows[:2]]) + "\n")]),
        ("3", "CSV with a duplicated column",
         ["check", w("dupcol.csv", "\n".join([dup] + [r + "," + r.split(",")[1] for r in rows]) + "\n"),
          "--no-suggest"]),
        ("3", "platform with mass 10**20",
         ["check", sample, "--no-suggest", "--platform",
          w("mass.toml", re.sub(r"(?m)^mass\s*=.*$", "mass = 100000000000000000000", toml, count=1))]),
        ("3", "platform with base_radius 1e308",
         ["check", sample, "--no-suggest", "--platform",
          w("radius.toml", re.sub(r"(?m)^(base_radius\s*=).*$", r"\1 1e308", toml, count=1))]),
        ("3", "--scale 1e308", ["check", sample, "--scale", "1e308", "--no-suggest"]),
        ("3", "export --rate 1e9", ["export", sample, "--rate", "1e9", "--out", str(d / "x.csv")]),
        ("3", "export --rate 1e-6", ["export", sample, "--rate", "1e-6", "--out", str(d / "x.csv")]),
        ("3", "--rrd /dev/full", ["check", sample, "--no-suggest", "--rrd", "/dev/full"]),
        ("3", "--rrd to a folder", ["check", sample, "--no-suggest", "--rrd", str(d / "folder.rrd")]),
        ("3", "--json /dev/full", ["check", sample, "--no-suggest", "--json", "/dev/full"]),
        ("3", "/dev/zero", ["check", "/dev/zero"]),
        ("4", "--html into a missing folder", ["check", sample, "--html", str(d / "missing" / "r.html")]),
        ("4", "--json ok, --markdown into a file-as-folder",
         ["check", sample, "--no-suggest", "--json", str(d / "ok.json"), "--markdown", str(csv / "r.md")]),
    ]  # fmt: skip
    return cases


def run_case(tree: Path, d: Path, argv: list) -> dict:
    """One CLI run under RLIMIT_AS: exit code, wall time, peak RSS and stderr."""
    (d / "ok.json").unlink(missing_ok=True)
    rss = d / "rss.txt"
    cmd = ["/usr/bin/time", "-f", "MAXRSS %M", "-o", str(rss), sys.executable, "-m", "auditor", *argv]

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))

    t0 = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(tree)}
    pr = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=limit)
    try:
        out, err = pr.communicate(timeout=300)
        code = pr.returncode
    except subprocess.TimeoutExpired:
        pr.kill()
        out, err = pr.communicate()
        code = "timeout"
    wall = time.perf_counter() - t0
    try:
        peak_mb = int(rss.read_text().split("MAXRSS")[-1]) / 1024
    except (OSError, ValueError):
        peak_mb = float("nan")
    lines = [ln for ln in err.decode(errors="replace").splitlines() if ln.strip()]
    first = next((ln for ln in lines if "error" in ln.lower()), lines[0] if lines else "")
    if argv[0] == "inspect":
        try:
            json.loads(out)
            first += " (stdout is valid JSON)"
        except ValueError:
            first += " (stdout is NOT valid JSON)"
    if "--markdown" in argv:
        first += f" (ok.json left behind: {(d / 'ok.json').exists()})"
    tb = any("Traceback" in ln for ln in lines)
    return {"code": code, "wall_s": wall, "peak_mb": peak_mb, "lines": len(lines), "traceback": tb, "first": first}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tree", type=Path, default=ROOT, help="source tree to run (default: this one)")
    ap.add_argument("--out", type=Path, help="write the Markdown table here (default: stdout)")
    ap.add_argument("--big", action="store_true", help="50 MB patterns and a 10^7-row CSV")
    a = ap.parse_args()
    tree = a.tree.resolve()
    d = Path(tempfile.mkdtemp(prefix="auditor-cases-"))
    rows = ["| § | case | exit | time s | peak RSS MB | stderr lines | traceback | first error line |",
            "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    try:
        for sec, what, argv in make_cases(tree, d, a.big):
            r = run_case(tree, d, argv)
            first = r["first"][:160].replace("|", "/")
            rows.append(f"| {sec} | {what} | {r['code']} | {r['wall_s']:.1f} | {r['peak_mb']:.0f} | {r['lines']} | "
                        f"{'yes' if r['traceback'] else 'no'} | {first} |")  # fmt: skip
            print(rows[-1], file=sys.stderr, flush=True)
    finally:
        shutil.rmtree(d, ignore_errors=True)
    text = "\n".join(rows) + "\n"
    if a.out:
        a.out.write_text(text)
    else:
        print(text)


if __name__ == "__main__":
    main()
