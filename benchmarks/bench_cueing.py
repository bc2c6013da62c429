"""Benchmark: cue a one-hour 50 Hz flight, compiled kernels vs their references.

Run: ``python benchmarks/bench_cueing.py`` from the repository root. For

- a multirotor-like flight (attitude and specific force with 0.5 Hz content,
  tilt-rate limit active part of the time), and
- a worst case whose tilt command keeps the rate limiter busy most of the
  time,

prints the best wall time of ``cueing.washout`` and of one tilt axis, with
the compiled kernels (``cueing._fast``) and, in the same run, with their
plain references put back in their place (scipy.signal's ``sosfilt`` and
``lfilter``, the tilt loop in Python: the code before the kernels, which
gives the same numbers bit for bit, checked here), and the ratio. Then the
cost of designing every washout filter once (numpy vs scipy.signal) and of
the imports each needs, in fresh processes.
"""

import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from scipy import signal

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cueing  # noqa: E402
from auditor.core import filter_design as design  # noqa: E402
from auditor.core.frames import body_rates_from_euler_rates  # noqa: E402
from auditor.core.series import FlightSeries  # noqa: E402
from cueing import _fast, filters  # noqa: E402
from cueing.classical import replay_filter, rotational_filter, translational_filters  # noqa: E402
from cueing.tilt import drive_reference, limited_lowpass2  # noqa: E402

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


def _sosfilt_reference(sos, x, zi=None, *, final=False):
    if zi is None:
        zi = np.zeros((sos.shape[0], 2) + np.shape(x)[1:])
    y, zf = signal.sosfilt(sos, x, axis=0, zi=zi)
    return (y, zf) if final else y


def _recurrence_reference(y0, y1, a1, a2, length):
    a = [1.0, a1, a2]
    return signal.lfilter([1.0], a, np.zeros(length), zi=signal.lfiltic([1.0], a, y=[y1, y0]))[0]


@contextmanager
def references():
    """The kernels' plain references in their place (the code before them)."""
    from cueing import tilt

    places = ((filters, "sosfilt"), (tilt, "sosfilt"), (_fast, "tilt_drive"), (_fast, "recurrence2"))
    refs = (_sosfilt_reference, _sosfilt_reference, drive_reference, _recurrence_reference)
    saved = [getattr(m, k) for m, k in places]
    for (m, k), ref in zip(places, refs):
        setattr(m, k, ref)
    try:
        yield
    finally:
        for (m, k), fn in zip(places, saved):
            setattr(m, k, fn)


def _same(a, b) -> bool:
    d1, d2 = a.demand, b.demand
    return all(
        np.array_equal(getattr(d1, k), getattr(d2, k)) for k in vars(d1) if isinstance(getattr(d1, k), np.ndarray)
    )


def bench_flights(params):
    tp = params.tilt
    for label, fl in (("multirotor-like", flight()), ("tilt-limiter worst case", flight(f_std=3.0))):
        u = np.arcsin(np.clip(params.scale.specific_force[0] * (fl.f_body[:, 0]) / G, -1, 1))

        def tilt(u=u):
            return limited_lowpass2(u, FS, tp.lp_cutoff_hz, tp.lp_damping, tp.rate_limit, tp.angle_limit)

        dt, res = best(lambda fl=fl: cueing.washout(fl, params))
        dt_tilt, tres = best(tilt)
        with references():
            dt0, res0 = best(lambda fl=fl: cueing.washout(fl, params), repeat=3)
            dt0_tilt, _ = best(tilt, repeat=3)
        n = len(fl)
        print(
            f"{label}: {n} samples ({n / FS / 3600:.1f} h at {FS:g} Hz), tilt loop on "
            f"{res.loop_steps / (2 * n):.1%} of roll+pitch samples, {len(res.events)} cueing events\n"
            f"  washout     {dt * 1e3:7.0f} ms compiled vs {dt0 * 1e3:7.0f} ms references: {dt0 / dt:5.1f}x "
            f"(demand identical: {_same(res, res0)})\n"
            f"  1 tilt axis {dt_tilt * 1e3:7.1f} ms compiled vs {dt0_tilt * 1e3:7.1f} ms references: "
            f"{dt0_tilt / dt_tilt:5.1f}x ({tres.loop_steps / n:.1%} looped)"
        )


def _all_filters(params):
    out = [filters.lowpass2(params.tilt.lp_cutoff_hz, params.tilt.lp_damping)]
    for i in range(3):
        out += list(translational_filters(params, i))
        for hp in (rotational_filter(params, i), replay_filter(params, i)):
            out += [hp, hp.integrated(1)] if hp.a != (1.0,) else [hp]
    return out


def bench_design(params):
    tfs = _all_filters(params)

    def numpy_designs():
        for tf in tfs:
            z, p, k = design.tf2zpk(tf.b, tf.a)
            design.sosfilt_zi(design.zpk2sos(*design.bilinear_zpk(z, p, k, FS)))

    def scipy_designs():
        for tf in tfs:
            z, p, k = signal.tf2zpk(tf.b, tf.a)
            signal.sosfilt_zi(signal.zpk2sos(*signal.bilinear_zpk(z, p, k, FS)))

    dn, _ = best(numpy_designs, 20)
    ds, _ = best(scipy_designs, 20)
    print(
        f"design of the washout's {len(tfs)} filters at {FS:g} Hz, uncached: numpy {dn * 1e3:.2f} ms, "
        f"scipy.signal {ds * 1e3:.2f} ms ({ds / dn:.1f}x)"
    )


def _import_seconds(module: str) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT) for _ in range(3)]
    return min(float(r.stdout) for r in runs)


def bench_imports():
    base = _import_seconds("numpy")
    sig, nb = _import_seconds("scipy.signal"), _import_seconds("numba")
    print(
        f"imports in a fresh process (best of 3): scipy.signal {sig:.2f} s (what a check paid before), "
        f"numba {nb:.2f} s (what a long flight's check pays; a short one's imports neither), numpy alone {base:.2f} s"
    )


def main():
    params = cueing.load_cueing()
    cueing.washout(flight(60.0), params)  # load (or compile) the kernels before timing
    bench_flights(params)
    bench_design(params)
    bench_imports()


if __name__ == "__main__":
    main()
