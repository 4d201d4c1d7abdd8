"""
The controller layer's messages, built in one place (nodes and the experiment alike).

* ``/<joint>/effort_command``: ``sensor_msgs/msg/JointState`` with one name and one effort;
  ``header.stamp`` is the stamp of the state the command answers.
* ``/<joint>/controller_state``: ``std_msgs/msg/Float64MultiArray`` holding the step record's
  11 fields in :data:`exo_control.laws.FIELDS` order; ``layout.dim[0].label`` is the
  comma-separated field names.
"""

from __future__ import annotations

from typing import Iterable

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from exo_control.laws import FIELDS
from exo_graph.contract import controller_state_topic, effort_command_topic
from exo_graph.stamps import time_msg

#: ``layout.dim[0].label`` of every controller_state message.
CONTROLLER_STATE_LABEL = ','.join(FIELDS)

__all__ = ['CONTROLLER_STATE_LABEL', 'controller_state_msg', 'controller_state_topic',
           'effort_command_msg', 'effort_command_topic']


def effort_command_msg(stamp_ns: int, joint: str, effort: float) -> JointState:
    """Build the effort command of one joint answering the state stamped ``stamp_ns``."""
    msg = JointState()
    msg.header.stamp = time_msg(stamp_ns)
    msg.name = [joint]
    msg.effort = [float(effort)]
    return msg


def controller_state_msg(record: Iterable[float]) -> Float64MultiArray:
    """Build the controller_state message of one step record."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=CONTROLLER_STATE_LABEL, size=len(FIELDS),
                                          stride=len(FIELDS))]
    msg.layout.data_offset = 0
    msg.data = [float(v) for v in record]
    return msg
