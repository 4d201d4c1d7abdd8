"""
The graph's public contract as plain names: topics, message types, step, nodes, modes.

No rclpy import: scripts, reports and bag tools use these names without ROS set up. The QoS
profiles of these topics are in :mod:`exo_graph.qos`.
"""

from __future__ import annotations

CLOCK_TOPIC = '/clock'
JOINT_STATES_TOPIC = '/joint_states'
REFERENCE_TOPIC = '/gait/reference'
INTENTION_TOPIC = '/gait/intention'
MODE_TOPIC = '/gait/mode'
SIM_STATUS_TOPIC = '/sim/status'
#: The plant's true state (published when the controllers read something else: a device).
TRUE_JOINT_STATES_TOPIC = '/sim/true_joint_states'
#: The wearer's torque on each joint (published when the scenario has a wearer).
WEARER_TORQUE_TOPIC = '/wearer/torque'

CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
JOINT_STATES_TYPE = 'sensor_msgs/msg/JointState'
EFFORT_COMMAND_TYPE = 'sensor_msgs/msg/JointState'
CONTROLLER_STATE_TYPE = 'exo_msgs/msg/ControllerState'
#: The controller_state type of bags written before exo_msgs (still read by report and replay).
LEGACY_CONTROLLER_STATE_TYPE = 'std_msgs/msg/Float64MultiArray'
REFERENCE_TYPE = 'trajectory_msgs/msg/JointTrajectory'
INTENTION_TYPE = 'std_msgs/msg/String'
MODE_TYPE = 'exo_msgs/msg/GaitMode'
#: The /gait/mode type of bags written before exo_msgs (the mode name only).
LEGACY_MODE_TYPE = 'std_msgs/msg/String'
SIM_STATUS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
TRUE_JOINT_STATES_TYPE = 'sensor_msgs/msg/JointState'
WEARER_TORQUE_TYPE = 'sensor_msgs/msg/JointState'
#: A controller's gain changes (live ``gain_<key>`` sets), as ``/parameter_events`` has them.
GAIN_CHANGES_TYPE = 'rcl_interfaces/msg/ParameterEvent'

#: One simulation step (sample time T = 1 ms), in nanoseconds of sim time.
STEP_NS = 1_000_000

#: Accepted values on /gait/intention.
INTENTIONS = ('fast', 'slow')
#: Values on /gait/mode, in the order a switch goes through them.
MODES = ('slow', 'transition', 'fast')
#: The simulator's stepping modes (``mode`` of the simulator and of the controller layer).
STEPPING_MODES = ('lockstep', 'realtime')

#: Node names.
SIM_NODE = 'sim_node'
GAIT_NODE = 'gait_node'
RECORDER_NODE = 'recorder'
#: A joint's controller node is this prefix + the joint name (``mfanftsmc_left_knee_fe``).
CONTROLLER_NODE_PREFIX = 'mfanftsmc_'


def effort_command_topic(joint: str) -> str:
    """``/<joint>/effort_command``."""
    return f'/{joint}/effort_command'


def controller_state_topic(joint: str) -> str:
    """``/<joint>/controller_state``."""
    return f'/{joint}/controller_state'


def gain_changes_topic(joint: str) -> str:
    """
    ``/<joint>/gain_changes``: each live gain change of the joint's controller, once applied.

    A ``rcl_interfaces/msg/ParameterEvent`` whose ``stamp`` is the stamp of the first state the
    new gains answered (the step it took effect), ``node`` the controller node and
    ``changed_parameters`` the ``gain_<key>`` parameters with their new (double) values.
    """
    return f'/{joint}/gain_changes'


def controller_node_name(joint: str) -> str:
    """Return the node name of ``joint``'s controller."""
    return CONTROLLER_NODE_PREFIX + joint
