"""
ROS domains for test graphs: each one claimed for this session with a lock file.

Another test session on this machine (a second checkout's suite, a benchmark's) must not share a
domain with this one: its graphs would join ours. Each domain a session uses is claimed with an
exclusive ``flock`` on ``<lock_dir>/<domain>.lock``, released when the session no longer needs it
(only its ``hold`` most recent stay claimed) or exits (the kernel drops the locks).

Example
-------
>>> import tempfile
>>> allocator = DomainAllocator(base=120, span=100, lock_dir=tempfile.mkdtemp())
>>> 120 <= allocator.next_domain() <= 219
True
"""

import collections
import fcntl
import itertools
import os
from typing import Tuple


class DomainAllocator:
    """
    Hands out ROS domains ``base .. base + span - 1`` that no other session holds.

    Within a session the domains go round (the graphs of a test are gone before the next
    test's); a domain another session holds is skipped.

    Parameters
    ----------
    base, span : int, keyword-only
        The range of domains, ``base`` first.
    lock_dir : str, keyword-only
        Where the lock files are (made when needed).
    hold : int, keyword-only
        How many of this session's most recent domains stay claimed.
    start : int, keyword-only
        Offset into the range of the first domain tried (sessions start apart).

    """

    def __init__(self, *, base: int, span: int, lock_dir: str, hold: int = 16, start: int = 0):
        if not 0 <= base <= base + span - 1 <= 232 or span < 1:
            raise ValueError(f'domains {base}..{base + span - 1}: expected within 0..232')
        if hold < 1:
            raise ValueError(f'hold {hold}: expected >= 1')
        self.base, self.span, self.lock_dir, self.hold = base, span, lock_dir, hold
        self._next = itertools.count(start % span)
        self._locks: 'collections.OrderedDict[int, int]' = collections.OrderedDict()

    @property
    def held(self) -> Tuple[int, ...]:
        """The domains this session holds now, oldest first."""
        return tuple(self._locks)

    def claim(self, domain: int) -> bool:
        """Claim ``domain`` for this session; False if another session holds it."""
        if domain in self._locks:
            self._locks.move_to_end(domain)
            return True
        os.makedirs(self.lock_dir, exist_ok=True)
        fd = os.open(os.path.join(self.lock_dir, f'{domain}.lock'), os.O_RDWR | os.O_CREAT,
                     0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        self._locks[domain] = fd
        while len(self._locks) > self.hold:
            _, old = self._locks.popitem(last=False)
            os.close(old)  # releases its lock
        return True

    def next_domain(self) -> int:
        """Return a domain claimed for this session (RuntimeError when every one is held)."""
        return self.next_block(1)

    def next_block(self, n: int) -> int:
        """
        Return the first of ``n`` consecutive domains, all claimed for this session.

        For a tool that puts its own graphs on the domains after ``ROS_DOMAIN_ID`` (the study:
        ``ROS_DOMAIN_ID + 1``, ``+ 2``, ...). A block with a domain another session holds is
        skipped.
        """
        if not 1 <= n <= min(self.hold, self.span):
            raise ValueError(f'a block of {n} domains: expected 1..{min(self.hold, self.span)}')
        for _ in range(self.span):
            first = self.base + next(self._next) % (self.span - n + 1)
            if all(self.claim(d) for d in range(first, first + n)):
                return first
        what = 'ROS_DOMAIN_ID' if n == 1 else f'{n} consecutive ROS_DOMAIN_IDs'
        raise RuntimeError(f'no {what} free in {self.base}..{self.base + self.span - 1}: '
                           f'held by other test sessions on this machine (locks in '
                           f'{self.lock_dir})')
