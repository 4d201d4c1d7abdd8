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
