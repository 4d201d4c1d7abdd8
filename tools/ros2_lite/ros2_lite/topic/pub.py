"""
``ros2 topic pub [--once | -t N] [-r RATE] [-w N] [--qos-* ...] TOPIC TYPE [VALUES]``.

VALUES is YAML (``"{data: fast}"``), loaded with ``yaml.safe_load`` into the message. With
``--once`` / ``--times`` the publisher first waits for a matching subscription (``-w``,
default 1 then), at most ``--max-wait-time-secs`` (default 5 s here; ros2cli waits without
limit), then publishes and stays alive ``--keep-alive`` seconds so the message is delivered.
"""

import sys
import time

import yaml

from ros2_lite.graph import cli_node
from ros2_lite.graph import spin_for
from ros2_lite.graph import spin_until
from ros2_lite.msg_utils import get_message_class
from ros2_lite.msg_utils import set_message_fields
from ros2_lite.msg_utils import SetFieldError
from ros2_lite.topic.echo import non_negative_int
from ros2_lite.topic.echo import positive_float
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension

DEFAULT_MAX_WAIT_S = 5.0


def build_message(message_type: str, values: str):
    """Build the message of ``message_type`` filled from the YAML text ``values``."""
    try:
        message_class = get_message_class(message_type)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    try:
        fields = yaml.safe_load(values)
    except yaml.YAMLError as exc:
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise UsageError(f'the values {values!r} are not valid YAML: {problem}') from None
    if fields is None:
        fields = {}
    if not isinstance(fields, dict):
        raise UsageError(f'The passed value needs to be a dictionary in YAML format, got '
                         f'{values!r}')
    msg = message_class()
    try:
        set_message_fields(msg, fields)
    except SetFieldError as exc:
        raise UsageError(str(exc)) from None
    return msg


class PubVerb(VerbExtension):
    """Publish a message to a topic."""

    def add_arguments(self, parser, cli_name):
        from ros2_lite.qos import add_qos_arguments
        parser.add_argument('topic_name',
                            help="Name of the ROS topic to publish to (e.g. '/chatter')")
        parser.add_argument('message_type',
                            help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
        parser.add_argument('values', nargs='?', default='{}',
                            help='Values to fill the message with in YAML format (e.g. '
                                 '"{data: Hello World}"), otherwise the message will be '
                                 'published with default values')
        parser.add_argument('-r', '--rate', metavar='N', type=positive_float, default=1.0,
                            help='Publishing rate in Hz (default: 1)')
        parser.add_argument('-p', '--print', metavar='N', type=non_negative_int, default=1,
                            help='Only print every N-th published message (0 = never, '
                                 'default: 1)')
        group = parser.add_mutually_exclusive_group()
        group.add_argument('-1', '--once', action='store_true',
                           help='Publish one message and exit')
        group.add_argument('-t', '--times', type=non_negative_int, metavar='N', default=0,
                           help='Publish this number of times and then exit')
        parser.add_argument('-w', '--wait-matching-subscriptions', type=non_negative_int,
                            metavar='N', default=None,
                            help='Wait until finding the specified number of matching '
                                 'subscriptions (default: 1 with --once or --times, else 0)')
        parser.add_argument('--max-wait-time-secs', type=positive_float, metavar='S',
                            default=DEFAULT_MAX_WAIT_S,
                            help='Longest wait for the matching subscriptions, then fail '
                                 f'(default: {DEFAULT_MAX_WAIT_S})')
        parser.add_argument('--keep-alive', metavar='S', type=positive_float, default=0.1,
                            help='Keep publishing node alive for S seconds after the last '
                                 'message (default: 0.1)')
        parser.add_argument('-n', '--node-name', default=None,
                            help='Name of the created publishing node')
        add_qos_arguments(parser, 'publish', 'default')

    def main(self, *, parser, args):
        from rclpy.executors import SingleThreadedExecutor
        from ros2_lite.qos import qos_profile_from_args
        msg = build_message(args.message_type, args.values)
        times = 1 if args.once else args.times
        wanted = args.wait_matching_subscriptions
        if wanted is None:
            wanted = 1 if times else 0
        profile = qos_profile_from_args(args)
        with cli_node(args.node_name) as node:
            publisher = node.create_publisher(type(msg), args.topic_name, profile)
            if wanted:
                print(f'Waiting for at least {wanted} matching subscription(s)...', flush=True)
                matched = spin_until(node, lambda: publisher.get_subscription_count() >= wanted,
                                     timeout=args.max_wait_time_secs)
                if not matched:
                    raise RuntimeFailure(
                        f'Timed out waiting for subscribers: expected {wanted} matching '
                        f'subscription(s) on {publisher.topic_name} within '
                        f'{args.max_wait_time_secs} s, found '
                        f'{publisher.get_subscription_count()}')
            print('publisher: beginning loop', flush=True)
            period = 1.0 / args.rate
            count = 0
            next_time = time.monotonic()
            # one executor for the whole loop (not a new one, with its guard conditions, at
            # every period)
            executor = SingleThreadedExecutor(context=node.context)
            executor.add_node(node)
            try:
                while node.context.ok():
                    publisher.publish(msg)
                    count += 1
                    if args.print and count % args.print == 0:
                        print(f'publishing #{count}: {msg!r}\n', flush=True)
                    if times and count >= times:
                        break
                    next_time += period
                    spin_for(node, next_time - time.monotonic(), executor)
                spin_for(node, args.keep_alive, executor)
            finally:
                executor.remove_node(node)
                executor.shutdown(timeout_sec=0)
        sys.stdout.flush()
        return 0
