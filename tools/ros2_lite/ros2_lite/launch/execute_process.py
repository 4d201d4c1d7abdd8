"""
The ExecuteProcess action: run one child process and manage its life as launch does.

* The child runs in its own process group, stdin from /dev/null, stdout/stderr piped;
  its lines are shown as ``[name-N] line`` (``output``: ``screen`` shows both streams,
  ``log`` (launch's default) sends stdout to the log file and stderr to screen and log,
  ``both`` shows and logs both; ``OVERRIDE_LAUNCH_PROCESS_OUTPUT`` overrides it).
* On a :class:`~ros2_lite.launch.events.Shutdown` event the process group gets SIGINT;
  still alive ``sigterm_timeout`` s later (launch configuration ``sigterm_timeout``,
  default 5) it gets SIGTERM, and ``sigkill_timeout`` s after that (default 5) SIGKILL.
* Events: ProcessStarted, ProcessStdout/ProcessStderr, ProcessExited (its ``on_exit``
  entities are visited then, e.g. :class:`~ros2_lite.launch.actions.Shutdown`: a *required*
  process). A process that cannot be started emits ProcessExited too (``pid`` None, return
  code 127 for a missing program, else 126), so a required one still ends the launch.
"""

import asyncio
import ctypes
import os
import shlex
import signal
import sys
from typing import Callable
from typing import Optional
from typing import Sequence
from typing import Union

from ros2_lite.launch.actions import Action
from ros2_lite.launch.actions import ensure_type
from ros2_lite.launch.actions import LaunchDescriptionEntity
from ros2_lite.launch.conditions import Condition
from ros2_lite.launch.errors import LaunchError
from ros2_lite.launch.events import describe_returncode
from ros2_lite.launch.events import EventHandler
from ros2_lite.launch.events import NOT_FOUND_RETURNCODE
from ros2_lite.launch.events import NOT_STARTED_RETURNCODE
from ros2_lite.launch.events import OnProcessExit
from ros2_lite.launch.events import OnShutdown
from ros2_lite.launch.events import ProcessExited
from ros2_lite.launch.events import ProcessStarted
from ros2_lite.launch.events import ProcessStderr
from ros2_lite.launch.events import ProcessStdout
from ros2_lite.launch.events import ShutdownProcess
from ros2_lite.launch.events import SignalProcess
from ros2_lite.launch.substitutions import LaunchConfiguration
from ros2_lite.launch.substitutions import normalize_to_list_of_substitutions
from ros2_lite.launch.substitutions import perform_substitutions
from ros2_lite.launch.substitutions import SomeSubstitutions

OUTPUT_MODES = ('screen', 'log', 'both')
# stream -> (to screen, to log file)
_ROUTES = {
    'screen': {'stdout': (True, False), 'stderr': (True, False)},
    'log': {'stdout': (False, True), 'stderr': (True, True)},
    'both': {'stdout': (True, True), 'stderr': (True, True)},
}
# The child leads a process group of its own: the terminal's Ctrl-C reaches only the
# launcher, which signals each group itself (process_group needs Python 3.11).
_OWN_PROCESS_GROUP = ({'process_group': 0} if sys.version_info >= (3, 11)
                      else {'start_new_session': True})
_READ_SIZE = 65536
# After the child exits, how long its pipes may stay open (held by a grandchild) before
# the remaining output is dropped.
_PIPE_GRACE_S = 1.0
_PR_SET_PDEATHSIG = 1


def _load_prctl():
    if not sys.platform.startswith('linux'):
        return None
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


# Looked up once here: the child only calls it (between fork and exec), so that a child
# left behind by a killed launcher still gets SIGTERM.
_PRCTL = _load_prctl()


def _die_with_parent():
    _PRCTL(_PR_SET_PDEATHSIG, int(signal.SIGTERM))


def _timeout_value(context, substitutions, name: str, label: str) -> tuple:
    text = perform_substitutions(context, substitutions)
    try:
        value = float(text)
    except ValueError:
        raise LaunchError(
            f"process[{label}]: {name} '{text}' is not a number of seconds") from None
    if value < 0:
        raise LaunchError(f"process[{label}]: {name} '{text}' must not be negative")
    return text, value


class ExecuteProcess(Action):
    """
    Run ``cmd`` as a child process (``executable`` in YAML).

    Parameters
    ----------
    cmd : list
        The command, one item per argument (each a str, a Substitution or a list of both).
    name : str or substitutions, optional
        Label of the process (``[name-N]``); the basename of ``cmd[0]`` by default.
    cwd : str or substitutions, optional
        Working folder of the child.
    env : dict, optional
        The child's whole environment (default: the launch's environment).
    additional_env : dict, optional
        Variables added to the child's environment.
    output : str or substitutions
        ``'screen'``, ``'log'`` (default, as launch) or ``'both'``.
    on_exit : list or callable, optional
        Entities visited when the process exits, or ``callable(event, context)``.
    sigterm_timeout, sigkill_timeout : str, float or substitutions
        Escalation delays in seconds (default: launch configurations ``sigterm_timeout``
        and ``sigkill_timeout``, else 5).
    condition : Condition, optional
        ``if``/``unless``.

    """

    def __init__(self, *, cmd: Sequence[SomeSubstitutions],
                 name: Optional[SomeSubstitutions] = None,
                 cwd: Optional[SomeSubstitutions] = None,
                 env: Optional[dict] = None,
                 additional_env: Optional[dict] = None,
                 output: SomeSubstitutions = 'log',
                 on_exit: Union[None, Sequence[LaunchDescriptionEntity], Callable] = None,
                 sigterm_timeout: Union[SomeSubstitutions, float] = LaunchConfiguration(
                     'sigterm_timeout', default='5'),
                 sigkill_timeout: Union[SomeSubstitutions, float] = LaunchConfiguration(
                     'sigkill_timeout', default='5'),
                 condition: Optional[Condition] = None) -> None:
        super().__init__(condition=condition)
        owner = type(self).__name__
        if isinstance(cmd, str) or not isinstance(cmd, (list, tuple)):
            raise TypeError(f"{owner}: 'cmd' must be a list of arguments, got {cmd!r} "
                            '(split a command line with shlex.split)')
        if not cmd and owner == 'ExecuteProcess':
            raise ValueError(f"{owner}: 'cmd' must not be empty")
        self.cmd = [normalize_to_list_of_substitutions(arg) for arg in cmd]
        self.name = None if name is None else normalize_to_list_of_substitutions(name)
        self.cwd = None if cwd is None else normalize_to_list_of_substitutions(cwd)
        self.env = self._checked_env(env, 'env', owner)
        self.additional_env = self._checked_env(additional_env, 'additional_env', owner)
        self.output = normalize_to_list_of_substitutions(output)
        if on_exit is not None and not callable(on_exit):
            ensure_type(on_exit, (list, tuple), 'on_exit', owner)
            for entity in on_exit:
                ensure_type(entity, LaunchDescriptionEntity, 'on_exit item', owner)
            on_exit = list(on_exit)
        self.on_exit = on_exit
        self.sigterm_timeout = normalize_to_list_of_substitutions(
            str(sigterm_timeout) if isinstance(sigterm_timeout, (int, float)) else sigterm_timeout)
        self.sigkill_timeout = normalize_to_list_of_substitutions(
            str(sigkill_timeout) if isinstance(sigkill_timeout, (int, float)) else sigkill_timeout)
        # run-time state
        self.process_name = None
        self.final_cmd = None
        self.returncode = None
        self.pid = None
        self._process = None
        self._completed = None
        self._shutdown_requested = False
        self._escalation_started = False
        self._timers = []
        self._handlers = []
        self._routes = None
        self._log = None

    @staticmethod
    def _checked_env(env, name, owner):
        if env is None:
            return None
        ensure_type(env, dict, name, owner)
        for key in env:
            ensure_type(key, str, f'{name} key', owner)
        return {k: normalize_to_list_of_substitutions(v) for k, v in env.items()}

    def get_sub_entities(self):
        return list(self.on_exit) if isinstance(self.on_exit, list) else []

    def get_asyncio_future(self):
        return self._completed

    def describe(self):
        return f'{type(self).__name__}(cmd={self.final_cmd or self.cmd})'

    # expansion ---------------------------------------------------------------------------
    def expand_cmd(self, context) -> list:
        """Return the command line, substitutions performed."""
        return [perform_substitutions(context, arg) for arg in self.cmd]

    def default_label(self, cmd) -> str:
        return os.path.basename(cmd[0]) if cmd else 'process'

    def _expand_env(self, context):
        if self.env is not None:
            env = {k: perform_substitutions(context, v) for k, v in self.env.items()}
        else:
            env = dict(context.environment)
        if self.additional_env:
            env.update({k: perform_substitutions(context, v)
                        for k, v in self.additional_env.items()})
        return env

    def _expand_output(self, context) -> str:
        output = os.environ.get('OVERRIDE_LAUNCH_PROCESS_OUTPUT') or perform_substitutions(
            context, self.output)
        if output not in OUTPUT_MODES:
            raise LaunchError(f"process '{self.process_name}': output '{output}' is not "
                              f"supported (supported: {', '.join(OUTPUT_MODES)})")
        return output

    # execution ---------------------------------------------------------------------------
    def execute(self, context):
        if self._completed is not None:
            raise LaunchError(f'{self.describe()} executed more than once')
        if context.is_shutdown:
            return None
        cmd = self.expand_cmd(context)
        if not cmd or not cmd[0]:
            raise LaunchError(f'{type(self).__name__}: empty command')
        label = (perform_substitutions(context, self.name) if self.name is not None
                 else self.default_label(cmd))
        self.process_name = f'{label}-{context.next_process_number()}'
        self.final_cmd = cmd
        self._routes = _ROUTES[self._expand_output(context)]
        env = self._expand_env(context)
        cwd = None if self.cwd is None else perform_substitutions(context, self.cwd)
        self._log = context.logger
        self._handlers = [
            OnShutdown(on_shutdown=lambda event, ctx: self._shutdown_process(ctx)),
            EventHandler(matcher=lambda event: isinstance(event, SignalProcess)
                         and event.process_matcher(self),
                         handler=lambda event, ctx: self._send_signal(event.signal)),
            EventHandler(matcher=lambda event: isinstance(event, ShutdownProcess)
                         and event.process_matcher(self),
                         handler=lambda event, ctx: self._shutdown_process(ctx)),
        ]
        if self.on_exit is not None:
            self._handlers.append(OnProcessExit(target_action=self, on_exit=self.on_exit))
        for handler in self._handlers:
            context.register_event_handler(handler)
        self._completed = context.asyncio_loop.create_future()
        context.asyncio_loop.create_task(self._run(context, cmd, env, cwd))
        return None

    def _event_args(self):
        return {'action': self, 'name': self.process_name, 'cmd': self.final_cmd,
                'pid': self.pid}

    async def _run(self, context, cmd, env, cwd):
        try:
            if self._shutdown_requested or context.is_shutdown:
                return
            try:
                self._process = await asyncio.create_subprocess_exec(
                    *cmd, stdin=asyncio.subprocess.DEVNULL, stdout=asyncio.subprocess.PIPE,
                    stderr=asyncio.subprocess.PIPE, env=env, cwd=cwd, **_OWN_PROCESS_GROUP,
                    preexec_fn=_die_with_parent if _PRCTL is not None else None)
            except OSError as exc:
                self._log.error(self.process_name, f'failed to start process: {exc.strerror}: '
                                f"'{cmd[0]}'")
                context.record_failure(f'process[{self.process_name}] failed to start')
                self.returncode = (NOT_FOUND_RETURNCODE if isinstance(exc, FileNotFoundError)
                                   else NOT_STARTED_RETURNCODE)
                context.emit_event(ProcessExited(returncode=self.returncode,
                                                 **self._event_args()))
                return
            self.pid = self._process.pid
            self._log.info(self.process_name, f'process started with pid [{self.pid}]')
            context.emit_event(ProcessStarted(**self._event_args()))
            if self._shutdown_requested:
                self._begin_escalation(context)
            readers = [
                asyncio.ensure_future(self._read(context, self._process.stdout, 'stdout')),
                asyncio.ensure_future(self._read(context, self._process.stderr, 'stderr')),
            ]
            returncode = await self._process.wait()
            done, pending = await asyncio.wait(readers, timeout=_PIPE_GRACE_S)
            for task in pending:
                task.cancel()
            self.returncode = returncode
            self._report_exit(context, returncode, cmd)
            context.emit_event(ProcessExited(returncode=returncode, **self._event_args()))
        except Exception as exc:  # noqa: BLE001 - reported; the launch goes on shutting down
            self._log.error(self.process_name, f'error while running the process: '
                            f'{type(exc).__name__}: {exc}')
            context.record_failure(f'process[{self.process_name}] {exc}')
            if self._running():
                self._send_signal(signal.SIGKILL)
        finally:
            self._cleanup(context)

    def _report_exit(self, context, returncode, cmd):
        if returncode == 0:
            self._log.info(self.process_name, f'process has finished cleanly [pid {self.pid}]')
            return
        code = describe_returncode(returncode)
        command = ' '.join(shlex.quote(part) for part in cmd)
        self._log.error(self.process_name,
                        f"process has died [pid {self.pid}, exit code {code}, cmd '{command}'].")
        context.record_failure(f'process[{self.process_name}] exit code {code}')

    async def _read(self, context, stream, which):
        screen, log = self._routes[which]
        event_type = ProcessStdout if which == 'stdout' else ProcessStderr
        pending = ''
        try:
            while True:
                data = await stream.read(_READ_SIZE)
                if not data:
                    break
                context.emit_event(event_type(text=data, **self._event_args()))
                pending += data.decode(errors='replace')
                *lines, pending = pending.split('\n')
                for line in lines:
                    self._log.output(self.process_name, line.rstrip('\r'), screen=screen, log=log)
        finally:
            if pending:
                self._log.output(self.process_name, pending, screen=screen, log=log)

    def _cleanup(self, context):
        for timer in self._timers:
            timer.cancel()
        self._timers = []
        for handler in self._handlers:
            if not (isinstance(handler, OnProcessExit) and handler.target_action is self):
                context.unregister_event_handler(handler)
        if self._completed is not None and not self._completed.done():
            self._completed.set_result(self.returncode)

    # shutdown ----------------------------------------------------------------------------
    def _running(self) -> bool:
        return self._process is not None and self._process.returncode is None

    def _shutdown_process(self, context):
        if self._shutdown_requested:
            return None
        self._shutdown_requested = True
        if self._running():
            self._begin_escalation(context)
        return None

    def _begin_escalation(self, context):
        if self._escalation_started:
            return
        self._escalation_started = True
        term_text, term = _timeout_value(context, self.sigterm_timeout, 'sigterm_timeout',
                                         self.process_name)
        _, kill = _timeout_value(context, self.sigkill_timeout, 'sigkill_timeout',
                                 self.process_name)
        self._send_signal(signal.SIGINT)
        loop = context.asyncio_loop
        self._timers = [
            loop.call_later(term, self._escalate, term_text, 'SIGINT', signal.SIGTERM),
            loop.call_later(term + kill, self._escalate, str(term + kill), 'SIGTERM',
                            signal.SIGKILL),
        ]

    def _escalate(self, timeout_text, previous, next_signal):
        if not self._running():
            return
        self._log.error(
            self.process_name,
            f"process[{self.process_name}] failed to terminate '{timeout_text}' seconds after "
            f"receiving '{previous}', escalating to '{next_signal.name}'")
        self._send_signal(next_signal)

    def _send_signal(self, sig):
        sig = signal.Signals(sig)
        if not self._running():
            self._log.debug(self.process_name, f"signal '{sig.name}' not sent to "
                            f'process[{self.process_name}]: it is not running')
            return None
        self._log.info(self.process_name,
                       f"sending signal '{sig.name}' to process[{self.process_name}]")
        try:
            os.killpg(self._process.pid, sig)
        except ProcessLookupError:
            pass
        return None
