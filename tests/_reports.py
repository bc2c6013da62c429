"""Realistic audit results built directly, for the report tests.

The series are smooth leg motions on the Table 1 actuator (0.3..0.6 m,
0.02 m/s, 90 N); the summaries and violations are derived from them the
way the audit defines them, so plots, tables and shading agree.
"""

import numpy as np

from auditor.audit.result import AuditResult, AuditSeries, LimitSummary, SuggestedScale, Violation
from auditor.core.limits import Limit

ACTUATOR = {
    "min_length": 0.3,
    "max_length": 0.6,
    "max_speed": 0.02,
    "max_force": 90.0,
    "m1": 0.25,
    "m2": 0.25,
    "d1": 0.15,
    "l2": 0.15,
    "I1c": 0.004375,
    "I2c": 0.004375,
}
MARGIN = 0.005
WARNINGS = (
    "log rate 4.8 Hz for ATTITUDE is below 10 Hz: fast motion may be missed",
    "the log clock jumped back by 2.1 s at t = 31.4 s (time_boot_ms); samples re-ordered",
    "cue clipped: specific_force_x limiter active for 3.2 s | <see events>",
)


def _runs(mask):
    m = np.concatenate([[False], mask, [False]])
    e = np.flatnonzero(m[1:] != m[:-1])
    return e.reshape(-1, 2)


def make_result(*, failing=True, n=3000, seed=5, warnings=WARNINGS) -> AuditResult:
    """An audit result with series of ``n`` samples at 50 Hz.

    Parameters
    ----------
    failing : bool
        A motion that exceeds stroke, speed and force on several legs (and
        an unbounded force at two singular samples), or one that passes.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 50.0
    mid, half = 0.45, 0.15
    amp = 0.16 if failing else 0.05
    w = rng.uniform(0.05, 0.12, size=6)
    ph = rng.uniform(0, 2 * np.pi, size=6)
    length = mid + amp * np.sin(w * t[:, None] + ph)
    speed = amp * w * np.cos(w * t[:, None] + ph)
    force = 40.0 + (70.0 if failing else 20.0) * np.sin(0.3 * t[:, None] + ph)
    cond = 50.0 + 10.0 * np.sin(0.2 * t)
    if failing:
        speed = speed * 2.5
        force[1500, 2] = np.inf
        force[1501, 2] = np.inf
        cond[1500:1502] = 1e17

    lim = {"stroke": half - MARGIN, "speed": ACTUATOR["max_speed"], "force": ACTUATOR["max_force"], "singularity": 1e6}
    vals = {"stroke": np.abs(length - mid), "speed": np.abs(speed), "force": np.abs(force), "singularity": cond}
    bounds = {
        "stroke": (mid - half + MARGIN, mid + half - MARGIN),
        "speed": (-lim["speed"], lim["speed"]),
        "force": (-lim["force"], lim["force"]),
        "singularity": (0.0, lim["singularity"]),
    }
    series = {"leg_length": length, "leg_speed": speed, "leg_force": force, "condition": cond}
    utilisation = {}
    limits, violations = {}, []
    for name, v in vals.items():
        spec = Limit(name, lim[name], bounds[name])
        u = spec.utilisation(v)
        utilisation[name] = u
        if v.ndim == 1:
            i = int(np.argmax(v))
            limits[name] = LimitSummary(spec, float(v[i]), None, float(t[i]))
            cols = [(None, v)]
        else:
            i, j = np.unravel_index(int(np.argmax(v)), v.shape)
            limits[name] = LimitSummary(spec, float(v[i, j]), int(j) + 1, float(t[i]))
            cols = [(j + 1, v[:, j]) for j in range(6)]
        for legno, col in cols:
            for a, b in _runs(col > lim[name]):
                k = a + int(np.argmax(col[a:b]))
                violations.append(
                    Violation(
                        name,
                        legno,
                        float(t[a]),
                        float(t[b - 1]),
                        float(t[k]),
                        float(col[k]),
                        lim[name],
                        channel=("translation", "tilt", "rotation", None)[k % 4],
                        channel_shares={"translation": 0.6, "tilt": 0.3, "rotation": 0.1},
                    )
                )
    violations.sort(key=lambda v: v.t_start)
    if failing:
        scale = SuggestedScale(
            0.41796875,
            translational=0.6,
            rotational=None,
            evaluations=9,
            notes=("rotation alone cannot pass: stroke fails at full rate",),
        )
    else:
        scale = SuggestedScale(1.0, 1.0, 1.0, 1, ())
    events = (
        (
            {
                "kind": "limiter",
                "channel": "specific_force_x",
                "t_start": 10.0,
                "t_end": 13.2,
                "peak": 14.2,
                "limit": 9.0,
            },
            {
                "kind": "tilt_rate",
                "channel": "tilt_pitch",
                "t_start": 20.0,
                "t_end": 21.0,
                "peak": 0.11,
                "limit": 0.0524,
            },
        )
        if failing
        else ()
    )
    series["rpy"] = 0.2 * np.sin(np.outer(t, [0.5, 0.3, 0.1]))
    series["omega_body"] = 0.1 * np.cos(np.outer(t, [0.5, 0.3, 0.1]))
    series["f_body"] = np.column_stack([np.sin(t), 0.5 * np.cos(t), -9.80665 + 0.1 * np.sin(t)])
    series["p_base"] = np.column_stack([0.01 * np.sin(t), 0.01 * np.cos(t), -0.45 + 0.005 * np.sin(t)])
    series["rpy_platform"] = 0.5 * series["rpy"]
    info = {
        "log": {"name": "flight.tlog", "source": "/data/flights/flight.tlog", "rate_hz": 50.0},
        "platform": {"name": "Table 1 (Yomchinda)", "source": "embedded default", "actuator": dict(ACTUATOR)},
        "cueing": {"name": "classical", "source": "preset reid-nahon-1986"},
        "auditor_version": "0.1.0",
    }
    return AuditResult(
        verdict="fail" if violations else "pass",
        model="paper",
        scale=1.0,
        limits=limits,
        violations=tuple(violations),
        suggested_scale=scale,
        warnings=tuple(warnings),
        info=info,
        events=events,
        t_s=t,
        series=AuditSeries(**series, utilisation=utilisation),
    )
