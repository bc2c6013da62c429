"""The benchmark corpus: one-hour flights of different shapes, as real MAVLink tlogs.

Every shape is written by ``samples/make_flight.py``'s record writer
(:func:`records_of_states`: the same streams, rates, noise and quantisation
as the benchmark flight, the fuller stream set of an analysis log, about
44 MB an hour), from deterministic kinematics (seeded, no wall clock), and
cached under ``$TMPDIR/auditor_corpus/`` (never committed). The character of
each was designed for one thing the audit must stay fast on, and checked
with the tool itself (``python benchmarks/corpus.py --characterise``, which
runs ``auditor check --json`` on each and reads the cue events and the
suggested scales). Figures below are for 10-minute flights of the tree this
module was written with (default platform and cueing); the hour flights
repeat the same patterns.

``sample``
    The project's own benchmark flight (``make_flight.py --hour``, the
    other log benchmarks' ``/tmp/auditor_hour.tlog`` for one hour): the
    two-minute sample manoeuvres (take-off, 10 m/s cruise, S-turns, a hard
    stop, jinks, a pirouette) repeated. Worst utilisation 20.9 (speed),
    suggested scale 0.043; the search takes 5 runs on it; tilt-rate events on
    3% of the samples.
``cruise``
    A gentle multirotor cruise: seeded legs of 2 to 5 m/s, each reached
    over 8 s (at most about 0.5 m/s^2), slow turns (at most 0.05 rad/s),
    small climbs and descents. Worst utilisation 2.1, suggested scale 0.43
    (translational alone 0.43); no limiter events, tilt-rate events on 0% of
    the samples (the rotor drag's sustained tilt touches the 10 deg tilt
    angle limit now and then). The search takes 14 runs.
``aggressive``
    An aggressive multirotor: seeded velocity set-points up to 12 m/s per
    horizontal axis, changed every 2 to 6 s within about 1 s (up to about
    1.5 g of horizontal acceleration, bank and pitch up to 50 deg), vertical
    jumps of up to 3 m/s, yaw rates up to 1.5 rad/s. Worst utilisation 66,
    suggested scale 0.0056; about 1,500 specific-force limiter events and
    tilt-rate events on 79% of the samples. The search takes 6 runs.
``tilt``
    Tilt coordination at its rate limit most of the time: a vehicle that
    stays level (a car on a test track) and alternately accelerates and
    brakes at 2 to 3 m/s^2 for 5 to 8 s, while slaloming at 2 to 3 m/s^2 of
    lateral acceleration. The accelerometer thus reads a sustained
    longitudinal and lateral specific force that reverses every few seconds;
    the tilt command (10 deg limit) swings by about 20 deg each time and the
    3 deg/s tilt-rate limiter takes longer than the half period to follow:
    the ``tilt_rate`` events cover 90% of the samples. Worst utilisation
    12.7, suggested scale 0.15 (translational alone 0.11). The search takes
    16 runs (14 on the one-hour flight).
``rotation``
    The rotational cue alone nearly binds: each minute, a vehicle hovering in
    place yaws back and forth for half a minute (two frequencies, up to about
    45 deg/s, into the body-rate limiter's soft range) with no specific force
    at all beyond gravity, then for the other half stays level and sways
    gently (0.8 m/s, 10 s period: at most 0.5 m/s^2). Its yaw amplitude
    :data:`ROTATION_YAW` was set (``--tune-rotation``, then checked on the
    10-minute flight) so that the cue with the rotational channel at full
    scale and the specific-force channels at zero holds a leg just under its
    limit: worst utilisation 0.9964. The full cue fails (1.93), so the
    translational-only search (translation scaled, rotation at 1) runs, and
    its worst utilisation sits on a plateau just under 1 (0.9964, 1.0000,
    0.9986 at k = 0, 0.1, 0.2; not even monotonic) before crossing at
    k = 0.28: the case that took the old search about 60 runs on another
    flight, and 32 runs on this one (``--characterise`` prints
    ``worst(k, 1)``; on the one-hour flight the search took 41 runs). No
    tilt-rate or tilt-angle events.
``real``
    The shared real tlogs (``../shared/logs/*.tlog`` beside the clone, when
    present), concatenated into one long flight: a tlog is a plain stream of
    stamped frames, so the concatenation is itself a valid tlog; the vehicle
    clock restarts at each seam, which the reader treats as a reboot (a gap
    between segments). The DataFlash and ULog logs are not added: they cannot
    be concatenated with tlogs, pymavlink's ``recv_match`` (the baseline of
    every ratio) does not read ULog, and the DataFlash ones are short or
    ground-only; ``bench_logs.py`` and the tests cover their readers. With
    the two tlogs there today: 25 minutes, 75,857 samples (resampled to
    50 Hz from about 2 to 4 Hz of telemetry), worst utilisation 25.9, the
    search takes 7 runs; tilt-rate events on 11% of the samples.

Write the corpus and check each shape's character::

    python benchmarks/corpus.py --characterise               # 10-minute flights
    python benchmarks/corpus.py --minutes 60 --flight tilt   # one hour flight
"""

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common  # noqa: E402

from auditor.audit import limits as lim  # noqa: E402
from auditor.audit.evaluator import Evaluator  # noqa: E402
from auditor.core.frames import body_rates_from_euler_rates  # noqa: E402
from auditor.core.recorder import Recorder  # noqa: E402
from auditor.logs import read_flight  # noqa: E402
from auditor.platform import load_platform  # noqa: E402
from cueing.params import load_cueing  # noqa: E402

_spec = importlib.util.spec_from_file_location("make_flight", ROOT / "samples" / "make_flight.py")
assert _spec is not None and _spec.loader is not None
make_flight = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_flight)

G = make_flight.G
DT = make_flight.DT_MODEL
CACHE = Path(tempfile.gettempdir()) / "auditor_corpus"
SHARED_LOGS = ROOT.parent / "shared" / "logs"
#: Bump when a shape changes, so cached flights are written again.
VERSION = 1
#: Worst utilisation of the ``rotation`` flight's rotational cue alone, aimed at by ``--tune-rotation``.
ROTATION_TARGET = 0.99
#: Yaw amplitude of the ``rotation`` flight, rad, found for :data:`ROTATION_TARGET`
#: by ``--tune-rotation`` (default platform and cueing).
ROTATION_YAW = 0.350
#: Amplitude of the ``rotation`` flight's translational sway, m/s (10 s period).
SWAY_M_S = 0.8
#: Roll and pitch wobble of the ``rotation`` flight, as a fraction of its yaw amplitude.
ROLL_PITCH = 0.0


def legs(t, rng, length_s, values, edge_s):
    """A seeded piecewise-constant profile with smooth steps between its legs.

    Parameters
    ----------
    t : ndarray, shape (n,)
        s, increasing.
    rng : numpy.random.Generator
    length_s : (float, float)
        Range of each leg's duration, s (uniform).
    values : callable
        ``values(rng, m)`` -> ndarray, shape (m,): the legs' levels.
    edge_s : float
        Duration of each smooth step, s.

    Returns
    -------
    ndarray, shape (n,)
    """
    span = t[-1] - t[0] if t.size else 0.0
    m = int(span / length_s[0]) + 2
    starts = t[0] + np.concatenate(([0.0], np.cumsum(rng.uniform(*length_s, m - 1))))
    level = values(rng, m)
    prev = np.concatenate(([level[0]], level[:-1]))
    i = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, m - 1)
    return prev[i] + (level[i] - prev[i]) * make_flight._step(t - starts[i], 0.0, edge_s)


def alternating(rng, m, low, high):
    """Levels of alternating sign with magnitudes in [low, high]."""
    return np.where(np.arange(m) % 2 == 0, 1.0, -1.0) * rng.uniform(low, high, m)


def rigid_states(t, v, rpy):
    """States of a vehicle whose attitude is given (not set by its thrust).

    The accelerometer reads ``R^T (a - g)`` whatever the attitude.

    Parameters
    ----------
    t : ndarray, shape (n,)
        s, step :data:`DT`.
    v : ndarray, shape (n, 3)
        Velocity, m/s, NED.
    rpy : ndarray, shape (n, 3)
        ZYX Euler angles, rad (yaw unwrapped).

    Returns
    -------
    t, rpy, omega_body, f_body, p_ned, v_ned
        As ``make_flight.flight_states`` (yaw wrapped).
    """
    a = np.gradient(v, DT, axis=0)
    p = np.cumsum(v, axis=0) * DT
    f_ned = a - np.array([0.0, 0.0, G])
    cr, sr = np.cos(rpy[:, 0]), np.sin(rpy[:, 0])
    cp, sp = np.cos(rpy[:, 1]), np.sin(rpy[:, 1])
    cy, sy = np.cos(rpy[:, 2]), np.sin(rpy[:, 2])
    R = np.empty((t.shape[0], 3, 3))  # body -> NED, ZYX
    R[:, 0] = np.column_stack((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr))
    R[:, 1] = np.column_stack((sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr))
    R[:, 2] = np.column_stack((-sp, cp * sr, cp * cr))
    omega = body_rates_from_euler_rates(rpy, np.gradient(rpy, DT, axis=0))
    f_body = np.einsum("nji,nj->ni", R, f_ned)
    rpy = rpy.copy()
    rpy[:, 2] = (rpy[:, 2] + np.pi) % (2 * np.pi) - np.pi
    return t, rpy, omega, f_body, p, v


def cruise(t, rng):
    """Gentle multirotor cruise (see the module doc)."""
    speed = legs(t, rng, (40, 90), lambda r, m: r.uniform(2, 5, m), 8.0)
    turn = legs(t, rng, (20, 60), lambda r, m: r.choice([0.0, 0.0, 0.05, -0.05], m), 5.0)
    heading = np.cumsum(turn) * DT
    v_d = legs(t, rng, (30, 60), lambda r, m: r.choice([0.0, 0.0, 0.5, -0.5], m), 4.0)
    v = np.column_stack((speed * np.cos(heading), speed * np.sin(heading), v_d))
    return make_flight.multirotor_states(t, v, 0.3 + heading)


def aggressive(t, rng):
    """Aggressive multirotor (see the module doc)."""
    v_n = legs(t, rng, (2, 6), lambda r, m: r.uniform(-12, 12, m), 1.0)
    v_e = legs(t, rng, (2, 6), lambda r, m: r.uniform(-12, 12, m), 1.0)
    v_d = legs(t, rng, (2, 5), lambda r, m: r.uniform(-3, 3, m), 1.0)
    yaw_rate = legs(t, rng, (1, 4), lambda r, m: r.uniform(-1.5, 1.5, m), 0.5)
    v = np.column_stack((v_n, v_e, v_d))
    return make_flight.multirotor_states(t, v, np.cumsum(yaw_rate) * DT)


def tilt(t, rng):
    """Level vehicle, alternating sustained longitudinal and lateral force (see the module doc)."""
    half = rng.uniform(5, 8, int(t[-1] / 10) + 2)
    starts = np.concatenate(([0.0], np.cumsum(np.repeat(half, 2))))  # +a then -a for as long: speed stays bounded
    level = np.repeat(rng.uniform(2, 3, half.size), 2) * np.tile([1.0, -1.0], half.size)
    i = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, level.size - 1)
    prev = np.concatenate(([0.0], level[:-1]))
    a_long = prev[i] + (level[i] - prev[i]) * make_flight._step(t - starts[i], 0.0, 0.5)
    speed = 20.0 + np.cumsum(a_long) * DT
    a_lat = legs(t, rng, (4, 7), lambda r, m: alternating(r, m, 2, 3), 0.5)
    heading = np.cumsum(a_lat / speed) * DT
    v = np.column_stack((speed * np.cos(heading), speed * np.sin(heading), np.zeros_like(t)))
    rpy = np.column_stack((np.zeros_like(t), np.zeros_like(t), heading))
    return rigid_states(t, v, rpy)


def rotation(t, rng, yaw_amplitude=None):
    """Rotation that nearly binds alone, then translation elsewhere in time (see the module doc)."""
    a = ROTATION_YAW if yaw_amplitude is None else yaw_amplitude
    w = 2 * np.pi / 60.0  # the pattern repeats every minute
    phase = t % 60.0
    hover = make_flight._box(phase, 2.0, 28.0, 3.0)  # the first half: rotation only
    sway = make_flight._box(phase, 32.0, 58.0, 3.0)  # the second half: translation only, level
    yaw = a * hover * (np.sin(9 * w * t) + 0.5 * np.sin(23 * w * t + 1.0))
    roll = ROLL_PITCH * a * hover * np.sin(31 * w * t + 0.3)
    pitch = ROLL_PITCH * a * hover * np.sin(37 * w * t + 2.0)
    v_n = SWAY_M_S * sway * np.sin(2 * np.pi * t / 10.0)
    v = np.column_stack((v_n, 0.5 * v_n, np.zeros_like(t)))
    return rigid_states(t, v, np.column_stack((roll, pitch, yaw)))


#: name -> (shape function of (t, rng) returning states, seed)
SHAPES: dict[str, tuple[Callable, int]] = {
    "cruise": (cruise, 11),
    "aggressive": (aggressive, 12),
    "tilt": (tilt, 13),
    "rotation": (rotation, 14),
}
#: Every flight of the corpus, in the order the benchmarks run them.
FLIGHTS = ("sample", *SHAPES, "real")


def write_shape(name, path, minutes):
    """Write the shape ``name`` for ``minutes`` as a tlog at ``path``."""
    shape, seed = SHAPES[name]
    t = np.arange(0.0, minutes * 60.0 + DT / 2, DT)
    states = shape(t, np.random.default_rng(seed))
    records = make_flight.records_of_states(*states, hour=True, seed=seed)
    tmp = Path(f"{path}.part")
    make_flight.write_tlog(tmp, records)
    os.replace(tmp, path)


def real_logs():
    """The shared real tlogs present beside the clone, sorted by name (may be empty)."""
    return sorted(SHARED_LOGS.glob("*.tlog")) if SHARED_LOGS.is_dir() else []


def flight_path(name, minutes=60.0):
    """The cached tlog of flight ``name``, written first if missing; None if it cannot be made.

    ``real`` is None when no shared real tlog is present; its length is
    that of the logs whatever ``minutes`` says.
    """
    CACHE.mkdir(parents=True, exist_ok=True)
    if name == "real":
        logs = real_logs()
        if not logs:
            return None
        path = CACHE / f"real_v{VERSION}.tlog"
        if not path.exists():
            tmp = Path(f"{path}.part")
            with open(tmp, "wb") as out:
                for log in logs:
                    out.write(log.read_bytes())
            os.replace(tmp, path)
        return path
    if name == "sample" and minutes == 60:
        return _common.ensure_hour_log()  # the other log benchmarks' one-hour flight, the same bytes
    tag = f"{minutes:g}min"
    path = CACHE / f"{name}_{tag}_v{VERSION}.tlog"
    if path.exists():
        return path
    if name == "sample":
        script = ROOT / "samples" / "make_flight.py"
        cmd = [sys.executable, str(script), "--hour", "--duration", f"{minutes * 60:g}", "--out", str(path)]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    else:
        write_shape(name, path, minutes)
    return path


def check_json(path, *extra, env=None):
    """``auditor check PATH --json`` in a child process; the report as a dict."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.json"
        cmd = [sys.executable, "-m", "auditor", "check", str(path), "--json", str(out), "-q", *extra]
        subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return json.loads(out.read_text())


def event_fraction(report, kind):
    """Fraction of the flight's samples inside cue events of ``kind`` (any channel)."""
    rate = report["log"]["sample_rate_hz"]
    n = report["samples"]
    hit = np.zeros(n + 1, dtype=bool)
    for e in report["events"]:
        if e["kind"] == kind:
            hit[round(e["t_start"] * rate) : round(e["t_end"] * rate) + 1] = True
    return float(hit[:n].mean()) if n else 0.0


def rotation_alone(path, ks=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 1.0)):
    """Worst utilisation with the rotational cue at 1 and the specific-force cues at 0."""
    platform = load_platform()
    ev = Evaluator(read_flight(str(path)), platform, load_cueing(), "paper", lim.limit_values(platform), Recorder())
    return {k: ev.worst(k, 1.0).worst for k in ks}


def tune_rotation(target=ROTATION_TARGET, minutes=4.0):
    """The yaw amplitude (rad) at which the ``rotation`` flight's rotational cue alone peaks at ``target``.

    Secant steps on the amplitude, each on a written ``minutes`` flight (the
    pattern repeats every minute, so a short flight has the hour's worst).
    """
    a, path = ROTATION_YAW, CACHE / "rotation_tune.tlog"
    t = np.arange(0.0, minutes * 60.0 + DT / 2, DT)
    CACHE.mkdir(parents=True, exist_ok=True)
    for _ in range(4):
        make_flight.write_tlog(path, make_flight.records_of_states(*rotation(t, None, a), hour=True, seed=14))
        w = rotation_alone(path, (0.0,))[0.0]
        print(f"yaw amplitude {a:.5f} rad: worst utilisation {w:.5f}")
        if abs(w - target) < 2e-3:
            break
        a *= target / w
    return a


def characterise(name, path):
    """One line on a flight's character: cue events, suggested scales, search runs."""
    rep = check_json(path)
    s = rep["suggested_scale"]
    counts: dict[str, int] = {}
    for e in rep["events"]:
        counts[e["kind"]] = counts.get(e["kind"], 0) + 1
    line = (
        f"{name:10s} {rep['samples']:8d} samples  verdict {rep['verdict']}  "
        f"worst util {max(v['utilisation'] for v in rep['limits'].values()):.3g}  "
        f"scale overall {s['overall']} translational {s['translational']} rotational {s['rotational']}  "
        f"runs {s['evaluations']}  events {counts}  "
        f"tilt_rate on {100 * event_fraction(rep, 'tilt_rate'):.0f}% of samples"
    )
    if name == "rotation":
        w = rotation_alone(path)
        line += (
            "\n"
            + " " * 11
            + "worst(k_translation, k_rotation = 1): "
            + ", ".join(f"k={k:g}: {v:.4f}" for k, v in w.items())
        )
    return line


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="length of each generated flight (default 10)")
    ap.add_argument("--flight", action="append", choices=FLIGHTS, help="only these flights (repeatable)")
    ap.add_argument("--characterise", action="store_true", help="audit each and print its character")
    ap.add_argument("--tune-rotation", action="store_true", help="find ROTATION_YAW for ROTATION_TARGET")
    args = ap.parse_args(argv)
    if args.tune_rotation:
        print(f"ROTATION_YAW = {tune_rotation():.5f}")
        return
    for name in args.flight or FLIGHTS:
        path = flight_path(name, args.minutes)
        if path is None:
            print(f"{name:10s} skipped: no real tlog in {SHARED_LOGS}")
            continue
        print(f"{name:10s} {path} ({path.stat().st_size / 1e6:.1f} MB)")
        if args.characterise:
            print(characterise(name, path), flush=True)


if __name__ == "__main__":
    main()
