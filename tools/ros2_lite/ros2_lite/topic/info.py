"""
``ros2 topic info TOPIC [-v|--verbose] [--spin-time S]``: type and endpoint counts.

``Type:``, ``Publisher count:``, ``Subscription count:`` as ros2cli prints them; with
``--verbose`` every endpoint follows its count (node, types, GID, QoS profile), the lines and
blank lines of ros2cli's layout. The topic is waited for by discovery (at most ``--spin-time``
seconds), then the answer waits until the topic's endpoints stop changing.
"""

from ros2_lite.graph import add_wait_time_argument
from ros2_lite.graph import cli_node
from ros2_lite.graph import raise_if_shut_down
from ros2_lite.graph import resolve_topic_name
from ros2_lite.graph import spin_until
from ros2_lite.graph import topic_types
from ros2_lite.graph import wait_until_settled
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension

# What the graph reports for an endpoint whose node it does not know (yet): rmw_dds_common.
UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'


def format_endpoint(info) -> str:
    """One endpoint's block (rclpy's ``TopicEndpointInfo`` text: ros2cli prints the same)."""
    return str(info)


def format_topic_info(types, publishers, subscriptions, verbose=False) -> str:
    """
    Format the text ``ros2 topic info`` prints.

    Parameters
    ----------
    types : list of str
        The topic's types.
    publishers, subscriptions : list
        The ``TopicEndpointInfo`` of each endpoint (only their number without ``verbose``).
    verbose : bool
        Print each endpoint, blank lines between the blocks.

    """
    line_end = '\n\n' if verbose else '\n'
    type_text = types[0] if len(types) == 1 else str(list(types))
    text = f'Type: {type_text}{line_end}'
    text += f'Publisher count: {len(publishers)}{line_end}'
    if verbose:
        text += ''.join(format_endpoint(info) + line_end for info in publishers)
    text += f'Subscription count: {len(subscriptions)}{line_end}'
    if verbose:
        text += ''.join(format_endpoint(info) + line_end for info in subscriptions)
    return text


def _endpoints(node, topic):
    def key(info):
        return (info.node_namespace, info.node_name, tuple(info.endpoint_gid))
    return (tuple(topic_types(node, topic)),
            tuple(sorted(node.get_publishers_info_by_topic(topic), key=key)),
            tuple(sorted(node.get_subscriptions_info_by_topic(topic), key=key)))


def _nodes_known(endpoints) -> bool:
    """Every endpoint has its node (the graph learns it after the endpoint, separately)."""
    _, publishers, subscriptions = endpoints
    return all(info.node_name != UNKNOWN_NODE_NAME for info in publishers + subscriptions)


class InfoVerb(VerbExtension):
    """Print information about a topic."""

    def add_arguments(self, parser, cli_name):
        parser.add_argument('topic_name',
                            help="Name of the ROS topic to get info (e.g. '/chatter')")
        parser.add_argument('--verbose', '-v', action='store_true',
                            help='Prints detailed information like the node name, node '
                                 'namespace, topic type, topic type hash, GUID, and QoS Profile '
                                 'of the publishers and subscribers to this topic')
        add_wait_time_argument(parser, 'the topic')
        parser.add_argument('--no-daemon', action='store_true',
                            help='Accepted for compatibility (there is no daemon here)')

    def main(self, *, parser, args):
        with cli_node() as node:
            topic = resolve_topic_name(node, args.topic_name)
            found = spin_until(node, lambda: topic_types(node, topic), timeout=args.spin_time)
            raise_if_shut_down(node)
            if not found:
                raise UsageError(f"Unknown topic '{topic}' (not discovered within "
                                 f'{args.spin_time:g} s)')
            types, publishers, subscriptions = wait_until_settled(
                node, lambda: _endpoints(node, topic), timeout=args.spin_time,
                ready=_nodes_known)
        if not types:   # it went away while the answer settled
            raise UsageError(f"Unknown topic '{topic}' (it left the graph)")
        print(format_topic_info(types, publishers, subscriptions, verbose=args.verbose), end='')
        return 0
