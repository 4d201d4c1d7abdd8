"""
The gait node's intention rule and its log hygiene, in-process (no other node, no spinning).

The rule: exactly ``fast`` or ``slow`` (case-sensitive, no whitespace stripped); anything else
is refused with a warning showing the value through ``shorten``; every per-message line is
throttled per cause (:class:`exo_graph.throttle.Throttle`).
"""

import pytest
import rclpy
from std_msgs.msg import String

from exo_gait.gait_node import GaitNode
from exo_graph.throttle import Throttle


class FakeClock:
    """A wall clock the test moves by hand."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class Lines:
    """Stands in for the node's logger: keeps (level, text)."""

    def __init__(self):
        self.lines = []

    def _add(level):
        def log(self, text):
            self.lines.append((level, text))
        return log

    info = _add('info')
    warning = _add('warning')
    error = _add('error')

    def texts(self, level=None):
        return [t for lv, t in self.lines if level is None or lv == level]


@pytest.fixture
def node(ros_domain_id):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    gait = GaitNode(context=context)
    lines, clock = Lines(), FakeClock()
    gait.get_logger = lambda: lines
    gait.log_throttle = Throttle(1.0, clock=clock)
    gait.test_lines, gait.test_clock = lines, clock
    try:
        yield gait
    finally:
        gait.destroy_node()
        rclpy.try_shutdown(context=context)


def intention(node, value):
    node._on_intention(String(data=value))


@pytest.mark.parametrize('value', ['FAST', ' fast', 'fast ', 'Fast', 'fast\n', 'slow\t', '',
                                   'medium', 'fast;slow', '\x00fast'])
def test_anything_but_exactly_fast_or_slow_is_refused(node, value):
    intention(node, value)
    assert node.reference.switch is None
    assert node.test_lines.lines == [
        ('warning', f'refusing intention {value!r}: accepted values are fast, slow (exactly, '
                    'case-sensitive); nothing changes')]


def test_fast_schedules_the_switch_and_slow_is_accepted(node):
    intention(node, 'slow')
    assert node.reference.switch is None
    assert node.test_lines.texts() == ['intention slow: already in slow mode']
    intention(node, 'fast')
    assert node.reference.switch is not None
    assert node.test_lines.texts('warning') == []


def test_a_huge_value_is_shortened_to_one_bounded_line(node):
    value = 'x' * 1_000_000 + '\n' + 'y' * 10
    intention(node, value)
    (level, text), = node.test_lines.lines
    assert level == 'warning' and '\n' not in text
    assert len(text) < 400
    assert text.startswith("refusing intention 'xxxx")
    assert f'... ({len(repr(value))} chars): accepted values are fast, slow' in text


def test_a_flood_of_bad_values_is_throttled_with_the_suppressed_count(node):
    for i in range(3000):
        node.test_clock.t = i * 0.001  # 1 kHz for 3 s
        intention(node, f'bad{i}')
    node.test_clock.t = 3.0
    intention(node, 'last')
    warnings = node.test_lines.texts('warning')
    assert len(warnings) == 4  # t = 0, 1, 2, 3 s
    assert warnings[0].startswith("refusing intention 'bad0'")
    assert warnings[1].startswith("refusing intention 'bad1000'")
    assert warnings[1].endswith('nothing changes (999 more suppressed in the last 1.0 s)')
    assert warnings[3].startswith("refusing intention 'last'")
    assert node.reference.switch is None
    intention(node, 'fast')
    assert node.reference.switch is not None


def test_each_cause_is_throttled_apart_and_pending_counts_are_logged(node):
    intention(node, 'FAST')
    intention(node, 'FAST')
    intention(node, 'fast')
    intention(node, 'fast')
    intention(node, 'fast')
    intention(node, 'slow')
    intention(node, 'slow')
    texts = node.test_lines.texts()
    assert len(texts) == 4, texts
    assert texts[0].startswith("refusing intention 'FAST'")
    assert texts[1].startswith('switch to fast mode scheduled at t = ')
    assert texts[2].startswith('intention fast: the switch is already scheduled')
    assert texts[3].startswith('intention slow: returning from the fast mode')
    node.log_suppressed()
    assert node.test_lines.texts()[4:] == [
        'refusing intention: 1 more line(s) suppressed since the last one',
        'intention fast: 1 more line(s) suppressed since the last one',
        'intention slow: 1 more line(s) suppressed since the last one']


def test_raw_clock_moves_the_time_fills_the_look_ahead_and_refuses_bad_data(node):
    from exo_graph.codecs import encode_clock
    look_ahead = node.lookahead * node.chunk_steps * 1_000_000
    node._on_clock(encode_clock(50_000_000))
    assert node.now_ns == 50_000_000
    assert node.next_chunk_ns > 50_000_000 + look_ahead
    node._on_clock(encode_clock(10_000_000))  # an older time: ignored
    assert node.now_ns == 50_000_000
    node._on_clock(b'\x00\x01\x00\x00\x05')  # truncated
    assert node.now_ns == 50_000_000
    (line,) = node.test_lines.texts('warning')
    assert line.startswith('ignoring a bad /clock message: ') and '\n' not in line


def test_gait_mode_carries_the_switch_times(node):
    """/gait/mode is an exo_msgs/msg/GaitMode: NaN times before a switch, then Ts and Ts + T0."""
    import math
    from exo_msgs.msg import GaitMode
    sent = []
    node.mode_pub.publish = sent.append
    node.mode = None
    node._publish_mode(0)
    (slow,) = sent
    assert isinstance(slow, GaitMode) and slow.mode == GaitMode.MODE_SLOW
    assert math.isnan(slow.switch_time) and math.isnan(slow.transient_end)
    intention(node, 'fast')
    ts, te = node.switch.switch_time, node.switch.end_time
    assert te > ts >= 0.0
    for t_ns in (int(ts * 1e9) + 1_000_000, int(te * 1e9) + 1_000_000):
        node._publish_mode(t_ns)
    assert [m.mode for m in sent] == ['slow', 'transition', 'fast']
    for m in sent[1:]:
        assert (m.switch_time, m.transient_end) == (ts, te)
    assert sent[1].stamp.sec * 10**9 + sent[1].stamp.nanosec == int(ts * 1e9) + 1_000_000
