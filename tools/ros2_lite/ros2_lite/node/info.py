"""
``ros2 node info NODE [--include-hidden] [--spin-time S]``: the node's endpoints.

``Subscribers:``, ``Publishers:``, ``Service Servers:``, ``Service Clients:``, ``Action
Servers:``, ``Action Clients:`` with ``name: type`` lines under each, as ros2cli prints them
(an empty section is a blank line). Hidden names (a token starting with ``_``) only with
``--include-hidden``. The node is waited for by discovery (at most ``--spin-time`` seconds),
then the answer waits until its endpoints stop changing.
"""

import sys

from ros2_lite.graph import absolute_node_name
from ros2_lite.graph import add_wait_time_argument
from ros2_lite.graph import cli_node
from ros2_lite.graph import is_hidden_name
from ros2_lite.graph import split_node_name
from ros2_lite.graph import wait_for_node
from ros2_lite.graph import wait_until_settled
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension

SECTIONS = ('Subscribers', 'Publishers', 'Service Servers', 'Service Clients',
            'Action Servers', 'Action Clients')

NONUNIQUE_WARNING = ('There are {count} nodes in the graph with the exact name '
                     '"{name}". You are seeing information about only one of them.')


def format_node_info(full_name: str, sections: dict) -> str:
    """Format ``ros2 node info``'s text; ``sections`` maps a section to ``[(name, [types])]``."""
    lines = [full_name]
    for section in SECTIONS:
        lines.append(f'  {section}:')
        entries = sections.get(section, [])
        if entries:
            lines.extend(f"    {name}: {', '.join(types)}" for name, types in entries)
        else:
            lines.append('')
    return '\n'.join(lines) + '\n'


def both_halves_discovered(sections: dict) -> bool:
    """
    Return True once the node's readers and its writers have started to arrive.

    Discovery brings a node's readers (subscriptions, service servers) and its writers
    (publishers, service clients) separately: an rclpy or rclcpp node has some of both
    (``/rosout``, its parameter services). A node that has only one half is shown after
    ``--spin-time``.
    """
    readers = sections.get('Subscribers') or sections.get('Service Servers')
    writers = sections.get('Publishers') or sections.get('Service Clients')
    return bool(readers and writers)


def node_sections(node, full_name: str, include_hidden=False) -> dict:
    """Return the endpoints of node ``full_name`` in the graph now, by section."""
    from rclpy.action.graph import get_action_client_names_and_types_by_node
    from rclpy.action.graph import get_action_server_names_and_types_by_node
    namespace, name = split_node_name(full_name)
    queries = {
        'Subscribers': node.get_subscriber_names_and_types_by_node,
        'Publishers': node.get_publisher_names_and_types_by_node,
        'Service Servers': node.get_service_names_and_types_by_node,
        'Service Clients': node.get_client_names_and_types_by_node,
        'Action Servers': lambda n, ns: get_action_server_names_and_types_by_node(node, n, ns),
        'Action Clients': lambda n, ns: get_action_client_names_and_types_by_node(node, n, ns),
    }
    sections = {}
    for section, query in queries.items():
        try:
            names_and_types = query(name, namespace)
        except Exception:  # noqa: BLE001 - the node left the graph between two queries
            names_and_types = []
        sections[section] = sorted(
            (topic, list(types)) for topic, types in names_and_types
            if include_hidden or not is_hidden_name(topic))
    return sections


class InfoVerb(VerbExtension):
    """Output information about a node."""

    def add_arguments(self, parser, cli_name):
        parser.add_argument('node_name', help='Fully qualified node name to request information')
        parser.add_argument('--include-hidden', action='store_true',
                            help='Display hidden topics, services, and actions as well')
        add_wait_time_argument(parser, 'the node')
        parser.add_argument('--no-daemon', action='store_true',
                            help='Accepted for compatibility (there is no daemon here)')

    def main(self, *, parser, args):
        full_name = absolute_node_name(args.node_name)
        with cli_node() as node:
            count = wait_for_node(node, full_name, args.spin_time)
            if not count:
                raise UsageError(f"Unable to find node '{full_name}' (not discovered within "
                                 f'{args.spin_time:g} s)')
            sections = wait_until_settled(
                node, lambda: node_sections(node, full_name, args.include_hidden),
                timeout=args.spin_time, ready=both_halves_discovered)
        if count > 1:
            print(NONUNIQUE_WARNING.format(count=count, name=full_name), file=sys.stderr)
        print(format_node_info(full_name, sections), end='')
        return 0
