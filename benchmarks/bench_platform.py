"""Throughput of inverse kinematics + dynamics: compiled kernels against numpy.

    python benchmarks/bench_platform.py [--samples N]

Prints samples per second for each stage of the model (IK; IK + ID forces;
IK + ID with Eq 15's exact condition number per sample; IK + ID with the
condition number certified against 10x the home condition, as the audit's
search runs it), once with the compiled (numba) kernels and once with the
numpy path, in the same run, and their ratio; then a Python loop calling the
model one sample at a time, for scale.
Target (issue 15): at least 3 M samples/s for IK + ID on a 2-core machine.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1]))
sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

from _motion import random_motion  # noqa: E402

from auditor.platform import (  # noqa: E402
    PlatformDemand,
    _fast,
    inverse_dynamics,
    inverse_kinematics,
    load_platform,
)


def per_sample_loop(platform, d):
    """The same model called one sample at a time, as a per-sample script would."""
    out = np.empty((len(d), 6))
    for j in range(len(d)):
        one = PlatformDemand(**{f: getattr(d, f)[j : j + 1] for f in d.__dataclass_fields__})
        out[j] = inverse_dynamics(platform, one, condition=False).force[0]
    return out


def best_of(f, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = f()
        best = min(best, time.perf_counter() - t0)
    return best, r


def stages(pf, demand, repeat):
    """Seconds for each stage, and the results (to compare the two paths)."""
    threshold = 10.0 * pf.home_condition
    runs = {
        "inverse kinematics": lambda: inverse_kinematics(pf, demand).length,
        "IK + ID (forces)": lambda: inverse_dynamics(pf, demand, condition=False).force,
        "IK + ID + condition numbers": lambda: inverse_dynamics(pf, demand, condition=True).condition,
        "IK + ID, certified condition": lambda: inverse_dynamics(pf, demand, certify_below=threshold).condition,
    }
    return {name: best_of(f, repeat) for name, f in runs.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--loop-samples", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    pf = load_platform()
    n = args.samples
    demand, _ = random_motion(np.random.default_rng(0), np.linspace(0, n / 100, n), pf.home, 0.05, 0.3, 5)

    compiled_min = getattr(_fast, "COMPILED_MIN_SAMPLES", None)
    if compiled_min is not None:
        choose = _fast.compiled
        _fast.compiled = lambda n, wanted: choose(n, True)  # every call as if compiled=True
    t0 = time.perf_counter()
    inverse_dynamics(pf, demand.rows(slice(0, 4096)), certify_below=10.0 * pf.home_condition)
    warm = time.perf_counter() - t0
    fast = stages(pf, demand, args.repeat)
    if compiled_min is not None:
        _fast.COMPILED_MIN_SAMPLES = sys.maxsize  # the numpy path everywhere
    slow = stages(pf, demand, args.repeat)
    if compiled_min is not None:
        _fast.COMPILED_MIN_SAMPLES = compiled_min
    small = demand.rows(slice(0, args.loop_samples))
    t_loop, ref = best_of(lambda: per_sample_loop(pf, small), 1)
    forces = slow["IK + ID (forces)"][1]
    assert np.allclose(ref, forces[: args.loop_samples], rtol=1e-10, atol=1e-10)
    for name in fast:  # the same numbers (round-off), relative to each result's scale
        ref = slow[name][1]
        np.testing.assert_allclose(fast[name][1], ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())

    print(f"samples: {n:,}; compiled kernels: {compiled_min is not None} (first call, 4096 samples: {warm:.2f} s)")
    print(f"{'stage':<32}{'compiled s':>11}{'samples/s':>13}{'numpy s':>9}{'samples/s':>13}{'ratio':>7}")
    for name in fast:
        tf, ts = fast[name][0], slow[name][0]
        print(f"{name:<32}{tf:>11.3f}{n / tf:>13,.0f}{ts:>9.3f}{n / ts:>13,.0f}{ts / tf:>7.1f}")
    rate = args.loop_samples / t_loop
    print(f"per-sample Python loop (IK + ID, numpy, {args.loop_samples:,} samples): {rate:,.0f} samples/s")


if __name__ == "__main__":
    main()
