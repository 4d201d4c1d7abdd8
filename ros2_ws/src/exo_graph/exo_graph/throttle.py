"""
Log hygiene for per-message warnings (ROS-free): throttling per cause and truncation.

A node that warns about bad input must not flood its log when the bad input arrives at 1 kHz
(or from an intruder): :class:`Throttle` lets at most one line per ``period_s`` through for each
cause and appends how many of that cause were suppressed since the last line. :func:`shorten`
truncates a value taken from a message (an intention string, a joint name) before it is logged.

Examples
--------
>>> t = Throttle(1.0, clock=iter([0.0, 0.1, 0.2, 1.5]).__next__)
>>> t.text('nan', 'non-finite command')
'non-finite command'
>>> t.text('nan', 'non-finite command') is None
True
>>> t.text('nan', 'non-finite command') is None
True
>>> t.text('nan', 'non-finite command')
'non-finite command (2 more suppressed in the last 1.5 s)'

"""

from __future__ import annotations

import time
from typing import Callable, Dict, Hashable, Optional, Tuple

__all__ = ['Throttle', 'shorten', 'SHORTEN_LIMIT']

#: Characters of a message-provided value kept in a log line.
SHORTEN_LIMIT = 200


def shorten(value: object, limit: int = SHORTEN_LIMIT) -> str:
    """
    Return ``repr(value)`` cut to about ``limit`` characters.

    Parameters
    ----------
    value : object
        What a message carried (a string, a name).
    limit : int
        Characters of the representation kept.

    Returns
    -------
    str
        The representation, or its first ``limit`` characters followed by
        ``'... (N chars)'`` where N is the representation's full length.

    """
    text = repr(value)
    if len(text) <= limit:
        return text
    return f'{text[:limit]}... ({len(text)} chars)'


class Throttle:
    """
    At most one log line per ``period_s`` per cause, with the count of the suppressed ones.

    Parameters
    ----------
    period_s : float
        Minimum time between two lines of one cause (s of ``clock``).
    clock : callable
        Returns the current time in s (default ``time.monotonic``: wall time, so that a
        flood is throttled whatever the sim clock does).

    """

    def __init__(self, period_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not period_s > 0:
            raise ValueError(f'period_s: must be > 0, got {period_s!r}')
        self.period_s = float(period_s)
        self._clock = clock
        #: cause -> (time of its last line, suppressed since, total occurrences)
        self._causes: Dict[Hashable, Tuple[float, int, int]] = {}

    def allow(self, cause: Hashable) -> Optional[Tuple[int, float]]:
        """
        Count one occurrence of ``cause``; whether a line may be logged now.

        Returns
        -------
        tuple or None
            None when the line is suppressed; else ``(suppressed, since_s)``: how many lines of
            this cause were suppressed since its last line, and how long ago that line was
            (0 and 0.0 for the first occurrence).

        """
        now = self._clock()
        last = self._causes.get(cause)
        if last is None:
            self._causes[cause] = (now, 0, 1)
            return 0, 0.0
        at, suppressed, total = last
        if now - at < self.period_s and now >= at:
            self._causes[cause] = (at, suppressed + 1, total + 1)
            return None
        self._causes[cause] = (now, 0, total + 1)
        return suppressed, now - at

    def text(self, cause: Hashable, line: str) -> Optional[str]:
        """
        Return ``line`` (with the suppressed count appended) if it may be logged, else None.

        Parameters
        ----------
        cause : hashable
            What the line is about (lines of different causes are throttled apart).
        line : str
            The log line.

        """
        verdict = self.allow(cause)
        if verdict is None:
            return None
        suppressed, since = verdict
        if suppressed:
            return f'{line} ({suppressed} more suppressed in the last {since:.1f} s)'
        return line

    def count(self, cause: Hashable) -> int:
        """Return how often ``cause`` occurred (logged or suppressed)."""
        entry = self._causes.get(cause)
        return 0 if entry is None else entry[2]

    def pending(self) -> Dict[Hashable, int]:
        """Return the causes with lines suppressed since their last line, and how many."""
        return {cause: s for cause, (_, s, _) in self._causes.items() if s}
