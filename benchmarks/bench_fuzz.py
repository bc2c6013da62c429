"""The long fuzzing profile: thousands of hostile files, and a census of what fails.

Usage::

    python benchmarks/bench_fuzz.py [--examples 2000] [--only readers,check,random,check-random] [--seed 0]
    python benchmarks/bench_fuzz.py --full-size      # also the 50 MB patterns of issue 13, section 2

Runs the properties of ``tests/test_fuzz.py`` (readers: ``read_flight`` and
``inspect_log``; ``check`` through ``auditor.cli.main``) over ``--examples``
hypothesis examples each, on mutated corpus files and on random bytes. Unlike
the tests it does not stop at the first failure and does not shrink: every
failing example is kept, grouped by the property that failed (numbers
blanked), and the census is printed with one example per group, the time per
example and the largest tracemalloc peak seen. Exit status 1 when anything
failed.

With ``--full-size``, the section-2 patterns at 50 MB (1 % flipped DataFlash,
0xFE run, ``A3 95 80`` run, random bytes; and a CSV of 10^6 rows) are also
run through ``auditor check`` in forked children under ``RLIMIT_AS`` (see
``tests/_hostile.py serve``), with exit code, peak RSS and wall time per file
against the 1 GB / 15 s targets.

``pytest -m fuzz_long tests/test_fuzz.py`` runs the same long profile as
failing tests instead (``AUDITOR_FUZZ_LONG_EXAMPLES`` sets the count).
"""

import argparse
import collections
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))


def census(name, prop, strategy, examples, seed, work):
    """Run ``prop(case, work)`` on ``examples`` cases; return (failures by class, count, seconds, max peak)."""
    import test_fuzz as F
    from hypothesis import HealthCheck, Phase, given, settings

    fails = collections.defaultdict(list)
    peaks = [0]
    count = [0]
    original = F.guarded

    def guarded(fn, path):
        r = original(fn, path)
        peaks[0] = max(peaks[0], r.peak)
        return r

    F.guarded = guarded

    @settings(max_examples=examples, deadline=None, database=None, derandomize=seed is None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(case=strategy)
    def run(case):
        count[0] += 1
        try:
            prop(case, work)
        except KeyboardInterrupt:
            raise
        except BaseException as e:  # every failure is kept, none stops the census
            msg = str(e).split("\n")[0]
            problem = msg.split(case.what + ":", 1)[-1] if case.what in msg else msg
            key = f"{type(e).__name__}: " + re.sub(r"0x[0-9a-f]+|\d+(\.\d+)?(e[-+]?\d+)?", "#", problem.strip())[:160]
            fails[key].append(f"{case.what} -> {msg[:300]}")

    if seed is not None:
        from hypothesis import seed as hseed

        run = hseed(seed)(run)
    t0 = time.perf_counter()
    try:
        run()
    finally:
        F.guarded = original
    return fails, count[0], time.perf_counter() - t0, peaks[0]


def full_size(work: Path) -> bool:
    """The 50 MB section-2 patterns through ``check`` in forked children; True when all meet the targets."""
    import _hostile as H
    import test_fuzz as F

    srv = F.Server()
    try:
        normal = srv.run(["check", str(H.SAMPLE), "--no-suggest", "-q"])
        limit = max(2 * F.GIB, normal["vmpeak_kb"] * 1024 + F.GIB)
        print(f"\nfull size, under RLIMIT_AS {limit / F.GIB:.1f} GiB (normal audit: {normal['maxrss_kb'] / 1e3:.0f} MB "
              f"RSS, {normal['vmpeak_kb'] / 1e6:.2f} GB address space)")  # fmt: skip
        cases = {
            "flipped-1pct.bin": lambda: H.flipped(H.long_bin(16_000), 0.01),
            "fe-run.tlog": lambda: H.ff_run(50_000_000),
            "fmt-run.bin": lambda: H.fmt_run(48_000_000),
            "random.tlog": lambda: H.random_bytes(50_000_000),
            "rows-1e6.csv": lambda: H.long_csv_rows(1_000_000),
        }
        ok = True
        for name, build in cases.items():
            p = work / name
            p.write_bytes(build())
            r = srv.run(["check", str(p), "--no-suggest", "-q"], as_limit=limit, timeout=120)
            first = (r["stderr"].splitlines() or [""])[0][:110]
            good = (not r["timed_out"] and r["code"] in (0, 1, 2) and "Traceback" not in r["stderr"]
                    and r["maxrss_kb"] < F.RSS_LIMIT_KB and r["wall_s"] < F.WALL_LIMIT_S)  # fmt: skip
            ok &= good
            print(f"  {'ok ' if good else 'BAD'} {name:<18} {p.stat().st_size / 1e6:6.1f} MB  exit {r['code']:>3}  "
                  f"{r['maxrss_kb'] / 1e3:7.0f} MB RSS  {r['wall_s']:6.1f} s  {first}")  # fmt: skip
            p.unlink()
        return ok
    finally:
        srv.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--examples", type=int, default=2000, help="examples per property (default 2000)")
    ap.add_argument("--only", default="readers,check,random,check-random", help="comma-separated properties")
    ap.add_argument("--seed", type=int, default=None, help="random seed (default: derandomized, reproducible)")
    ap.add_argument("--full-size", action="store_true", help="also run the 50 MB section-2 patterns")
    ap.add_argument("--show", type=int, default=2, help="examples shown per failure class")
    args = ap.parse_args(argv)

    import test_fuzz as F

    props = {
        "readers": (F._reader_property, F.mutated()),
        "random": (F._reader_property, F.random_files()),
        "check": (F._check_property, F.mutated()),
        "check-random": (F._check_property, F.random_files()),
    }
    bad = False
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        for name in args.only.split(","):
            prop, strategy = props[name]
            fails, n, dt, peak = census(name, prop, strategy, args.examples, args.seed, work)
            total = sum(len(v) for v in fails.values())
            bad |= total > 0
            print(
                f"\n{name}: {n} examples in {dt:.1f} s ({1e3 * dt / max(n, 1):.0f} ms each), "
                f"largest reader tracemalloc peak {peak / 1e6:.1f} MB, {total} failing in {len(fails)} class(es)"
            )
            for key, cases in sorted(fails.items(), key=lambda kv: -len(kv[1])):
                print(f"  {len(cases):5d}  {key}")
                for c in cases[: args.show]:
                    print(f"           e.g. {c[:260]}")
        if args.full_size:
            bad |= not full_size(work)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
