"""
``ros2 param list [NODE] [--param-type] [--param-prefixes P ...] [--include-hidden-nodes]``.

With NODE: its parameter names, two spaces in, sorted. Without: every node that offers
parameter services (after spinning ``--spin-time`` for discovery), each as ``/node:`` and
its names below.
"""

import sys

from ros2_lite.graph import cli_node
from ros2_lite.graph import DEFAULT_SPIN_TIME
from ros2_lite.graph import DEFAULT_WAIT_S
from ros2_lite.graph import node_full_names
from ros2_lite.graph import raise_if_shut_down
from ros2_lite.graph import spin_for
from ros2_lite.param.api import add_node_arguments
from ros2_lite.param.api import parameter_type_string
from ros2_lite.param.api import ParameterClients
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import VerbExtension


def format_names(names, types=None) -> list:
    """``  name`` lines, or ``  name (type: integer)`` with ``types`` (name -> type string)."""
    if types is None:
        return [f'  {name}' for name in names]
    return [f'  {name} (type: {types.get(name, "not set")})' for name in names]


def _node_lines(clients, args) -> list:
    names = clients.list_names(args.param_prefixes)
    types = None
    if args.param_type:
        types = {d.name: parameter_type_string(d.type) for d in clients.describe(names)}
    return format_names(names, types)


class ListVerb(VerbExtension):
    """Output a list of available parameters."""

    def add_arguments(self, parser, cli_name):
        add_node_arguments(parser, optional=True)
        parser.add_argument('--param-prefixes', nargs='+', default=[], metavar='PREFIX',
                            help='Only list parameters with the provided prefixes')
        parser.add_argument('--param-type', action='store_true',
                            help='Print parameter types with parameter names')

    def main(self, *, parser, args):
        with cli_node() as node:
            if args.node_name:
                wait = DEFAULT_WAIT_S if args.spin_time is None else args.spin_time
                lines = _node_lines(ParameterClients(node, args.node_name, wait), args)
            else:
                if args.spin_time is None:
                    args.spin_time = DEFAULT_SPIN_TIME
                lines = self._all_nodes(node, args)
        for line in lines:
            print(line)
        return 0

    @staticmethod
    def _all_nodes(node, args) -> list:
        spin_for(node, args.spin_time)
        raise_if_shut_down(node)
        services = {name for name, _ in node.get_service_names_and_types()}
        lines = []
        for full_name in sorted(set(node_full_names(node, args.include_hidden_nodes))):
            if f'{full_name}/list_parameters' not in services:
                continue
            try:
                node_lines = _node_lines(ParameterClients(node, full_name, args.spin_time), args)
            except RuntimeFailure as exc:  # one node that went away does not stop the rest
                print(f"Exception while calling service of node '{full_name}': {exc}",
                      file=sys.stderr)
                continue
            lines.append(f'{full_name}:')
            lines.extend(node_lines)
        return lines
