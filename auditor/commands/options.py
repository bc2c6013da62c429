"""Option types shared by several commands, checked when the line is parsed.

A bad value is refused by argparse in one line (``auditor check: error:
argument --scale: ...``) with exit 2, before any file is read.
"""

import argparse
import math
from collections.abc import Callable

from auditor.core.errors import ConfigError

#: ``--scale`` range: a cue gain above this many times the tuning's is no
#: audit anyone means (the limiters saturate long before), and larger values
#: only overflow.
MAX_SCALE = 1000.0

#: ``export --rate`` range, Hz: below 1 Hz no flight dynamics survive; above
#: 10 kHz the series is larger than any IMU's and the memory asked for grows
#: without bound (1e9 Hz asks for hundreds of GiB).
MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 10_000.0


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid float value: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def scale(text: str) -> float:
    """``--scale K``: a finite number in (0, MAX_SCALE]."""
    v = _finite(text)
    if not 0.0 < v <= MAX_SCALE:
        raise argparse.ArgumentTypeError(f"expected a cue scale K with 0 < K <= {MAX_SCALE:g}, got {text}")
    return v


def rate_hz(text: str) -> float:
    """``--rate HZ``: a finite rate in [MIN_RATE_HZ, MAX_RATE_HZ]."""
    v = _finite(text)
    if not MIN_RATE_HZ <= v <= MAX_RATE_HZ:
        raise argparse.ArgumentTypeError(f"expected a rate from {MIN_RATE_HZ:g} Hz to {MAX_RATE_HZ:g} Hz, got {text}")
    return v


def bounded(
    low: float, high: float, what: str, *, integer: bool = False, open_low: bool = False
) -> Callable[[str], float]:
    """An option type for a finite number in [low, high] (or (low, high] when ``open_low``)."""

    def parse(text: str) -> float:
        v: float
        if integer:
            try:
                v = int(text)
            except ValueError:
                raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
        else:
            v = _finite(text)
        if not ((low < v) if open_low else (low <= v)) or not v <= high:
            lo = "(" if open_low else "["
            raise argparse.ArgumentTypeError(f"expected {what} in {lo}{low:g}, {high:g}], got {text}")
        return v

    return parse


#: Largest ``sine --omega``, rad/s, and ``envelope --freq-*``, Hz: far above
#: any motion platform's bandwidth.
MAX_OMEGA_RAD_S = 1e4
MAX_FREQ_HZ = 1e3
#: Most ``envelope --points``: each costs a bisection per DOF.
MAX_POINTS = 10_000

SCALE_HELP = f"multiply every cue gain by K, 0 < K <= {MAX_SCALE:g} (default 1)"
RATE_HELP = f"output rate, {MIN_RATE_HZ:g} to {MAX_RATE_HZ:g} Hz (default 50)"


def parse_about(text: str | None) -> list[float] | None:
    """``--about X,Y,Z`` in m -> three floats; None when not given."""
    if not text:
        return None
    try:
        about = [float(v) for v in text.split(",")]
    except ValueError:
        about = []
    if len(about) != 3:
        raise ConfigError(f"--about must be three numbers X,Y,Z in m, got {text!r}")
    return about
