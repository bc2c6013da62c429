"""The Table 1 worked example of docs/envelope.md: table and plot.

    python docs/envelope_example.py            # prints the Markdown table
    python docs/envelope_example.py --plot     # also rewrites docs/img/envelope_table1.png

A test keeps the table in docs/envelope.md equal to this script's output.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1]))

from auditor.platform import load_platform  # noqa: E402
from auditor.platform.envelope import envelope, frequency_grid, payload_curve  # noqa: E402

FREQS_HZ = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)


def table() -> str:
    pf = load_platform()
    env = envelope(pf, "all", FREQS_HZ)
    head = "| f [Hz] | " + " | ".join(f"{d} [{'deg' if i >= 3 else 'mm'}]" for i, d in enumerate(env.dofs)) + " |"
    lines = [head, "|" + "---|" * (len(env.dofs) + 1)]
    for j, f in enumerate(env.frequency_hz):
        cells = []
        for i in range(len(env.dofs)):
            a = env.amplitude[i, j]
            a = np.rad2deg(a) if i >= 3 else 1000 * a
            cells.append(f"{a:.3g} {env.binding[i, j]}")
        lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
    curve = payload_curve(pf, "surge", 0.05, FREQS_HZ)
    lines += ["", "| f [Hz] | heaviest payload, surge 50 mm [kg] | stroke and speed |", "|---|---|---|"]
    for j, f in enumerate(curve.frequency_hz):
        m = "none" if np.isnan(curve.mass[j]) else f"{curve.mass[j]:.3g}"
        ok = "ok" if curve.kinematic_ok[j] else "exceeded"
        lines.append(f"| {f:g} | {m} | {ok} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())
    if "--plot" in sys.argv:
        from reports.envelope_plot import plot_envelope

        out = Path(__file__).parent / "img" / "envelope_table1.png"
        out.parent.mkdir(exist_ok=True)
        plot_envelope(envelope(load_platform(), "all", frequency_grid()), out, dpi=60)
