"""What a washout carries from one block of a long segment to the next.

A long flight is cued in blocks of samples (:mod:`cueing.blocks`) so that its
memory is a block's, not the flight's. Every stateful step of the washout
hands its state on: each filter its section states (``zf``, the next block's
``zi``), the tilt limiter its clamped and linear states, the rotational
channel its first angle (the cue is referred to the segment's first sample),
the attitude replay its unwrapping correction. Differences need neighbours:
a block is cued with a few *context* samples of the flight on either side
(``before``, ``after``), used by the differences only and not returned.
"""

from dataclasses import dataclass, field
from typing import Any

#: Context samples a block needs on either side: the attitude replay's
#: second derivative is a difference of differences (two samples each way).
CONTEXT = 2


@dataclass
class Carry:
    """The washout's state between blocks of one segment.

    Attributes
    ----------
    before, after : int
        Context samples of the flight passed in, before and after the
        block's own samples (0 at the segment's edges).
    states : dict
        Each stateful step's state by a key of its own; empty for a
        segment's first block, so every step starts as a flight does.
    """

    before: int = 0
    after: int = 0
    states: dict[str, Any] = field(default_factory=dict)

    def kept(self, n: int) -> slice:
        """The block's own rows of ``n`` passed in (the context left out)."""
        return slice(self.before, n - self.after)
