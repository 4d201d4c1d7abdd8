"""
The controller node's input guard: which samples may step the law (ROS-free).

Plain Python (no ROS): :class:`InputGuard` decides, for one ``/joint_states`` sample of one
joint, what the node does with it, exactly as the controller node has always done
(:mod:`exo_control.controller_node` is a thin adapter around this class and the law):

1. no reference chunk received yet -> :class:`Wait` (``first=True`` the first time: the node
   logs once that it waits for ``/gait/reference``); the node keeps the sample and answers it
   when the first chunk arrives;
2. the sample lacks this joint's position or velocity -> :class:`Zero`;
3. the reference has no point at the stamp: if the stamp is within ``reference_grace_ns`` past
   the end of what the received chunks cover, the next chunk is on its way -> :class:`Wait`
   (``first=False``); further past (or before the first chunk) -> :class:`Zero`, "the reference
   has run out";
4. NaN/inf in q, qdot or the reference point -> :class:`Zero`;
5. the sample is more than ``max_state_age_ns`` older than ``now_ns`` (the node's time: the
   newest state stamp its process has received) -> :class:`Zero`;
6. otherwise :class:`Step` with the law's inputs; ``recovered_from`` is the reason of the last
   zero-torque command when the inputs were bad before (reset the law first, and log it).

A :class:`Zero` carries ``new=True`` when its kind of fault (missing input, reference run out,
NaN/inf, stale) differs from the last one's (the node logs a warning only then, and throttled).
The guard's only state is the current fault and whether the wait was announced;
:meth:`InputGuard.check` costs a few comparisons per sample.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Optional, Tuple, Union

__all__ = ['Step', 'Zero', 'Wait', 'Decision', 'InputGuard', 'Bounds', 'Refusal',
           'StateGate']


class Step(NamedTuple):
    """
    Step the law with these inputs (and reset it first when ``recovered_from`` is set).

    Attributes
    ----------
    q_d, qdot_d, qddot_d : float
        The reference point at the sample's stamp.
    q, qdot : float
        The measured state.
    recovered_from : str or None
        Reason of the previous zero-torque command if the inputs were bad until now: reset the
        law before this step; None in normal operation.

    """

    q_d: float
    qdot_d: float
    qddot_d: float
    q: float
    qdot: float
    recovered_from: Optional[str] = None


class Zero(NamedTuple):
    """
    Command zero torque for this sample.

    Attributes
    ----------
    reason : str
        Why (the text the node logs after ``commanding zero torque: ``).
    new : bool
        The reason differs from the previous zero command's (log it only then).

    """

    reason: str
    new: bool


class Wait(NamedTuple):
    """
    Publish nothing yet: keep the sample and answer it when the next reference chunk arrives.

    Attributes
    ----------
    first : bool
        True for the first wait for the very first reference chunk (log it once); False for a
        later such wait and for the grace wait for the next chunk.
    grace : bool
        True when the reference exists but ends just before the stamp (within the grace).

    """

    first: bool
    grace: bool


Decision = Union[Step, Zero, Wait]


class InputGuard:
    """
    The input checks of one joint's controller, in the node's order (module docstring).

    Parameters
    ----------
    max_state_age_ns : int
        A sample this much older than ``now_ns`` commands zero torque.
    reference_grace_ns : int
        A stamp this far past the received reference waits for the next chunk.

    """

    __slots__ = ('max_state_age_ns', 'reference_grace_ns', '_fault', '_fault_kind',
                 '_wait_announced')

    def __init__(self, max_state_age_ns: int, reference_grace_ns: int):
        self.max_state_age_ns = int(max_state_age_ns)
        self.reference_grace_ns = int(reference_grace_ns)
        self._fault: Optional[str] = None
        self._fault_kind: Optional[str] = None
        self._wait_announced = False

    @property
    def fault(self) -> Optional[str]:
        """Reason of the last zero-torque command while the inputs are still bad, else None."""
        return self._fault

    def check(self, stamp_ns: int, q: Optional[float], qdot: Optional[float],
              reference: Optional[Tuple[float, float, float]],
              covered_until_ns: Optional[int], now_ns: int) -> Decision:
        """
        Decide what to do with one sample.

        Parameters
        ----------
        stamp_ns : int
            The sample's stamp (``header.stamp``, ns).
        q, qdot : float or None
            This joint's position and velocity; None when the sample lacks them.
        reference : tuple or None
            ``(q_d, qdot_d, qddot_d)`` looked up at ``stamp_ns``, None if no chunk covers it.
        covered_until_ns : int or None
            First stamp the received chunks do not cover; None before the first chunk.
        now_ns : int
            The node's time (ns): the newest state stamp received.

        Returns
        -------
        Step, Zero or Wait

        """
        if covered_until_ns is None:
            first = not self._wait_announced
            self._wait_announced = True
            return Wait(first, False)
        if q is None or qdot is None:
            return self._zero('/joint_states lacks position or velocity for this joint',
                              'missing')
        if reference is None:
            if covered_until_ns <= stamp_ns < covered_until_ns + self.reference_grace_ns:
                return Wait(False, True)
            return self._zero(f'the reference has run out (no point at t={stamp_ns / 1e9:.3f} s)',
                              'ran_out')
        q_d, qdot_d, qddot_d = reference
        if not (math.isfinite(q) and math.isfinite(qdot) and math.isfinite(q_d)
                and math.isfinite(qdot_d) and math.isfinite(qddot_d)):
            return self._zero('NaN/inf in the inputs', 'non_finite')
        if now_ns - stamp_ns > self.max_state_age_ns:
            return self._zero(f'stale state ({(now_ns - stamp_ns) / 1e6:.1f} ms old)', 'stale')
        fault, self._fault, self._fault_kind = self._fault, None, None
        return Step(q_d, qdot_d, qddot_d, q, qdot, fault)

    def _zero(self, why: str, kind: str) -> Zero:
        # "new" compares the kind of fault, not its text (which carries a time or an age)
        new = self._fault_kind != kind
        self._fault, self._fault_kind = why, kind
        return Zero(why, new)


class Bounds(NamedTuple):
    """
    What a joint's measured state can physically be: q in ``[lower, upper]``, ``|qdot| <= speed``.

    Attributes
    ----------
    lower, upper : float
        Joint range (rad), the hard stops widened by a margin.
    speed : float
        Largest plausible speed (rad/s).

    """

    lower: float
    upper: float
    speed: float


class Refusal(NamedTuple):
    """
    Why a :class:`StateGate` refused a sample.

    Attributes
    ----------
    kind : str
        ``'stamp'`` (not the expected next stamp) or ``'value'`` (physically impossible).
    reason : str
        The text the node logs.
    cause : str
        What exactly was wrong (e.g. ``'backward'``, ``'left_knee_fe q'``): the node throttles
        its log lines per cause.

    """

    kind: str
    reason: str
    cause: str = ''


class StateGate:
    """
    Which ``/joint_states`` samples a controller process accepts at all (ROS-free).

    One gate per controller process, in front of every joint's :class:`InputGuard`. A refused
    sample is answered by no joint: it never resets a law, never changes an adaptive gain and
    never produces a second command for a step. :meth:`check` returns None to accept, else a
    :class:`Refusal` whose reason is one of:

    * not the expected next stamp: a stamp equal to the last accepted one (a duplicate), behind
      it (a backward jump), or, in lockstep (``max_skip_ns == step_ns``), anything but the next
      step; in realtime a step may be skipped (best effort), so any stamp up to ``max_skip_ns``
      ahead is accepted. A stream that really jumped further (the process was stopped, say) is
      accepted again after ``resync_samples`` consecutive samples that follow each other within
      ``max_skip_ns``; a single forged far-future sample is never followed, so never accepted;
    * a value that is physically impossible for one of ``bounds``' joints: not finite, q outside
      the range, or a speed beyond it; a sample missing one of them.

    Parameters
    ----------
    bounds : mapping
        Joint name -> :class:`Bounds`, for the joints of the process.
    step_ns : int
        The sample period (ns).
    max_skip_ns : int
        Largest accepted stamp increment: ``step_ns`` in lockstep, more in realtime.
    resync_samples : int
        Consecutive samples that re-establish a stream after a longer jump (realtime).

    """

    def __init__(self, bounds, *, step_ns: int, max_skip_ns: int, resync_samples: int = 3):
        if max_skip_ns < step_ns or step_ns <= 0:
            raise ValueError(f'max_skip_ns: expected >= step_ns > 0, got {max_skip_ns}, '
                             f'{step_ns}')
        self.bounds = dict(bounds)
        self.step_ns = int(step_ns)
        self.max_skip_ns = int(max_skip_ns)
        self.resync_samples = int(resync_samples)
        #: the last accepted stamp (None before the first sample)
        self.last_ns: Optional[int] = None
        #: refusals so far, per kind ('stamp', 'value')
        self.refused = {'stamp': 0, 'value': 0}
        self._chain: Optional[Tuple[int, int]] = None  # (last stamp, length) of a jump
        self._index: dict = {}

    @property
    def lockstep(self) -> bool:
        """Whether only the next step's stamp is accepted (``max_skip_ns == step_ns``)."""
        return self.max_skip_ns == self.step_ns

    def check(self, stamp_ns: int, names: Tuple[str, ...], position,
              velocity) -> Optional[Refusal]:
        """
        Accept (None) or refuse (a :class:`Refusal`) one sample; an accepted stamp is the last.

        Parameters
        ----------
        stamp_ns : int
            ``header.stamp`` (ns).
        names : tuple of str
            ``name``.
        position, velocity : sequence of float
            ``position`` and ``velocity``, in ``names`` order.

        """
        found = self._values(names, position, velocity)
        if found is not None:
            self.refused['value'] += 1
            return Refusal('value', found[1], found[0])
        found = self._stamp(stamp_ns)
        if found is not None:
            self.refused['stamp'] += 1
            return Refusal('stamp', found[1], found[0])
        self.last_ns = stamp_ns
        self._chain = None
        return None

    def _stamp(self, stamp: int) -> Optional[Tuple[str, str]]:
        last = self.last_ns
        if last is None:
            return None if stamp >= 0 else ('negative', f'negative stamp t={stamp / 1e9:.3f} s')
        if stamp == last:
            return 'duplicate', f'duplicate stamp t={stamp / 1e9:.3f} s'
        if stamp < last:
            return 'backward', f'stamp t={stamp / 1e9:.3f} s goes back from t={last / 1e9:.3f} s'
        if stamp - last <= self.max_skip_ns:
            return None
        if self.lockstep:
            return 'ahead', (f'stamp t={stamp / 1e9:.3f} s is not the next step '
                             f't={(last + self.step_ns) / 1e9:.3f} s')
        chain = self._chain
        if chain is not None and 0 < stamp - chain[0] <= self.max_skip_ns:
            chain = (stamp, chain[1] + 1)
        else:
            chain = (stamp, 1)
        self._chain = chain
        if chain[1] >= self.resync_samples:
            return None  # a real stream after a gap: check() accepts it
        return 'ahead', (f'stamp t={stamp / 1e9:.3f} s jumps {(stamp - last) / 1e9:.3f} s ahead '
                         f'of t={last / 1e9:.3f} s (more than {self.max_skip_ns / 1e9:g} s)')

    def _values(self, names, position, velocity) -> Optional[Tuple[str, str]]:
        index = self._index.get(names)
        if index is None:
            index = {}
            for joint in self.bounds:
                if joint not in names:
                    return f'{joint} missing', f'no joint {joint}'
                index[joint] = names.index(joint)
            self._index = {names: index}
        for joint, i in index.items():
            if i >= len(position) or i >= len(velocity):
                return f'{joint} missing', f'no position or velocity for {joint}'
            q, qdot = position[i], velocity[i]
            b = self.bounds[joint]
            if not (b.lower <= q <= b.upper):  # also NaN
                return (f'{joint} q {_finite(q)}',
                        f'{joint}: q = {q!r} rad is impossible (range {b.lower:.3f}..'
                        f'{b.upper:.3f} rad with margin)')
            if not (-b.speed <= qdot <= b.speed):
                return (f'{joint} qdot {_finite(qdot)}',
                        f'{joint}: qdot = {qdot!r} rad/s is beyond the plausible {b.speed:g} '
                        'rad/s')
        return None


def _finite(value: float) -> str:
    return 'finite' if math.isfinite(value) else 'non-finite'
