"""Where a running audit or batch says what it is doing, and how long each stage took.

One :class:`Recorder` is handed to :func:`auditor.audit.audit` (or
:func:`auditor.check`, :func:`auditor.batch.run_batch`); it keeps the wall
time per stage (``auditor check --profile``) and passes every update to an
optional listener: the command line's :class:`ProgressLine` on a terminal, a
service's status endpoint, a test's list. The audit never writes to a
terminal itself.
"""

import sys
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TextIO


@dataclass(frozen=True)
class Update:
    """One thing a recorder was told.

    Attributes
    ----------
    stage : str
        What is being done ("reading the log", "cueing and model: 6000
        samples", "auditing").
    done, total : int or None
        Items finished and to do (a batch's audits); None for a stage.
    counts : Mapping of str to int
        Running tallies (a batch's pass, fail and error counts).
    """

    stage: str
    done: int | None = None
    total: int | None = None
    counts: Mapping[str, int] = field(default_factory=dict)


Listener = Callable[[Update], None]


class Recorder:
    """Stage timings and progress updates of one run.

    Parameters
    ----------
    listener : callable, optional
        ``listener(update: Update)`` on every :meth:`say`, :meth:`stage`
        start and :meth:`step`.
    clock : callable
        Seconds, monotonic (default :func:`time.perf_counter`).

    Attributes
    ----------
    timings : dict
        Stage -> wall time (s) summed over every :meth:`stage` block of that
        name, in the order the stages first ran.
    counts : dict
        Name -> tally summed over every :meth:`count` of that name (the
        pipeline runs of each scale search), in the order first counted.
    runs : list of [str, int, int]
        One entry per pipeline run, in order (:meth:`run`): what it was for,
        the samples it cued and the samples the model evaluated on that cue.
    """

    def __init__(self, listener: Listener | None = None, clock: Callable[[], float] = time.perf_counter):
        self.listener = listener
        self.clock = clock
        self.timings: dict[str, float] = {}
        self.counts: dict[str, int] = {}
        self.runs: list[list] = []

    def say(self, stage: str) -> None:
        """Announce a stage without timing it."""
        if self.listener is not None:
            self.listener(Update(stage))

    @contextmanager
    def stage(self, name: str, announce: str | None = None) -> Iterator[None]:
        """Time the block as ``name`` (added to earlier blocks of that name).

        ``announce``: what to tell the listener as the block starts (default
        nothing: inner stages of a long step, such as each cue run, are timed
        but not shown).
        """
        if announce is not None:
            self.say(announce)
        t0 = self.clock()
        try:
            yield
        finally:
            self.timings[name] = self.timings.get(name, 0.0) + self.clock() - t0

    def run(self, label: str, cued: int) -> None:
        """A pipeline run begins: ``label`` (what it is for), ``cued`` samples."""
        self.runs.append([label, cued, 0])

    def evaluated(self, n: int) -> None:
        """The model evaluated ``n`` samples more on the latest run's cue."""
        if self.runs:
            self.runs[-1][2] += n

    def count(self, name: str, n: int = 1) -> None:
        """Add ``n`` to the tally ``name`` (``auditor check --profile`` prints them)."""
        self.counts[name] = self.counts.get(name, 0) + n

    def step(self, done: int, total: int, counts: Mapping[str, int]) -> None:
        """A batch's progress: ``done`` of ``total`` items, with running tallies."""
        if self.listener is not None:
            self.listener(Update("auditing", done, total, dict(counts)))


class ProgressLine:
    """One self-overwriting status line on a stream (stderr): a recorder's listener.

    A stage update draws ``auditor: <stage> (12 s)``; a step update draws a
    bar, ``[#####-----] 40/100  pass 30  fail 8  error 2  3.1/s  ETA 19 s``.
    Nothing is drawn for the first ``quiet_s`` seconds, so short runs print
    nothing; steps are redrawn at most ten times a second (and always for
    the last item). The commands use it only on a terminal.

    Parameters
    ----------
    stream : text stream, optional
        Default ``sys.stderr``.
    quiet_s : float
        Seconds of silence at the start.
    clock : callable
        Seconds of a monotonic clock (``time.monotonic``) the elapsed time,
        the quiet start and the rate are measured on; the tests give a fake one.
    """

    WIDTH = 24

    def __init__(self, stream: TextIO | None = None, quiet_s: float = 0.0, clock: Callable[[], float] = time.monotonic):
        self.stream = stream or sys.stderr
        self.quiet_s = quiet_s
        self.clock = clock
        self.t0 = clock()
        self.last = -1.0
        self.shown = False
        self.steps = False

    def bar(self, done: int, total: int, counts: Mapping[str, int]) -> str:
        """The bar of a step update."""
        frac = done / total if total else 1.0
        fill = int(round(self.WIDTH * frac))
        elapsed = self.clock() - self.t0
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = f"  ETA {(total - done) / rate:.0f} s" if rate > 0 and done < total else ""
        return (
            f"[{'#' * fill}{'-' * (self.WIDTH - fill)}] {done}/{total}  "
            f"pass {counts.get('pass', 0)}  fail {counts.get('fail', 0)}  "
            f"error {counts.get('error', 0)}  {rate:.1f}/s{eta}"
        )

    def __call__(self, update: Update) -> None:
        now = self.clock()
        elapsed = now - self.t0
        if elapsed < self.quiet_s:
            return
        if update.done is None or update.total is None:
            text = f"auditor: {update.stage} ({elapsed:.0f} s)"
        else:
            if update.done < update.total and now - self.last < 0.1:
                return
            self.last, self.steps = now, True
            text = self.bar(update.done, update.total, update.counts)
        self.stream.write("\r\x1b[K" + text)
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        """Leave the terminal clean: a bar stays (with a newline), a stage line is erased."""
        if self.shown:
            self.stream.write("\n" if self.steps else "\r\x1b[K")
            self.stream.flush()
