"""
Events of the launch core, and the event handlers that react to them.

Processes emit :class:`ProcessStarted`, :class:`ProcessStdout` / :class:`ProcessStderr` and
:class:`ProcessExited`; a :class:`Shutdown` event makes every process shut down (SIGINT,
then SIGTERM, then SIGKILL after the timeouts). Handlers return entities (actions) to visit,
e.g. ``OnProcessExit(target_action=node, on_exit=[Shutdown()])`` is ``on_exit: shutdown``
(the process is *required*: a Shutdown event caused by its exit carries its ``returncode``,
which becomes the launch's exit code, see :func:`exit_code_of` and
:mod:`ros2_lite.launch.launch_service`).
"""

import signal as _signal
from typing import Callable
from typing import Optional


class Event:
    """Base class of events."""

    name = 'event'

    def __repr__(self):
        fields = ', '.join(f'{k}={v!r}' for k, v in vars(self).items() if k != 'action')
        return f'{type(self).__name__}({fields})'


#: Exit code of a process that could not be started: its program was not found (as a shell).
NOT_FOUND_RETURNCODE = 127
#: Exit code of a process that could not be started for another reason (as a shell).
NOT_STARTED_RETURNCODE = 126


def exit_code_of(returncode: int) -> int:
    """
    Return the exit code a shell would report for a child's ``returncode``.

    Parameters
    ----------
    returncode : int
        As asyncio/subprocess give it: the exit status, or -N when signal N killed it.

    Returns
    -------
    int
        ``returncode`` itself when it is >= 0, else 128 + N (SIGINT 130, SIGKILL 137,
        SIGTERM 143).

    """
    returncode = int(returncode)
    return returncode if returncode >= 0 else 128 - returncode


def describe_returncode(returncode: int) -> str:
    """Return ``'3'``, or ``'-9 (killed by SIGKILL)'`` for a signal death."""
    text = str(returncode)
    if returncode < 0:
        try:
            text += f' (killed by {_signal.Signals(-returncode).name})'
        except ValueError:
            pass
    return text


class Shutdown(Event):
    """
    The launch is shutting down (idle, Ctrl-C, ``on_exit: shutdown``, an error ...).

    Parameters
    ----------
    reason : str
        Why (logged at DEBUG level).
    due_to_sigint : bool
        The launch got Ctrl-C.
    process_name : str, optional
        The required process (``on_exit: shutdown``) whose exit caused this shutdown.
    returncode : int, optional
        That process's return code (-N for signal N); a non-zero one becomes the launch's
        exit code if it is the first such (:mod:`ros2_lite.launch.launch_service`).

    """

    name = 'shutdown'

    def __init__(self, *, reason: str = 'reason not given', due_to_sigint: bool = False,
                 process_name: Optional[str] = None, returncode: Optional[int] = None):
        if not isinstance(reason, str):
            raise TypeError("Shutdown: 'reason' must be a str")
        if process_name is not None and not isinstance(process_name, str):
            raise TypeError("Shutdown: 'process_name' must be a str")
        if returncode is not None and (isinstance(returncode, bool)
                                       or not isinstance(returncode, int)):
            raise TypeError("Shutdown: 'returncode' must be an int")
        if (process_name is None) != (returncode is None):
            raise ValueError("Shutdown: 'process_name' and 'returncode' go together")
        self.reason = reason
        self.due_to_sigint = bool(due_to_sigint)
        self.process_name = process_name
        self.returncode = returncode


class ProcessEvent(Event):
    """Base of the events about one process (``action`` is the ExecuteProcess)."""

    def __init__(self, *, action, name: str, cmd, pid: Optional[int] = None):
        self.action = action
        self.name = name
        self.cmd = list(cmd)
        self.pid = pid


class ProcessStarted(ProcessEvent):
    """The process is running (``pid`` is set)."""


class ProcessExited(ProcessEvent):
    """
    The process ended; ``returncode`` is negative (-N) when signal N killed it.

    A process that could not be started at all also "exits", with ``pid`` None and
    ``returncode`` :data:`NOT_FOUND_RETURNCODE` (127: no such program) or
    :data:`NOT_STARTED_RETURNCODE` (126: any other reason), as a shell reports them; so
    ``on_exit: shutdown`` also ends a launch whose required process never ran.
    """

    def __init__(self, *, returncode: int, **kwargs):
        super().__init__(**kwargs)
        self.returncode = returncode


class ProcessIO(ProcessEvent):
    """Output of the process (``text`` is bytes, as read from the pipe)."""

    def __init__(self, *, text: bytes, **kwargs):
        super().__init__(**kwargs)
        self.text = text


class ProcessStdout(ProcessIO):
    """Bytes the process wrote to stdout."""


class ProcessStderr(ProcessIO):
    """Bytes the process wrote to stderr."""


class SignalProcess(Event):
    """Ask the matching process(es) to receive a signal (name, number or ``'SIGKILL'``)."""

    def __init__(self, *, signal_number, process_matcher: Callable):
        if isinstance(signal_number, str):
            signal_number = _signal.Signals[signal_number]
        self.signal = _signal.Signals(signal_number)
        self.process_matcher = process_matcher


class ShutdownProcess(Event):
    """Ask the matching process(es) to shut down (SIGINT, then the escalation timers)."""

    def __init__(self, *, process_matcher: Callable):
        self.process_matcher = process_matcher


class EventHandler:
    """
    Reacts to the events ``matcher`` accepts by returning entities to visit.

    Parameters
    ----------
    matcher : callable
        ``matcher(event) -> bool``.
    entities : list, optional
        Entities (actions) returned on each matching event.
    handler : callable, optional
        ``handler(event, context) -> entities or None``, called on each matching event.
    handle_once : bool
        Unregister after the first matching event.

    """

    def __init__(self, *, matcher: Callable, entities=None, handler: Callable = None,
                 handle_once: bool = False):
        if not callable(matcher):
            raise TypeError("EventHandler: 'matcher' must be callable")
        if handler is not None and not callable(handler):
            raise TypeError("EventHandler: 'handler' must be callable")
        self.matcher = matcher
        self.entities = list(entities) if entities is not None else []
        self.handler = handler
        self.handle_once = handle_once

    def matches(self, event) -> bool:
        return bool(self.matcher(event))

    def handle(self, event, context):
        """Entities to visit for ``event`` (``context.locals.event`` is set while handling)."""
        if self.handle_once:
            context.unregister_event_handler(self)
        out = list(self.entities)
        if self.handler is not None:
            result = self.handler(event, context)
            if result is not None:
                out.extend(result if isinstance(result, (list, tuple)) else [result])
        return out


def _callback_or_entities(value, name):
    """``(callable or None, entities)`` from a callback ``(event, context)`` or entities."""
    if value is None:
        return None, []
    if callable(value):
        return value, []
    if isinstance(value, (list, tuple)):
        return None, list(value)
    return None, [value]


class _ProcessEventHandler(EventHandler):
    event_type = ProcessEvent

    def __init__(self, *, target_action=None, callback=None, handle_once=False):
        self.target_action = target_action
        function, entities = _callback_or_entities(callback, 'callback')

        def matcher(event):
            return isinstance(event, self.event_type) and (
                target_action is None or event.action is target_action)

        super().__init__(matcher=matcher, entities=entities, handler=function,
                         handle_once=handle_once)


class OnProcessStart(_ProcessEventHandler):
    """Handle :class:`ProcessStarted` of ``target_action`` (or of any process)."""

    event_type = ProcessStarted

    def __init__(self, *, target_action=None, on_start=None, handle_once=False):
        super().__init__(target_action=target_action, callback=on_start,
                         handle_once=handle_once)


class OnProcessExit(_ProcessEventHandler):
    """Handle :class:`ProcessExited` of ``target_action`` (or of any process)."""

    event_type = ProcessExited

    def __init__(self, *, target_action=None, on_exit=None, handle_once=False):
        super().__init__(target_action=target_action, callback=on_exit,
                         handle_once=handle_once)


class OnProcessIO(EventHandler):
    """Handle output of ``target_action`` (or of any process): ``on_stdout(event)`` ..."""

    def __init__(self, *, target_action=None, on_stdout: Callable = None,
                 on_stderr: Callable = None):
        def matcher(event):
            return isinstance(event, ProcessIO) and (
                target_action is None or event.action is target_action)

        def handler(event, context):
            callback = on_stdout if isinstance(event, ProcessStdout) else on_stderr
            return None if callback is None else callback(event)
        super().__init__(matcher=matcher, handler=handler)


class OnShutdown(EventHandler):
    """Handle the :class:`Shutdown` event: ``on_shutdown(event, context)``."""

    def __init__(self, *, on_shutdown):
        function, entities = _callback_or_entities(on_shutdown, 'on_shutdown')
        super().__init__(matcher=lambda event: isinstance(event, Shutdown),
                         entities=entities, handler=function)
