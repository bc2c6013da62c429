"""The largest cue scale at which a flight passes.

Leg lengths and forces are not linear in the cue scale k (the geometry is
not linear, the limiters bend the cue, gravity does not scale), so the
search runs the pipeline at every trial k. It brackets the crossing of the
worst utilisation through 1 between a passing and a failing scale, placing
each trial by false position (Illinois variant) rather than bisecting,
until the two are 1% apart; then it checks the definition directly: the
answer k passes and 1.01 k fails (unless k = 1). If 1.01 k passes after
all (the margin is not monotonic in k), the search goes on above it.
"""

TOLERANCE = 0.01


def search_scale(
    worst, w_full: float, w_zero: float, tolerance: float = TOLERANCE, max_runs: int = 60, k_full: float = 1.0
):
    """Largest k in (0, 1] with ``worst(k) <= 1``, guided by the margin.

    Like :func:`largest_passing_scale`, but ``worst(k)`` returns the worst
    utilisation (not only pass/fail), so each trial k is placed where the
    line through the bracket's ends crosses 1 (regula falsi), just below it,
    and the next trial just above closes the bracket: a few runs instead of a
    bisection's dozen. Safeguards keep every trial inside the bracket.

    Parameters
    ----------
    worst : callable
        ``worst(k) -> float``, the largest utilisation at scale k.
    w_full, w_zero : float
        ``worst(k_full)`` and the utilisation with no cue at all (k -> 0),
        known to the caller.
    tolerance : float
        The result k passes and ``(1 + tolerance) k`` fails, unless k = 1.
    max_runs : int
        Give up (return the best passing k found, which may be less tight)
        after this many calls; never reached on well-behaved margins.
    k_full : float
        Where ``w_full`` was measured: 1, or a smaller scale already known to
        fail (``w_full > 1``), which then bounds the search from above.

    Returns
    -------
    k : float or None
        None when even k -> 0 fails (``w_zero > 1``).
    """
    if w_full <= 1.0:
        return 1.0
    if w_zero > 1.0:
        return None
    points = {0.0: w_zero, k_full: w_full}

    def at(k):
        if k not in points:
            points[k] = worst(k)
        return points[k]

    lo, hi = 0.0, k_full
    # Illinois variant of false position: when one end of the bracket has
    # stayed put twice, its margin is halved towards 1 so the line moves.
    weight_lo = weight_hi = 1.0
    last = None
    for _ in range(max_runs):
        if lo > 0 and hi <= lo * (1 + tolerance):
            up = lo * (1 + tolerance)
            if up >= 1.0 or at(up) > 1.0:
                return lo
            lo = up  # the margin is not monotonic here: search on above it
            hi = min(k for k, w in points.items() if k > lo and w > 1.0)
            weight_lo = weight_hi = 1.0
            continue
        w_lo = 1.0 + weight_lo * (points[lo] - 1.0)
        w_hi = 1.0 + weight_hi * (points[hi] - 1.0)
        k_line = lo + (1.0 - w_lo) * (hi - lo) / (w_hi - w_lo) if w_hi > w_lo else 0.5 * (lo + hi)
        if lo > 0 and k_line <= lo * (1 + tolerance):
            k = lo * (1 + tolerance)  # the crossing is within tolerance: test the top of it
        else:
            k = k_line * (1 - tolerance / 2)  # just below the crossing
        # keep each trial off the bracket's ends, where false position stalls;
        # above a passing end, one tolerance step is far enough (a step of 2%
        # of a wide bracket would overshoot a crossing just above it)
        span = hi - lo
        low_step = 0.02 * span if lo == 0 else min(0.02 * span, tolerance * lo)
        k = min(max(k, lo + low_step), hi - 0.02 * span)
        side = "lo" if at(k) <= 1.0 else "hi"
        if side == "lo":
            lo, weight_lo = k, 1.0
            weight_hi = weight_hi / 2 if last == "lo" else 1.0
        else:
            hi, weight_hi = k, 1.0
            weight_lo = weight_lo / 2 if last == "hi" else 1.0
        last = side
    return lo if lo > 0 else None
