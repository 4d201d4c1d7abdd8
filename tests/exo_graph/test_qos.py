"""The named QoS profiles of :mod:`exo_graph.qos`: lockstep and realtime."""

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from exo_graph import qos


def test_realtime_profiles_are_best_effort_keep_last_one():
    for profile in (qos.JOINT_STATES_REALTIME_QOS, qos.EFFORT_COMMAND_REALTIME_QOS):
        assert profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert profile.history == HistoryPolicy.KEEP_LAST and profile.depth == 1
        assert profile.durability == DurabilityPolicy.VOLATILE


def test_lockstep_profiles_are_unchanged():
    for profile in (qos.JOINT_STATES_QOS, qos.EFFORT_COMMAND_QOS):
        assert profile.reliability == ReliabilityPolicy.RELIABLE
        assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert profile.depth == qos.STEP_HISTORY == 1000


def test_profiles_by_mode():
    assert qos.joint_states_qos('lockstep') is qos.JOINT_STATES_QOS
    assert qos.joint_states_qos('realtime') is qos.JOINT_STATES_REALTIME_QOS
    assert qos.effort_command_qos('lockstep') is qos.EFFORT_COMMAND_QOS
    assert qos.effort_command_qos('realtime') is qos.EFFORT_COMMAND_REALTIME_QOS
    with pytest.raises(ValueError, match="parameter mode: 'fast' is not one of lockstep, "
                                         'realtime'):
        qos.joint_states_qos('fast')


def test_gain_changes_are_reliable_latched_and_deep():
    """A recorder that subscribes late still gets every live gain change (replay needs each)."""
    from exo_graph import contract
    profile = qos.GAIN_CHANGES_QOS
    assert profile.reliability == ReliabilityPolicy.RELIABLE
    assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert profile.history == HistoryPolicy.KEEP_LAST and profile.depth == qos.STEP_HISTORY
    topic = contract.gain_changes_topic('left_knee_fe')
    assert topic == '/left_knee_fe/gain_changes'
    assert qos.GRAPH_TOPICS[topic] == ('rcl_interfaces/msg/ParameterEvent', profile)
