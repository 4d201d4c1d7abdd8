"""
The CLI's own ROS node and ROS graph queries (as ros2cli's DirectNode, without a daemon).

The node is hidden (``_ros2cli_<pid>``) so it does not show in ``ros2 node list``. Waiting
for the graph is done by spinning the node (which processes discovery) until a condition
holds or a deadline passes; nothing sleeps blindly.
"""

import contextlib
import os
import time

# Without a daemon every command discovers the graph from scratch. Fast DDS' localhost
# discovery here takes from 0 to ~2.5 s (endpoint discovery waits for the builtin
# heartbeats), so listing spins 3 s by default (ros2cli: 0.5 s, but it asks its daemon).
DEFAULT_SPIN_TIME = 3.0
# Waiting for a topic: say it is not there yet only after this long.
WARN_AFTER_S = 2.0
HIDDEN_NODE_PREFIX = '_'


def add_spin_time_argument(parser, default=DEFAULT_SPIN_TIME) -> None:
    """``--spin-time SECONDS``: how long to spin for discovery before answering."""
    parser.add_argument(
        '--spin-time', type=float, default=default, metavar='SECONDS',
        help=f'Spin time in seconds to wait for discovery (default: {default})')


@contextlib.contextmanager
def cli_node(node_name=None):
    """
    Provide an initialised rclpy context with one node; shut down on exit.

    Parameters
    ----------
    node_name : str, optional
        Default: the hidden ``_ros2cli_<pid>``.

    """
    import rclpy
    from ros2_lite.verb import UsageError
    dds = _project_dds()
    error = dds.profile_error() if dds is not None else None
    if error:
        raise UsageError(error)
    context = rclpy.context.Context()
    rclpy.init(args=['ros2'], context=context)
    node = None
    try:
        node = rclpy.create_node(node_name or f'_ros2cli_{os.getpid()}', context=context,
                                 start_parameter_services=False)
        error = dds.exposure_error(context.get_domain_id()) if dds is not None else None
        if error:
            raise UsageError(error)
        yield node
    finally:
        if node is not None:
            node.destroy_node()
        if context.ok():
            rclpy.shutdown(context=context)


def _project_dds():
    """
    Return the workspace's DDS checks (``exo_graph.dds``), or None outside the workspace.

    With the workspace sourced, the CLI checks the project's Fast DDS profile like every
    process of the graph: a profile Fast DDS cannot use would make it listen on every
    interface.
    """
    try:
        from exo_graph import dds
    except ImportError:
        return None
    return dds


def spin_for(node, seconds: float, executor=None) -> None:
    """
    Process the node's callbacks and discovery for ``seconds``.

    ``executor``: one that already has the node (a loop that spins many times, such as
    ``topic pub``'s, makes one and passes it; by default a new one for this call).
    """
    own = executor is None
    if own:
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
    deadline = time.monotonic() + max(0.0, seconds)
    try:
        while node.context.ok():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            executor.spin_once(timeout_sec=min(remaining, 0.1))
    finally:
        if own:
            executor.remove_node(node)


def spin_until(node, condition, timeout=None, poll=0.05):
    """
    Spin ``node`` until ``condition()`` returns a truthy value; return that value.

    Returns None when ``timeout`` seconds pass first (``timeout=None`` waits until the
    context is shut down, e.g. by Ctrl-C).
    """
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = None if timeout is None else time.monotonic() + timeout
    try:
        while node.context.ok():
            value = condition()
            if value:
                return value
            if deadline is not None and time.monotonic() >= deadline:
                return None
            step = poll if deadline is None else max(0.0, min(poll, deadline - time.monotonic()))
            executor.spin_once(timeout_sec=step)
    finally:
        executor.remove_node(node)
    return None


def is_hidden_name(name: str) -> bool:
    """Return True when a token of the name starts with ``_`` (ROS hidden topics and nodes)."""
    return any(token.startswith(HIDDEN_NODE_PREFIX) for token in name.split('/') if token)


def resolve_topic_name(node, topic: str) -> str:
    """Fully qualified topic name (relative names are in the CLI node's namespace ``/``)."""
    try:
        return node.resolve_topic_name(topic)
    except Exception:  # noqa: BLE001 - invalid names are reported by the caller's checks
        return topic if topic.startswith('/') else '/' + topic


def topic_types(node, topic: str) -> list:
    """Return the types of ``topic`` in the graph now (empty when unknown)."""
    for name, types in node.get_topic_names_and_types():
        if name == topic:
            return list(types)
    return []


def wait_for_topic_type(node, topic: str, timeout=None, warn=None):
    """
    Wait for the type of ``topic`` to appear in the graph; None after ``timeout``.

    ``warn(message)`` is called once if the topic is still not there after
    ``WARN_AFTER_S`` seconds (discovery takes a moment).

    Raises
    ------
    ValueError
        The topic has more than one type.

    """
    first_wait = WARN_AFTER_S if timeout is None else min(WARN_AFTER_S, timeout)
    types = spin_until(node, lambda: topic_types(node, topic), timeout=first_wait)
    if not types and (timeout is None or timeout > first_wait):
        if warn is not None:
            warn(f'WARNING: topic [{topic}] does not appear to be published yet')
        types = spin_until(node, lambda: topic_types(node, topic),
                           timeout=None if timeout is None else timeout - first_wait)
    if not types:
        return None
    if len(types) > 1:
        raise ValueError(f"topic '{topic}' has more than one type: {', '.join(types)}")
    return types[0]


# Waiting for a named node or topic: once it is there, its other endpoints (services,
# subscriptions) may still be arriving; the answer is given when the graph has not changed
# for this long (bounded by the verb's --spin-time).
SETTLE_S = 0.5
# Bound on discovering a named node or topic (the verbs that wait for one answer as soon as
# it is there): Fast DDS here sometimes needs its next participant announcement (~3 s).
DEFAULT_WAIT_S = 5.0
# Bound on one service call (a parameter service of a node that is busy or going away).
SERVICE_TIMEOUT_S = 10.0


def raise_if_shut_down(node) -> None:
    """
    Raise KeyboardInterrupt when the CLI's context was shut down while it waited.

    A shutdown (rclpy's signal handling, an external shutdown) ends a wait early: the verb
    must then stop (exit code 0) instead of reporting what it waited for as missing.
    """
    if not node.context.ok():
        raise KeyboardInterrupt


def add_wait_time_argument(parser, what: str, default=DEFAULT_WAIT_S) -> None:
    """``--spin-time SECONDS`` as a bound: how long to wait for ``what`` to be discovered."""
    parser.add_argument(
        '--spin-time', type=float, default=default, metavar='SECONDS',
        help=f'Wait at most this long for {what} to be discovered; the answer comes as soon '
             f'as it is there (default: {default})')


def absolute_node_name(name: str) -> str:
    """``'talker'`` -> ``'/talker'`` (node names on the command line may omit the ``/``)."""
    return name if name.startswith('/') else '/' + name


def split_node_name(full_name: str):
    """``'/ns/talker'`` -> ``('/ns', 'talker')``; ``'/talker'`` -> ``('/', 'talker')``."""
    namespace, _, name = absolute_node_name(full_name).rpartition('/')
    return namespace or '/', name


def full_node_name(name: str, namespace: str) -> str:
    """``/ns/name`` from a node's name and namespace."""
    return ('' if namespace == '/' else namespace.rstrip('/')) + '/' + name


def node_full_names(node, include_hidden=True) -> list:
    """Fully qualified names of the nodes in the graph now (with repeats, unsorted)."""
    return [full_node_name(name, namespace)
            for name, namespace in node.get_node_names_and_namespaces()
            if include_hidden or not is_hidden_name(name)]


def wait_for_node(node, full_name: str, timeout: float) -> int:
    """
    Spin until the node ``full_name`` is in the graph; return how many such nodes there are.

    Returns 0 when it is not discovered within ``timeout`` seconds.
    """
    full_name = absolute_node_name(full_name)
    count = spin_until(node, lambda: node_full_names(node).count(full_name), timeout=timeout)
    raise_if_shut_down(node)
    return count or 0


def wait_until_settled(node, snapshot, timeout: float, settle: float = SETTLE_S, ready=None):
    """
    Spin until ``snapshot()`` has returned the same value for ``settle`` seconds.

    With ``ready``, the settling starts only once ``ready(value)`` is true (e.g. a node's
    endpoints have started to arrive). Returns the last value, also when ``timeout`` seconds
    pass first (the graph was still changing: the answer is as complete as discovery got).
    """
    state = {'value': snapshot(), 'since': time.monotonic()}

    def settled():
        value = snapshot()
        now = time.monotonic()
        if value != state['value'] or (ready is not None and not ready(value)):
            state['value'], state['since'] = value, now
        return now - state['since'] >= settle
    spin_until(node, settled, timeout=max(timeout, settle))
    raise_if_shut_down(node)
    return state['value']


def wait_for_service(node, client, timeout: float) -> bool:
    """Spin until the server of ``client`` is available; False after ``timeout`` seconds."""
    ready = bool(spin_until(node, client.service_is_ready, timeout=timeout))
    raise_if_shut_down(node)
    return ready


def call_service(node, client, request, timeout: float = SERVICE_TIMEOUT_S):
    """
    Call the service of ``client`` and spin until the response; return it.

    Raises
    ------
    TimeoutError
        No response within ``timeout`` seconds (the call is cancelled).
    RuntimeError
        The call failed (the exception of the future, as text).

    """
    future = client.call_async(request)
    spin_until(node, future.done, timeout=timeout)
    raise_if_shut_down(node)
    if not future.done():
        client.remove_pending_request(future)
        raise TimeoutError(f"no response from '{client.service_name}' within {timeout:g} s")
    if future.exception() is not None:
        raise RuntimeError(f"calling '{client.service_name}' failed: {future.exception()}")
    return future.result()
