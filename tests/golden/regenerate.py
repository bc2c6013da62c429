"""Regenerate the golden outputs in this folder from the current code.

    python tests/golden/regenerate.py

Run it only when an output is meant to change, and say why in the commit:
`tests/test_golden.py` compares these files with what the CLI prints now,
after normalising every float to 12 significant digits (so round-off in the
last bits does not count, but any change a user could see does).

Each case is one CLI invocation; its stdout (or the file it writes) is the
golden text, and its exit code goes to exit_codes.json. Cases live in
CASES: name -> (argv, which output to keep).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SAMPLE = str(ROOT / "samples" / "flight.tlog")

# name -> (argv, output): output "stdout" keeps what the command prints,
# "json" keeps the file passed as {json}.
CASES: dict[str, tuple[list[str], str]] = {
    "check_flight.json": (["check", SAMPLE, "--json", "{json}", "-q"], "json"),
    "check_flight.txt": (["check", SAMPLE], "stdout"),
    "platform_show.json": (["platform", "show", "--json"], "stdout"),
    "sine_heave.txt": (["sine", "--dof", "heave", "--amplitude", "10cm", "--omega", "6.28"], "stdout"),
    "sine_roll.txt": (["sine", "--dof", "roll", "--amplitude", "10deg", "--offset", "2deg", "--omega", "3"], "stdout"),
    "sine_surge_exact.txt": (
        ["sine", "--dof", "surge", "--amplitude", "5cm", "--omega", "2", "--model", "exact"],
        "stdout",
    ),
}


def run_case(name: str) -> tuple[int, str]:
    """Run one case in-process; return (exit code, golden text)."""
    from auditor.cli import main

    argv, output = CASES[name]
    with tempfile.TemporaryDirectory() as tmp:
        json_path = os.path.join(tmp, "report.json")
        argv = [a.replace("{json}", json_path) for a in argv]
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
        text = Path(json_path).read_text() if output == "json" else out.getvalue()
    # The report names the log by its base name, but be safe about paths anyway.
    return code, text.replace(str(ROOT), "<root>")


def main() -> int:
    codes = {}
    for name in CASES:
        code, text = run_case(name)
        (HERE / name).write_text(text)
        codes[name] = code
        print(f"{name}: exit {code}, {len(text)} characters")
    (HERE / "exit_codes.json").write_text(json.dumps(codes, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
