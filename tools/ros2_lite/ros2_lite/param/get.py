"""``ros2 param get NODE NAME [--hide-type]``: ``Integer value is: 3`` and the like."""

from ros2_lite.graph import cli_node
from ros2_lite.param.api import add_node_arguments
from ros2_lite.param.api import format_get
from ros2_lite.param.api import ParameterClients
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import VerbExtension


class GetVerb(VerbExtension):
    """Get parameter."""

    def add_arguments(self, parser, cli_name):
        add_node_arguments(parser)
        parser.add_argument('parameter_name', help='Name of the parameter')
        parser.add_argument('--hide-type', action='store_true',
                            help='Hide the type information')

    def main(self, *, parser, args):
        with cli_node() as node:
            clients = ParameterClients(node, args.node_name, args.spin_time)
            values = clients.get_values([args.parameter_name])
            if not values:
                # undeclared, or declared without a value (statically typed, uninitialized)
                clients.require_declared(args.parameter_name, 'Parameter not set')
                raise RuntimeFailure(f"Parameter not set: '{args.parameter_name}' of node "
                                     f"'{clients.node_name}' has no value")
            if len(values) != 1:
                raise RuntimeFailure(f"'{clients.node_name}/get_parameters' answered "
                                     f'{len(values)} values for one parameter')
            line = format_get(values[0], hide_type=args.hide_type)
        print(line)
        return 0
