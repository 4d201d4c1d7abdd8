# noqa: A005 - the module mirrors ROS 2 launch's ``launch.logging`` (a public name)
"""
Launch's output: ``[LEVEL] [name]: message`` lines on screen, and a ``launch.log`` file.

Process output lines are ``[name-N] line`` on screen. The log folder is, like launch's,
``$ROS_LOG_DIR`` or ``$ROS_HOME/log`` or ``~/.ros/log``, then
``<date-time>-<host>-<pid>/launch.log``.
"""

import datetime
import os
import socket
import sys
import time

from ros2_lite.stdio import stdout_closed

LEVELS = ('DEBUG', 'INFO', 'WARNING', 'ERROR')


def default_log_base_dir(environment=None) -> str:
    """Return the folder launch writes its log folders into."""
    env = os.environ if environment is None else environment
    if env.get('ROS_LOG_DIR'):
        return os.path.expanduser(env['ROS_LOG_DIR'])
    home = env.get('ROS_HOME') or os.path.join(os.path.expanduser('~'), '.ros')
    return os.path.join(os.path.expanduser(home), 'log')


class LaunchLog:
    """
    Writes launch messages and process output to the screen and to ``launch.log``.

    Parameters
    ----------
    screen : file-like
        Where screen lines go (stdout by default, as launch).
    log_dir : str or None
        Folder of this launch's ``launch.log``; None writes no file.
    debug : bool
        Also show DEBUG messages on screen.

    """

    def __init__(self, *, screen=None, log_dir=None, debug: bool = False):
        self.screen = sys.stdout if screen is None else screen
        self.debug_enabled = debug
        self.log_dir = None
        self._file = None
        self._file_error = None
        if log_dir is not None:
            try:
                os.makedirs(log_dir, exist_ok=True)
                self._file = open(os.path.join(log_dir, 'launch.log'), 'a', encoding='utf-8')
                self.log_dir = log_dir
            except OSError as exc:
                self._file_error = f'cannot write the launch log in {log_dir}: {exc.strerror}'

    @classmethod
    def for_new_launch(cls, *, screen=None, debug=False, environment=None):
        """Open a log in a new ``<date-time>-<host>-<pid>`` folder of the default log folder."""
        stamp = datetime.datetime.now().strftime('%Y-%m-%d-%H-%M-%S-%f')
        name = f'{stamp}-{socket.gethostname()}-{os.getpid()}'
        return cls(screen=screen, log_dir=os.path.join(default_log_base_dir(environment), name),
                   debug=debug)

    def _write_screen(self, line: str) -> None:
        if self.screen is None:
            return
        try:
            self.screen.write(line + '\n')
            self.screen.flush()
        except BrokenPipeError:
            # the screen's reader went away (`ros2 launch ... | head`): the launch goes on with
            # its log file only, and nothing fails at the interpreter's exit
            if self.screen is sys.stdout:
                stdout_closed()
            self.screen = None
        except ValueError:
            pass

    def _write_file(self, line: str) -> None:
        if self._file is not None:
            self._file.write(f'{time.time():.7f} {line}\n')
            self._file.flush()

    def log(self, name: str, level: str, message: str) -> None:
        """One launch message from logger ``name`` (``launch``, ``node-1`` ...)."""
        if level not in LEVELS:
            raise ValueError(f'unknown log level {level!r}')
        line = f'[{level}] [{name}]: {message}'
        self._write_file(line)
        if level != 'DEBUG' or self.debug_enabled:
            self._write_screen(line)

    def debug(self, name, message):
        self.log(name, 'DEBUG', message)

    def info(self, name, message):
        self.log(name, 'INFO', message)

    def warning(self, name, message):
        self.log(name, 'WARNING', message)

    def error(self, name, message):
        self.log(name, 'ERROR', message)

    def output(self, label: str, line: str, *, screen: bool, log: bool) -> None:
        """One line of a process' output, shown as ``[label] line``."""
        text = f'[{label}] {line}'
        if log:
            self._write_file(text)
        if screen:
            self._write_screen(text)

    def announce(self) -> None:
        """Log the first messages of a launch (where the log is, the verbosity)."""
        if self.log_dir is not None:
            self.info('launch', f'All log files can be found below {self.log_dir}')
        elif self._file_error is not None:
            self.warning('launch', self._file_error)
        self.info('launch', 'Default logging verbosity is set to '
                  + ('DEBUG' if self.debug_enabled else 'INFO'))

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
