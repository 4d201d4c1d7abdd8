"""Integration tests of the ROS graph (launch_testing style).

Each test starts the graph with the project's own launcher on its own ROS_DOMAIN_ID
(localhost-only discovery), waits for readiness by discovery and first messages, asserts while
the graph runs, then lets it end (duration) or stops it with SIGINT, and checks every exit code
and that no process printed a traceback.
"""

import math
import re
import signal

import numpy as np
import numpy.testing as npt
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from exo_msgs.msg import GaitMode
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from graph import experiment_states, launch, Observer, ros2_run

from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_description.scenario import load_scenario
from exo_gait.gait import BaseGait, GaitReference, ModeSwitch, load_gait_config

pytestmark = pytest.mark.integration


def _stamp(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _states(raw_messages):
    return [deserialize_message(m, JointState) for m in raw_messages]


def _arrays(states):
    return (np.array([s.position for s in states]), np.array([s.velocity for s in states]),
            np.array([s.effort for s in states]))


# The observer keeps every sample (a Python subscriber in the test process may lag behind).
KEEP_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


def _run_lockstep(domain, duration, switch_at=None, layout='composed', controller='mfanftsmc',
                  extra=()):
    """Run the lockstep graph to its end; return the raw /joint_states bytes observed."""
    obs = Observer(domain)
    obs.record(contract.JOINT_STATES_TOPIC, JointState, KEEP_ALL, raw=True)
    args = [f'duration:={duration}', f'layout:={layout}', f'controller:={controller}',
            'wait_for:=test_observer', *extra]
    if switch_at is not None:
        args.append(f'switch_at:={switch_at}')
    graph = launch(*args)
    try:
        graph.wait_for_line(r'discovery complete: simulation starts')
        steps = int(round(duration * 1000))
        code = graph.wait(timeout=900)
        obs.wait_until(lambda: len(obs.get(contract.JOINT_STATES_TOPIC)) >= steps, timeout=30,
                       what=f'{steps} /joint_states (got {len(obs.get(contract.JOINT_STATES_TOPIC))}'
                            f'); graph output:\n{graph.output[-3000:]}')
    finally:
        graph.kill_group()
        obs.close()
    assert code == 0, graph.output
    graph.assert_no_traceback()
    assert re.search(r'run complete: %d steps' % int(round(duration * 1000)), graph.output)
    assert graph.output.count('process has finished cleanly') >= 3, graph.output
    return obs.get(contract.JOINT_STATES_TOPIC)


@pytest.mark.slow
def test_lockstep_paper_scenario_equals_in_process_experiment(ros_domain_id, tmp_path):
    raw = _run_lockstep(ros_domain_id, 8.0, switch_at=4.0)
    graph_states = _states(raw)
    assert [_stamp(s) for s in graph_states] == [k * 1_000_000 for k in range(8000)]
    ref_states = experiment_states(tmp_path, 8.0, 4.0)
    for got, want in zip(_arrays(graph_states), _arrays(ref_states)):
        npt.assert_array_equal(got, want)


@pytest.mark.slow
def test_lockstep_unstable_law_equals_in_process_experiment(ros_domain_id, tmp_path):
    """
    Table 3's mfc on rehab's drives is unstable: by 1.5 s the right ankle moves at 2.4x its
    documented speed. Those are real states of the plant; the controllers' gate must take them
    (a state it refuses is answered by no node, and the lockstep graph stalled on one).
    """
    from exo_description.scenario import table3_gains_path
    gains = table3_gains_path()
    raw = _run_lockstep(ros_domain_id, 1.5, controller='mfc', extra=[f'gains_file:={gains}'])
    ref_states = experiment_states(tmp_path, 1.5, None, controller='mfc', gains=gains)
    graph_states = _states(raw)
    assert len(graph_states) == len(ref_states) == 1500
    for got, want in zip(_arrays(graph_states), _arrays(ref_states)):
        npt.assert_array_equal(got, want)


@pytest.mark.slow
@pytest.mark.parametrize('scenario', ['rehab_device', 'rehab_spastic'])
def test_device_and_wearer_scenarios_equal_in_process_experiment(ros_domain_id, tmp_path,
                                                                 scenario):
    """
    The device's measurement, the true state and the wearer's torques: bit for bit those of the
    in-process experiment with the same scenario and seed (rehab's gains: the same law).

    3 s with the switch at 1.5 s: the fast mode's stretch of the spastic ankle is past its
    reflex threshold, and a new stride redraws the threshold.
    """
    from exo_bag import open_bag
    from exo_control import experiment
    from exo_description.scenario import tuned_gains_path
    gains = tuned_gains_path('rehab', 'mfanftsmc')
    topics = [contract.JOINT_STATES_TOPIC, contract.TRUE_JOINT_STATES_TOPIC]
    if scenario == 'rehab_spastic':
        topics.append(contract.WEARER_TORQUE_TOPIC)
    obs = Observer(ros_domain_id)
    for topic in topics:
        obs.record(topic, JointState, KEEP_ALL, raw=True)
    graph = launch('duration:=3.0', 'switch_at:=1.5', f'scenario:={scenario}',
                   f'gains_file:={gains}', 'wearer_seed:=7', 'wait_for:=test_observer')
    try:
        graph.wait_for_line(r'discovery complete: simulation starts')
        code = graph.wait(timeout=900)
        obs.wait_until(lambda: all(len(obs.get(t)) >= 3000 for t in topics), timeout=30,
                       what='3000 messages on each topic')
    finally:
        graph.kill_group()
        obs.close()
    assert code == 0, graph.output[-3000:]
    graph.assert_no_traceback()
    args = ['--controller', 'mfanftsmc', '--scenario', scenario, '--gains', str(gains),
            '--duration', '3.0', '--switch-at', '1.5', '--wearer-seed', '7', '--out',
            str(tmp_path), '--quiet']
    assert experiment.main(args) == 0
    with open_bag(tmp_path / 'run.mcap') as bag:
        want = {t: [bytes(m.data) for m in bag.messages(topics=[t])] for t in topics}
        assert set(bag.topics) >= set(topics)
    for topic in topics:
        got = [bytes(m) for m in obs.get(topic)]
        assert len(got) == len(want[topic]) == 3000, topic
        assert got == want[topic], topic
    measured, true = (_states(want[t]) for t in topics[:2])
    # what the controllers read is not the truth: quantized to 17-bit counts and 2 cycles late
    q_meas = np.array([s.position for s in measured])
    q_true = np.array([s.position for s in true])
    count = 2 * np.pi / 2 ** 17
    knee = ALL_JOINTS.index('left_knee_fe')
    npt.assert_allclose(q_meas[:, knee] / count, np.round(q_meas[:, knee] / count), atol=1e-6)
    assert np.abs(q_meas[500:, knee] - np.round(q_true[498:-2, knee] / count) * count).max() \
        < 1e-12


def test_two_lockstep_runs_are_byte_identical(ros_domain_id):
    first = _run_lockstep(ros_domain_id, 0.4, switch_at=0.2)
    second = _run_lockstep(ros_domain_id, 0.4, switch_at=0.2)
    assert len(first) == len(second) == 400
    assert [bytes(m) for m in first] == [bytes(m) for m in second]


def test_separate_layout_equals_composed(ros_domain_id, tmp_path):
    separate = _states(_run_lockstep(ros_domain_id, 0.3, layout='separate', controller='mfc'))
    ref = experiment_states(tmp_path, 0.3, None, controller='mfc')
    for got, want in zip(_arrays(separate), _arrays(ref)):
        npt.assert_array_equal(got, want)


def test_intention_switches_gait_and_bad_intention_is_refused(ros_domain_id):
    obs = Observer(ros_domain_id)
    obs.record(contract.CLOCK_TOPIC, Clock, graph_qos.CLOCK_QOS)
    obs.record(contract.MODE_TOPIC, GaitMode, graph_qos.MODE_QOS)
    obs.record(contract.REFERENCE_TOPIC, JointTrajectory, graph_qos.REFERENCE_QOS)
    obs.record(contract.JOINT_STATES_TOPIC, JointState, graph_qos.JOINT_STATES_QOS)
    # runs until stopped (SIGINT below), and step 0 waits for this observer: the intention's
    # timing never races the end of the run or the observer's discovery
    graph = launch('controller:=mfc', 'wait_for:=test_observer')
    gait_file = load_scenario().gait_path  # the launch's default scenario's gait
    switch_length = load_gait_config(gait_file)[1]['transient']
    try:
        graph.wait_for_line(r'discovery complete: simulation starts')
        obs.wait_until(lambda: obs.sim_time() >= 0.3, what='sim time 0.3 s')
        obs.publish(contract.INTENTION_TOPIC, String(data='medium'), graph_qos.INTENTION_QOS)
        graph.wait_for_line(r"refusing intention 'medium': accepted values are fast, slow")
        obs.wait_until(lambda: obs.sim_time() >= 0.5, what='sim time 0.5 s')
        # readiness by first message: the latched mode reaches the observer once discovered
        obs.wait_until(lambda: obs.get(contract.MODE_TOPIC), timeout=30, what='the latched /gait/mode')
        assert [m.mode for m in obs.get(contract.MODE_TOPIC)] == ['slow']
        # no switch scheduled yet: NaN times
        assert math.isnan(obs.get(contract.MODE_TOPIC)[0].switch_time)
        assert math.isnan(obs.get(contract.MODE_TOPIC)[0].transient_end)
        sent_at_ns = obs.sim_time_ns()
        obs.publish(contract.INTENTION_TOPIC, String(data='fast'), graph_qos.INTENTION_QOS)
        line = graph.wait_for_line(r'switch to fast mode scheduled at t = ([0-9.]+) s '
                                   r'\(intention received at t = ([0-9.]+) s\)')
        found = re.search(r't = ([0-9.]+) s \(intention received at t = ([0-9.]+) s', line)
        ts, received = float(found.group(1)), float(found.group(2))
        obs.wait_until(lambda: [m.mode for m in obs.get(contract.MODE_TOPIC)][-1:] == ['fast'],
                       timeout=300, what='/gait/mode fast')
        # some fast-mode reference too, then stop
        obs.wait_until(lambda: obs.sim_time() >= ts + switch_length + 0.5,
                       what='0.5 s of fast mode')
        code = graph.stop(timeout=60)
    finally:
        graph.kill_group()
        obs.close()
    assert code == 0, graph.output
    graph.assert_no_traceback()
    # the switch falls at the first uncovered instant, within 100 ms of the message's arrival;
    # compared in whole ms (the log's precision; sim time steps by 1 ms), never as float sums
    sent_ms, received_ms, ts_ms = sent_at_ns // 10**6, round(received * 1e3), round(ts * 1e3)
    assert sent_ms <= received_ms <= ts_ms <= received_ms + 100
    modes = obs.get(contract.MODE_TOPIC)
    assert [m.mode for m in modes] == ['slow', 'transition', 'fast']
    # GaitMode carries the switch: Ts (to the ms of the log line) and Ts + T0
    for m in modes[1:]:
        assert m.switch_time == pytest.approx(ts, abs=1e-3)
        assert m.transient_end == pytest.approx(m.switch_time + switch_length, abs=1e-12)
    # the published reference is eqs. (25)-(26) with that Ts, and the base gait before it
    params, switch = load_gait_config(gait_file)
    base = BaseGait(params)
    expected = GaitReference(base, ModeSwitch(switch_time=ts, **switch))
    checked = 0
    for msg in obs.get(contract.REFERENCE_TOPIC):
        t0 = _stamp(msg)
        for i, pt in enumerate(msg.points[::5]):
            t = (t0 + 5 * i * 1_000_000) / 1e9
            npt.assert_array_equal(pt.positions, expected.evaluate(t).position)
            if t <= ts:
                npt.assert_array_equal(pt.positions, base.evaluate(t).position)
            checked += 1
    assert checked > 300


def test_realtime_killed_controller_gets_safe_torque_off(ros_domain_id):
    from diagnostic_msgs.msg import DiagnosticArray
    obs = Observer(ros_domain_id)
    obs.record(contract.SIM_STATUS_TOPIC, DiagnosticArray, graph_qos.SIM_STATUS_QOS)
    obs.record(contract.CLOCK_TOPIC, Clock, graph_qos.CLOCK_QOS)
    others = [j for j in ACTUATED_JOINTS if j != 'left_knee_fe']
    procs = [
        ros2_run('sim', 'exo_sim', 'sim_node', '--ros-args', '-p', 'mode:=realtime'),
        ros2_run('gait', 'exo_gait', 'gait_node'),
        ros2_run('knee', 'exo_control', 'mfanftsmc_node', '--ros-args', '-p',
                 'joints:=[left_knee_fe]', '-p', 'mode:=realtime'),
        ros2_run('others', 'exo_control', 'mfanftsmc_node', '--ros-args', '-p',
                 f'joints:=[{",".join(others)}]', '-p', 'mode:=realtime'),
    ]
    sim, gait, knee, rest = procs

    def off_steps():
        status = obs.get(contract.SIM_STATUS_TOPIC)
        if not status:
            return -1
        values = {kv.key: kv.value for kv in status[-1].status[0].values}
        return int(values.get('safe_torque_off_steps/left_knee_fe', -1))

    try:
        sim.wait_for_line(r'discovery complete: simulation starts')
        # realtime /clock comes every 10 ms (clock_period): wait on its time, not its count
        obs.wait_until(lambda: obs.sim_time() > 0.5, what='0.5 s of realtime')
        knee.signal(signal.SIGKILL)
        assert knee.wait(10) == -signal.SIGKILL
        killed_at = obs.sim_time()
        obs.wait_until(lambda: off_steps() > 0, timeout=60,
                       what='safe torque off counted on /sim/status')
        # the simulator keeps running
        obs.wait_until(lambda: obs.sim_time() > killed_at + 0.5,
                       what='the simulator still stepping')
        codes = {p.name: p.stop() for p in (rest, gait, sim)}
    finally:
        for p in procs:
            p.kill_group()
        obs.close()
    assert codes == {'others': 0, 'gait': 0, 'sim': 0}, [p.output for p in procs]
    for p in procs:
        p.assert_no_traceback()
    assert re.search(r'safe_torque_off_steps/left_knee_fe=[1-9]', sim.output), sim.output
