"""``ros2 topic list [-t] [-c] [--include-hidden-topics] [--spin-time S]``."""

from ros2_lite.graph import add_spin_time_argument
from ros2_lite.graph import cli_node
from ros2_lite.graph import is_hidden_name
from ros2_lite.graph import spin_for
from ros2_lite.verb import VerbExtension


def format_topic_list(names_and_types, *, show_types=False, count=False,
                      include_hidden=False) -> list:
    """Format the lines ``ros2 topic list`` prints for ``[(name, [types])]`` (sorted by name)."""
    rows = sorted((name, list(types)) for name, types in names_and_types
                  if include_hidden or not is_hidden_name(name))
    if count:
        return [str(len(rows))]
    if show_types:
        return [f"{name} [{', '.join(types)}]" for name, types in rows]
    return [name for name, _ in rows]


class ListVerb(VerbExtension):
    """Output a list of available topics."""

    def add_arguments(self, parser, cli_name):
        add_spin_time_argument(parser)
        parser.add_argument('-t', '--show-types', action='store_true',
                            help='Additionally show the topic type')
        parser.add_argument('-c', '--count-topics', action='store_true',
                            help='Only display the number of topics discovered')
        parser.add_argument('--include-hidden-topics', action='store_true',
                            help='Consider hidden topics as well')

    def main(self, *, parser, args):
        with cli_node() as node:
            spin_for(node, args.spin_time)
            names_and_types = node.get_topic_names_and_types()
        for line in format_topic_list(names_and_types, show_types=args.show_types,
                                      count=args.count_topics,
                                      include_hidden=args.include_hidden_topics):
            print(line)
        return 0
