"""The plot of ``auditor sine --plot F``: one Eq 18 cycle per leg against the limits.

It draws a :class:`~auditor.platform.sine.SineAnalysis` as it is, in the style of the paper's
Figs 7-16. matplotlib (Agg backend) is imported inside the function, so importing this module
costs nothing; the file's format (PNG, SVG, PDF) is matplotlib's choice from the suffix.
"""

import numpy as np

from auditor.platform.sine import DOFS, SineAnalysis


def plot_sine(result: SineAnalysis, platform, path) -> None:
    """Draw length, speed and force against omega t, with the limits.

    The style of the paper's Figs 7-16: one curve per actuator over a cycle.
    """
    import matplotlib  # here, not at the top: 1-3 s of start-up (measured), only for a plot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    act = platform.actuator
    deg = np.rad2deg(result.phase)
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    panels = [
        (result.length, "length [m]", (act.min_length, act.max_length)),
        (result.speed, "speed [m/s]", (-act.max_speed, act.max_speed)),
        (result.force, "force [N]", (-act.max_force, act.max_force)),
    ]
    for ax, (y, label, lims) in zip(axes, panels):
        for i in range(6):
            ax.plot(deg, y[:, i], label=f"leg {i + 1}")
        for lim in lims:
            ax.axhline(lim, color="k", ls="--", lw=1)
        over = np.any((y < lims[0]) | (y > lims[1]), axis=1)  # where any leg is beyond a limit
        if over.any():
            ax.fill_between(deg, 0, 1, where=over, color="#d93025", alpha=0.15, transform=ax.get_xaxis_transform(),
                            label="limit exceeded")  # fmt: skip
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=6, fontsize=7, loc="upper center")
    axes[-1].set_xlabel("omega t [deg]")
    axes[-1].set_xticks(np.arange(0, 361, 45))
    rotation = DOFS.index(result.dof) >= 3
    amp = f"{np.rad2deg(result.amplitude):g} deg" if rotation else f"{result.amplitude:g} m"
    name = platform.name or platform.source
    fig.suptitle(
        f"{name}\n{result.dof}: A1 = {amp}, omega = {result.omega:g} rad/s ({result.model} model); "
        "dashed: limits, shaded: exceeded"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
