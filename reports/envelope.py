"""The envelope's outputs: ``auditor envelope --json/--csv`` and ``check --envelope F.json``.

The model (:mod:`auditor.platform.envelope`) returns frozen dataclasses of arrays; this module
turns them into the documented files (docs/envelope.md), whose schemas sit in ``reports/schema/``:

=================================  ===================================================
:func:`envelope_to_dict`           ``auditor.envelope/1``, from an ``Envelope``
:func:`envelope_csv`               one row per (DOF, frequency)
:func:`payload_to_dict`            ``auditor.payload/1``, from a ``PayloadCurve``
:func:`payload_csv`                one row per frequency
:func:`flight_envelope_to_dict`    ``auditor.flight-envelope/1``, from a ``FlightSpectrum``
:func:`flight_envelope_summary`    its one line for the terminal
=================================  ===================================================

Every number is one the result holds, in SI (m or rad, ``unit`` says which); JSON has no NaN or
infinity, so ``null`` stands for "none" or "not measured".
"""

import csv
import io

import numpy as np

from auditor.platform.envelope import LIMITS, Envelope, FlightSpectrum, PayloadCurve, unit_of

ENVELOPE_SCHEMA = "auditor.envelope/1"
PAYLOAD_SCHEMA = "auditor.payload/1"
FLIGHT_ENVELOPE_SCHEMA = "auditor.flight-envelope/1"

ENVELOPE_COLUMNS = ("dof", "frequency_hz", "omega_rad_s", "amplitude", "unit", "binding", "leg",
                    "stroke_utilisation", "speed_utilisation", "force_utilisation", "feasible_above")  # fmt: skip
PAYLOAD_COLUMNS = ("frequency_hz", "omega_rad_s", "mass_kg", "leg", "phase_deg", "force_n", "kinematic_ok")


def _finite_or_none(a) -> list:
    """Floats, with None where a value is NaN or infinite (JSON has neither)."""
    return [None if not np.isfinite(v) else float(v) for v in a]


def envelope_to_dict(env: Envelope) -> dict:
    """JSON-ready dict, schema ``auditor.envelope/1``; SI units."""
    return {
        "schema": ENVELOPE_SCHEMA,
        "platform": env.platform,
        "model": env.model,
        "about": env.about.tolist(),
        "phases_per_half_cycle": env.phases,
        "rtol": env.rtol,
        "frequency_hz": env.frequency_hz.tolist(),
        "omega_rad_s": env.omega.tolist(),
        "dofs": {
            dof: {
                "unit": unit_of(dof),
                "amplitude": env.amplitude[i].tolist(),
                "binding": env.binding[i].tolist(),
                "leg": env.leg[i].tolist(),
                "utilisation": {name: env.utilisation[i, :, j].tolist() for j, name in enumerate(LIMITS)},
                "feasible_above": env.feasible_above[i].tolist(),
            }
            for i, dof in enumerate(env.dofs)
        },
    }


def envelope_csv(env: Envelope) -> str:
    """One row per (DOF, frequency), :data:`ENVELOPE_COLUMNS`; amplitude in m or rad, ``unit`` says which."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(ENVELOPE_COLUMNS)
    for i, dof in enumerate(env.dofs):
        for j in range(len(env.omega)):
            u = env.utilisation[i, j]
            w.writerow(
                [
                    dof,
                    f"{env.frequency_hz[j]:.6g}",
                    f"{env.omega[j]:.6g}",
                    f"{env.amplitude[i, j]:.6g}",
                    unit_of(dof),
                    env.binding[i, j],
                    int(env.leg[i, j]),
                    f"{u[0]:.6f}",
                    f"{u[1]:.6f}",
                    f"{u[2]:.6f}",
                    int(env.feasible_above[i, j]),
                ]
            )
    return out.getvalue()


def write_envelope_csv(env: Envelope, path) -> None:
    """Write :func:`envelope_csv` to ``path`` (as it is: the command passes its output's temporary name)."""
    _write(path, envelope_csv(env))


def payload_to_dict(curve: PayloadCurve) -> dict:
    """JSON-ready dict, schema ``auditor.payload/1``; SI units, null for none."""
    return {
        "schema": PAYLOAD_SCHEMA,
        "dof": curve.dof,
        "unit": unit_of(curve.dof),
        "amplitude": curve.amplitude,
        "model": curve.model,
        "frequency_hz": curve.frequency_hz.tolist(),
        "omega_rad_s": curve.omega.tolist(),
        "mass_kg": _finite_or_none(curve.mass),
        "leg": curve.leg.tolist(),
        "phase_rad": _finite_or_none(curve.phase),
        "force_n": _finite_or_none(curve.force),
        "kinematic_ok": curve.kinematic_ok.tolist(),
    }


def payload_csv(curve: PayloadCurve) -> str:
    """One row per frequency, :data:`PAYLOAD_COLUMNS`; empty cells where no payload can be carried."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(PAYLOAD_COLUMNS)
    for j in range(len(curve.omega)):
        w.writerow(
            [
                f"{curve.frequency_hz[j]:.6g}",
                f"{curve.omega[j]:.6g}",
                "" if np.isnan(curve.mass[j]) else f"{curve.mass[j]:.6g}",
                int(curve.leg[j]),
                "" if np.isnan(curve.phase[j]) else f"{np.rad2deg(curve.phase[j]):.2f}",
                "" if np.isnan(curve.force[j]) else f"{curve.force[j]:g}",
                int(curve.kinematic_ok[j]),
            ]
        )
    return out.getvalue()


def write_payload_csv(curve: PayloadCurve, path) -> None:
    """Write :func:`payload_csv` to ``path``."""
    _write(path, payload_csv(curve))


def _write(path, text: str) -> None:
    with open(path, "w", newline="") as f:
        f.write(text)


def flight_envelope_summary(spec: FlightSpectrum) -> str:
    """One line: where the flight's demand exceeds the envelope, with the largest ratio per DOF."""
    parts = []
    for i, dof in enumerate(spec.dofs):
        bad = np.nonzero(spec.exceeds[i])[0]
        if bad.size:
            f = spec.frequency_hz[bad]
            parts.append(f"{dof} {f.min():.3g}-{f.max():.3g} Hz (x{np.nanmax(spec.ratio[i]):.3g})")
    if not parts:
        return "the flight's demand stays inside the platform's envelope at every frequency"
    return "the flight's demand exceeds the platform's envelope in " + ", ".join(parts)


def flight_envelope_to_dict(spec: FlightSpectrum) -> dict:
    """JSON-ready dict, schema ``auditor.flight-envelope/1``; SI units, null where not measured."""
    env = spec.envelope
    return {
        "schema": FLIGHT_ENVELOPE_SCHEMA,
        "measure": "largest local sinusoid amplitude (Hann-weighted demodulation over spans of "
        "`cycles` periods, local mean removed) of the platform demand's deviation "
        "from home; translations of the rotation point",
        "cycles": float(np.max(spec.spans)) if spec.spans.size else 0.0,
        "spans": spec.spans.tolist(),
        "frequency_hz": spec.frequency_hz.tolist(),
        "summary": flight_envelope_summary(spec),
        "envelope": envelope_to_dict(env),
        "dofs": {
            dof: {
                "unit": unit_of(dof),
                "demand": _finite_or_none(spec.demand[i]),
                "envelope": env.amplitude[i].tolist(),
                "ratio": _finite_or_none(spec.ratio[i]),
                "exceeds": spec.exceeds[i].tolist(),
            }
            for i, dof in enumerate(spec.dofs)
        },
    }
