"""The simulator's measurement noise on the graph: noisy /joint_states, deterministic lockstep."""

import numpy as np
import numpy.testing as npt
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from graph import Observer, launch

from exo_graph import contract
from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_gait.gait import BaseGait, GaitReference, load_gait_config
from exo_sim.noise import MeasurementNoise

pytestmark = pytest.mark.integration

KEEP_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
DURATION = 0.2
NOISE = {'q_std': 0.01, 'qdot_std': 0.1, 'seed': 7}


def _run(domain):
    """A short lockstep run with noise; the raw /joint_states."""
    obs = Observer(domain)
    obs.record(contract.JOINT_STATES_TOPIC, JointState, KEEP_ALL, raw=True)
    graph = launch(f'duration:={DURATION}', 'controller:=mfc', 'wait_for:=test_observer',
                   f'noise_q_std:={NOISE["q_std"]}', f'noise_qdot_std:={NOISE["qdot_std"]}',
                   f'noise_seed:={NOISE["seed"]}')
    steps = int(round(DURATION * 1000))
    try:
        code = graph.wait(timeout=300)
        obs.wait_until(lambda: len(obs.get(contract.JOINT_STATES_TOPIC)) >= steps, timeout=30,
                       what=f'{steps} /joint_states; graph output:\n{graph.output[-3000:]}')
    finally:
        graph.kill_group()
        obs.close()
    assert code == 0, graph.output
    graph.assert_no_traceback()
    return obs.get(contract.JOINT_STATES_TOPIC)


def test_noise_on_published_states_and_lockstep_stays_deterministic(ros_domain_id):
    raw = _run(ros_domain_id)
    assert len(raw) == 200
    msg0 = deserialize_message(raw[0], JointState)
    assert list(msg0.name) == list(ALL_JOINTS)
    # The plant starts exactly at the reference at t = 0 (passive joints at rest, 0), so
    # state 0's noise is what the published message adds to it: the generator's first draw.
    # (the launch's default scenario's gait)
    from exo_description.scenario import load_scenario
    ref0 = GaitReference(BaseGait(load_gait_config(load_scenario().gait_path)[0])).evaluate(0.0)
    ref_q = dict(zip(ACTUATED_JOINTS, ref0.position))
    ref_v = dict(zip(ACTUATED_JOINTS, ref0.velocity))
    true_q = [ref_q.get(j, 0.0) for j in ALL_JOINTS]
    true_v = [ref_v.get(j, 0.0) for j in ALL_JOINTS]
    want_q, want_v = MeasurementNoise(ALL_JOINTS, ACTUATED_JOINTS, **NOISE).apply(true_q,
                                                                                  true_v)
    npt.assert_allclose(msg0.position, want_q, rtol=0, atol=1e-9)
    npt.assert_allclose(msg0.velocity, want_v, rtol=0, atol=1e-9)
    act = [ALL_JOINTS.index(j) for j in ACTUATED_JOINTS]
    assert np.min(np.abs(np.array(msg0.position)[act] - np.array(true_q)[act])) > 1e-6
    # the passive ankles are published without noise
    for j in ('left_ankle_aa', 'right_ankle_aa'):
        i = ALL_JOINTS.index(j)
        assert abs(msg0.position[i]) < 1e-12 and abs(msg0.velocity[i]) < 1e-12
    # the same seed gives the same bytes, step for step
    again = _run(ros_domain_id)
    assert [bytes(m) for m in again] == [bytes(m) for m in raw]
