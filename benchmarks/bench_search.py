"""The scale search on the candidates (issue 28) against the search before it, same flights, same run.

    python benchmarks/bench_search.py                        # the corpus's one-hour flights
    python benchmarks/bench_search.py --minutes 10 --flight tilt

For each flight of the corpus (``benchmarks/corpus.py``), in this process:
the three searches of ``auditor check`` (overall, translational,
rotational, as :func:`auditor.audit.scale.suggest_scale` runs them), once as
shipped (trials on the candidate samples, their demand made only there, one
verification of the answer on every sample) and once as before (``whole``:
every trial whose candidates pass runs the model on the rest of the flight).
Both start from the same full-scale run (not timed). The table gives each
one's runs, the samples the model evaluated, and its CPU time (one thread:
``os.cpu_count`` is set to 1, so the model's chunks run on one core and the
CPU time is the work, whatever else the shared machine runs), the fastest
of ``--repeat``. It checks that both give the same scales, bit for bit, and
judges the saving by the worst flight.

The essential work of a search is one pass of the model over the binding
samples: the last column gives it (the model alone, on the samples above
half the worst excess at the answer), beside the cost of one cue of the
flight, which every run pays (the filters have memory).
"""

import argparse
import os
import sys
import time
from pathlib import Path

os.cpu_count = lambda: 1  # one core: CPU time is the work done

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import corpus  # noqa: E402


def searches(ev, w_full, w_home, start, whole):
    from auditor.audit import scale as S

    out = []
    for name, pair, grid, w0 in (
        ("overall", S._both, S.GRID, w_home),
        ("translational", S._translation, S.CHANNEL_GRID, None),
        ("rotational", S._rotation, S.CHANNEL_GRID, None),
    ):
        found = S._search(ev, pair, name, w_full, w0, start, grid, whole=whole)
        out.append(found.k)
        if name == "overall" and (found.k is None or found.k >= 1.0):
            break
    return out


def one(flight, platform, params, whole):
    from auditor.audit import limits as lim
    from auditor.audit import scale as S
    from auditor.audit.evaluator import Evaluator
    from auditor.core.recorder import Recorder

    rec = Recorder()
    ev = Evaluator(flight, platform, params, "paper", lim.limit_values(platform), rec)
    at_1 = ev.worst(1.0, 1.0)
    w_home = lim.worst_utilisation(ev.home_values, ev.limits)
    start = S.candidates(at_1.excess, S.FRACTION_FROM_FULL)
    rec.runs.clear()
    t0 = time.process_time()
    ks = searches(ev, at_1.worst, w_home, start, whole)
    cpu = time.process_time() - t0
    return ks, len(rec.runs), sum(r[2] for r in rec.runs), cpu, ev


def essentials(ev, k):
    """CPU s of one cue of the flight, and of the model alone on the samples that bind at k."""
    import numpy as np

    from auditor.audit import scale as S

    t0 = time.process_time()
    margins = []
    demands = {}
    for sl, cue in ev.cue_blocks(k, k, record_events=False):
        demands[sl.start] = cue.demand
    cue_s = time.process_time() - t0
    for d in demands.values():
        margins.append(ev.margins(d).excess)
    excess = np.concatenate(margins)
    binding = S.candidates(excess, S.FRACTION_FROM_TRIAL)
    t0 = time.process_time()
    for start, d in demands.items():
        lo, hi = np.searchsorted(binding, [start, start + len(d)])
        if hi > lo:
            ev.margins(d.rows(binding[lo:hi] - start))
    return cue_s, time.process_time() - t0, binding.size


def main(argv=None) -> int:
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from cueing import load_cueing

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flight", action="append", choices=corpus.FLIGHTS, help="only these flights (repeatable)")
    ap.add_argument("--minutes", type=float, default=60.0, help="length of each generated flight (default 60)")
    ap.add_argument("--repeat", type=int, default=2, help="keep the fastest of N runs of each (default 2)")
    args = ap.parse_args(argv)
    platform, params = load_platform(), load_cueing()
    print(
        f"{'flight':<11}{'samples':>9}{'runs old':>9}{'new':>5}{'model old':>11}{'new':>10}"
        f"{'cpu old s':>10}{'new s':>7}{'saved':>7}   one cue s, model on binding s (samples)"
    )
    worst = None
    for name in args.flight or corpus.FLIGHTS:
        path = corpus.flight_path(name, args.minutes)
        if path is None:
            print(f"{name:<11} (absent)")
            continue
        flight = read_flight(str(path))
        best = {}
        for whole in (True, False):
            for _ in range(args.repeat):
                got = one(flight, platform, params, whole)
                if whole not in best or got[3] < best[whole][3]:
                    best[whole] = got
        (k_old, r_old, m_old, c_old, _), (k_new, r_new, m_new, c_new, ev) = best[True], best[False]
        if k_old != k_new:
            print(f"{name}: the scales differ: {k_old} before, {k_new} now")
            return 1
        saved = 1.0 - c_new / c_old
        k = k_new[0] if k_new and k_new[0] is not None else 1.0
        cue_s, model_s, nb = essentials(ev, k)
        print(
            f"{name:<11}{len(flight):>9}{r_old:>9}{r_new:>5}{m_old:>11}{m_new:>10}"
            f"{c_old:>10.2f}{c_new:>7.2f}{100 * saved:>6.0f}%   {cue_s:.3f}, {model_s:.3f} ({nb})"
        )
        worst = saved if worst is None else min(worst, saved)
    if worst is not None:
        print(f"worst flight: the search's CPU time {100 * worst:.0f} % lower; same scales on every flight")
    return 0


if __name__ == "__main__":
    sys.exit(main())
