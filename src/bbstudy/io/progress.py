"""Progress of the long loops: a tqdm bar with an ETA on stderr, or lines in a rule's log.

A loop reports through a plain callback ``progress(done, total)`` (the studies take one;
:func:`progress` makes it): first with the work already done (0, or the trials a resumed
study has) before the first unit, then after each unit. Where the output goes is set
once for the process:

* on a terminal (the CLI): a tqdm bar on stderr, redrawn in place, with rate and ETA;
* stderr that is not a terminal (a pipe, a file): one line per :data:`LINE_INTERVAL`
  seconds, the first and the last always;
* inside :func:`to_log` (``bbstudy.workflow.rule_log.logged``: a Snakemake job): the same lines
  as INFO records of the ``bbstudy.progress`` logger, so into the rule's log file;
* :func:`set_enabled` ``(False)`` (the CLI's ``--quiet``): nothing.

Progress never reaches a table: the outputs are the same with it or without it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import sys
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["LINE_INTERVAL", "LOGGER", "enabled", "note", "progress", "set_enabled", "to_log"]

#: seconds between two progress lines off a terminal (rule logs stay a few lines long)
LINE_INTERVAL = 10.0
#: seconds between two redraws of a bar on a terminal
BAR_INTERVAL = 0.5
#: the logger of the progress lines inside :func:`to_log`
LOGGER = "bbstudy.progress"
#: a progress line off a terminal: count, share, elapsed < remaining (the ETA), rate
LINE_FORMAT = "{desc}: {n_fmt}/{total_fmt} ({percentage:.0f}%) [{elapsed}<{remaining}, {rate_fmt}{postfix}]"


@dataclasses.dataclass
class _Sink:
    enabled: bool = True
    log: logging.Logger | None = None  # None: stderr
    interval: float = LINE_INTERVAL


_sink = _Sink()


def set_enabled(on: bool) -> None:
    """Progress on (the default) or off (``--quiet``) for the rest of the process."""
    _sink.enabled = bool(on)


def enabled() -> bool:
    """Whether progress is shown."""
    return _sink.enabled


@contextlib.contextmanager
def to_log(logger: str = LOGGER, interval: float = LINE_INTERVAL) -> Iterator[None]:
    """Within the block, progress goes to ``logger`` as INFO lines, one per ``interval``
    seconds (a Snakemake rule's log: :func:`bbstudy.workflow.rule_log.logged`), not to stderr."""
    before = dataclasses.replace(_sink)
    _sink.log, _sink.interval = logging.getLogger(logger), float(interval)
    try:
        yield
    finally:
        _sink.log, _sink.interval = before.log, before.interval


def _emit(line: str) -> None:
    if _sink.log is not None:
        _sink.log.info("%s", line)
    else:
        print(line, file=sys.stderr, flush=True)  # noqa: T201  # progress is the user's stderr


def note(text: str) -> None:
    """One progress line without a count (``sensitivity: exporting the tables``)."""
    if _sink.enabled:
        _emit(text)


class _Lines:
    """The file tqdm writes to off a terminal: each redraw (``\\r`` + text) one line."""

    def write(self, text: str) -> None:
        line = text.replace("\r", "").strip()
        if line:
            _emit(line)

    def flush(self) -> None:
        pass


class _Progress:
    """The callback of :func:`progress`: a tqdm bar opened on the first call."""

    def __init__(self, label: str, unit: str):
        self.label, self.unit = label, unit
        self.bar: Any = None
        self.lines = False  # the bar writes lines (off a terminal)

    def __call__(self, done: int, total: int) -> None:
        if not _sink.enabled:
            return
        if self.bar is None:  # the first call: the work done before this run is the bar's start
            self.bar = self._open(int(done), int(total))
            return
        if total != self.bar.total:
            self.bar.total = int(total)
        if done > self.bar.n:
            self.bar.update(int(done) - self.bar.n)

    def _open(self, done: int, total: int) -> Any:
        from tqdm import tqdm  # ~30 ms; only where a loop reports

        common: dict[str, Any] = {"desc": self.label, "unit": self.unit, "total": total, "initial": done, "miniters": 1}
        self.lines = not (_sink.log is None and sys.stderr.isatty())
        if not self.lines:
            return tqdm(file=sys.stderr, mininterval=BAR_INTERVAL, dynamic_ncols=True, leave=True, **common)
        # a line per interval, the last one at close (leave=False: tqdm's own final redraw would repeat it)
        return tqdm(file=_Lines(), mininterval=_sink.interval, bar_format=LINE_FORMAT, leave=False, **common)

    def close(self) -> None:
        if self.bar is None:
            return
        if self.lines and self.bar.last_print_n != self.bar.n:
            self.bar.refresh()
        self.bar.close()
        self.bar = None


@contextlib.contextmanager
def progress(label: str, unit: str = "it") -> Iterator[Callable[[int, int], None]]:
    """A ``progress(done, total)`` callback for a loop, its bar closed with the block.

    Parameters
    ----------
    label : str
        What runs (``matsuoka_stability shard 0``): the line's start.
    unit : str
        One unit of work (``trial``, ``batch``): the rate is units per second.
    """
    callback = _Progress(label, unit)
    try:
        yield callback
    finally:
        callback.close()
