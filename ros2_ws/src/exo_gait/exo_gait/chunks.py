"""
Look-ahead chunks of the gait reference, and the buffer that answers "what is q_d at step k".

Plain Python (no ROS). A chunk holds the reference at ``n`` consecutive steps starting at an
integer nanosecond stamp; the gait node publishes them ahead of sim time on /gait/reference,
the controllers and the simulator keep them in a :class:`ReferenceBuffer` and look up the
exact stamp of a state (so every controller uses the reference the gait computed for that
instant, bit for bit, whether in the graph or in the in-process experiment).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Deque, Optional, Sequence, Tuple


@dataclass(frozen=True)
class Chunk:
    """
    The reference at ``len(positions)`` steps from ``start_ns`` every ``step_ns``.

    ``positions[i]``, ``velocities[i]`` and ``accelerations[i]`` are tuples over the chunk's
    joints (``joint_names``).
    """

    start_ns: int
    step_ns: int
    joint_names: Tuple[str, ...]
    positions: Tuple[Tuple[float, ...], ...]
    velocities: Tuple[Tuple[float, ...], ...]
    accelerations: Tuple[Tuple[float, ...], ...]

    def __post_init__(self):
        n = len(self.positions)
        if n == 0:
            raise ValueError('chunk: no points')
        if self.step_ns <= 0:
            raise ValueError(f'chunk: step must be positive, got {self.step_ns} ns')
        if len(self.velocities) != n or len(self.accelerations) != n:
            raise ValueError('chunk: positions, velocities and accelerations differ in length')
        width = len(self.joint_names)
        for row in (*self.positions, *self.velocities, *self.accelerations):
            if len(row) != width:
                raise ValueError(f'chunk: a point has {len(row)} values for {width} joints')

    @property
    def end_ns(self) -> int:
        """First stamp after the chunk."""
        return self.start_ns + len(self.positions) * self.step_ns


class ReferenceBuffer:
    """
    The chunks received so far that still cover the future.

    Parameters
    ----------
    keep : int
        How many chunks to keep (older ones are dropped first).

    """

    def __init__(self, keep: int = 64):
        self._chunks: Deque[Chunk] = deque(maxlen=keep)
        self.received = 0
        self._hit = None  # (start_ns, end_ns, step_ns, chunk) of the last lookup

    def add(self, chunk: Chunk) -> None:
        """Add a chunk (a chunk starting where an older one did replaces it from there on)."""
        while self._chunks and self._chunks[-1].start_ns >= chunk.start_ns:
            self._chunks.pop()
        self._chunks.append(chunk)
        self.received += 1
        self._hit = None

    @property
    def empty(self) -> bool:
        return not self._chunks

    @property
    def covered_until_ns(self) -> Optional[int]:
        """First stamp not covered (None before any chunk), assuming contiguous chunks."""
        return self._chunks[-1].end_ns if self._chunks else None

    def covers(self, stamp_ns: int) -> bool:
        """Whether :meth:`lookup` of ``stamp_ns`` will succeed."""
        return self._find(stamp_ns) is not None

    def _find(self, stamp_ns: int):
        hit = self._hit  # consecutive lookups fall into the same chunk: no search
        if hit is not None and hit[0] <= stamp_ns < hit[1]:
            offset = stamp_ns - hit[0]
            if offset % hit[2]:
                return None
            return hit[3], offset // hit[2]
        for chunk in reversed(self._chunks):
            if chunk.start_ns <= stamp_ns < chunk.end_ns:
                offset = stamp_ns - chunk.start_ns
                self._hit = (chunk.start_ns, chunk.end_ns, chunk.step_ns, chunk)
                if offset % chunk.step_ns:
                    return None
                return chunk, offset // chunk.step_ns
            if chunk.end_ns <= stamp_ns:
                return None
        return None

    def lookup(self, stamp_ns: int, column: int) -> Optional[Tuple[float, float, float]]:
        """
        Return ``(q_d, qdot_d, qddot_d)`` of joint column ``column`` at ``stamp_ns``.

        None if not covered.
        """
        found = self._find(stamp_ns)
        if found is None:
            return None
        chunk, i = found
        return (chunk.positions[i][column], chunk.velocities[i][column],
                chunk.accelerations[i][column])

    def drop_before(self, stamp_ns: int) -> None:
        """Forget chunks that end at or before ``stamp_ns``."""
        while self._chunks and self._chunks[0].end_ns <= stamp_ns:
            self._chunks.popleft()
        self._hit = None


def chunk_from_reference(reference, start_ns: int, step_ns: int, count: int,
                         joint_names: Sequence[str]) -> Chunk:
    """Evaluate a :class:`exo_gait.gait.GaitReference` at ``count`` steps from ``start_ns``."""
    from exo_gait.gait import stamp_to_time
    pos, vel, acc = [], [], []
    for i in range(count):
        ref = reference.evaluate(stamp_to_time(start_ns + i * step_ns))
        pos.append(tuple(ref.position))
        vel.append(tuple(ref.velocity))
        acc.append(tuple(ref.acceleration))
    return Chunk(start_ns, step_ns, tuple(joint_names), tuple(pos), tuple(vel), tuple(acc))
