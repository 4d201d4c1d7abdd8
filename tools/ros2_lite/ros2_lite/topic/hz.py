"""
``ros2 topic hz TOPIC [--window N] [--wall-time]``: the rate of a topic, every second.

Prints ``average rate: R`` then ``min/max/std dev/window`` lines like ros2 topic hz, with
the statistics of the intervals between the last N messages (wall clock). Ctrl-C ends it
(exit code 0).
"""

import math
import sys
import time

from ros2_lite.graph import cli_node
from ros2_lite.graph import resolve_topic_name
from ros2_lite.graph import spin_until
from ros2_lite.graph import wait_for_topic_type
from ros2_lite.msg_utils import get_message_class
from ros2_lite.topic.echo import add_refused_filter_argument
from ros2_lite.topic.echo import non_negative_int
from ros2_lite.topic.echo import refuse_filter
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension

DEFAULT_WINDOW_SIZE = 10000


class RateStatistics:
    """
    Intervals between message arrivals, as ros2topic's ROSTopicHz keeps them.

    Parameters
    ----------
    window_size : int
        Number of intervals kept (0 keeps them all).

    """

    def __init__(self, window_size: int = DEFAULT_WINDOW_SIZE):
        self.window_size = window_size
        self._last_ns = None
        self._intervals = []
        self._last_printed_ns = None

    def add(self, stamp_ns: int) -> None:
        """One message arrived at ``stamp_ns`` (nanoseconds, monotonic)."""
        if self._last_ns is not None and stamp_ns >= self._last_ns:
            self._intervals.append(stamp_ns - self._last_ns)
            if self.window_size and len(self._intervals) > self.window_size:
                del self._intervals[0]
        elif self._last_ns is not None:
            self._intervals = []
        self._last_ns = stamp_ns

    def statistics(self):
        """``(rate Hz, min s, max s, std dev s, window)`` of the kept intervals, or None."""
        if not self._intervals:
            return None
        n = len(self._intervals)
        mean = sum(self._intervals) / n
        rate = 1e9 / mean if mean > 0 else 0.0
        std = math.sqrt(sum((x - mean) ** 2 for x in self._intervals) / n)
        return (rate, min(self._intervals) * 1e-9, max(self._intervals) * 1e-9, std * 1e-9, n)

    def report(self):
        """Return the text to print now (at most once per second of message time), or None."""
        if not self._intervals:
            return None
        if self._last_printed_ns is None:
            self._last_printed_ns = self._last_ns
            return None
        if self._last_ns < self._last_printed_ns + 1_000_000_000:
            return None
        self._last_printed_ns = self._last_ns
        return format_rate(*self.statistics())


def format_rate(rate, min_delta, max_delta, std_dev, window) -> str:
    """Format the two lines ros2 topic hz prints."""
    return (f'average rate: {rate:.3f}\n\tmin: {min_delta:.3f}s max: {max_delta:.3f}s '
            f'std dev: {std_dev:.5f}s window: {window}')


class HzVerb(VerbExtension):
    """Print the average publishing rate to screen."""

    def add_arguments(self, parser, cli_name):
        parser.add_argument('topic_name',
                            help="Name of the ROS topic to listen to (e.g. '/chatter')")
        parser.add_argument('--window', '-w', dest='window_size', type=non_negative_int,
                            default=DEFAULT_WINDOW_SIZE, metavar='WINDOW',
                            help='window size, in # of messages, for calculating rate '
                                 f'(default: {DEFAULT_WINDOW_SIZE})')
        parser.add_argument('--wall-time', dest='use_wtime', action='store_true',
                            help='calculates rate using wall time (always the case here)')
        add_refused_filter_argument(parser)

    def main(self, *, parser, args):
        from rclpy.qos import qos_profile_sensor_data
        refuse_filter(args)
        with cli_node() as node:
            topic = resolve_topic_name(node, args.topic_name)
            try:
                type_name = wait_for_topic_type(
                    node, topic, warn=lambda text: print(text, file=sys.stderr))
            except ValueError as exc:
                raise UsageError(str(exc)) from None
            if type_name is None:
                return 0
            stats = RateStatistics(args.window_size)
            node.create_subscription(get_message_class(type_name), topic,
                                     lambda msg: stats.add(time.monotonic_ns()),
                                     qos_profile_sensor_data)

            def print_when_due():
                text = stats.report()
                if text is not None:
                    print(text, flush=True)
                return False
            spin_until(node, print_when_due, timeout=None, poll=0.1)
        return 0
