"""``ros2 topic info [-v]`` against a running node (tests/tools/param_talker.py).

The node publishes ``/torque`` (reliable, transient local) and subscribes to ``/command``
(best effort). The commands wait for the topic by discovery (``--spin-time`` bounds it) and
run at the same time; nothing here sleeps. The node must end with exit code 0 on SIGINT.
"""

import re

import pytest

from ros2cli import assert_one_line_error, param_talker, run_all

pytestmark = pytest.mark.integration

ENDPOINT_LINES = [
    r'Node name: param_talker',
    r'Node namespace: /',
    r'Topic type: {type}',
    r'Topic type hash: RIHS01_[0-9a-f]{{64}}',
    r'Endpoint type: {endpoint}',
    r'GID: [0-9a-f]{{2}}(\.[0-9a-f]{{2}}){{15}}',
    r'QoS profile:',
    r'  Reliability: {reliability}',
    r'  History \(Depth\): (UNKNOWN|KEEP_LAST \(\d+\))',
    r'  Durability: {durability}',
    r'  Lifespan: Infinite',
    r'  Deadline: Infinite',
    r'  Liveliness: AUTOMATIC',
    r'  Liveliness lease duration: Infinite',
]


def assert_endpoint(lines, **fields):
    assert len(lines) == len(ENDPOINT_LINES), lines
    for line, pattern in zip(lines, ENDPOINT_LINES):
        assert re.fullmatch(pattern.format(**fields), line), (line, pattern)


@pytest.fixture(scope='module')
def results(module_ros_domain_id):
    """The talker's topics as ``ros2 topic info`` shows them (all commands run at once)."""
    with param_talker():
        yield dict(zip(('plain', 'relative', 'verbose', 'subscription', 'unknown'), run_all(
            ['topic', 'info', '/torque'],
            ['topic', 'info', 'torque', '--spin-time', '10'],
            ['topic', 'info', '-v', '/torque'],
            ['topic', 'info', '/command', '--verbose'],
            ['topic', 'info', '/nope', '--spin-time', '0.5'])))


def test_counts(results):
    for key in ('plain', 'relative'):
        assert results[key].returncode == 0, results[key].stderr
        assert results[key].stdout == ('Type: std_msgs/msg/Float64\n'
                                       'Publisher count: 1\n'
                                       'Subscription count: 0\n')
        assert 'Traceback' not in results[key].stderr


def test_verbose_shows_the_publisher_and_its_qos(results):
    result = results['verbose']
    assert result.returncode == 0, result.stderr
    lines = result.stdout.split('\n')
    assert lines[:4] == ['Type: std_msgs/msg/Float64', '', 'Publisher count: 1', '']
    assert_endpoint(lines[4:18], type='std_msgs/msg/Float64', endpoint='PUBLISHER',
                    reliability='RELIABLE', durability='TRANSIENT_LOCAL')
    assert lines[18:] == ['', 'Subscription count: 0', '', '']


def test_verbose_shows_the_subscription(results):
    result = results['subscription']
    assert result.returncode == 0, result.stderr
    lines = result.stdout.split('\n')
    assert lines[:6] == ['Type: std_msgs/msg/String', '', 'Publisher count: 0', '',
                         'Subscription count: 1', '']
    assert_endpoint(lines[6:20], type='std_msgs/msg/String', endpoint='SUBSCRIPTION',
                    reliability='BEST_EFFORT', durability='VOLATILE')
    assert lines[20:] == ['', '']


def test_unknown_topic_is_a_usage_error(results):
    assert_one_line_error(results['unknown'], 'ros2 topic info', "Unknown topic '/nope'",
                          'not discovered within 0.5 s')
    assert results['unknown'].stdout == ''
