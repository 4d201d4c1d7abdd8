"""
The simulator's messages, built in one place.

Both the ROS simulator node and the in-process experiment build ``/joint_states`` and
``/clock`` with these functions, so a bag of either holds the same bytes for the same state.
Stamps are integer nanoseconds of sim time.
"""

from __future__ import annotations

from typing import Sequence

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from exo_graph.stamps import stamp_ns_of, time_msg

__all__ = ['JOINT_STATES_FRAME', 'clock_msg', 'joint_state_msg', 'stamp_ns_of', 'time_msg']

#: Frame of /joint_states (the fixed pelvis).
JOINT_STATES_FRAME = 'pelvis'


def clock_msg(stamp_ns: int) -> Clock:
    """Build the ``/clock`` message of a step."""
    return Clock(clock=time_msg(stamp_ns))


def joint_state_msg(stamp_ns: int, names: Sequence[str], position: Sequence[float],
                    velocity: Sequence[float], effort: Sequence[float]) -> JointState:
    """
    Build the ``/joint_states`` message.

    All joints, anatomical angles, effort = applied torque.
    """
    msg = JointState()
    msg.header.stamp = time_msg(stamp_ns)
    msg.header.frame_id = JOINT_STATES_FRAME
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg
