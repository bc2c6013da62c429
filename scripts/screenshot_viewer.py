#!/usr/bin/env python3
"""Render the Rerun viewer on the sample audit, headless, for the README.

    python scripts/screenshot_viewer.py [--log samples/flight.tlog] [--out docs/img/viewer.png]

Audits the log (no suggested-scale search), writes the recording to a
temporary folder, opens it in a headless ``rerun`` viewer paused at the
worst violation, and saves the screenshot as an indexed-colour PNG (small
enough to commit). No display or X server is needed, but a Vulkan driver
is: on a machine without a GPU, Mesa's software renderer lavapipe
(Debian/Ubuntu: ``apt-get install mesa-vulkan-drivers``).
"""

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--log", default=str(ROOT / "samples" / "flight.tlog"))
    p.add_argument("--out", default=str(ROOT / "docs" / "img" / "viewer.png"))
    p.add_argument("--max-size", type=int, default=1600, help="longest side, px (default 1600)")
    p.add_argument("--colours", type=int, default=128, help="palette size of the PNG (0: keep RGB)")
    args = p.parse_args(argv)

    from auditor import check
    from auditor.commands.view import screenshot
    from reports.recording import write_recording

    result = check(args.log, suggest=False)
    with tempfile.TemporaryDirectory() as tmp:
        rrd = write_recording(result, Path(tmp) / "audit.rrd")
        out = screenshot(rrd, args.out, max_size=args.max_size)
    if args.colours:
        from PIL import Image  # matplotlib's dependency

        Image.open(out).convert("RGB").quantize(args.colours, dither=Image.Dither.NONE).save(out, optimize=True)
    print(f"{out}: {out.stat().st_size // 1024} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
