"""
Abuse of /gait/intention on a running lockstep graph (issue 10, launch_testing style).

Any process on the domain may publish the intention (no DDS security here: docs/security.md).
The gait node's rule: exactly ``fast`` or ``slow`` (case-sensitive, no whitespace stripped);
anything else is refused with a warning that shows the value through ``shorten`` (its repr,
at most 200 characters), throttled to one line per second per cause with the suppressed
count. The test sends ``FAST``, `` fast``, a string that is not UTF-8, a 1 MB string and a
flood of 3000 bad values, and checks that the mode never changes, that the log stays short
and slow, and that ``fast`` still switches afterwards. Readiness comes from the launch's output and first messages;
a refusal that the throttle may hide is re-sent until its line appears (an event, not a
sleep).
"""

import re
import struct
import time

import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from exo_msgs.msg import GaitMode
from std_msgs.msg import String

from graph import launch, Observer

from exo_graph import contract
from exo_graph import qos as graph_qos

pytestmark = pytest.mark.integration

FLOOD = 3000
FLOOD_RATE_HZ = 1000.0
#: Longest message the gait node may log (a 200-character repr plus the text around it), and
#: longest line of its output with the ``[gait_node-2] [WARN] [stamp] [gait_node]: `` prefix.
MAX_MESSAGE = 400
MAX_LINE = 430
_ROS_STAMP = re.compile(r'^\[gait_node-\d+\] \[\w+\] \[(\d+\.\d+)\] \[gait_node\]: (.*)$')


def _gait_lines(output):
    """Return (wall stamp, text) of the gait node's log lines."""
    found = []
    for line in output.splitlines():
        match = _ROS_STAMP.match(line)
        if match:
            found.append((float(match.group(1)), match.group(2)))
    return found


def test_bad_intentions_are_refused_throttled_and_fast_still_switches(ros_domain_id):
    obs = Observer(ros_domain_id)
    obs.record(contract.CLOCK_TOPIC, Clock, graph_qos.CLOCK_QOS)
    obs.record(contract.MODE_TOPIC, GaitMode, graph_qos.MODE_QOS)
    obs.record(contract.JOINT_STATES_TOPIC, JointState, graph_qos.JOINT_STATES_QOS)
    graph = launch('controller:=mfc', 'wait_for:=test_observer')
    publisher = None

    def modes():
        return [m.mode for m in obs.get(contract.MODE_TOPIC)]

    def send_until_logged(value, pattern, timeout=60.0):
        """Publish ``value`` until a gait node line matches ``pattern`` (throttle-proof)."""
        deadline = time.monotonic() + timeout
        while True:
            publisher.publish(value if isinstance(value, bytes) else String(data=value))
            try:
                return graph.wait_for_line(pattern, timeout=0.25)
            except AssertionError:
                if time.monotonic() > deadline:
                    raise

    try:
        graph.wait_for_line(r'discovery complete: simulation starts')
        obs.wait_until(lambda: obs.sim_time() >= 0.1, what='sim time 0.1 s')
        obs.wait_until(lambda: modes() == ['slow'], timeout=30, what='the latched /gait/mode')
        publisher = obs.publish(contract.INTENTION_TOPIC, String(data='FAST'),
                                graph_qos.INTENTION_QOS)
        graph.wait_for_line(r"refusing intention 'FAST': accepted values are fast, slow")
        send_until_logged(' fast', r"refusing intention ' fast': accepted values are fast")
        # not UTF-8 (a raw CDR std_msgs/String): rclpy decodes it with replacement characters
        payload = b'\xff\xfe fast \xc3'
        raw = b'\x00\x01\x00\x00' + struct.pack('<I', len(payload) + 1) + payload + b'\x00'
        send_until_logged(raw, "refusing intention '\ufffd\ufffd fast \ufffd': accepted")
        huge = 'F' * 1_000_000
        send_until_logged(huge, r"refusing intention 'FFFF.*\.\.\. \(1000002 chars\): "
                                r'accepted values are fast, slow')
        # the flood: 3000 bad values at about 1 kHz (paced by the wall clock)
        lines_before = len(_gait_lines(graph.output))
        sim_before = obs.sim_time()
        start = time.monotonic()
        for i in range(FLOOD):
            while time.monotonic() < start + i / FLOOD_RATE_HZ:
                pass
            publisher.publish(String(data=f'flood {i}'))
        flood_s = time.monotonic() - start
        # the graph still steps, and the last flood values reach the node: a refusal line
        # after the flood (re-sent until the throttle lets it through)
        obs.wait_until(lambda: obs.sim_time() > sim_before + 0.1,
                       what='the graph stepping after the flood')
        send_until_logged('after the flood', r"refusing intention 'after the flood'")
        assert modes() == ['slow'], modes()
        assert 'switch to fast mode scheduled' not in graph.output
        sent_at_ns = obs.sim_time_ns()
        publisher.publish(String(data='fast'))
        line = graph.wait_for_line(r'switch to fast mode scheduled at t = ([0-9.]+) s '
                                   r'\(intention received at t = ([0-9.]+) s\)')
        obs.wait_until(lambda: 'transition' in modes(), timeout=120,
                       what='/gait/mode transition after fast')
        code = graph.stop(timeout=60)
    finally:
        graph.kill_group()
        obs.close()
    assert code == 0, graph.output[-5000:]
    graph.assert_no_traceback()
    received = float(re.search(r'intention received at t = ([0-9.]+) s', line).group(1))
    assert round(received * 1e3) >= sent_at_ns // 10**6  # in whole ms, the log's precision
    assert modes()[:2] == ['slow', 'transition']

    lines = _gait_lines(graph.output)
    longest = max(len(text) for _, text in lines)
    assert longest <= MAX_MESSAGE, longest
    longest_line = max(len(full) for full in graph.output.splitlines()
                       if full.startswith('[gait_node-'))
    assert longest_line <= MAX_LINE, longest_line
    assert max(len(full) for full in graph.output.splitlines()) < 2000
    assert 'F' * 300 not in graph.output
    # (the shutdown's "refusing intention: N more line(s) suppressed since the last one" is the
    # throttle's closing count, not a refusal line: it can come less than 1 s after the last)
    refusals = [(t, text) for t, text in lines if text.startswith('refusing intention')
                and not text.startswith('refusing intention:')]
    # one cause: two refusal lines are at least the throttle period (1 s) apart
    gaps = [b[0] - a[0] for a, b in zip(refusals, refusals[1:])]
    assert min(gaps) >= 0.99, gaps
    flood_lines = [text for _, text in lines[lines_before:]
                   if text.startswith("refusing intention 'flood")]
    suppressed = [int(n) for n in re.findall(r'\((\d+) more suppressed in the last',
                                             ' '.join(flood_lines))]
    after = next(text for _, text in lines if "'after the flood'" in text)
    suppressed += [int(n) for n in re.findall(r'\((\d+) more suppressed', after)]
    print(f'flood of {FLOOD} in {flood_s:.2f} s: {len(flood_lines)} refusal line(s), '
          f'{sum(suppressed)} suppressed; longest gait message {longest} chars (line '
          f'{longest_line}); '
          f'{len(refusals)} refusal lines in all')
    for stamp, text in refusals:
        shown = text if len(text) <= 180 else f'{text[:100]} [...] {text[-70:]}'
        print(f'  {stamp:.3f} {shown}')
    assert 1 <= len(flood_lines) <= flood_s + 2, flood_lines
    assert any(n > 100 for n in suppressed), (flood_lines, after)
    assert sum(suppressed) + len(flood_lines) <= FLOOD + 10
