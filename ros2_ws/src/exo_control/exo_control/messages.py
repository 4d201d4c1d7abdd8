"""
The controller layer's messages, built in one place (nodes and the experiment alike).

* ``/<joint>/effort_command``: ``sensor_msgs/msg/JointState`` with one name and one effort;
  ``header.stamp`` is the stamp of the state the command answers.
* ``/<joint>/controller_state``: ``exo_msgs/msg/ControllerState``: ``header.stamp`` is the
  stamp of the state the step answered, ``joint`` the joint, then the step record's 11 fields
  in :data:`exo_control.laws.FIELDS` order (names lower-cased: ``e_hat``, ``f_hat``).
  Before exo_msgs it was a ``std_msgs/msg/Float64MultiArray`` of the 11 values with the
  comma-separated field names in ``layout.dim[0].label``
  (:func:`float64_multi_array_state_msg`; old bags still have it).
"""

from __future__ import annotations

from typing import Iterable

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from exo_control.laws import FIELDS
from exo_graph.contract import controller_state_topic, effort_command_topic
from exo_graph.stamps import time_msg
from exo_msgs.msg import ControllerState

#: ``layout.dim[0].label`` of every controller_state message of the old contract
#: (std_msgs/msg/Float64MultiArray, bags written before exo_msgs).
CONTROLLER_STATE_LABEL = ','.join(FIELDS)
#: The ControllerState field of each step-record field (FIELDS order).
CONTROLLER_STATE_FIELDS = tuple(f.lower() for f in FIELDS)

__all__ = ['CONTROLLER_STATE_FIELDS', 'CONTROLLER_STATE_LABEL', 'controller_state_msg',
           'controller_state_topic', 'effort_command_msg', 'effort_command_topic',
           'float64_multi_array_state_msg']


def effort_command_msg(stamp_ns: int, joint: str, effort: float) -> JointState:
    """Build the effort command of one joint answering the state stamped ``stamp_ns``."""
    msg = JointState()
    msg.header.stamp = time_msg(stamp_ns)
    msg.name = [joint]
    msg.effort = [float(effort)]
    return msg


def controller_state_msg(stamp_ns: int, joint: str, record: Iterable[float]) -> ControllerState:
    """Build the controller_state message of one joint's step record of the state ``stamp_ns``."""
    msg = ControllerState()
    msg.header.stamp = time_msg(stamp_ns)
    msg.joint = joint
    for field, value in zip(CONTROLLER_STATE_FIELDS, record, strict=True):
        setattr(msg, field, float(value))
    return msg


def float64_multi_array_state_msg(record: Iterable[float]) -> Float64MultiArray:
    """Build the controller_state of the old contract (Float64MultiArray) of one step record."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=CONTROLLER_STATE_LABEL, size=len(FIELDS),
                                          stride=len(FIELDS))]
    msg.layout.data_offset = 0
    msg.data = [float(v) for v in record]
    return msg
