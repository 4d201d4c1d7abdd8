"""
The launch service: visits launch descriptions and runs the event loop until all is done.

``LaunchService(launch_arguments=[('name', 'value')]).include_launch_description(ld)``
then ``run()`` returns the exit code.

A process is *required* when its exit shuts the launch down: ``on_exit: shutdown`` in YAML
(what ros2/launch's front end accepts too), ``on_exit=[Shutdown()]`` from Python, or any
``OnProcessExit`` handler returning a :class:`~ros2_lite.launch.actions.Shutdown`. Whenever
a required process exits (during start-up or the run, whatever its code) every process gets
SIGINT, as below. The exit code of the launch, first rule that applies:

* 2: the launch description is wrong (missing/bad argument, unknown package, bad
  substitution ...), found before any process was started;
* the code of the *first required process that exited non-zero*, in the order the launch
  saw the exits: its exit status N (1..255); 128 + S when signal S killed it (a shell's
  convention: SIGINT 130, SIGKILL 137, SIGTERM 143, also when the launch's own escalation
  killed it); 127 when its program does not exist and 126 when it could not be started for
  another reason. A required process exiting 0 (the simulator at the end of a run) shuts
  the launch down without setting a code;
* 1: another process died (non-zero exit code or a signal) or failed to start, or an error
  happened while the launch was running (each is logged, naming the process);
* 0: every process exited with code 0 (including after Ctrl-C).

ros2/launch's ``Shutdown`` action only logs "process[...] was required: shutting down
launched system" and shuts down; its return code does not carry the process's code (0 unless
launch itself failed). This launcher reports the code so that scripts and tests see why the
graph stopped.

Ctrl-C (SIGINT) or SIGTERM to the launcher shuts everything down: every process group gets
SIGINT, then SIGTERM after ``sigterm_timeout`` and SIGKILL after ``sigkill_timeout`` more
seconds (launch configurations, default 5 s each). A second Ctrl-C is ignored, as in launch.
"""

import asyncio
import signal
import threading
import traceback

from ros2_lite.launch.actions import ensure_type
from ros2_lite.launch.actions import LaunchDescriptionEntity
from ros2_lite.launch.errors import LaunchError
from ros2_lite.launch.events import describe_returncode
from ros2_lite.launch.events import exit_code_of
from ros2_lite.launch.events import OnShutdown
from ros2_lite.launch.events import Shutdown
from ros2_lite.launch.launch_context import LaunchContext
from ros2_lite.launch.logging import LaunchLog

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2


class LaunchService:
    """
    Runs launch descriptions.

    Parameters
    ----------
    launch_arguments : sequence of (str, str)
        Launch configurations set before anything is visited (``name:=value``).
    argv : list of str, optional
        The raw launch arguments (kept in the context).
    noninteractive : bool
        Kept for compatibility with launch; processes are always signalled directly.
    debug : bool
        Show DEBUG messages.
    log : LaunchLog, optional
        Where messages and output go; default a new log folder (see
        :mod:`ros2_lite.launch.logging`) and stdout.

    """

    def __init__(self, *, launch_arguments=(), argv=None, noninteractive: bool = True,
                 debug: bool = False, log: LaunchLog = None) -> None:
        self.context = LaunchContext(argv=argv, noninteractive=noninteractive)
        for item in launch_arguments:
            if not (isinstance(item, (tuple, list)) and len(item) == 2
                    and all(isinstance(x, str) for x in item)):
                raise TypeError(f'LaunchService: launch argument {item!r} must be a '
                                '(name, value) pair of str')
            self.context.launch_configurations[item[0]] = item[1]
        self._log = log
        self._debug = debug
        self._entities = []
        self._futures = []
        self._shutting_down = False
        self._sigint_received = False
        self._usage_error = False
        self._runtime_error = False
        self._required_exit = None
        self._loop = None

    def include_launch_description(self, launch_description) -> None:
        """Visit ``launch_description`` (any entity) when the service runs."""
        ensure_type(launch_description, LaunchDescriptionEntity, 'launch_description',
                    'LaunchService.include_launch_description')
        self._entities.append(launch_description)

    # running -----------------------------------------------------------------------------
    def run(self, *, shutdown_when_idle: bool = True) -> int:
        """Run until everything is done; return the exit code (see the module doc)."""
        return asyncio.run(self.run_async(shutdown_when_idle=shutdown_when_idle))

    async def run_async(self, *, shutdown_when_idle: bool = True) -> int:
        """:meth:`run` as a coroutine (signal handlers only in the main thread)."""
        loop = asyncio.get_running_loop()
        self._loop = loop
        context = self.context
        if self._log is None:
            self._log = LaunchLog.for_new_launch(debug=self._debug,
                                                 environment=context.environment)
        context.logger = self._log
        context._loop = loop
        context._event_queue = asyncio.Queue()
        signals = self._install_signal_handlers(loop)
        get_event = None
        try:
            self._log.announce()
            context.register_event_handler(OnShutdown(on_shutdown=self._on_shutdown_event))
            for entity in self._entities:
                try:
                    self._visit(entity)
                except LaunchError as exc:
                    self._log.error('launch', str(exc))
                    self._usage_error = True
                    self._shutdown(reason=str(exc))
                    break
            while True:
                self._futures = [f for f in self._futures if not f.done()]
                idle = not self._futures and context._event_queue.empty()
                if idle:
                    if self._shutting_down:
                        break
                    if shutdown_when_idle:
                        self._shutdown(reason='idle')
                        continue
                if get_event is None:
                    get_event = loop.create_task(context._event_queue.get())
                done, _ = await asyncio.wait([get_event] + self._futures,
                                             return_when=asyncio.FIRST_COMPLETED)
                if get_event in done:
                    event, get_event = get_event.result(), None
                    self._process_event(event)
        finally:
            if get_event is not None:
                get_event.cancel()
            for sig in signals:
                loop.remove_signal_handler(sig)
            if self._required_exit is not None and not self._usage_error:
                name, returncode = self._required_exit
                self._log.error('launch', f'exit code {exit_code_of(returncode)}: required '
                                f'process[{name}] exited with code '
                                f'{describe_returncode(returncode)}')
            self._log.close()
            context._loop = None
        return self._exit_code()

    def shutdown(self) -> None:
        """Ask a running service to shut down; callable from any thread, or a handler."""
        loop = self._loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(self._shutdown, 'LaunchService.shutdown() called')

    # internals ---------------------------------------------------------------------------
    def _install_signal_handlers(self, loop):
        if threading.current_thread() is not threading.main_thread():
            return []
        loop.add_signal_handler(signal.SIGINT, self._on_sigint)
        loop.add_signal_handler(signal.SIGTERM, self._on_sigterm)
        return [signal.SIGINT, signal.SIGTERM]

    def _on_sigint(self):
        message = 'user interrupted with ctrl-c (SIGINT)'
        if self._sigint_received:
            self._log.warning('launch', f'{message} again, ignoring...')
            return
        self._sigint_received = True
        self._log.warning('launch', message)
        self._shutdown(reason='ctrl-c (SIGINT)', due_to_sigint=True)

    def _on_sigterm(self):
        self._log.warning('launch', 'received SIGTERM: shutting down the launched processes')
        self._shutdown(reason='SIGTERM')

    def _shutdown(self, reason: str, due_to_sigint: bool = False) -> None:
        if not self._shutting_down:
            self.context.emit_event(Shutdown(reason=reason, due_to_sigint=due_to_sigint))
        self._shutting_down = True
        self.context._is_shutdown = True

    def _exit_code(self) -> int:
        if self._usage_error:
            return EXIT_USAGE
        if self._required_exit is not None:
            return exit_code_of(self._required_exit[1])
        if self.context.failures or self._runtime_error:
            return EXIT_FAILURE
        return EXIT_OK

    def _on_shutdown_event(self, event, context):
        if event.returncode and self._required_exit is None:
            self._required_exit = (event.process_name, event.returncode)
        self._shutting_down = True
        context._is_shutdown = True
        if event.reason != 'idle':
            self._log.debug('launch', f'shutting down: {event.reason}')
        return None

    def _visit(self, entity) -> None:
        sub_entities = entity.visit(self.context)
        future = entity.get_asyncio_future()
        if future is not None and not future.done():
            self._futures.append(future)
        for sub_entity in sub_entities or []:
            self._visit(sub_entity)

    def _process_event(self, event) -> None:
        context = self.context
        for handler in list(context._event_handlers):
            if not handler.matches(event):
                continue
            context._push_locals()
            context.extend_locals({'event': event})
            try:
                for entity in handler.handle(event, context) or []:
                    self._visit(entity)
            except LaunchError as exc:
                self._log.error('launch', str(exc))
                self._runtime_error = True
                self._shutdown(reason=str(exc))
            except Exception as exc:  # noqa: BLE001 - the launch must still shut down cleanly
                self._log.debug('launch', traceback.format_exc())
                self._log.error('launch', f'Caught exception in launch (see debug for '
                                f'traceback): {type(exc).__name__}: {exc}')
                self._runtime_error = True
                self._shutdown(reason=str(exc))
            finally:
                context._pop_locals()
