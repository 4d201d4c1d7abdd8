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
5. the sample is older than ``max_state_age_ns`` on the node's clock -> :class:`Zero`;
6. otherwise :class:`Step` with the law's inputs; ``recovered_from`` is the reason of the last
   zero-torque command when the inputs were bad before (reset the law first, and log it).

A :class:`Zero` carries ``new=True`` when its reason differs from the last one (the node logs a
warning only then). The guard's only state is the current fault and whether the wait was
announced; :meth:`InputGuard.check` costs a few comparisons per sample.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Optional, Tuple, Union

__all__ = ['Step', 'Zero', 'Wait', 'Decision', 'InputGuard']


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
        A sample older than this on the node's clock commands zero torque.
    reference_grace_ns : int
        A stamp this far past the received reference waits for the next chunk.

    """

    __slots__ = ('max_state_age_ns', 'reference_grace_ns', '_fault', '_wait_announced')

    def __init__(self, max_state_age_ns: int, reference_grace_ns: int):
        self.max_state_age_ns = int(max_state_age_ns)
        self.reference_grace_ns = int(reference_grace_ns)
        self._fault: Optional[str] = None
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
            The node clock's time (ns).

        Returns
        -------
        Step, Zero or Wait

        """
        if covered_until_ns is None:
            first = not self._wait_announced
            self._wait_announced = True
            return Wait(first, False)
        if q is None or qdot is None:
            return self._zero('/joint_states lacks position or velocity for this joint')
        if reference is None:
            if covered_until_ns <= stamp_ns < covered_until_ns + self.reference_grace_ns:
                return Wait(False, True)
            return self._zero(f'the reference has run out (no point at t={stamp_ns / 1e9:.3f} s)')
        q_d, qdot_d, qddot_d = reference
        if not (math.isfinite(q) and math.isfinite(qdot) and math.isfinite(q_d)
                and math.isfinite(qdot_d) and math.isfinite(qddot_d)):
            return self._zero('NaN/inf in the inputs')
        if now_ns - stamp_ns > self.max_state_age_ns:
            return self._zero(f'stale state ({(now_ns - stamp_ns) / 1e6:.1f} ms old)')
        fault, self._fault = self._fault, None
        return Step(q_d, qdot_d, qddot_d, q, qdot, fault)

    def _zero(self, why: str) -> Zero:
        new = self._fault != why
        self._fault = why
        return Zero(why, new)
