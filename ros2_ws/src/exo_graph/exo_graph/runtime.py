"""
What every node executable of the graph shares: the executor, sim time, the main() idiom.

* :func:`make_executor`: ``rclpy.experimental.EventsExecutor`` where it imports (about 3x faster
  than the SingleThreadedExecutor for the graph's lockstep message pattern), else the
  SingleThreadedExecutor.
* :func:`sim_time_overrides`: this graph runs on sim time by default; ``-p use_sim_time:=false``
  (or a params file that sets it) still wins.
* :func:`run_nodes`: the ros2/examples idiom: ``rclpy.init`` in try/finally, the nodes spun on
  one executor until Ctrl-C (exit 0), an external shutdown (exit 0) or a node's
  :meth:`ProcessExit.request` (its exit code).
"""

from __future__ import annotations

import importlib
import signal
import sys
import threading
import traceback
from typing import Callable, List, Optional, Sequence

import yaml


def make_executor(context=None):
    """Make the fastest available executor (EventsExecutor, else SingleThreadedExecutor)."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # older rclpy
        EventsExecutor = None
    if EventsExecutor is not None:
        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


def declare_scenario(node, what: str):
    """
    Declare a node's ``scenario`` parameter and load the scenario it names.

    Parameters
    ----------
    node : rclpy.node.Node
        The node (its parameter ``scenario``, default ``rehab``).
    what : str
        What the node takes from the scenario (the parameter's description).

    Returns
    -------
    exo_description.scenario.Scenario
        The loaded scenario.

    Raises
    ------
    ValueError
        For an unknown scenario or a bad scenario file, naming the parameter (one line).

    """
    from rcl_interfaces.msg import ParameterDescriptor

    from exo_description.scenario import DEFAULT_SCENARIO, load_scenario
    node.declare_parameter('scenario', DEFAULT_SCENARIO, ParameterDescriptor(
        description=f'scenario (rehab | rehab_device | rehab_spastic | paper): {what}'))
    try:
        return load_scenario(node.get_parameter('scenario').value)
    except ValueError as exc:
        raise ValueError(f'parameter scenario: {exc}') from None


def declare_realtime(node, *, priority: int, cpus: Optional[Sequence[int]], what: str,
                     lock_memory: Optional[bool] = None,
                     receive_priority: Optional[int] = None) -> dict:
    """
    Declare a node's realtime-mode parameters and return them as keywords of realtime.apply.

    Parameters
    ----------
    node : rclpy.node.Node
        The node (parameters ``rt_priority``, ``cpus`` and, unless ``lock_memory`` is None,
        ``lock_memory``).
    priority : int
        Default SCHED_FIFO priority (0: none).
    cpus : sequence of int or None
        Default CPUs; None: no such parameter (the threads may run on any CPU).
    what : str
        What the settings apply to (``'the stepping thread'``), for the descriptions.
    lock_memory : bool, optional
        Default of ``lock_memory``; None: no such parameter.
    receive_priority : int, optional
        Default of ``rt_receive_priority``, the SCHED_FIFO priority of the process's DDS
        shared-memory receive threads (0: none); None: no such parameter.

    Returns
    -------
    dict
        ``priority``, ``cpus`` (and ``lock_memory``, ``receive_priority``), for
        :func:`exo_graph.realtime.apply`.

    Raises
    ------
    ValueError
        For a priority outside 0..99 (one line naming the parameter).

    """
    from rcl_interfaces.msg import ParameterDescriptor
    node.declare_parameter('rt_priority', int(priority), ParameterDescriptor(
        description=f'realtime mode: SCHED_FIFO priority of {what} (0: none)'))
    out = {'priority': int(node.get_parameter('rt_priority').value)}
    if cpus is not None:
        node.declare_parameter('cpus', [int(c) for c in cpus], ParameterDescriptor(
            description=f'realtime mode: CPUs {what} may run on ([]: any)'))
        out['cpus'] = [int(c) for c in node.get_parameter('cpus').value]
    if not 0 <= out['priority'] <= 99:
        raise ValueError(f'parameter rt_priority: expected 0..99, got {out["priority"]}')
    if lock_memory is not None:
        node.declare_parameter('lock_memory', bool(lock_memory), ParameterDescriptor(
            description='realtime mode: lock the process memory (mlockall)'))
        out['lock_memory'] = bool(node.get_parameter('lock_memory').value)
    if receive_priority is not None:
        node.declare_parameter('rt_receive_priority', int(receive_priority), ParameterDescriptor(
            description='realtime mode: SCHED_FIFO priority of the DDS shared-memory receive '
                        f'threads that deliver the input (on the CPUs of {what}; 0: none)'))
        out['receive_priority'] = int(node.get_parameter('rt_receive_priority').value)
        if not 0 <= out['receive_priority'] <= 99:
            raise ValueError(f'parameter rt_receive_priority: expected 0..99, got '
                             f'{out["receive_priority"]}')
    return out


def log_outcome(logger, ok: bool, text: str, *, failure: str = 'warning') -> None:
    """
    Log ``text`` at info when ``ok``, else as a warning (or ``failure='error'``).

    From two call sites: rclpy's logger refuses a severity that changes between calls from one
    line (``ValueError: Logger severity cannot be changed between calls``), which a
    ``(log.info if ok else log.warning)(text)`` line raises the first time both happen.
    """
    if ok:
        logger.info(text)
    elif failure == 'error':
        logger.error(text)
    else:
        logger.warning(text)


#: Exit status of a command whose standard output was closed (128 + SIGPIPE).
EXIT_STDOUT_CLOSED = 141


def quiet_when_stdout_closed(main: Callable) -> Callable:
    """
    Wrap a console script's ``main`` so that it ends quietly when its stdout is closed.

    ``experiment ... | head -3``: the reader goes away, the next write raises
    ``BrokenPipeError``. The wrapped ``main`` then points file descriptor 1 at ``/dev/null``
    (so that the interpreter's last flush does not print ``Exception ignored ...``) and returns
    :data:`EXIT_STDOUT_CLOSED`; nothing else changes (a node's logs go to stderr).
    """
    import functools

    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        try:
            code = main(*args, **kwargs)
            sys.stdout.flush()
            return code
        except BrokenPipeError:
            import os
            devnull = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(devnull, sys.stdout.fileno())
            finally:
                os.close(devnull)
            return EXIT_STDOUT_CLOSED
    return wrapped


def _ros_args(argv: Sequence[str]) -> List[List[str]]:
    """Return the ``--ros-args ... [--]`` sections of ``argv``."""
    sections, current = [], None
    for arg in argv:
        if arg == '--ros-args':
            current = []
            sections.append(current)
        elif arg == '--' and current is not None:
            current = None
        elif current is not None:
            current.append(arg)
    return sections


def cli_sets_parameter(argv: Sequence[str], name: str) -> bool:
    """Whether ``--ros-args`` in ``argv`` set parameter ``name`` (``-p`` or a params file)."""
    for section in _ros_args(argv):
        it = iter(section)
        for arg in it:
            if arg in ('-p', '--param'):
                value = next(it, '')
                key = value.split(':=', 1)[0]
                if key == name or key.endswith(':' + name):
                    return True
            elif arg == '--params-file':
                path = next(it, '')
                try:
                    with open(path, 'r', encoding='utf-8') as stream:
                        data = yaml.safe_load(stream) or {}
                except (OSError, yaml.YAMLError):
                    continue
                for node_params in (data.values() if isinstance(data, dict) else ()):
                    params = (node_params or {}).get('ros__parameters', {}) \
                        if isinstance(node_params, dict) else {}
                    if isinstance(params, dict) and name in params:
                        return True
    return False


def sim_time_overrides(argv: Optional[Sequence[str]]):
    """Parameter overrides making ``use_sim_time`` true unless the command line sets it."""
    from rclpy.parameter import Parameter
    argv = sys.argv if argv is None else argv
    if cli_sets_parameter(argv, 'use_sim_time'):
        return []
    return [Parameter('use_sim_time', Parameter.Type.BOOL, True)]


#: How long one executor wait may block before the loop checks for shutdown, s.
SPIN_TIMEOUT_S = 0.1

#: Set by SIGINT/SIGTERM from the moment :func:`run_entry` starts (the imports included).
_STOP = threading.Event()
#: Whether :func:`run_entry` installed the early handlers (so run_nodes keeps _STOP as it is).
_ENTRY = {'deferred': False}


def _on_stop_signal(*_) -> None:
    _STOP.set()


def run_entry(target: str, args: Optional[Sequence[str]] = None) -> int:
    """
    Run a node executable's ``main`` with Ctrl-C handled from the very start.

    A graph node's imports (rclpy, PyBullet, numpy) take up to a second; a SIGINT then (the
    launch shutting down a graph that is still starting) would end the process with a
    ``KeyboardInterrupt`` traceback. The console-script entry points call this instead:
    SIGINT/SIGTERM set a flag from the first line; a signal that arrives during the imports ends
    the process with exit 0 before anything starts, and one that arrives later is seen by
    :func:`run_nodes`, whose loop uses the same flag.

    Parameters
    ----------
    target : str
        ``'package.module:function'``, the executable's ``main(args=None) -> int``.
    args : sequence of str, optional
        Passed to ``main``.

    """
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _on_stop_signal)
    _ENTRY['deferred'] = True
    module, _, function = target.partition(':')
    main = getattr(importlib.import_module(module), function)
    if _STOP.is_set():
        return 0
    return quiet_when_stdout_closed(main)(args)


class ProcessExit:
    """Lets a node end the process with an exit code (e.g. the simulator at the end of a run)."""

    def __init__(self):
        self.code: Optional[int] = None

    def request(self, code: int = 0) -> None:
        """Stop spinning and exit with ``code`` (first request wins; any thread)."""
        if self.code is None:
            self.code = int(code)


def _end_process(code: int) -> None:
    """
    End a node executable with ``code`` without destroying its nodes.

    Destroying the last node destroys the process's DDS participant, and rmw_fastrtps can
    deadlock there: gdb of a controller process that never ended after SIGINT (about 1 in 8
    separate-layout shutdowns) showed the main thread, holding the GIL, in ``rcl_node_fini`` ->
    ``destroy_participant`` -> ``DomainParticipant::set_listener``, waiting for a listener
    callback blocked on a mutex in a Fast DDS thread handling a reader removal
    (``PDP::removeReaderProxyData`` -> ``onReaderDiscovery``) while the graph's other processes
    shut down; and once a gait node died of SIGSEGV in its teardown. The executor is shut down
    and the files are flushed; the operating system frees the rest, and the other participants
    see this one go (shared-memory watchdog, lease).
    """
    import os
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def run_nodes(build: Callable[[Optional[Sequence[str]], ProcessExit], list],
              args: Optional[Sequence[str]] = None,
              on_shutdown: Optional[Callable[[list], None]] = None) -> int:
    """
    Init rclpy, build the nodes, spin them on one executor, and clean up.

    Parameters
    ----------
    build : callable
        ``build(args, exit) -> list of Node``; may raise ``ValueError`` for a usage error
        (reported on one line, exit 2).
    args : sequence of str, optional
        Command line (default ``sys.argv``), ``--ros-args`` included.
    on_shutdown : callable, optional
        Called with the nodes before they are destroyed (final reports, flushing files).

    Returns
    -------
    int
        The exit code: 0 on Ctrl-C or external shutdown, else the code a node requested.

    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    code = 0
    nodes: list = []
    exit_ = ProcessExit()
    # SIGINT/SIGTERM only set a flag (checked between executor waits); the context is shut
    # down by us afterwards. rclpy's own handler shuts the context down at any moment, and a
    # signal during start-up then leaves rclpy 7.1.6 hanging (EventsExecutor.spin_once never
    # returns on a context shut down before it was created; Node.destroy_node can loop).
    if not _ENTRY['deferred']:
        _STOP.clear()  # a fresh run in this process (tests run several)
    stop = _STOP
    previous = {sig: signal.signal(sig, _on_stop_signal)
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        init_rclpy(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except DdsProfileError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    try:
        try:
            nodes = build(args, exit_)
            if nodes:
                check_exposure(nodes[0])
        except (ValueError, DdsProfileError) as exc:
            print(f'error: {exc}', file=sys.stderr)
            code = 2
            return code
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # spin_once with a timeout, not spin()/spin_until_future_complete(): in rclpy 7.1.6
        # the EventsExecutor's blocking spins never return on SIGINT (see the README).
        try:
            while not stop.is_set() and exit_.code is None and rclpy.ok():
                executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        code = exit_.code if exit_.code is not None else 0
        if on_shutdown is not None:
            on_shutdown(nodes)
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown()
    except KeyboardInterrupt:
        pass
    except Exception:  # noqa: BLE001 - an unexpected error
        if not _ENTRY['deferred']:
            raise
        # _end_process below ends the process at once, before Python could report the error:
        # print it as Python would, and exit 1 as Python would
        traceback.print_exc()
        code = 1
    finally:
        if _ENTRY['deferred']:
            _end_process(code)
        for node in nodes:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - best effort at teardown
                pass
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


class DdsProfileError(Exception):
    """The project's Fast DDS profile cannot be used (one line; exit code 2)."""


def init_rclpy(**kwargs):
    """
    ``rclpy.init(**kwargs)`` once the project's DDS profile has been checked.

    The profile in ``FASTRTPS_DEFAULT_PROFILES_FILE`` must be readable and keep DDS on loopback
    (:func:`exo_graph.dds.profile_error`): Fast DDS would otherwise fall back to its defaults,
    every interface, and only log it. Once the process has its first node (the DDS participant
    exists then), :func:`check_exposure` checks what the participant listens on.

    Parameters
    ----------
    **kwargs
        Passed to ``rclpy.init`` (``args``, ``context``, ``domain_id``,
        ``signal_handler_options``).

    Raises
    ------
    DdsProfileError
        One line naming the profile and what is wrong.

    """
    import rclpy
    from exo_graph import dds
    error = dds.profile_error()
    if error:
        raise DdsProfileError(error)
    rclpy.init(**kwargs)


def check_exposure(node) -> None:
    """
    Raise :class:`DdsProfileError` if ``node``'s DDS participant listens beyond loopback.

    Call it once the process has its first node (rclpy creates the participant then), with the
    project's profile in effect (:func:`exo_graph.dds.exposure_error`).
    """
    from exo_graph import dds
    error = dds.exposure_error(node.context.get_domain_id())
    if error:
        raise DdsProfileError(error)


def full_node_name(namespace: str, name: str) -> str:
    """Return a node's full name, ``/ns/name`` (``/name`` in the root namespace)."""
    return (namespace.rstrip('/') + '/' + name) if namespace else '/' + name


def all_acknowledged(publishers, timeout_s: float) -> bool:
    """
    Whether every reliable reader has acknowledged all that ``publishers`` sent.

    Parameters
    ----------
    publishers : iterable of rclpy.publisher.Publisher
        The publishers to ask, in order.
    timeout_s : float
        Wall seconds to wait in all (0: ask without waiting). Each publisher gets what is left
        of it; a best-effort publisher counts as acknowledged.

    Returns
    -------
    bool
        True when all were acknowledged in time (the first that was not stops the asking).

    """
    import time
    from rclpy.duration import Duration
    deadline = time.monotonic() + timeout_s
    for pub in publishers:
        left = max(deadline - time.monotonic(), 0.0)
        if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            return False
    return True


def _participant(info) -> bytes:
    """Return the DDS participant (one per process here) of an endpoint: its GUID prefix."""
    return bytes(info.endpoint_gid[:12])


def missing_controllers(node, joints: Sequence[str],
                        inputs: Optional[Sequence[str]] = None) -> tuple:
    """
    Return what the controller layer of ``joints`` still lacks before a state may be published.

    Each joint's controller node (``mfanftsmc_<joint>``) publishes ``/<joint>/effort_command``,
    and the process that hosts it (told by the DDS participant of that publisher) has a
    subscription to each input topic (its :class:`exo_control.controller_node.InputFanout`
    subscriptions, which may be on another of its nodes).

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose graph view is asked.
    joints : sequence of str
        The joints whose controllers are expected.
    inputs : sequence of str, optional
        The topics each controller process must subscribe to (default ``/joint_states``; the
        replay also needs ``/gait/reference``).

    Returns
    -------
    tuple
        ``(missing, processes)``: the list of what is missing (readable phrases, empty when
        everything is there) and the number of distinct controller processes found.

    """
    from exo_graph import contract
    inputs = (contract.JOINT_STATES_TOPIC,) if inputs is None else tuple(inputs)
    subscribers = {topic: {_participant(i) for i in node.get_subscriptions_info_by_topic(topic)}
                   for topic in inputs}
    missing: List[str] = []
    processes = set()
    for joint in joints:
        name = contract.controller_node_name(joint)
        topic = contract.effort_command_topic(joint)
        owners = [i for i in node.get_publishers_info_by_topic(topic) if i.node_name == name]
        if not owners:
            missing.append(f'{name} publishing {topic}')
            continue
        process = _participant(owners[0])
        processes.add(process)
        for source in inputs:
            if process not in subscribers[source]:
                missing.append(f'the {source} subscription of the process of {name}')
    return missing, len(processes)
