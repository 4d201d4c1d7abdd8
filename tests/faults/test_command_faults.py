"""Fault injection: rogue effort commands (launch_testing style, on the running graph).

An intruder on the same machine and ROS domain publishes on a joint's command topic. The
simulator takes a command only from its own joint's topic and for that joint's name, refuses
future-stamped, non-finite and over-limit commands, and, since it cannot tell an intruder's
message from the owner's (no publisher GID in rclpy 7.1.6's message info), treats any
publisher other than the joint's controller as an intruder: in realtime that joint gets safe
torque off while the intruder is present; a lockstep run stops with exit code 4.
"""

import math
import re

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from graph import launch, Observer

from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph.stamps import time_msg

pytestmark = pytest.mark.integration

KNEE = 'left_knee_fe'
KNEE_TOPIC = contract.effort_command_topic(KNEE)
ROGUE = 'rogue'


def _command(joint, stamp_ns, effort):
    msg = JointState()
    msg.header.stamp = time_msg(stamp_ns)
    msg.name = [joint]
    msg.effort = [effort]
    return msg


def _sim_now_ns(obs):
    clock = obs.get(contract.CLOCK_TOPIC)
    return 0 if not clock else clock[-1].clock.sec * 10 ** 9 + clock[-1].clock.nanosec


def _status(obs):
    status = obs.get(contract.SIM_STATUS_TOPIC)
    return {} if not status else {kv.key: kv.value for kv in status[-1].status[0].values}


def _publish_until(obs, graph, msg, pattern, qos=graph_qos.EFFORT_COMMAND_REALTIME_QOS,
                   topic=KNEE_TOPIC, refresh=None):
    """Publish ``msg`` (best effort: again and again) until the graph logs ``pattern``."""
    pub = obs.node.create_publisher(JointState, topic, qos)
    try:
        obs.wait_until(lambda: pub.get_subscription_count() >= 1, what=f'the sim on {topic}')

        def logged():
            if refresh is not None:
                refresh(msg)
            pub.publish(msg)
            return re.search(pattern, graph.output) is not None
        obs.wait_until(logged, what=f'{pattern!r} in the graph log')
    finally:
        obs.destroy_publisher(pub)


@pytest.fixture(scope='module')
def realtime_graph(module_ros_domain_id):
    """The realtime graph, running until the module's tests are done; then SIGINT: exit 0."""
    obs = Observer(module_ros_domain_id, name=ROGUE)
    obs.record(contract.SIM_STATUS_TOPIC, DiagnosticArray, graph_qos.SIM_STATUS_QOS)
    obs.record(contract.CLOCK_TOPIC, Clock, graph_qos.CLOCK_QOS)
    graph = launch('mode:=realtime', 'controller:=mfc')
    try:
        graph.wait_for_line(r'the 1 kHz schedule starts')
        yield graph, obs
        code = graph.stop(timeout=60)
    finally:
        graph.kill_group()
        obs.close()
    assert code == 0, graph.output[-4000:]
    graph.assert_no_traceback()


def test_cross_topic_command_is_refused(realtime_graph):
    graph, obs = realtime_graph
    msg = _command('left_hip_fe', _sim_now_ns(obs), 10.0)
    _publish_until(obs, graph, msg, r"/left_knee_fe/effort_command: refusing a command for "
                                    r"joint 'left_hip_fe' \(a topic commands only its own joint")


def test_second_publisher_is_named_and_its_joint_gets_safe_torque_off(realtime_graph):
    graph, obs = realtime_graph
    pub = obs.node.create_publisher(JointState, KNEE_TOPIC,
                                    graph_qos.EFFORT_COMMAND_REALTIME_QOS)
    try:
        line = graph.wait_for_line(r'/left_knee_fe/effort_command: publisher\(s\) other than its '
                                   r"owner /mfanftsmc_left_knee_fe: '/rogue'")
        assert '[ERROR]' in line
        # safe torque off on the knee while the intruder is there, counted on /sim/status
        start = int(_status(obs).get(f'safe_torque_off_steps/{KNEE}', 0))
        obs.wait_until(lambda: int(_status(obs).get(f'safe_torque_off_steps/{KNEE}', 0)) >
                       start + 100, what='safe torque off on the knee counted')
    finally:
        obs.destroy_publisher(pub)
    graph.wait_for_line(r'/left_knee_fe/effort_command: only its owner publishes again')


def test_future_stamped_command_is_refused(realtime_graph):
    graph, obs = realtime_graph

    def refresh(msg):
        msg.header.stamp = time_msg(_sim_now_ns(obs) + 1000 * 10 ** 9)
    msg = _command(KNEE, 0, 50.0)
    _publish_until(obs, graph, msg, r'/left_knee_fe/effort_command: refusing a command: '
                                    r'stamped t=\d+\.\d+ s, more than one step ahead',
                   refresh=refresh)
    obs.wait_until(lambda: int(_status(obs).get('refused_commands', 0)) >= 1,
                   what='refused_commands counted on /sim/status')


def test_nan_command_is_refused(realtime_graph):
    graph, obs = realtime_graph

    def refresh(msg):
        msg.header.stamp = time_msg(_sim_now_ns(obs))
    _publish_until(obs, graph, _command(KNEE, 0, math.nan),
                   r'/left_knee_fe/effort_command: refusing a command: non-finite effort nan',
                   refresh=refresh)


def test_over_limit_command_is_refused(realtime_graph):
    graph, obs = realtime_graph

    def refresh(msg):
        msg.header.stamp = time_msg(_sim_now_ns(obs))
    _publish_until(obs, graph, _command(KNEE, 0, 1e6),
                   r'/left_knee_fe/effort_command: refusing a command: effort 1e\+06 N m is '
                   r'beyond the torque limit 120 N m', refresh=refresh)


def test_lockstep_run_stops_on_an_intruder(ros_domain_id):
    obs = Observer(ros_domain_id, name=ROGUE)
    graph = launch('controller:=mfc')
    try:
        graph.wait_for_line(r'discovery complete: simulation starts')
        obs.node.create_publisher(JointState, KNEE_TOPIC, graph_qos.EFFORT_COMMAND_QOS)
        line = graph.wait_for_line(r'lockstep run stopped: commands from a node other than')
        assert "/left_knee_fe/effort_command: '/rogue'" in line or '/rogue' in line, line
        code = graph.wait(timeout=60)
    finally:
        graph.kill_group()
        obs.close()
    assert code != 0
    assert re.search(r'\[sim_node-1\]: process has died \[pid \d+, exit code 4', graph.output)
    graph.assert_no_traceback()
