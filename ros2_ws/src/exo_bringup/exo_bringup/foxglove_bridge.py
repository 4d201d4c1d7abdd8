"""
The live bridge: the graph's topics over the Foxglove WebSocket protocol (foxglove-sdk).

``ros2 run exo_bringup foxglove_bridge [--ros-args -p port:=8765 -p rate_hz:=100.0]``, then open
``ws://127.0.0.1:8765`` in Foxglove or Lichtblick (subprotocol ``foxglove.sdk.v1``).

* **Topics** (parameter ``topics``, default: the graph's): the topics of
  :mod:`exo_graph.contract` (types known in advance), plus every other topic discovered on the
  domain by the end of the discovery wait (``discovery_timeout`` s, ended early once the
  simulator's ``/clock`` is seen and the topics seen stay the same for a discovery period). A
  topic named in ``topics`` that is neither in the contract nor discovered within the wait is a
  usage error (one line, exit 2). Every channel is created before the server starts: a channel
  added after a client connected was not always subscribable (foxglove-sdk 0.30.3).
* **Messages**: the CDR bytes as DDS delivered them (raw subscriptions, never deserialized),
  with the ``ros2msg`` schema that rosbag2 writes into a bag
  (:func:`exo_bag.interfaces.message_definition`: the same text live and recorded, so a layout
  made on a bag reads the live stream), logged with the publisher's source timestamp.
* **Cost, and the graph's hot path:** a topic is subscribed in ROS only while a client subscribes
  to its channel (``Channel.has_sinks``), on a node that no executor spins, with a reader of
  depth 1 (best effort and volatile for the per-step 1 kHz topics, so the graph's writers wait
  for no acknowledgement of ours; reliable and transient-local, like their writers, for the
  latched ones). A timer at ``rate_hz`` (every :data:`IDLE_POLL_S` while no client subscribes
  to anything) takes the newest sample of each subscribed topic and logs it: at most
  ``rate_hz`` messages a second per topic, decimated before anything reaches Python (DDS keeps
  only the newest sample between two takes), so the bridge's Python work does not grow with the
  input rate. DDS's delivery of every sample to the bridge's reader does (about 2.5 % of a core
  per subscribed 1 kHz topic here: benchmarks/bench_bridge.py). A slow client cannot block
  anything: ``Channel.log`` only queues (the SDK keeps at most 1024 messages per client and
  drops the oldest).
* **Parameters** (the protocol's parameter capability): a client's get is answered from the
  ``rcl_interfaces`` parameter services of the graph's nodes (``list_parameters``,
  ``get_parameter_types``, ``get_parameters``), named ``/<node>.<parameter>`` as ROS's
  foxglove_bridge does, within :data:`PARAMETERS_TIMEOUT_S` (the SDK holds that client's stream
  meanwhile; other clients are not held).
  Get only: a set is refused (the current values are sent back, and a warning status): a
  WebSocket client is not authenticated, and a set would reach the controllers' live gains.
* **Client publish** (``client_publish``, default false): refused unless enabled (the capability
  is then not advertised, and the SDK answers a client's advertise with an error status). Enabled,
  a client may publish CDR on a topic with its advertised type (a topic of the graph only with
  the graph's type), with the graph's QoS for the graph's topics.
* **Exposure**: ``host`` defaults to 127.0.0.1; any other address is the user's choice and is
  logged as a warning naming what it exposes (no authentication, no TLS: docs/security.md).

Shutdown: SIGINT/SIGTERM end the process with exit 0. foxglove-sdk's ``WebSocketServer.stop``
never returns while a client that stopped reading still has a full queue (seen: > 70 s), so the
server is stopped on a thread given :data:`STOP_TIMEOUT_S`; the process then ends anyway
(:func:`exo_graph.runtime.run_nodes`).
"""

from __future__ import annotations

import ipaddress
import math
import sys
import threading
import time
from typing import Dict, List, Optional, Sequence, Tuple

import foxglove
from foxglove.websocket import Capability, ServerListener
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rcl_interfaces.srv import GetParameters, GetParameterTypes, ListParameters
from rclpy.exceptions import (InvalidParameterTypeException, InvalidTopicNameException,
                              ParameterUninitializedException)
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.validate_full_topic_name import validate_full_topic_name

from exo_bag.errors import BagError
from exo_bag.interfaces import full_type, message_class, message_definition, split_type
from exo_description.model import ACTUATED_JOINTS
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph.runtime import full_node_name, ProcessExit, run_entry, run_nodes
from exo_graph.throttle import shorten, Throttle

NODE_NAME = 'foxglove_bridge'
#: The node that holds the ROS subscriptions; no executor spins it (the poll timer takes).
TOPICS_NODE = '_foxglove_bridge_topics'
#: The node of the parameter clients and the client publishers (used from the SDK's threads).
CLIENTS_NODE = '_foxglove_bridge_clients'

DEFAULT_HOST = '127.0.0.1'
DEFAULT_PORT = 8765
DEFAULT_RATE_HZ = 100.0
#: The graph steps at 1 kHz: a faster poll would forward nothing more.
MAX_RATE_HZ = 1000.0
DEFAULT_DISCOVERY_S = 5.0
#: The poll timer's period while no client subscribes to anything (s): how soon a first
#: subscription is taken up. At ``rate_hz`` (100 Hz) an idle bridge's wake-ups alone slowed a
#: lockstep run on 2 cores by 7-9 % (benchmarks/bench_bridge.py).
IDLE_POLL_S = 0.25
#: How often the discovery wait looks at the graph (s).
DISCOVERY_PERIOD_S = 0.1
#: Wall seconds a client's parameter get may take in all (the SDK holds that client's stream).
PARAMETERS_TIMEOUT_S = 1.0
#: A parameter read (:class:`_NodeParameters`) without an answer for this long is dropped (s).
PARAMETERS_STALE_S = 10.0
#: Wall seconds given to ``WebSocketServer.stop`` at shutdown.
STOP_TIMEOUT_S = 2.0
#: Discovered topics that are never bridged (every node's own).
IGNORED_TOPICS = ('/rosout', '/parameter_events')
#: The parameter services the bridge calls, in the order it calls them.
SERVICES = {'list_parameters': ListParameters, 'get_parameter_types': GetParameterTypes,
            'get_parameters': GetParameters}
#: Message encodings a client may publish in (client_publish).
CLIENT_ENCODINGS = ('cdr',)

#: Topic -> (type, the graph's QoS) of every topic the contract names.
KNOWN_TOPICS: Dict[str, Tuple[str, QoSProfile]] = {
    **graph_qos.GRAPH_TOPICS,
    contract.SIM_STATUS_TOPIC: (contract.SIM_STATUS_TYPE, graph_qos.SIM_STATUS_QOS),
    contract.INTENTION_TOPIC: (contract.INTENTION_TYPE, graph_qos.INTENTION_QOS),
}

#: The reader of a per-step topic: the newest sample only, no acknowledgement to the writer.
LATEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
#: The reader of a latched topic: its last value, also when it was published before.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: A client publisher on a topic outside the contract.
CLIENT_PUBLISH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)


#: The contract's topics that carry a message every step (1 kHz).
PER_STEP_TOPICS = frozenset((
    contract.CLOCK_TOPIC, contract.JOINT_STATES_TOPIC, contract.TRUE_JOINT_STATES_TOPIC,
    contract.WEARER_TORQUE_TOPIC,
    *(contract.effort_command_topic(j) for j in ACTUATED_JOINTS),
    *(contract.controller_state_topic(j) for j in ACTUATED_JOINTS)))


def reader_qos(topic: str, publishers: Sequence = ()) -> QoSProfile:
    """
    Return the bridge's reader profile of ``topic``.

    A per-step topic (:data:`PER_STEP_TOPICS`) gets :data:`LATEST_QOS`; the contract's other
    topics (rare or latched: the reference chunks, the mode, the gain changes ...) keep their
    writers' reliability and durability, depth 1. A topic outside the contract gets
    :data:`LATCHED_QOS` when every publisher offers a reliable, transient-local writer
    (``publishers``: its ``TopicEndpointInfo``), else :data:`LATEST_QOS`.
    """
    if topic in PER_STEP_TOPICS:
        return LATEST_QOS
    if topic in KNOWN_TOPICS:
        profile = KNOWN_TOPICS[topic][1]
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=profile.reliability, durability=profile.durability)
    offered = [p.qos_profile for p in publishers]
    if offered and all(q.reliability == ReliabilityPolicy.RELIABLE
                       and q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered):
        return LATCHED_QOS
    return LATEST_QOS


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address, or ``localhost``) binds loopback only."""
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _declare(node: Node, name: str, default, description: str, dynamic: bool = False):
    """
    Declare a parameter and return its value; a value of the wrong type is a one-line error.

    ``default`` may be a ``Parameter.Type`` (no default: None when the command line does not
    set it).
    """
    try:
        node.declare_parameter(name, default, ParameterDescriptor(description=description,
                                                                  dynamic_typing=dynamic))
        return node.get_parameter(name).value
    except ParameterUninitializedException:
        return None
    except InvalidParameterTypeException as exc:
        raise ValueError(f'parameter {name}: {str(exc).split(": ")[0]}') from None


def _number(name: str, value, high: float, zero_ok: bool = False) -> float:
    """Return ``value`` as a float in (0, high] (``zero_ok``: [0, high]), else a ValueError."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) \
        and math.isfinite(float(value)) and float(value) <= high \
        and (float(value) >= 0.0 if zero_ok else float(value) > 0.0)
    if not ok:
        raise ValueError(f'parameter {name}: expected a number {">=" if zero_ok else ">"} 0 and '
                         f'<= {high:g}, got {value!r}')
    return float(value)


def message_type(type_name: str) -> str:
    """``pkg/msg/Name`` of a message type name (``pkg/Name`` too); BagError if it is not one."""
    if split_type(type_name)[1] != 'msg':
        raise BagError(f'{type_name}: not a message type (pkg/msg/Name)')
    return full_type(type_name)


class _Topic:
    """One bridged topic: its channel, its (lazy) ROS subscription, its counts."""

    __slots__ = ('name', 'type', 'msg_class', 'qos', 'channel', 'sub', 'forwarded')

    def __init__(self, name: str, type_name: str, msg_class, qos: QoSProfile, channel):
        self.name = name
        self.type = type_name
        self.msg_class = msg_class
        self.qos = qos
        self.channel = channel
        self.sub = None
        self.forwarded = 0


def _never(_data) -> None:  # pragma: no cover - no executor spins the topics node
    """Stand-in callback of the subscriptions the poll timer takes from."""


class _NodeParameters:
    """
    One node's parameters as last read, and the read in progress.

    A read is three calls, each started when the previous one has answered: ``list_parameters``,
    ``get_parameter_types`` (a declared parameter without a value has type NOT_SET, and one such
    name in a ``get_parameters`` request makes rclpy answer nothing at all), ``get_parameters`` of
    the names with a value. A read that has not finished when a client's get must answer goes on
    at the next get (its answers wait in DDS meanwhile); one without an answer for
    :data:`PARAMETERS_STALE_S` is dropped.
    """

    def __init__(self, clients: tuple):
        self.clients = clients
        #: name -> rcl_interfaces/ParameterValue, of the last complete read
        self.values: Dict[str, object] = {}
        self._stage = -1          # -1: no read in progress, else the index of the call
        self._future = None
        self._started = 0.0
        self._names: List[str] = []

    @property
    def reading(self) -> bool:
        """Whether a read is in progress."""
        return self._stage >= 0

    def ready(self) -> bool:
        """Whether the node's three services have been discovered."""
        return all(c.service_is_ready() for c in self.clients)

    def start(self) -> None:
        """Start a read (the services must be ready)."""
        self._call(0, ListParameters.Request())

    def _call(self, stage: int, request) -> None:
        self._stage, self._started = stage, time.monotonic()
        self._future = self.clients[stage].call_async(request)

    def advance(self) -> None:
        """Go on with the read in progress as far as the answers allow."""
        while self.reading:
            if not self._future.done():
                if time.monotonic() - self._started > PARAMETERS_STALE_S:
                    self._stage = -1
                return
            response = self._future.result()
            if response is None:
                self._stage = -1
            elif self._stage == 0:
                self._names = list(response.result.names)
                self._call(1, GetParameterTypes.Request(names=self._names))
            elif self._stage == 1:
                if len(response.types) != len(self._names):   # a name vanished meanwhile
                    self._stage = -1
                    return
                self._names = [n for n, t in zip(self._names, response.types)
                               if t != ParameterType.PARAMETER_NOT_SET]
                self._call(2, GetParameters.Request(names=self._names))
            else:
                if len(response.values) == len(self._names):
                    self.values = dict(zip(self._names, response.values))
                self._stage = -1


class ParameterBridge:
    """
    The graph nodes' parameters for the protocol's get (``rcl_interfaces`` services).

    Called from the SDK's threads; one request at a time (a lock), on a node of its own spun
    by a private executor while a request waits. Each get starts a fresh read of every node it
    concerns and answers, within the timeout, with each node's last complete read.
    """

    def __init__(self, node: Node, timeout_s: float = PARAMETERS_TIMEOUT_S):
        self.node = node
        self.timeout_s = timeout_s
        self.lock = threading.Lock()
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self._nodes: Dict[str, _NodeParameters] = {}

    def _nodes_with_parameters(self) -> List[str]:
        """Return the fully qualified names of the nodes that serve their parameters."""
        out = []
        for name, ns in self.node.get_node_names_and_namespaces():
            fqn = full_node_name(ns, name)
            services = {s for s, _ in self.node.get_service_names_and_types_by_node(name, ns)}
            if all(f'{fqn}/{s}' in services for s in SERVICES):
                out.append(fqn)
        return sorted(set(out))

    def _state(self, fqn: str) -> _NodeParameters:
        if fqn not in self._nodes:
            self._nodes[fqn] = _NodeParameters(tuple(
                self.node.create_client(srv, f'{fqn}/{name}') for name, srv in SERVICES.items()))
        return self._nodes[fqn]

    def prepare(self) -> None:
        """Create the clients of the nodes there are now (the first get then finds them ready)."""
        with self.lock:
            for fqn in self._nodes_with_parameters():
                self._state(fqn)

    def get(self, names: Sequence[str]) -> list:
        """
        Return ``foxglove.Parameter`` values of ``names`` (``/<node>.<parameter>``; [] = all).

        A node that has not answered yet is left out; a parameter declared without a value too.
        """
        with self.lock:
            deadline = time.monotonic() + self.timeout_s
            known = self._nodes_with_parameters()
            wanted: Dict[str, Optional[set]] = {}
            if names:
                for full in names:
                    fqn, dot, param = full.partition('.')
                    if dot and param and fqn in known:
                        wanted.setdefault(fqn, set()).add(param)
            else:
                wanted = dict.fromkeys(known)
            states = {fqn: self._state(fqn) for fqn in wanted}
            pending = set(states)      # each gets one read started by this get
            while True:
                for fqn in list(pending):
                    state = states[fqn]
                    state.advance()
                    if not state.reading and state.ready():
                        state.start()
                        pending.discard(fqn)
                if not pending and not any(st.reading for st in states.values()):
                    break
                if time.monotonic() >= deadline:
                    break
                self.executor.spin_once(timeout_sec=0.01)
                for state in states.values():
                    state.advance()
            out = []
            for fqn in sorted(states):
                for param, value in sorted(states[fqn].values.items()):
                    if wanted[fqn] is not None and param not in wanted[fqn]:
                        continue
                    converted = _to_foxglove(f'{fqn}.{param}', value)
                    if converted is not None:
                        out.append(converted)
            return out


def _to_foxglove(name: str, value):
    """Return a ``foxglove.Parameter`` of an ``rcl_interfaces/ParameterValue`` (None: not set)."""
    kind = value.type
    if kind == ParameterType.PARAMETER_NOT_SET:
        return None
    python = parameter_value_to_python(value)
    if kind == ParameterType.PARAMETER_DOUBLE:
        return foxglove.Parameter(name, value=float(python),
                                  type=foxglove.ParameterType.Float64)
    if kind == ParameterType.PARAMETER_DOUBLE_ARRAY:
        return foxglove.Parameter(name, value=[float(v) for v in python],
                                  type=foxglove.ParameterType.Float64Array)
    if kind == ParameterType.PARAMETER_BYTE_ARRAY:
        return foxglove.Parameter(name, value=b''.join(python),
                                  type=foxglove.ParameterType.ByteArray)
    if kind in (ParameterType.PARAMETER_BOOL_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY,
                ParameterType.PARAMETER_STRING_ARRAY):
        return foxglove.Parameter(name, value=list(python))
    return foxglove.Parameter(name, value=python)


class ClientPublish:
    """What a client advertises and sends: refused unless enabled, else published in ROS."""

    def __init__(self, node: Node, enabled: bool, log):
        self.node = node
        self.enabled = enabled
        self.log = log
        self.lock = threading.Lock()
        #: (client id, client channel id) -> (publisher, topic)
        self.channels: Dict[Tuple[int, int], tuple] = {}

    def advertise(self, client, channel) -> None:
        """Create the publisher of a client channel (or refuse it)."""
        topic, type_name = channel.topic, channel.schema_name
        if not self.enabled:
            self.log('warning', 'client publish refused',
                     f'client {client.id}: refusing to publish on {shorten(topic)}: '
                     'client_publish is false')
            return
        try:
            if channel.encoding not in CLIENT_ENCODINGS:
                raise ValueError(f'encoding {shorten(channel.encoding)} is not one of '
                                 f'{", ".join(CLIENT_ENCODINGS)}')
            validate_full_topic_name(topic)
            type_name = message_type(type_name)
            known = KNOWN_TOPICS.get(topic)
            existing = {t for name, types in self.node.get_topic_names_and_types()
                        if name == topic for t in types}
            if known is not None:
                existing.add(known[0])
            if existing and existing != {type_name}:
                raise ValueError(f'the topic has type {", ".join(sorted(existing))}')
            message_class(type_name)
        except (ValueError, BagError, InvalidTopicNameException) as exc:
            self.log('warning', 'client advertise refused',
                     f'client {client.id}: refusing {shorten(topic)} ({shorten(type_name)}): '
                     f'{shorten(str(exc))}')
            return
        qos = known[1] if known is not None else CLIENT_PUBLISH_QOS
        with self.lock:
            publisher = self.node.create_publisher(message_class(type_name), topic, qos)
            self.channels[(client.id, channel.id)] = (publisher, topic)
        self.log('info', 'client publishes',
                 f'client {client.id} publishes on {topic} ({type_name}, {channel.encoding})')

    def unadvertise(self, client, channel_id: int) -> None:
        """Destroy the publisher of a client channel."""
        with self.lock:
            entry = self.channels.pop((client.id, channel_id), None)
            if entry is not None:
                self.node.destroy_publisher(entry[0])

    def data(self, client, channel_id: int, data: bytes) -> None:
        """Publish one message of a client channel."""
        with self.lock:
            entry = self.channels.get((client.id, channel_id))
        if entry is None:
            if not self.enabled:
                self.log('warning', 'client publish refused',
                         f'client {client.id}: refusing a message: client_publish is false')
            return
        publisher, topic = entry
        try:
            if len(data) < 4 or data[:2] not in (b'\x00\x01', b'\x00\x00'):
                raise ValueError('not CDR (no encapsulation header 00 01 or 00 00)')
            publisher.publish(bytes(data))
        except Exception as exc:  # noqa: BLE001 - a client's bad message: logged, refused
            self.log('warning', 'bad client message',
                     f'client {client.id}: refusing a message on {topic}: '
                     f'{shorten(str(exc))}')


class _Listener(ServerListener):
    """The SDK's callbacks (its threads): no exception gets back into the SDK."""

    def __init__(self, bridge: 'FoxgloveBridge'):
        self.bridge = bridge

    def on_subscribe(self, client, channel) -> None:
        self.bridge.log('info', f'subscribe {channel.topic}',
                        f'client {client.id} subscribed to {channel.topic}')

    def on_client_advertise(self, client, channel) -> None:
        self.bridge.guarded(self.bridge.client_publish.advertise, client, channel)

    def on_client_unadvertise(self, client, client_channel_id) -> None:
        self.bridge.guarded(self.bridge.client_publish.unadvertise, client, client_channel_id)

    def on_message_data(self, client, client_channel_id, data) -> None:
        self.bridge.guarded(self.bridge.client_publish.data, client, client_channel_id, data)

    def on_get_parameters(self, client, param_names, request_id=None) -> list:
        return self.bridge.guarded(self.bridge.parameters.get, list(param_names)) or []

    def on_set_parameters(self, client, parameters, request_id=None) -> list:
        names = [p.name for p in parameters]
        self.bridge.log('warning', 'set parameters refused',
                        f'client {client.id}: refusing to set {len(names)} parameter(s) '
                        f'({shorten(", ".join(names))}): the bridge serves parameters read-only')
        server = self.bridge.server
        if server is not None:
            server.publish_status('foxglove_bridge: parameters are read-only here; nothing was '
                                  'set', foxglove.StatusLevel.Warning)
        return self.bridge.guarded(self.bridge.parameters.get, names) or []


class FoxgloveBridge(Node):
    """Thin adapter: parameters, discovery, the WebSocket server and the poll timer."""

    def __init__(self, exit_: ProcessExit):
        super().__init__(NODE_NAME)
        self._exit = exit_
        self._throttle = Throttle(1.0)
        self._log_lock = threading.Lock()
        self.host = _declare(self, 'host', DEFAULT_HOST,
                             'address the WebSocket server binds (default loopback only; '
                             'any other exposes the bridged topics and parameters)')
        self.port = _declare(self, 'port', DEFAULT_PORT,
                             'TCP port of the WebSocket server (0: any free port)')
        topics = _declare(self, 'topics', Parameter.Type.STRING_ARRAY,
                          "topics to bridge ([]: the graph's, discovered)")
        if topics is None:  # not set: an empty string array (a value, for parameter clients)
            self.set_parameters([Parameter('topics', Parameter.Type.STRING_ARRAY, [])])
        self.rate_hz = _number('rate_hz', _declare(
            self, 'rate_hz', DEFAULT_RATE_HZ, 'per-topic forwarding rate (Hz, > 0): the newest '
            'sample of each subscribed topic, rate_hz times a second', dynamic=True),
            MAX_RATE_HZ)
        self.publish_enabled = _declare(self, 'client_publish', False,
                                        'let WebSocket clients publish on ROS topics')
        self.discovery_timeout = _declare(
            self, 'discovery_timeout', DEFAULT_DISCOVERY_S, 'wall seconds of the discovery wait '
            'before the server starts (a named topic not found by then is an error)',
            dynamic=True)
        if not isinstance(self.host, str) or not self.host.strip():
            raise ValueError(f'parameter host: expected an address, got {self.host!r}')
        if isinstance(self.port, bool) or not isinstance(self.port, int) \
                or not 0 <= self.port <= 65535:
            raise ValueError(f'parameter port: expected 0..65535, got {self.port!r}')
        self.discovery_timeout = _number('discovery_timeout', self.discovery_timeout, 3600.0,
                                         zero_ok=True)
        self.requested = self._topic_names(topics)
        self.topics: List[_Topic] = []
        self.server = None
        self._topics_node = Node(TOPICS_NODE, start_parameter_services=False,
                                 enable_rosout=False)
        self._clients_node = Node(CLIENTS_NODE, start_parameter_services=False,
                                  enable_rosout=False)
        self.parameters = ParameterBridge(self._clients_node)
        self.client_publish = ClientPublish(self._clients_node, self.publish_enabled, self.log)
        self._deadline = time.monotonic() + self.discovery_timeout
        self._last_discovered: Optional[set] = None
        self._poll_timer = None
        self._discovery_timer = self.create_timer(DISCOVERY_PERIOD_S, self._discover)

    @staticmethod
    def _topic_names(topics) -> Optional[List[str]]:
        if not topics:
            return None
        out = []
        for topic in topics:
            name = topic if topic.startswith('/') else '/' + topic
            try:
                validate_full_topic_name(name)
            except InvalidTopicNameException as exc:
                raise ValueError(f'parameter topics: {shorten(topic)} is not a topic name: '
                                 f'{str(exc).splitlines()[0]}') from None
            if name not in out:
                out.append(name)
        return out

    # -- logging from any thread -------------------------------------------------------------

    def log(self, level: str, cause: str, line: str) -> None:
        """Log ``line`` at ``level``, at most once a second per ``cause`` (any thread)."""
        with self._log_lock:
            text = self._throttle.text(cause, line)
        if text is None:
            return
        # one call site per severity: rclpy refuses a severity that changes between calls
        if level == 'info':
            self.get_logger().info(text)
        elif level == 'warning':
            self.get_logger().warning(text)
        else:
            self.get_logger().error(text)

    def guarded(self, fn, *args):
        """Call ``fn`` for the SDK; an unexpected error is logged (throttled), not raised."""
        try:
            return fn(*args)
        except Exception as exc:  # noqa: BLE001 - the SDK would only print it
            self.log('error', f'callback {fn.__name__}',
                     f'{fn.__name__}: {type(exc).__name__}: {shorten(str(exc))}')
            return None

    # -- discovery, then the channels, then the server ---------------------------------------

    def _discovered(self) -> Dict[str, List[str]]:
        return {name: types for name, types in self.get_topic_names_and_types()
                if name not in IGNORED_TOPICS and not name.startswith('/_')}

    def _discover(self) -> None:
        discovered = self._discovered()
        waiting = time.monotonic() < self._deadline
        if self.requested is None:
            # the simulator is up (its /clock), and the topics seen did not change in a period
            settled = bool(self.get_publishers_info_by_topic(contract.CLOCK_TOPIC)) and \
                set(discovered) == self._last_discovered
            self._last_discovered = set(discovered)
            if waiting and not settled:
                return
            names = list(KNOWN_TOPICS) + sorted(t for t in discovered if t not in KNOWN_TOPICS)
        else:
            unknown = [t for t in self.requested if t not in KNOWN_TOPICS and t not in discovered]
            if unknown and waiting:
                return
            if unknown:
                self._fail(f'parameter topics: {", ".join(shorten(t) for t in unknown)}: no such '
                           f'topic on ROS_DOMAIN_ID {self.context.get_domain_id()} after '
                           f'{self.discovery_timeout:g} s of discovery (and not a topic of the '
                           "graph's contract)")
                return
            names = self.requested
        self._discovery_timer.cancel()
        self.destroy_timer(self._discovery_timer)
        try:
            self._start(names, discovered)
        except ValueError as exc:
            self._fail(str(exc))

    def _fail(self, line: str) -> None:
        print(f'error: {line}', file=sys.stderr, flush=True)
        self._exit.request(2)

    def _resolve(self, name: str, discovered: Dict[str, List[str]]) -> Optional[str]:
        """Return the type of topic ``name`` (None: several types on it, logged)."""
        if name in KNOWN_TOPICS:
            return KNOWN_TOPICS[name][0]
        types = discovered.get(name, [])
        if len(types) != 1:
            self.get_logger().warning(f'{name}: not bridged: it has {len(types)} types '
                                      f'({", ".join(types)})')
            return None
        return types[0]

    def _start(self, names: Sequence[str], discovered: Dict[str, List[str]]) -> None:
        explicit = self.requested is not None
        for name in names:
            type_name = self._resolve(name, discovered)
            if type_name is None:
                if explicit:
                    raise ValueError(f'parameter topics: {name}: has several types')
                continue
            try:
                text = message_definition(type_name)
                msg_class = message_class(type_name)
            except (ValueError, BagError) as exc:
                if explicit:
                    raise ValueError(f'parameter topics: {name}: {exc}') from None
                self.get_logger().warning(f'{name}: not bridged: {exc}')
                continue
            channel = foxglove.Channel(name, schema=foxglove.Schema(
                name=type_name, encoding='ros2msg', data=text.encode('utf-8')),
                message_encoding='cdr')
            qos = reader_qos(name, self.get_publishers_info_by_topic(name))
            self.topics.append(_Topic(name, type_name, msg_class, qos, channel))
        capabilities = [Capability.Parameters]
        encodings = None
        if self.publish_enabled:
            capabilities.append(Capability.ClientPublish)
            encodings = list(CLIENT_ENCODINGS)
        try:
            self.server = foxglove.start_server(
                name='exo foxglove_bridge', host=self.host, port=self.port,
                capabilities=capabilities, supported_encodings=encodings,
                server_listener=_Listener(self))
        except Exception as exc:  # noqa: BLE001 - the SDK raises RuntimeError or its own
            raise ValueError(f'parameters host, port: cannot serve on {self.host}:{self.port}: '
                             f'{shorten(str(exc))}') from None
        for line in self._exposure(self.server.port):
            self.get_logger().warning(line)
        self.parameters.prepare()
        #: whether a client subscribes to any channel (the poll timer then runs at rate_hz)
        self._serving = False
        self._poll_timer = self.create_timer(IDLE_POLL_S, self._poll)
        self.get_logger().info(
            f'serving {len(self.topics)} topics on ws://{self._url_host()}:{self.server.port} '
            f'(foxglove.sdk.v1); at most {self.rate_hz:g} messages/s per topic; parameters: '
            f'get only; client publish: {"on" if self.publish_enabled else "off"}')

    def _url_host(self) -> str:
        return f'[{self.host}]' if ':' in self.host else self.host

    def _exposure(self, port: int) -> List[str]:
        lines = []
        if not is_loopback(self.host):
            what = "reads every bridged topic and every graph node's parameters"
            if self.publish_enabled:
                what += ', and publishes on any ROS topic (client_publish is true)'
            lines.append(f'host {self.host}: the WebSocket server listens beyond loopback: anyone '
                         f'who can reach {self._url_host()}:{port} {what}; no '
                         'authentication, no TLS (docs/security.md)')
        if self.publish_enabled:
            lines.append('client_publish is true: any WebSocket client of this server may '
                         'publish on any ROS topic of the graph')
        return lines

    # -- the hot path: one take per subscribed topic per period ------------------------------

    def _poll(self) -> None:
        served = False
        for topic in self.topics:
            if not topic.channel.has_sinks():
                if topic.sub is not None:
                    self._topics_node.destroy_subscription(topic.sub)
                    topic.sub = None
                continue
            served = True
            sub = topic.sub
            if sub is None:
                topic.sub = self._topics_node.create_subscription(
                    topic.msg_class, topic.name, _never, topic.qos, raw=True)
                continue
            # every reader has depth 1: one take gives the newest sample (or None)
            with sub.handle:
                newest = sub.handle.take_message(sub.msg_type, True)
            if newest is not None:
                data, info = newest
                stamp = info.get('source_timestamp') or time.time_ns()
                topic.channel.log(data, log_time=stamp)
                topic.forwarded += 1
        if served != self._serving:
            # at rate_hz while a client subscribes to something, else at IDLE_POLL_S
            self._serving = served
            self._poll_timer.timer_period_ns = int(
                (1e9 / self.rate_hz) if served else IDLE_POLL_S * 1e9)

    # -- shutdown ------------------------------------------------------------------------------

    def close(self) -> None:
        """Stop the server (bounded: a stalled client can hold it) and report the counts."""
        if self.server is None:
            return
        stopper = threading.Thread(target=self.server.stop, daemon=True, name='foxglove stop')
        stopper.start()
        stopper.join(STOP_TIMEOUT_S)
        if stopper.is_alive():
            self.get_logger().warning(
                f'the WebSocket server did not stop within {STOP_TIMEOUT_S:g} s (a client that '
                'stopped reading holds it); exiting anyway')
        forwarded = sum(t.forwarded for t in self.topics)
        busy = [f'{t.name} {t.forwarded}' for t in self.topics if t.forwarded]
        self.get_logger().info(f'forwarded {forwarded} messages'
                               + (f' ({", ".join(busy)})' if busy else ''))


def build_nodes(args, exit_: ProcessExit) -> list:
    """Build the bridge's node (its helper nodes are not spun)."""
    return [FoxgloveBridge(exit_)]


def _on_shutdown(nodes) -> None:
    for node in nodes:
        node.close()


def main(args=None) -> int:
    """Entry point of ``foxglove_bridge``."""
    return run_nodes(build_nodes, args, on_shutdown=_on_shutdown)


def entry(args=None) -> int:
    """Console script: :func:`main` under :func:`exo_graph.runtime.run_entry`."""
    return run_entry('exo_bringup.foxglove_bridge:main', args)


if __name__ == '__main__':
    raise SystemExit(entry())
