"""Fault injection in realtime mode: a controller process stopped and continued.

SIGSTOP makes the controller process as slow as it can be. The simulator keeps its 1 kHz
schedule, gives the stopped joints safe torque off, warns (throttled) about the overload while
it lasts, and, at the end of the run, says that the run was not under control and exits 3.
After SIGCONT the controllers take up the newest state (best effort, keep last 1: no backlog)
and command again.
"""

import re
import signal

import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from graph import finish_graph, Observer, realtime_graph

from exo_graph import contract
from exo_graph import qos as graph_qos

pytestmark = pytest.mark.integration

LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.BEST_EFFORT)


def _stamp(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _realtime_graph(duration):
    """The simulator (realtime, ``duration`` sim s), the gait node and the mfc controllers."""
    return realtime_graph(f'duration:={duration}', gait_realtime=False)


def test_stopped_controller_is_an_overload_and_the_run_exits_3(ros_domain_id):
    obs = Observer(ros_domain_id)
    knee = contract.effort_command_topic('left_knee_fe')
    obs.record(knee, JointState, LATEST)
    obs.record(contract.JOINT_STATES_TOPIC, JointState, graph_qos.JOINT_STATES_REALTIME_QOS)
    procs = _realtime_graph(6.0)
    sim, gait, ctl = procs
    try:
        sim.wait_for_line(r'the 1 kHz schedule starts')
        obs.wait_until(lambda: obs.get(knee) and obs.get(contract.JOINT_STATES_TOPIC),
                       what='a first knee command and a first state')
        ctl.signal(signal.SIGSTOP)
        sim.wait_for_line(r'realtime overload: safe torque off on \d+ of the last \d+ steps')
        stopped_at = _stamp(obs.get(contract.JOINT_STATES_TOPIC)[-1])
        ctl.signal(signal.SIGCONT)
        # the controllers answer a state newer than the stop: no backlog to work through
        obs.wait_until(lambda: _stamp(obs.get(knee)[-1]) > stopped_at + 100_000_000,
                       what='knee commands after SIGCONT')
        code = sim.wait(timeout=120)
        codes = {p.name: p.stop() for p in (ctl, gait)}
    finally:
        for p in procs:
            p.kill_group()
        obs.close()
    assert code == 3, sim.output[-3000:]
    assert codes == {'controllers': 0, 'gait': 0}
    assert re.search(r'\[ERROR\].*realtime verdict: NOT under control: fresh commands on '
                     r'\d+\.\d\d% of steps; worst joint \w+: safe torque off on', sim.output)
    assert re.search(r'realtime counters: steps=6000, .*jitter_p50_us=[\d.]+, '
                     r'jitter_p99_us=[\d.]+, fresh_command_fraction=0\.\d+', sim.output)
    # the overload warning is throttled: at most one line per second of the 6 s run
    assert 1 <= sim.output.count('realtime overload') <= 7
    for p in procs:
        p.assert_no_traceback()


def _log_time(line):
    """The wall time (s) of a ROS log line: ``[LEVEL] [seconds.nanoseconds] [node]: ...``."""
    return float(re.search(r'\] \[(\d+\.\d+)\] \[', line).group(1))


def test_a_loop_that_cannot_keep_up_is_named_within_the_first_second(ros_domain_id):
    """
    Controllers that cannot answer (stopped from the start) make the first half second an
    overload: the simulator warns then, naming the CPU its stepping thread used per step, long
    before its end-of-run verdict.
    """
    procs = _realtime_graph(3.0)
    sim, gait, ctl = procs
    seen = {}

    def until(sim):
        seen['started'] = sim.wait_for_line(r'the 1 kHz schedule starts')
        ctl.signal(signal.SIGSTOP)
        seen['warning'] = sim.wait_for_line(r'realtime: this machine looks too slow for the '
                                            r'1 kHz loop')
        ctl.signal(signal.SIGCONT)
        return sim.wait(timeout=120)
    code, codes = finish_graph(procs, until)
    started, warning = seen['started'], seen['warning']
    assert code == 3, sim.output[-3000:]
    assert codes == {'controllers': 0, 'gait': 0}
    assert '[WARN]' in warning
    assert re.search(r'in the first 500 steps the stepping thread used \d+\.\d{3} ms of CPU per '
                     r'1 ms step \(\d+% of the period; the simulator process \d+\.\d\d CPU s '
                     r'per s\), [\d.]+% of the steps started more than 1 ms late, safe torque '
                     r'off on [\d.]+% of them; expect a NOT-under-control verdict', warning)
    off = float(re.search(r'safe torque off on ([\d.]+)% of them', warning).group(1))
    assert off > 1.0
    # within the first second of the schedule (500 steps of 1 ms, plus the log's own delay)
    assert _log_time(warning) - _log_time(started) < 1.5
    for p in procs:
        p.assert_no_traceback()
