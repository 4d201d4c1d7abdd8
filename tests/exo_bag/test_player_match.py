"""exo_bag.player: the rule for waiting until the graph's subscriptions have matched (unit parts).

The process-level test (a running subscriber gets every message) is in
tests/faults/test_bag_faults.py.
"""

import argparse

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.duration import Duration, Infinite  # noqa: E402
from rclpy.qos import (DurabilityPolicy, LivelinessPolicy, QoSProfile,  # noqa: E402
                       ReliabilityPolicy)

from exo_bag.player import (_describe, add_play_arguments, DISCOVERY_TIME,  # noqa: E402
                            MATCH_TIMEOUT, qos_compatible)


def test_qos_compatible_follows_dds_request_offer():
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    graph_view = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                            deadline=Infinite, liveliness_lease_duration=Infinite)
    assert qos_compatible(latched, reliable) and qos_compatible(latched, graph_view)
    assert qos_compatible(reliable, best_effort)
    assert not qos_compatible(best_effort, reliable)
    assert not qos_compatible(reliable, latched)
    deadline = QoSProfile(depth=1, deadline=Duration(seconds=1))
    assert not qos_compatible(reliable, deadline)
    assert qos_compatible(QoSProfile(depth=1, deadline=Duration(seconds=0.5)), deadline)
    manual = QoSProfile(depth=1, liveliness=LivelinessPolicy.MANUAL_BY_TOPIC)
    assert not qos_compatible(reliable, manual)


def test_play_match_options():
    parser = argparse.ArgumentParser()
    add_play_arguments(parser)
    ns = parser.parse_args(['b'])
    assert (ns.match_timeout, ns.discovery_time) == (MATCH_TIMEOUT, DISCOVERY_TIME) == (10.0, 3.5)
    ns = parser.parse_args(['b', '--match-timeout', '0', '--discovery-time', '1'])
    assert (ns.match_timeout, ns.discovery_time) == (0.0, 1.0)


def test_unmatched_topics_are_named_and_cut():
    pending = [(f'/t{i}', 0, 1) for i in range(8)]
    text = _describe(pending)
    assert text.startswith('/t0 (0 of 1 matched), /t1 (0 of 1 matched)')
    assert text.endswith('/t5 (0 of 1 matched) and 2 more topics')
    assert _describe(pending[:1]) == '/t0 (0 of 1 matched)'


class _Log:
    def __init__(self):
        self.lines = []

    def info(self, line):
        self.lines.append(('info', line))

    def warning(self, line):
        self.lines.append(('warning', line))


class _Stop:
    requested = False


def _playback(states):
    from exo_bag.player import Playback
    playback = object.__new__(Playback)  # no node: the graph's answers are given
    playback._outputs = [(topic, 'std_msgs/msg/String', None) for topic, _, _ in states[0]]
    answers = iter(states)
    last = []

    def match_state():
        last[:] = [next(answers, None) or last[0]]
        return last[0]
    playback.match_state = match_state
    return playback


def test_wait_for_matches_times_out_naming_the_unmatched_topics():
    import time
    log = _Log()
    playback = _playback([[('/a', 0, 1), ('/b', 1, 1)]])
    start = time.monotonic()
    assert not playback.wait_for_matches(_Stop(), timeout=0.3, discovery=0.1, since=start,
                                         log=log)
    assert time.monotonic() - start >= 0.3
    levels = [level for level, _ in log.lines]
    assert levels[0] == 'info' and 'discovery 0.1 s, at most 0.3 s' in log.lines[0][1]
    assert ('info', 'Waiting for /a (0 of 1 matched)') in log.lines
    assert log.lines[-1] == ('warning', 'Match timeout (0.3 s): playing anyway; not matched: '
                                        '/a (0 of 1 matched)')


def test_wait_for_matches_ends_when_all_matched_after_discovery():
    import time
    log = _Log()
    playback = _playback([[('/a', 0, 1)], [('/a', 0, 1)], [('/a', 1, 1)]])
    start = time.monotonic()
    assert playback.wait_for_matches(_Stop(), timeout=5.0, discovery=0.2, since=start, log=log)
    assert 0.2 <= time.monotonic() - start < 5.0  # not before the discovery time
    assert log.lines[-1][0] == 'info'
    assert log.lines[-1][1].startswith('1 subscription(s) on 1 played topic(s) matched after')
    quiet = _Log()
    assert _playback([[('/a', 0, 0)]]).wait_for_matches(_Stop(), timeout=5.0, discovery=0.0,
                                                        since=time.monotonic(), log=quiet)
    assert quiet.lines[-1][1].startswith('No subscription on the played topics after')
