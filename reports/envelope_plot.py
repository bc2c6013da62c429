"""Plots of the envelope, the payload curve and a flight held against the envelope.

They draw the model's results (:mod:`auditor.platform.envelope`) as they are:
``auditor envelope --plot F`` and ``auditor check --envelope F.png``.
matplotlib (Agg backend) is imported inside each function, so importing
this module costs nothing. Every function writes one file (PNG, SVG, PDF:
matplotlib picks the format from the suffix).
"""

import numpy as np

from auditor.platform.envelope import LIMITS, Envelope, FlightSpectrum, PayloadCurve, unit_of

#: Marker and colour of each binding limit.
STYLE = {
    "stroke": ("s", "tab:blue"),
    "speed": ("o", "tab:orange"),
    "force": ("^", "tab:red"),
    "range": ("x", "tab:gray"),
}


def _pyplot():
    import matplotlib  # here, not at the top: 1-3 s of start-up (measured), only for a plot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _shown(dof: str, values):
    """Amplitudes as plotted: m as they are, rotations in deg."""
    values = np.asarray(values, dtype=float)
    return (np.rad2deg(values), "deg") if unit_of(dof) == "rad" else (values, "m")


def _envelope_axes(ax, env: Envelope, i: int, legend: bool):
    dof = env.dofs[i]
    y, unit = _shown(dof, env.amplitude[i])
    ax.loglog(env.frequency_hz, y, color="k", lw=1.2, label="envelope")
    for name in (*LIMITS, "range"):
        sel = env.binding[i] == name
        if sel.any():
            marker, colour = STYLE[name]
            ax.loglog(
                env.frequency_hz[sel],
                y[sel],
                marker,
                color=colour,
                ms=4,
                ls="none",
                label=f"{name} binds" if legend else None,
            )
    ax.set_title(dof)
    ax.set_ylabel(f"amplitude A1 [{unit}]")
    ax.grid(alpha=0.3, which="both")


def plot_envelope(env: Envelope, path, dpi: int = 100) -> None:
    """Amplitude against frequency per DOF, log-log, each point marked by the limit that binds."""
    plt = _pyplot()
    d = len(env.dofs)
    cols = 3 if d > 2 else d
    rows = -(-d // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.9 * rows), squeeze=False, sharex=True)
    for i in range(rows * cols):
        ax = axes.flat[i]
        if i >= d:
            ax.set_visible(False)
            continue
        _envelope_axes(ax, env, i, legend=True)
        if i >= d - cols:
            ax.set_xlabel("frequency [Hz]")
    _shared_legend(fig, axes.flat[:d])
    fig.suptitle(f"Envelope of {env.platform} ({env.model} model): largest Eq 18 amplitude", fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 0.97))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def plot_payload(curve: PayloadCurve, path, dpi: int = 100, platform: str = "") -> None:
    """Heaviest payload (Eq 17) against frequency; hollow where stroke or speed fails anyway."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ok = curve.kinematic_ok
    ax.semilogx(curve.frequency_hz, curve.mass, color="k", lw=1)
    ax.semilogx(
        curve.frequency_hz[ok], curve.mass[ok], "o", color="tab:green", ms=4, label="stroke and speed within limits"
    )
    ax.semilogx(
        curve.frequency_hz[~ok],
        curve.mass[~ok],
        "o",
        mfc="none",
        color="tab:red",
        ms=4,
        label="stroke or speed exceeded at this amplitude",
    )
    a, unit = _shown(curve.dof, curve.amplitude)
    on = f" on {platform}" if platform else ""
    ax.set_title(f"{curve.dof} A1 = {float(a):.4g} {unit}{on}: heaviest payload (Eq 17, {curve.model})", fontsize=10)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("payload mass [kg]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def plot_flight_spectrum(spec: FlightSpectrum, path, dpi: int = 100) -> None:
    """The flight's demand amplitude per DOF over the envelope, exceedances marked."""
    plt = _pyplot()
    env = spec.envelope
    d = len(spec.dofs)
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), squeeze=False, sharex=True)
    for i in range(6):
        ax = axes.flat[i]
        if i >= d:
            ax.set_visible(False)
            continue
        _envelope_axes(ax, env, i, legend=True)
        y, _ = _shown(spec.dofs[i], spec.demand[i])
        pos = np.where(y > 0, y, np.nan)
        ax.loglog(spec.frequency_hz, pos, color="tab:purple", lw=1.2, label="flight demand" if i == 0 else None)
        bad = spec.exceeds[i]
        if bad.any():
            ax.loglog(
                spec.frequency_hz[bad],
                pos[bad],
                "o",
                mfc="none",
                mec="red",
                ms=8,
                mew=1.5,
                label="demand above envelope" if i == 0 else None,
            )
        if i >= 3:
            ax.set_xlabel("frequency [Hz]")
    _shared_legend(fig, axes.flat[:d])
    fig.suptitle(
        f"Flight demand (largest local sinusoid amplitude, deviation from home) against the envelope of {env.platform}",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _shared_legend(fig, axes) -> None:
    """One legend below the panels, each label once."""
    handles: dict[str, object] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=len(handles), fontsize=8)
