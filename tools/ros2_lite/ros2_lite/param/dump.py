"""
``ros2 param dump NODE``: the node's parameters as a parameter file, on stdout.

``/node:`` / ``  ros__parameters:`` / the values, dotted names nested (``a.b: 1`` as
``a:`` / ``  b: 1``), as ros2cli writes it; redirect it to a file to load it later with
``--params-file``.
"""

import yaml

from ros2_lite.graph import cli_node
from ros2_lite.param.api import add_node_arguments
from ros2_lite.param.api import parameter_value
from ros2_lite.param.api import ParameterClients
from ros2_lite.stdio import data_stdout
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import VerbExtension

PARAMETER_SEPARATOR = '.'


def insert_nested(tree: dict, name: str, value) -> None:
    """Set ``tree['a']['b'] = value`` for the ``name`` ``'a.b'`` (dotted names nest)."""
    head, separator, rest = name.partition(PARAMETER_SEPARATOR)
    if separator:
        sub = tree.setdefault(head, {})
        if not isinstance(sub, dict):   # 'a' and 'a.b' both exist: keep the flat name
            tree[name] = value
            return
        insert_nested(sub, rest, value)
    else:
        tree[name] = value


def format_dump(node_name: str, names_and_values) -> str:
    """Format the YAML text of ``ros2 param dump`` for ``[(name, value)]``."""
    parameters = {}
    for name, value in names_and_values:
        insert_nested(parameters, name, value)
    return yaml.safe_dump({node_name: {'ros__parameters': parameters}},
                          default_flow_style=False)


class DumpVerb(VerbExtension):
    """Dump the parameters of a node to a yaml file."""

    def add_arguments(self, parser, cli_name):
        add_node_arguments(parser)

    def main(self, *, parser, args):
        with data_stdout() as out, cli_node() as node:
            clients = ParameterClients(node, args.node_name, args.spin_time)
            names = clients.list_names()
            values = clients.get_values(names) if names else []
            if len(values) != len(names):
                raise RuntimeFailure(f"'{clients.node_name}/get_parameters' answered "
                                     f'{len(values)} values for {len(names)} parameters '
                                     '(did the node change its parameters meanwhile?)')
            text = format_dump(clients.node_name,
                               [(name, parameter_value(value))
                                for name, value in zip(names, values)])
            print(text, file=out)
        return 0
