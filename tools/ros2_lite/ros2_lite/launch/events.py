"""
Events of the launch core, and the event handlers that react to them.

Processes emit :class:`ProcessStarted`, :class:`ProcessStdout` / :class:`ProcessStderr` and
:class:`ProcessExited`; a :class:`Shutdown` event makes every process shut down (SIGINT,
then SIGTERM, then SIGKILL after the timeouts). Handlers return entities (actions) to visit,
e.g. ``OnProcessExit(target_action=node, on_exit=[Shutdown()])`` is ``on_exit: shutdown``.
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


class Shutdown(Event):
    """The launch is shutting down (idle, Ctrl-C, ``on_exit: shutdown``, an error ...)."""

    name = 'shutdown'

    def __init__(self, *, reason: str = 'reason not given', due_to_sigint: bool = False):
        if not isinstance(reason, str):
            raise TypeError("Shutdown: 'reason' must be a str")
        self.reason = reason
        self.due_to_sigint = bool(due_to_sigint)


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
    """The process ended; ``returncode`` is negative (-N) when signal N killed it."""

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
