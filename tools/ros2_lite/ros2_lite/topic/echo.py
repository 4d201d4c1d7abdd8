"""
``ros2 topic echo TOPIC [TYPE] [--once] [--timeout S] [--field a.b] [--qos-* ...]``.

Prints each message as YAML followed by ``---`` (as ros2 topic echo). Without TYPE the type
is taken from the graph, waiting for the topic to appear. Without ``--qos-*`` options the
subscription adapts to the publishers (reliable / transient local when all of them are).
"""

import sys

from ros2_lite.graph import cli_node
from ros2_lite.graph import resolve_topic_name
from ros2_lite.graph import spin_until
from ros2_lite.graph import wait_for_topic_type
from ros2_lite.msg_utils import get_message_class
from ros2_lite.msg_utils import message_to_yaml
from ros2_lite.stdio import data_stdout
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension

DEFAULT_TRUNCATE_LENGTH = 128


def positive_float(text):
    import argparse
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"'{text}' must be positive")
    return value


def non_negative_int(text):
    import argparse
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"'{text}': value must be non-negative integer")
    return value


def add_refused_filter_argument(parser):
    parser.add_argument('--filter', dest='filter_expr', metavar='EXPR',
                        help='not supported here (it evaluates Python code)')


def refuse_filter(args):
    if getattr(args, 'filter_expr', None) is not None:
        raise UsageError('--filter is not supported: this ros2 never evaluates Python '
                         'expressions')


def parse_field(field: str, message_class) -> list:
    """``'a.b'`` -> ``['a', 'b']``, checked against the message type."""
    parts = [p for p in field.split('.') if p]
    if not parts:
        raise UsageError(f"Invalid field value '{field}'")
    value = message_class()
    for index, part in enumerate(parts):
        if not hasattr(value, '__slots__') or not hasattr(value, 'get_fields_and_field_types'):
            raise UsageError(f"Invalid field '{field}': '{'.'.join(parts[:index])}' has no "
                             'sub-fields')
        fields = value.get_fields_and_field_types()
        if part not in fields:
            raise UsageError(f"Invalid field '{field}': '{part}' is not one of "
                             f"{', '.join(fields)}")
        value = getattr(value, part)
    return parts


def choose_qos(node, topic, args):
    """Choose the subscription profile: the options if given, else adapted to the publishers."""
    from rclpy.qos import QoSDurabilityPolicy
    from rclpy.qos import QoSPresetProfiles
    from rclpy.qos import QoSReliabilityPolicy
    from ros2_lite.qos import copy_profile
    from ros2_lite.qos import qos_overrides_given
    from ros2_lite.qos import qos_profile_from_args
    if qos_overrides_given(args):
        return qos_profile_from_args(args)
    profile = copy_profile(QoSPresetProfiles.get_from_short_key(args.qos_profile))
    publishers = node.get_publishers_info_by_topic(topic)
    if not publishers:
        return profile
    reliable = sum(p.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE
                   for p in publishers)
    latched = sum(p.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL
                  for p in publishers)
    if reliable == len(publishers):
        profile.reliability = QoSReliabilityPolicy.RELIABLE
    else:
        if reliable:
            print('Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. '
                  'Falling back to QoSReliabilityPolicy.BEST_EFFORT as it will connect to all '
                  'publishers', file=sys.stderr)
        profile.reliability = QoSReliabilityPolicy.BEST_EFFORT
    if latched == len(publishers):
        profile.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
    else:
        if latched:
            print('Some, but not all, publishers are offering '
                  'QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling back to '
                  'QoSDurabilityPolicy.VOLATILE as it will connect to all publishers',
                  file=sys.stderr)
        profile.durability = QoSDurabilityPolicy.VOLATILE
    return profile


class EchoVerb(VerbExtension):
    """Output messages from a topic."""

    def add_arguments(self, parser, cli_name):
        from ros2_lite.qos import add_qos_arguments
        parser.add_argument('topic_name',
                            help="Name of the ROS topic to listen to (e.g. '/chatter')")
        parser.add_argument('message_type', nargs='?',
                            help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
        add_qos_arguments(parser, 'subscribe', 'sensor_data')
        parser.add_argument('--field', type=str, default=None,
                            help="Echo a selected field of a message. Use '.' to select "
                                 'sub-fields (e.g. --field pose.position)')
        parser.add_argument('--full-length', '-f', action='store_true',
                            help='Output all elements for arrays, bytes, and strings')
        parser.add_argument('--truncate-length', '-l', type=non_negative_int,
                            default=DEFAULT_TRUNCATE_LENGTH,
                            help='The length to truncate arrays, bytes, and strings to '
                                 f'(default: {DEFAULT_TRUNCATE_LENGTH})')
        parser.add_argument('--no-arr', action='store_true',
                            help="Don't print array fields of messages")
        parser.add_argument('--no-str', action='store_true',
                            help="Don't print string fields of messages")
        parser.add_argument('--flow-style', action='store_true',
                            help='Print collections in the flow style')
        parser.add_argument('--once', action='store_true',
                            help='Print the first message received and then exit.')
        parser.add_argument('--timeout', metavar='N', type=positive_float, default=None,
                            help='Set a timeout in seconds for waiting')
        parser.add_argument('--no-daemon', action='store_true',
                            help='Accepted for compatibility (there is no daemon here)')
        add_refused_filter_argument(parser)

    def main(self, *, parser, args):
        refuse_filter(args)
        truncate = None if args.full_length else args.truncate_length
        with data_stdout() as out, cli_node() as node:
            topic = resolve_topic_name(node, args.topic_name)
            if args.message_type is not None:
                try:
                    message_class = get_message_class(args.message_type)
                except ValueError as exc:
                    raise UsageError(str(exc)) from None
            else:
                try:
                    type_name = wait_for_topic_type(
                        node, topic, timeout=args.timeout,
                        warn=lambda text: print(text, file=sys.stderr))
                except ValueError as exc:
                    raise UsageError(f'{exc}: give the type to use') from None
                if type_name is None:
                    raise RuntimeFailure(f"Could not determine the type of topic '{topic}' "
                                         f'within {args.timeout} s')
                message_class = get_message_class(type_name)
            field = None if args.field is None else parse_field(args.field, message_class)
            received = []

            def on_message(msg):
                value = msg
                for part in field or []:
                    value = getattr(value, part)
                if hasattr(value, 'get_fields_and_field_types'):
                    text = message_to_yaml(value, truncate_length=truncate,
                                           no_arr=args.no_arr, no_str=args.no_str,
                                           flow_style=args.flow_style)
                    print(text, end='---\n', flush=True, file=out)
                else:
                    print(value, end='\n---\n', flush=True, file=out)
                received.append(True)

            node.create_subscription(message_class, topic, on_message,
                                     choose_qos(node, topic, args))
            if args.once:
                spin_until(node, lambda: received, timeout=args.timeout)
            else:
                spin_until(node, lambda: False, timeout=args.timeout)
        return 0
