"""``ros2 node list [-a] [-c] [--spin-time S]``."""

from ros2_lite.graph import add_spin_time_argument
from ros2_lite.graph import cli_node
from ros2_lite.graph import full_node_name
from ros2_lite.graph import is_hidden_name
from ros2_lite.graph import spin_for
from ros2_lite.verb import VerbExtension


def format_node_list(names_and_namespaces, *, include_hidden=False, count=False) -> list:
    """Format the lines ``ros2 node list`` prints for ``[(name, namespace)]`` (sorted)."""
    names = sorted(full_node_name(name, namespace) for name, namespace in names_and_namespaces
                   if include_hidden or not is_hidden_name(name))
    return [str(len(names))] if count else names


class ListVerb(VerbExtension):
    """Output a list of available nodes."""

    def add_arguments(self, parser, cli_name):
        add_spin_time_argument(parser)
        parser.add_argument('-a', '--all', action='store_true',
                            help='Display all nodes even hidden ones')
        parser.add_argument('-c', '--count-nodes', action='store_true',
                            help='Only display the number of nodes discovered')

    def main(self, *, parser, args):
        with cli_node() as node:
            spin_for(node, args.spin_time)
            names = node.get_node_names_and_namespaces()
        for line in format_node_list(names, include_hidden=args.all, count=args.count_nodes):
            print(line)
        return 0
