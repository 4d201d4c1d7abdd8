"""
What the ``ros2 param`` sub-verbs share: the node's parameter services, value conversions.

Every rclpy (and rclcpp) node offers ``<node>/list_parameters``, ``get_parameters``,
``set_parameters`` and ``describe_parameters`` (``rcl_interfaces/srv/...``); the sub-verbs call
them with clients of the CLI's own node. A named node is first waited for by discovery (at
most ``--spin-time`` seconds), then its service (as long again).
"""

import logging
import re

import yaml

from ros2_lite.graph import absolute_node_name
from ros2_lite.graph import call_service
from ros2_lite.graph import DEFAULT_SPIN_TIME
from ros2_lite.graph import DEFAULT_WAIT_S
from ros2_lite.graph import wait_for_node
from ros2_lite.graph import wait_for_service
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import UsageError

_logger = logging.getLogger(__name__)

INT64_MIN = -2 ** 63
INT64_MAX = 2 ** 63 - 1

# rcl_interfaces/msg/ParameterType constants (as numbers: no import of the messages here,
# so that `ros2 --help` stays fast).
NOT_SET, BOOL, INTEGER, DOUBLE, STRING, BYTE_ARRAY, BOOL_ARRAY, INTEGER_ARRAY, \
    DOUBLE_ARRAY, STRING_ARRAY = range(10)

TYPE_STRINGS = {
    BOOL: 'boolean', INTEGER: 'integer', DOUBLE: 'double', STRING: 'string',
    BYTE_ARRAY: 'byte array', BOOL_ARRAY: 'boolean array', INTEGER_ARRAY: 'integer array',
    DOUBLE_ARRAY: 'double array', STRING_ARRAY: 'string array', NOT_SET: 'not set',
}

# (label of `ros2 param get`, ParameterValue field) by type.
_GET_LABELS = {
    BOOL: ('Boolean value is:', 'bool_value'),
    INTEGER: ('Integer value is:', 'integer_value'),
    DOUBLE: ('Double value is:', 'double_value'),
    STRING: ('String value is:', 'string_value'),
    BYTE_ARRAY: ('Byte values are:', 'byte_array_value'),
    BOOL_ARRAY: ('Boolean values are:', 'bool_array_value'),
    INTEGER_ARRAY: ('Integer values are:', 'integer_array_value'),
    DOUBLE_ARRAY: ('Double values are:', 'double_array_value'),
    STRING_ARRAY: ('String values are:', 'string_array_value'),
}


def add_node_arguments(parser, *, optional=False) -> None:
    """Add the ``node_name`` argument, ``--include-hidden-nodes``, ``--spin-time``."""
    if optional:
        parser.add_argument('node_name', nargs='?', help='Name of the ROS node')
        parser.add_argument(
            '--spin-time', type=float, default=None, metavar='SECONDS',
            help=f'With a node: wait at most this long for it to be discovered (default: '
                 f'{DEFAULT_WAIT_S}); without: spin this long to discover the nodes '
                 f'(default: {DEFAULT_SPIN_TIME})')
    else:
        parser.add_argument('node_name', help='Name of the ROS node')
        parser.add_argument(
            '--spin-time', '--timeout', dest='spin_time', type=float, default=DEFAULT_WAIT_S,
            metavar='SECONDS',
            help='Wait at most this long for the node to be discovered, and as long again for '
                 f'its parameter service; the answer comes as soon as they are there (default: '
                 f'{DEFAULT_WAIT_S})')
    parser.add_argument('--include-hidden-nodes', action='store_true',
                        help='Consider hidden nodes as well')
    parser.add_argument('--no-daemon', action='store_true',
                        help='Accepted for compatibility (there is no daemon here)')


def parameter_type_string(parameter_type: int) -> str:
    """``'integer'``, ``'double array'`` ... as ``ros2 param list --param-type`` prints."""
    return TYPE_STRINGS.get(parameter_type, f'unknown type {parameter_type}')


def _plain(value):
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (str, bool, int, float)):
        return value
    items = list(value)
    # byte arrays come back as a sequence of one-byte ``bytes``
    return [item[0] if isinstance(item, bytes) and len(item) == 1 else _plain(item)
            for item in items]


def parameter_value(value_msg):
    """Return the Python value of an ``rcl_interfaces/msg/ParameterValue`` (arrays: lists)."""
    entry = _GET_LABELS.get(value_msg.type)
    if entry is None:
        return None
    return _plain(getattr(value_msg, entry[1]))


def format_get(value_msg, hide_type=False) -> str:
    """Format the line ``ros2 param get`` prints: ``Integer value is: 3`` (or ``3``)."""
    if value_msg.type == NOT_SET:
        return 'None' if hide_type else 'Parameter not set.'
    entry = _GET_LABELS.get(value_msg.type)
    if entry is None:
        raise RuntimeFailure(f"Unknown parameter type '{value_msg.type}'")
    value = parameter_value(value_msg)
    return str(value) if hide_type else f'{entry[0]} {value}'


_EXPONENT_FLOAT = re.compile(r'[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+')


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def parameter_value_from_string(text: str):
    """
    Guess the ``ParameterValue`` meant by a command-line value, as ``ros2 param set`` does.

    The text is read as YAML (``yaml.safe_load``; nothing is evaluated): ``true`` is a bool,
    ``3`` an integer, ``3.0`` / ``1e-3`` a double, ``[1, 2]`` an integer array, ``[1.5, 2]`` a
    double array, ``[a, b]`` a string array; anything else is the string as typed.

    Raises
    ------
    UsageError
        An integer outside int64.

    """
    from rcl_interfaces.msg import ParameterValue
    value = ParameterValue()
    try:
        loaded = yaml.safe_load(text)
    except yaml.YAMLError:
        loaded = text
    if isinstance(loaded, str) and _EXPONENT_FLOAT.fullmatch(loaded.strip()):
        loaded = float(loaded)   # YAML 1.1 wants a dot in `1.0e-3`: take `1e-3` too
    if isinstance(loaded, bool):
        value.type, value.bool_value = BOOL, loaded
    elif isinstance(loaded, int):
        _check_int64(loaded, text)
        value.type, value.integer_value = INTEGER, loaded
    elif isinstance(loaded, float):
        value.type, value.double_value = DOUBLE, loaded
    elif isinstance(loaded, list) and all(isinstance(v, bool) for v in loaded):
        value.type, value.bool_array_value = BOOL_ARRAY, loaded
    elif isinstance(loaded, list) and all(_is_number(v) and isinstance(v, int) for v in loaded):
        for item in loaded:
            _check_int64(item, text)
        value.type, value.integer_array_value = INTEGER_ARRAY, loaded
    elif isinstance(loaded, list) and all(_is_number(v) for v in loaded):
        value.type, value.double_array_value = DOUBLE_ARRAY, [float(v) for v in loaded]
    elif isinstance(loaded, list) and all(isinstance(v, str) for v in loaded):
        value.type, value.string_array_value = STRING_ARRAY, loaded
    else:
        value.type, value.string_value = STRING, text
    return value


def _check_int64(number: int, text: str) -> None:
    if not INT64_MIN <= number <= INT64_MAX:
        raise UsageError(f"the value '{text}' is out of the range of a 64-bit integer "
                         'parameter')


class ParameterClients:
    """
    The parameter services of one node, reached through the CLI node.

    Parameters
    ----------
    node : rclpy.node.Node
        The CLI's node.
    node_name : str
        The target node (``/ns/name``; a missing leading ``/`` is added).
    spin_time : float
        Bound, in seconds, on discovering the node, and again on reaching each service.

    Raises
    ------
    UsageError
        The node was not discovered within ``spin_time``.

    """

    def __init__(self, node, node_name: str, spin_time: float):
        self.node = node
        self.node_name = absolute_node_name(node_name)
        self.spin_time = spin_time
        self._clients = {}
        if not wait_for_node(node, self.node_name, spin_time):
            raise UsageError(f"Node not found: '{self.node_name}' (not discovered within "
                             f'{spin_time:g} s)')

    def call(self, service: str, srv_type, request):
        """Call ``<node>/<service>`` (e.g. ``'get_parameters'``, a ``srv_type``)."""
        client = self._clients.get(service)
        if client is None:
            client = self.node.create_client(srv_type, f'{self.node_name}/{service}')
            self._clients[service] = client
        if not wait_for_service(self.node, client, self.spin_time):
            raise RuntimeFailure(f"node '{self.node_name}' offers no service "
                                 f"'{self.node_name}/{service}' (not available within "
                                 f'{self.spin_time:g} s)')
        _logger.debug('calling %s/%s', self.node_name, service)
        try:
            return call_service(self.node, client, request)
        except (TimeoutError, RuntimeError) as exc:
            raise RuntimeFailure(str(exc)) from None

    def list_names(self, prefixes=()) -> list:
        """Sorted names of the node's parameters (under ``prefixes`` if given)."""
        from rcl_interfaces.srv import ListParameters
        request = ListParameters.Request(prefixes=list(prefixes))
        return sorted(self.call('list_parameters', ListParameters, request).result.names)

    def get_values(self, names) -> list:
        """Return the ``ParameterValue`` of each name; empty when one is not declared."""
        from rcl_interfaces.srv import GetParameters
        request = GetParameters.Request(names=list(names))
        return list(self.call('get_parameters', GetParameters, request).values)

    def describe(self, names) -> list:
        """Return the ``ParameterDescriptor`` of each name."""
        from rcl_interfaces.srv import DescribeParameters
        request = DescribeParameters.Request(names=list(names))
        return list(self.call('describe_parameters', DescribeParameters, request).descriptors)

    def set_value(self, name: str, value_msg):
        """Set one parameter; return its ``SetParametersResult``."""
        from rcl_interfaces.msg import Parameter
        from rcl_interfaces.srv import SetParameters
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value_msg)])
        results = self.call('set_parameters', SetParameters, request).results
        if len(results) != 1:
            raise RuntimeFailure(f"'{self.node_name}/set_parameters' answered "
                                 f'{len(results)} results for one parameter')
        return results[0]

    def require_declared(self, name: str, what: str) -> None:
        """Raise a :class:`UsageError` naming ``name`` when the node does not declare it."""
        if name not in self.list_names():
            raise UsageError(f"{what}: node '{self.node_name}' has no parameter '{name}'")
