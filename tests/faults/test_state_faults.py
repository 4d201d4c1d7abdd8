"""Fault injection: forged /joint_states samples reach the controllers (launch_testing style).

A process on the domain publishes samples the controllers must refuse: impossible values (NaN,
q = 1e3 rad, a speed beyond the drive), a far-future stamp and a backward stamp. Each refusal is
logged with its reason; no refused sample resets a law, changes an adaptive gain or produces a
second command: the lockstep run stays bit for bit the run without the intruder.
"""

import math
import re

import numpy.testing as npt
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from graph import experiment_states, launch, Observer

from exo_description.model import ALL_JOINTS
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph.codecs import decode_effort_command
from exo_graph.stamps import time_msg

pytestmark = pytest.mark.integration

KEEP_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
DURATION = 1.5
FORGED = 'forged'


def _stamp(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _forged(stamp_ns, knee_q=0.3, knee_qdot=0.0):
    msg = JointState()
    msg.header.stamp = time_msg(stamp_ns)
    msg.header.frame_id = FORGED                  # tells the test's own copies apart
    msg.name = list(ALL_JOINTS)
    msg.position = [0.0] * len(ALL_JOINTS)
    msg.velocity = [0.0] * len(ALL_JOINTS)
    msg.effort = [0.0] * len(ALL_JOINTS)
    knee = ALL_JOINTS.index('left_knee_fe')
    msg.position[knee] = knee_q
    msg.velocity[knee] = knee_qdot
    return msg


def test_forged_states_are_refused_with_their_reason_and_change_nothing(ros_domain_id,
                                                                         tmp_path):
    obs = Observer(ros_domain_id)
    knee_topic = contract.effort_command_topic('left_knee_fe')
    obs.record(knee_topic, JointState, KEEP_ALL, raw=True)
    # The forging writer must match the controllers before step 0: a run of 1.5 s can end
    # before a writer created during it is discovered on a loaded machine. The simulator
    # waits for the observer's /joint_states subscription, so it is created only then.
    pub = obs.node.create_publisher(JointState, contract.JOINT_STATES_TOPIC,
                                    graph_qos.JOINT_STATES_QOS)
    graph = launch(f'duration:={DURATION}', 'controller:=mfc', 'wait_for:=test_observer')
    try:
        obs.wait_until(lambda: pub.get_subscription_count() >= 1, what='the controllers')
        obs.record(contract.JOINT_STATES_TOPIC, JointState, KEEP_ALL)
        graph.wait_for_line(r'discovery complete: simulation starts')
        obs.wait_until(lambda: len(obs.get(contract.JOINT_STATES_TOPIC)) > 50,
                       what='the run under way')
        now = _stamp(obs.get(contract.JOINT_STATES_TOPIC)[-1])
        forgeries = {
            r"left_knee_fe: q = nan rad is impossible": _forged(now + 1_000_000, math.nan),
            r'left_knee_fe: q = 1000.0 rad is impossible': _forged(now + 1_000_000, 1e3),
            r'left_knee_fe: qdot = 500.0 rad/s is beyond the plausible':
                _forged(now + 1_000_000, 0.3, 500.0),
            r'stamp t=1\d\d\.\d{3} s is not the next step': _forged(now + 100 * 10 ** 9),
            r'stamp t=0\.000 s goes back from': _forged(0),
        }
        for msg in forgeries.values():
            pub.publish(msg)
        for reason in forgeries:
            graph.wait_for_line(r'refusing a /joint_states sample: .*' + reason)
        code = graph.wait(timeout=600)
        steps = int(round(DURATION * 1000))
        obs.wait_until(lambda: len(obs.get(knee_topic)) >= steps, timeout=30,
                       what='every knee command')
    finally:
        graph.kill_group()
        obs.close()
    assert code == 0, graph.output[-4000:]
    graph.assert_no_traceback()
    assert 'resetting the law' not in graph.output
    # one command per step, for the real states only
    stamps = [decode_effort_command(bytes(m))[0] for m in obs.get(knee_topic)]
    assert stamps == [k * 1_000_000 for k in range(steps)]
    # the run is the run without the intruder, bit for bit
    real = [m for m in obs.get(contract.JOINT_STATES_TOPIC) if m.header.frame_id != FORGED]
    assert [_stamp(m) for m in real] == [k * 1_000_000 for k in range(steps)]
    want = experiment_states(tmp_path, DURATION, controller='mfc')
    npt.assert_array_equal([m.position for m in real], [m.position for m in want])
    npt.assert_array_equal([m.velocity for m in real], [m.velocity for m in want])
    assert len(re.findall(r'refusing a /joint_states sample', graph.output)) >= 1
