"""Fault injection: malformed /gait/reference chunks reach the graph (launch_testing style).

A process on the domain publishes chunks that the simulator and the controller process must
refuse. The chunks are data that does not decode, a chunk with no points, one with unevenly
spaced points, and one with a point narrower than its joint names. Both take the topic raw and
decode it once (the controllers through their process's one subscription, ``InputFanout``). Each
refusal is logged with its reason, throttled, and changes nothing: the lockstep run stays, bit
for bit, the in-process experiment's. A refusal that the throttle may hide is re-sent until its
line appears (an event, not a sleep).
"""

import time

import numpy.testing as npt
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from graph import experiment_states, launch, Observer

from exo_description.model import ACTUATED_JOINTS
from exo_gait.chunks import Chunk
from exo_gait.messages import chunk_to_msg
from exo_graph import contract
from exo_graph import qos as graph_qos

pytestmark = pytest.mark.integration

KEEP_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
#: Sim seconds: long enough for four refusals one throttle period (1 s of wall time) apart.
DURATION = 8.0
FAR_NS = 10 ** 12  # the bad chunks are for a time the run never reaches


def _bad_chunks():
    rows = ((0.0,) * len(ACTUATED_JOINTS),) * 3
    good = chunk_to_msg(Chunk(FAR_NS, 1_000_000, tuple(ACTUATED_JOINTS), rows, rows, rows))
    data = serialize_message(good)
    empty = chunk_to_msg(Chunk(FAR_NS, 1_000_000, tuple(ACTUATED_JOINTS), rows, rows, rows))
    empty.points = []
    uneven = chunk_to_msg(Chunk(FAR_NS, 1_000_000, tuple(ACTUATED_JOINTS), rows, rows, rows))
    uneven.points[2].time_from_start.nanosec = 2_500_000
    narrow = chunk_to_msg(Chunk(FAR_NS, 1_000_000, tuple(ACTUATED_JOINTS), rows, rows, rows))
    narrow.points[1].positions = [0.0]
    return {
        r'JointTrajectory: points.positions count 10 is beyond the data': data[:len(data) // 2],
        r'reference chunk has no points': empty,
        r'reference chunk: points are not evenly spaced': uneven,
        r'chunk: a point has 1 values for 10 joints': narrow,
    }


def test_malformed_reference_chunks_are_refused_and_change_nothing(ros_domain_id, tmp_path):
    obs = Observer(ros_domain_id)
    obs.record(contract.JOINT_STATES_TOPIC, JointState, KEEP_ALL)
    graph = launch(f'duration:={DURATION}', 'controller:=mfc', 'wait_for:=test_observer')
    try:
        graph.wait_for_line(r'discovery complete: simulation starts')
        pub = obs.node.create_publisher(JointTrajectory, contract.REFERENCE_TOPIC,
                                        graph_qos.REFERENCE_QOS)
        # the simulator and the controller process (the gait node only publishes)
        obs.wait_until(lambda: pub.get_subscription_count() >= 2, what='the subscribers')
        obs.wait_until(lambda: len(obs.get(contract.JOINT_STATES_TOPIC)) > 50,
                       what='the run under way')
        for reason, chunk in _bad_chunks().items():
            for who in (r'mfanftsmc_\w+', 'sim_node'):
                pattern = rf"\[{who}\]: ignoring a bad /gait/reference message: '{reason}"
                deadline = time.monotonic() + 60.0
                while True:
                    pub.publish(chunk)
                    try:
                        graph.wait_for_line(pattern, timeout=0.25)
                        break
                    except AssertionError:
                        if time.monotonic() > deadline:
                            raise
        code = graph.wait(timeout=600)
    finally:
        graph.kill_group()
        obs.close()
    assert code == 0, graph.output[-4000:]
    graph.assert_no_traceback()
    assert 'commanding zero torque' not in graph.output
    steps = int(round(DURATION * 1000))
    states = obs.get(contract.JOINT_STATES_TOPIC)
    assert len(states) == steps
    # the run is the run without the intruder, bit for bit
    want = experiment_states(tmp_path, DURATION, controller='mfc')
    npt.assert_array_equal([m.position for m in states], [m.position for m in want])
    npt.assert_array_equal([m.velocity for m in states], [m.velocity for m in want])
