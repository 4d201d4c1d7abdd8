"""
How well a realtime run tracks its reference, measured by the simulator (plain Python, no ROS).

The realtime verdict must say whether the loop did what lockstep does, and counters of fresh
commands cannot say that: a command may be fresh by the 20 ms ``command_timeout`` and still
several steps old, and a loop with a few steps of extra delay can oscillate at the torque limit
with every command "fresh". So the simulator also measures the tracking itself, from what it
already has: the plant's true state of every step and the ``/gait/reference`` chunks.

:class:`TrackingMonitor`
    The stepping thread hands it each step's true joint angles (:meth:`~TrackingMonitor.record`,
    a deque append); another thread (the simulator's executor, about once a second) matches them
    with the reference samples of the same stamps (:meth:`~TrackingMonitor.update`) and keeps,
    per actuated joint, the largest ``|q_d - q|`` and, per foot, the largest ankle position
    error ``FK(q) - FK(q_d)`` (D-H x, y and z of the leg's five actuated joints, the same
    closed-form FK as :func:`exo_control.metrics.ankle_errors`, so the figure is the gain
    tuner's ``max_ankle_error_m``). A joint whose error passes ``divergence_rad`` is reported
    once (:class:`Divergence`) while it happens.
:func:`lockstep_figure`
    The lockstep max ankle error that a tuned gains file's header states, with the run it holds
    for (duration and switch time), as the gain tuner (``exo_control.tune``) writes it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
from pathlib import Path
import re
import threading
from typing import Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from exo_description import kinematics
from exo_description.model import ACTUATED_JOINTS, ACTUATED_LEG_JOINTS, ALL_JOINTS, SIDES
from exo_graph.contract import STEP_NS

__all__ = ['Divergence', 'LockstepFigure', 'lockstep_figure', 'TrackingFigures',
           'TrackingMonitor']

#: Reference samples kept at most (steps): far more than the gait node's look-ahead (< 100 ms).
MAX_REFERENCE_ROWS = 10_000
#: Recorded states waiting for :meth:`TrackingMonitor.update` at most (10 s at 1 kHz).
MAX_PENDING = 10_000


@dataclass(frozen=True)
class Divergence:
    """A joint's tracking error passed the divergence threshold at sim time ``time_s``."""

    joint: str
    error_rad: float
    time_s: float
    threshold_rad: float
    ankle_error_m: float

    def text(self) -> str:
        """Return the warning line the simulator logs."""
        return (f'realtime tracking diverges: {self.joint} is {self.error_rad:.3f} rad off its '
                f'reference at t = {self.time_s:.3f} s (threshold {self.threshold_rad:g} rad); '
                f'max ankle error so far {1000 * self.ankle_error_m:.1f} mm')


@dataclass(frozen=True)
class TrackingFigures:
    """
    The tracking of a run so far.

    ``samples``: steps matched with a reference sample; ``max_ankle_error_m``: the largest
    ankle position error over both feet and the D-H x, y and z axes; ``worst_joint`` and
    ``worst_joint_error_rad``: the joint with the largest ``|q_d - q|`` and that error;
    ``joint_errors_rad``: every joint's largest error.
    """

    samples: int
    max_ankle_error_m: float
    worst_joint: str
    worst_joint_error_rad: float
    joint_errors_rad: Mapping[str, float]


class TrackingMonitor:
    """
    Per-step tracking of a run: the largest ``|q_d - q|`` per joint and the ankle error.

    Parameters
    ----------
    dh : exo_description.model.DHModel
        The legs' geometry (for the ankle positions).
    divergence_rad : float
        A joint error above this (rad) is a divergence, reported once per joint (> 0;
        ``math.inf``: never).
    joints : sequence of str
        The actuated joints the reference names (default :data:`ACTUATED_JOINTS`).
    state_joints : sequence of str
        The joints of a recorded state's angles, in order (default :data:`ALL_JOINTS`: the
        plant's :class:`exo_sim.plant.PlantState`).
    step_ns : int
        Sim ns per step.

    Notes
    -----
    :meth:`record` may be called from one thread (the stepping thread) while the others are
    called from any other: the states pass through a deque (atomic appends and pops), and
    :meth:`add_chunk`, :meth:`update` and :meth:`figures` take a lock of their own.

    """

    def __init__(self, *, dh, divergence_rad: float,
                 joints: Sequence[str] = ACTUATED_JOINTS,
                 state_joints: Sequence[str] = ALL_JOINTS, step_ns: int = STEP_NS) -> None:
        if not (divergence_rad > 0):
            raise ValueError(f'divergence_rad: must be > 0, got {divergence_rad!r}')
        if step_ns <= 0:
            raise ValueError(f'step_ns: must be > 0, got {step_ns!r}')
        self.joints = tuple(joints)
        missing = [j for j in self.joints if j not in state_joints]
        if missing:
            raise ValueError(f'joints: not in state_joints: {missing}')
        self.divergence_rad = float(divergence_rad)
        self.step_ns = int(step_ns)
        self._columns = [list(state_joints).index(j) for j in self.joints]
        self._legs = {}
        for side in SIDES:
            names = [f'{side}_{j}' for j in ACTUATED_LEG_JOINTS]
            if all(n in self.joints for n in names):
                self._legs[side] = (dh[side], [self.joints.index(n) for n in names])
        self._pending: deque = deque(maxlen=MAX_PENDING)
        #: step index -> reference positions (in ``joints`` order)
        self._rows: Dict[int, Tuple[float, ...]] = {}
        self._max_error = np.zeros(len(self.joints))
        self._max_ankle = 0.0
        self.samples = 0
        #: states that found no reference sample (before the first chunk, or a gap)
        self.unmatched = 0
        self._diverged: set = set()
        self._lock = threading.Lock()

    # -- the stepping thread ---------------------------------------------------------------
    def record(self, stamp_ns: int, q: Sequence[float]) -> None:
        """Hand over the true joint angles ``q`` (``state_joints`` order) of step ``stamp_ns``."""
        self._pending.append((stamp_ns, q))

    # -- the other thread ------------------------------------------------------------------
    def add_chunk(self, chunk) -> None:
        """
        Take a reference chunk (an :class:`exo_gait.chunks.Chunk`).

        Its rows are reordered to ``joints``; a chunk that does not name every joint is ignored
        (the simulator refuses such chunks before this).
        """
        names = list(chunk.joint_names)
        try:
            order = [names.index(j) for j in self.joints]
        except ValueError:
            return
        if chunk.step_ns % self.step_ns:
            return
        stride = chunk.step_ns // self.step_ns
        first = chunk.start_ns // self.step_ns
        with self._lock:
            rows = self._rows
            for i, row in enumerate(chunk.positions):
                rows[first + i * stride] = tuple(row[c] for c in order)
            if len(rows) > MAX_REFERENCE_ROWS:  # never consumed (no states): keep the newest
                for k in sorted(rows)[:len(rows) - MAX_REFERENCE_ROWS]:
                    del rows[k]

    def update(self) -> List[Divergence]:
        """
        Match the states recorded since the last call with the reference; new divergences.

        A state whose reference sample has not arrived yet waits for the next call (the gait
        node publishes ahead of time, so this happens only at the very start); one older than
        every reference sample known is counted in :attr:`unmatched`.
        """
        with self._lock:
            return self._update()

    def _update(self) -> List[Divergence]:
        taken, waiting = [], []
        newest = max(self._rows) if self._rows else None
        while True:
            try:
                stamp, q = self._pending.popleft()
            except IndexError:
                break
            k = stamp // self.step_ns
            row = self._rows.pop(k, None)
            if row is not None:
                taken.append((k, q, row))
            elif newest is not None and k <= newest:
                self.unmatched += 1
            else:
                waiting.append((stamp, q))
        self._pending.extendleft(reversed(waiting))
        if taken:
            for k in [k for k in self._rows if k < taken[-1][0]]:
                del self._rows[k]  # older than every state to come
        if not taken:
            return []
        q = np.array([t[1] for t in taken], dtype=float)[:, self._columns]
        q_d = np.array([t[2] for t in taken], dtype=float)
        err = np.abs(q_d - q)
        self._max_error = np.maximum(self._max_error, err.max(axis=0))
        for leg, cols in self._legs.values():
            ankle = kinematics.ankle_positions(leg, q[:, cols]) - \
                kinematics.ankle_positions(leg, q_d[:, cols])
            self._max_ankle = max(self._max_ankle, float(np.max(np.abs(ankle))))
        self.samples += len(taken)
        out = []
        over = np.argwhere(err > self.divergence_rad)
        for row, col in over:
            joint = self.joints[col]
            if joint in self._diverged:
                continue
            self._diverged.add(joint)
            out.append(Divergence(joint=joint, error_rad=float(err[row, col]),
                                  time_s=taken[row][0] * self.step_ns / 1e9,
                                  threshold_rad=self.divergence_rad,
                                  ankle_error_m=self._max_ankle))
        return out

    def figures(self) -> TrackingFigures:
        """Return the tracking so far (of the states :meth:`update` has matched)."""
        with self._lock:
            errors = {j: float(e) for j, e in zip(self.joints, self._max_error)}
            samples, ankle = self.samples, self._max_ankle
        worst = max(self.joints, key=lambda j: errors[j])
        return TrackingFigures(samples=samples, max_ankle_error_m=ankle,
                               worst_joint=worst, worst_joint_error_rad=errors[worst],
                               joint_errors_rad=errors)


# ---------------------------------------------------------------------------- the baseline
@dataclass(frozen=True)
class LockstepFigure:
    """A gains file's lockstep max ankle error, and the run it holds for."""

    max_ankle_error_m: float
    duration_s: float
    switch_at_s: float
    source: str

    def holds_for(self, duration_s: float, switch_at_s: float) -> bool:
        """Whether a run of ``duration_s`` with the switch at ``switch_at_s`` is that run."""
        return math.isclose(duration_s, self.duration_s, abs_tol=1e-9) and \
            math.isclose(switch_at_s, self.switch_at_s, abs_tol=1e-9)


_BEST = re.compile(r'best trial \d+: objective [^(]*\((?:the worst over[^:]*: )?'
                   r'max ankle error ([\d.]+) mm')
_NOMINAL = re.compile(r'^#\s+0 step\(s\): objective \S+ \(max ankle error ([\d.]+) mm')
_RUN = re.compile(r'(\d+(?:\.\d+)?) s run with the switch at (\d+(?:\.\d+)?) s')


def lockstep_figure(path: Union[str, Path]) -> Optional[LockstepFigure]:
    """
    Read the lockstep max ankle error from a tuned gains file's header.

    The gain tuner writes ``best trial N: objective X (max ankle error Y mm, ...)`` and
    ``...; D s run with the switch at T s.``; a delay-robust tune also lists each delay's best
    trial, and then the figure is the one at 0 steps (the lockstep loop's).

    Parameters
    ----------
    path : str or pathlib.Path
        The gains file.

    Returns
    -------
    LockstepFigure or None
        None for a file without such a header (hand-written gains, Table 3) or that cannot be
        read.

    """
    try:
        text = Path(path).read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError):
        return None
    header = [line for line in text.splitlines() if line.startswith('#')]
    nominal = best = run = None
    for line in header:
        nominal = nominal or _NOMINAL.search(line)
        best = best or _BEST.search(line)
        run = run or _RUN.search(line)
    found = nominal or best
    if found is None or run is None:
        return None
    return LockstepFigure(max_ankle_error_m=float(found.group(1)) / 1000.0,
                          duration_s=float(run.group(1)), switch_at_s=float(run.group(2)),
                          source=str(path))
