"""`auditor tune` on the sample against issue 27's targets, and how its cost grows.

    python benchmarks/bench_tune.py                    # the sample, default budget (90 s)
    python benchmarks/bench_tune.py --budget-s 30 --seed 1
    python benchmarks/bench_tune.py --growth           # also: cost per candidate against length and flights
    python benchmarks/bench_tune.py --platform samples/platforms/rexroth_emotion1500.toml
    python benchmarks/bench_tune.py --corpus           # per flight, and held out, on the corpus's shapes

The targets, each measured by a separate process of the command line:

- ``auditor tune samples/flight.tlog --out T`` finishes within 120 s (wall,
  imports included) with its default budget;
- ``auditor check samples/flight.tlog --cueing T`` passes at scale 1
  (exit 0, ``verdict`` in its JSON);
- its ``fidelity.total_thr`` is at most 0.7 of the default cueing's at that
  cueing's suggested scale (``fidelity.at_suggested.total_thr`` of
  ``auditor check samples/flight.tlog --json``).

``--growth`` times one candidate's cheap evaluation (the search's inner
step, :func:`auditor.tuning.objective.evaluate`) on the sample repeated to
2, 4 and 8 minutes and on 1, 2 and 4 copies of it: the search's work is
its evaluations times this cost, and its generations within a budget are
the budget over (population x cost).

``--corpus`` runs the corpus's flights (``benchmarks/corpus.py``: the
sample's generator and the four shapes, each ``--minutes`` long, default 4,
and the shared real logs where present). For each flight: ``tune`` on it
alone, then ``check --cueing T`` of it at scale 1 against the default's
``total_thr`` at its suggested scale. Then each flight held out: ``tune`` on
all the others, and the held-out flight's verdict at scale 1 and its
``total_thr`` at its suggested scale against the default's. It prints both
tables and the worst rows. The corpus's flights are four minutes, not an
hour, because the search's cost is its evaluations, each linear in the
flight (``--growth``): a one-hour flight gets 1/15 of the generations.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
TARGET_S = 120.0
TARGET_RATIO = 0.7


def _auditor(*argv: str) -> tuple[int, str, float]:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "auditor", *argv], cwd=ROOT, capture_output=True, text=True)
    return r.returncode, r.stdout + r.stderr, time.perf_counter() - t0


def targets(budget_s: float | None, seed: int, tmp: Path, platform: str | None = None) -> bool:
    """Run tune, then check on its file and on the default; print each target's number."""
    tuned = tmp / "tuned.toml"
    extra = [] if budget_s is None else ["--budget-s", f"{budget_s:g}"]
    pf = [] if platform is None else ["--platform", platform]
    code, out, wall = _auditor("tune", str(SAMPLE), "--out", str(tuned), "--seed", str(seed), *extra, *pf)
    print(out.rstrip())
    print(f"\ntune exit {code}, wall {wall:.1f} s (target {TARGET_S:g} s)")
    if code != 0:
        print("FAIL: tune found no passing cueing")
        return False
    code_t, _, _ = _auditor("check", str(SAMPLE), "--cueing", str(tuned), "--json", str(tmp / "t.json"), "-q", *pf)
    code_d, _, _ = _auditor("check", str(SAMPLE), "--json", str(tmp / "d.json"), "-q", *pf)
    t, d = (json.loads((tmp / f"{n}.json").read_text()) for n in ("t", "d"))
    thr_t = t["fidelity"]["total_thr"]
    at = d["fidelity"]["at_suggested"]
    thr_d = at["total_thr"]
    ratio = thr_t / thr_d
    ok = [code_t == 0 and t["verdict"] == "pass", ratio <= TARGET_RATIO, wall <= TARGET_S]
    print(f"check --cueing tuned: exit {code_t}, verdict {t['verdict']} at scale 1")
    print(f"total_thr tuned {thr_t:.3f}; default at its suggested scale {at['scale']:.4g}: {thr_d:.3f}")
    print(f"ratio {ratio:.3f} (target <= {TARGET_RATIO:g}); cues felt {t['fidelity']['cues_felt_pct']:.1f} %")
    for name, good in zip(("passes at scale 1", "total_thr ratio", "wall time"), ok, strict=True):
        print(f"  {name:<20}{'met' if good else 'NOT met'}")
    return all(ok)


def growth(tmp: Path) -> None:
    """Cost of one cheap evaluation against flight length and the number of flights."""
    sys.path.insert(0, str(ROOT))
    import cueing
    import perception
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from auditor.tuning.objective import cases, evaluate

    pf, felt, start = load_platform(None), perception.load_perception(), cueing.load_cueing().scaled(0.04)

    def cost(flights) -> float:
        cs = cases(flights, pf, start, felt)
        evaluate(start, cs, felt)  # warm
        t0 = time.perf_counter()
        for _ in range(10):
            evaluate(start, cs, felt)
        return (time.perf_counter() - t0) / 10 * 1e3

    print("\ncheap evaluation, ms per candidate (a passing one: the model on every other sample)")
    for minutes in (2, 4, 8):
        log = tmp / f"s{minutes}.tlog"
        subprocess.run(
            [
                sys.executable,
                str(ROOT / "samples" / "make_flight.py"),
                "--duration",
                str(60 * minutes),
                "--out",
                str(log),
            ],
            check=True,
            capture_output=True,
        )
        print(f"  one flight of {minutes} min: {cost([read_flight(log)]):7.1f}")
    sample = read_flight(SAMPLE)
    for n in (1, 2, 4):
        print(f"  {n} x the 2-min sample:  {cost([sample] * n):7.1f}")


def _check(log: Path, tmp: Path, *extra: str) -> dict:
    out = tmp / "c.json"
    code, text, _ = _auditor("check", str(log), "--json", str(out), "-q", *extra)
    if code not in (0, 1):
        raise SystemExit(f"check failed on {log}: {text.strip()}")
    return json.loads(out.read_text())


def _tune(logs: list[Path], out: Path, budget_s: float | None, seed: int) -> tuple[int, float]:
    extra = [] if budget_s is None else ["--budget-s", f"{budget_s:g}"]
    code, text, wall = _auditor("tune", *map(str, logs), "--out", str(out), "--seed", str(seed), *extra)
    if code not in (0, 1):
        raise SystemExit(f"tune failed on {[p.name for p in logs]}: {text.strip()}")
    return code, wall


def corpus_tables(
    budget_s: float | None, seed: int, minutes: float, tmp: Path, only=None, tables=("per", "held")
) -> None:
    """Tuned per flight, and held out (tuned on the others), on the corpus's flights (``only``: the
    per-flight rows of these alone; the held-out table always tunes on every other flight)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import corpus

    logs = {name: corpus.flight_path(name, minutes) for name in corpus.FLIGHTS}
    logs = {k: Path(v) for k, v in logs.items() if v is not None}
    default = {}
    for name, log in logs.items():
        d = _check(log, tmp)
        at = d["fidelity"].get("at_suggested") or {}
        default[name] = (at.get("scale"), at.get("total_thr"))

    def row(name: str, tuned: Path | None, code: int, wall: float) -> tuple[str, bool, float | None]:
        scale, thr_d = default[name]
        if tuned is None or code != 0:
            print(f"  {name:<11}{'no cueing':>10}{'':>10}{'':>10}{thr_d or float('nan'):>10.3f}{'':>8}{wall:>7.0f}")
            return name, False, None
        t = _check(logs[name], tmp, "--cueing", str(tuned))
        # at scale 1 when it passes there (its suggested scale), else at its suggested scale
        at = t["fidelity"] if t["verdict"] == "pass" else (t["fidelity"].get("at_suggested") or {})
        thr_t = at.get("total_thr", float("nan"))
        ratio = thr_t / thr_d if thr_d else None
        print(
            f"  {name:<11}{t['verdict']:>10}{_worst(t):>10.3f}"
            f"{thr_t:>10.3f}{thr_d:>10.3f}{ratio if ratio is not None else float('nan'):>8.3f}{wall:>7.0f}"
        )
        return name, t["verdict"] == "pass", ratio

    head = f"  {'flight':<11}{'verdict':>10}{'worst u':>10}{'tuned thr':>10}{'default':>10}{'ratio':>8}{'wall s':>7}"
    print("(total_thr: the tuned cueing's at scale 1 where it passes there, else at its suggested scale; the")
    print(" default's at its suggested scale; verdict and worst utilisation at scale 1)")
    print(f"\ntuned per flight ({minutes:g} min each; default at its suggested scale; target ratio <= 0.7)")
    print(head)
    per = []
    for name, log in logs.items():
        if "per" not in tables or (only and name not in only):
            continue
        out = tmp / f"{name}.toml"
        code, wall = _tune([log], out, budget_s, seed)
        per.append(row(name, out, code, wall))
    print("\nheld out: tuned on every other flight, checked on this one")
    print(head)
    held = []
    for name in logs:
        if "held" not in tables or (only and name not in only):
            continue
        out = tmp / f"without_{name}.toml"
        code, wall = _tune([p for k, p in logs.items() if k != name], out, budget_s, seed)
        held.append(row(name, out, code, wall))
    for label, rows in (("per flight", per), ("held out", held)):
        ratios = [(r, n) for n, ok, r in rows if r is not None]
        passed = sum(ok for _, ok, _ in rows)
        worst = max(ratios) if ratios else (None, None)
        print(
            f"{label}: {passed}/{len(rows)} pass at scale 1; worst ratio "
            f"{'n/a' if worst[0] is None else f'{worst[0]:.3f} ({worst[1]})'}"
        )


def _worst(report: dict) -> float:
    """The largest utilisation over the limits of a report (1 is the limit)."""
    return max((v.get("utilisation") or 0.0) for v in report["limits"].values())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget-s", type=float, help="tune's --budget-s (default: tune's own default)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--platform", metavar="P.toml", help="platform file (default: the embedded Table 1)")
    ap.add_argument("--growth", action="store_true", help="also time one evaluation against length and flights")
    ap.add_argument("--corpus", action="store_true", help="tune per flight and held out on the corpus, not the sample")
    ap.add_argument("--flight", action="append", help="with --corpus: only these flights' rows (repeatable)")
    ap.add_argument("--table", choices=("per", "held"), help="with --corpus: only this table (default both)")
    ap.add_argument("--minutes", type=float, default=4.0, help="length of the corpus flights with --corpus (default 4)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        if args.corpus:
            tables = ("per", "held") if args.table is None else (args.table,)
            corpus_tables(args.budget_s, args.seed, args.minutes, Path(d), args.flight, tables)
            return 0
        ok = targets(args.budget_s, args.seed, Path(d), args.platform)
        if args.growth:
            growth(Path(d))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
