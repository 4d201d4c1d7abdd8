"""
``ros2 param set NODE NAME VALUE``: ``Set parameter successful`` or the node's reason.

VALUE is read as YAML, never evaluated (see :func:`parameter_value_from_string`). When the
node refuses (a wrong type, a value its callback rejects) ``Setting parameter failed:
<reason>`` goes to stderr and the exit code is 1; a parameter the node does not declare is a
usage error (exit 2).
"""

import sys

from ros2_lite.graph import cli_node
from ros2_lite.param.api import add_node_arguments
from ros2_lite.param.api import parameter_value_from_string
from ros2_lite.param.api import ParameterClients
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension


class SetVerb(VerbExtension):
    """Set parameter."""

    def add_arguments(self, parser, cli_name):
        add_node_arguments(parser)
        parser.add_argument('parameter_name', help='Name of the parameter')
        parser.add_argument('value', help='Value of the parameter (YAML: 3, 4.0, true, text, '
                                          '[1, 2] ...)')

    def main(self, *, parser, args):
        value = parameter_value_from_string(args.value)
        with cli_node() as node:
            clients = ParameterClients(node, args.node_name, args.spin_time)
            result = clients.set_value(args.parameter_name, value)
            if not result.successful and args.parameter_name not in clients.list_names():
                reason = f': {result.reason}' if result.reason else ''
                raise UsageError(f"Setting parameter failed: node '{clients.node_name}' has no "
                                 f"parameter '{args.parameter_name}'{reason}")
        if result.successful:
            print('Set parameter successful' + (f': {result.reason}' if result.reason else ''))
            return 0
        print('Setting parameter failed' + (f': {result.reason}' if result.reason else ''),
              file=sys.stderr)
        return 1
