"""The state shared by the entities of one launch: configurations, environment, events."""

import os
from typing import Dict


class LaunchContext:
    """
    Launch configurations (with scopes), environment, locals and the event queue.

    Parameters
    ----------
    argv : list of str, optional
        The launch arguments as given on the command line (kept for information).
    noninteractive : bool
        Recorded for compatibility with launch (children are always signalled here).
    environment : dict, optional
        Environment of launched processes and of ``$(env ...)``; a copy of
        ``os.environ`` by default.

    """

    def __init__(self, *, argv=None, noninteractive: bool = True, environment=None):
        self.argv = list(argv or [])
        self.noninteractive = noninteractive
        self.environment: Dict[str, str] = dict(os.environ if environment is None
                                                else environment)
        self._configurations: Dict[str, str] = {}
        self._configuration_stack = []
        self._locals_stack = [{}]
        self._event_handlers = []
        self._event_queue = None
        self._loop = None
        self._is_shutdown = False
        self._process_counter = 0
        self._failures = []
        self.logger = None

    # launch configurations -------------------------------------------------------------
    @property
    def launch_configurations(self) -> Dict[str, str]:
        """Return the current launch configurations (``name -> value``, both str)."""
        return self._configurations

    def push_launch_configurations(self) -> None:
        """Start a scope: later changes are undone by :meth:`pop_launch_configurations`."""
        self._configuration_stack.append(dict(self._configurations))

    def pop_launch_configurations(self) -> None:
        """End the innermost scope."""
        if not self._configuration_stack:
            raise RuntimeError('pop_launch_configurations() without a matching push')
        self._configurations = self._configuration_stack.pop()

    # locals (per visit: current launch file, event being handled) ------------------------
    def extend_locals(self, values: dict) -> None:
        """Add ``values`` to the innermost locals frame."""
        self._locals_stack[-1].update(values)

    def get_local(self, name, default=None):
        """Return the innermost local ``name``, or ``default``."""
        for frame in reversed(self._locals_stack):
            if name in frame:
                return frame[name]
        return default

    def _push_locals(self):
        self._locals_stack.append({})

    def _pop_locals(self):
        self._locals_stack.pop()

    # events ----------------------------------------------------------------------------
    def register_event_handler(self, handler) -> None:
        """Add ``handler`` (an :class:`~ros2_lite.launch.events.EventHandler`)."""
        self._event_handlers.append(handler)

    def unregister_event_handler(self, handler) -> None:
        """Remove ``handler`` (no error if it is not registered)."""
        if handler in self._event_handlers:
            self._event_handlers.remove(handler)

    def emit_event(self, event) -> None:
        """Queue ``event``; the launch service hands it to the matching handlers."""
        if self._event_queue is None:
            raise RuntimeError('emit_event() called while no launch service is running')
        self._event_queue.put_nowait(event)

    @property
    def asyncio_loop(self):
        """Return the event loop of the running launch service (None when not running)."""
        return self._loop

    @property
    def is_shutdown(self) -> bool:
        """Return True once the launch is shutting down (no new process is started)."""
        return self._is_shutdown

    def record_failure(self, description: str) -> None:
        """Note a failure (a process that died or did not start): the launch exits 1."""
        self._failures.append(description)

    @property
    def failures(self) -> list:
        """Return the failures recorded so far."""
        return list(self._failures)

    def next_process_number(self) -> int:
        """1, 2, 3 ... for the ``[name-N]`` labels of processes."""
        self._process_counter += 1
        return self._process_counter
