"""Benchmark: cue a one-hour 50 Hz flight; time the tilt-rate limiter loop.

Run: ``/work/venv/bin/python benchmarks/bench_cueing.py`` from the repository
root. Prints the best of 5 wall times of ``cueing.washout`` for

- a multirotor-like flight (attitude and specific force with 0.5 Hz content,
  tilt-rate limit active part of the time), and
- a worst case whose tilt command keeps the rate limiter busy most of the
  time,

and for each the share of samples that went through the sequential loop
and the time of the tilt channel alone.
"""

import sys
import time
from pathlib import Path

import numpy as np
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cueing  # noqa: E402
from auditor.core.frames import body_rates_from_euler_rates  # noqa: E402
from auditor.core.series import FlightSeries  # noqa: E402
from cueing.tilt import limited_lowpass2  # noqa: E402

FS = 50.0
G = 9.80665


def flight(seconds=3600.0, f_std=0.5, att_deg=8.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1.0 / FS)
    lp = signal.butter(2, 0.5, fs=FS, output="sos")
    rpy = signal.sosfilt(lp, rng.normal(0, 1, (t.size, 3)), axis=0)
    rpy *= np.radians(att_deg) / rpy.std(axis=0)
    w = body_rates_from_euler_rates(rpy, np.gradient(rpy, 1 / FS, axis=0))
    f = signal.sosfilt(lp, rng.normal(0, 1, (t.size, 3)), axis=0)
    f = np.array([0.0, 0.0, -G]) + f * (f_std / f.std(axis=0))
    return FlightSeries(t, rpy, w, f)


def best(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main():
    params = cueing.load_cueing()
    tp = params.tilt
    for label, fl in (("multirotor-like", flight()), ("tilt-limiter worst case", flight(f_std=3.0))):
        dt, res = best(lambda fl=fl: cueing.washout(fl, params))
        u = np.arcsin(np.clip(params.scale.specific_force[0] * (fl.f_body[:, 0]) / G, -1, 1))
        dt_tilt, tres = best(
            lambda u=u: limited_lowpass2(u, FS, tp.lp_cutoff_hz, tp.lp_damping, tp.rate_limit, tp.angle_limit)
        )
        n = len(fl)
        print(
            f"{label}: {n} samples ({n / FS / 3600:.1f} h at {FS:g} Hz): washout {dt * 1e3:.0f} ms; "
            f"tilt loop ran {res.loop_steps / (2 * n):.1%} of roll+pitch samples; "
            f"one tilt axis {dt_tilt * 1e3:.0f} ms ({tres.loop_steps / n:.1%} looped); "
            f"{len(res.events)} cueing events"
        )


if __name__ == "__main__":
    main()
