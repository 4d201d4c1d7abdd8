"""The named QoS profiles of :mod:`exo_graph.qos`: lockstep and realtime."""

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from exo_graph import qos


def test_realtime_profiles_are_best_effort_keep_last_one():
    for profile in (qos.JOINT_STATES_REALTIME_QOS, qos.EFFORT_COMMAND_REALTIME_QOS):
        assert profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert profile.history == HistoryPolicy.KEEP_LAST and profile.depth == 1
        assert profile.durability == DurabilityPolicy.VOLATILE


def test_realtime_writers_keep_a_deeper_history_of_the_same_best_effort_kind():
    """Compatible with the keep-last-1 readers (depth does not enter matching); deep enough
    that a late reader's sample is still valid in the writer's shared-memory segment."""
    for profile in (qos.JOINT_STATES_REALTIME_WRITER_QOS, qos.EFFORT_COMMAND_REALTIME_WRITER_QOS):
        assert profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert profile.history == HistoryPolicy.KEEP_LAST
        assert profile.depth == qos.REALTIME_WRITER_DEPTH > 1
        assert profile.durability == DurabilityPolicy.VOLATILE
    assert qos.joint_states_writer_qos('realtime') is qos.JOINT_STATES_REALTIME_WRITER_QOS
    assert qos.effort_command_writer_qos('realtime') is qos.EFFORT_COMMAND_REALTIME_WRITER_QOS
    # lockstep: one profile for writer and readers, as before
    assert qos.joint_states_writer_qos('lockstep') is qos.JOINT_STATES_QOS
    assert qos.effort_command_writer_qos('lockstep') is qos.EFFORT_COMMAND_QOS
    with pytest.raises(ValueError, match="parameter mode: 'x' is not one of"):
        qos.effort_command_writer_qos('x')


def test_realtime_controller_state_is_best_effort_so_no_reader_makes_the_controllers_resend():
    profile = qos.controller_state_qos('realtime')
    assert profile is qos.CONTROLLER_STATE_REALTIME_QOS
    assert profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert profile.depth == qos.REALTIME_WRITER_DEPTH
    assert qos.controller_state_qos('lockstep') is qos.CONTROLLER_STATE_QOS
    assert qos.CONTROLLER_STATE_QOS.reliability == ReliabilityPolicy.RELIABLE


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
