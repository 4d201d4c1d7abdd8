"""One process harness for every test that starts processes (launch_testing style)."""

import os
import queue
import re
import signal
import subprocess
import threading
import time

DEADLINE_S = 120.0


class Process:
    """A started subprocess whose merged output is read line by line in a thread.

    Parameters
    ----------
    cmd : sequence
        The command line.
    name : str, optional
        Shown in failure messages (default: the program name).
    new_session : bool
        Start it in its own session/process group (so :meth:`kill_group` reaches its
        children); a signal sent with :meth:`send_signal` still goes to the process alone.
    """

    def __init__(self, cmd, *, name=None, new_session=False, **kwargs):
        self.cmd = [str(c) for c in cmd]
        self.name = name or os.path.basename(self.cmd[0])
        self.popen = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True, bufsize=1, start_new_session=new_session,
                                      **kwargs)
        self.lines = []
        self._queue = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.popen.stdout:
            self._queue.put(line.rstrip('\n'))
        self._queue.put(None)

    def _drain(self):
        while True:
            try:
                line = self._queue.get_nowait()
            except queue.Empty:
                return
            if line is None:
                self._queue.put(None)
                return
            self.lines.append(line)

    @property
    def output(self) -> str:
        """Everything printed so far."""
        self._drain()
        return '\n'.join(self.lines)

    def wait_for_line(self, pattern, timeout=DEADLINE_S):
        """The first output line matching regex ``pattern``; fails at the deadline."""
        regex = re.compile(pattern)
        self._drain()
        for line in self.lines:
            if regex.search(line):
                return line
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise AssertionError(f'{self.name}: no line matching {pattern!r} within '
                                     f'{timeout} s; output:\n{self.output}')
            try:
                line = self._queue.get(timeout=min(remaining, 0.5))
            except queue.Empty:
                continue
            if line is None:
                self._queue.put(None)
                raise AssertionError(f'{self.name}: ended without a line matching {pattern!r};'
                                     f' output:\n{self.output}')
            self.lines.append(line)
            if regex.search(line):
                return line

    def send_signal(self, sig=signal.SIGINT):
        """Signal the process (not its children) if it still runs."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)

    signal = send_signal

    def wait(self, timeout=DEADLINE_S) -> int:
        """Exit code, after all output has been read; fails (and kills) at the deadline."""
        try:
            code = self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self._dump_stacks()
            self.kill_group()
            raise AssertionError(f'{self.name}: did not exit within {timeout} s; '
                                 f'output:\n{self.output}') from None
        self._reader.join(timeout=timeout)
        self._drain()
        return code

    def _dump_stacks(self) -> None:
        """Ask a hung process for its threads' stacks (SIGUSR1), for the failure message.

        The ros2 command registers faulthandler on SIGUSR1: the output then shows where it hangs.
        """
        if self.popen.poll() is not None:
            return
        try:
            self.popen.send_signal(signal.SIGUSR1)
        except ProcessLookupError:
            return
        try:
            self.popen.wait(timeout=2.0)  # a process without the handler dies of SIGUSR1
        except subprocess.TimeoutExpired:
            pass
        self._drain()

    def stop(self, timeout=30.0) -> int:
        """SIGINT, then the exit code."""
        self.send_signal(signal.SIGINT)
        return self.wait(timeout)

    def kill(self):
        """SIGKILL the process if it still runs."""
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.wait(timeout=DEADLINE_S)

    def kill_group(self):
        """SIGKILL the process and (with new_session) its process group."""
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                self.popen.kill()
            self.popen.wait()

    def assert_no_traceback(self):
        assert 'Traceback' not in self.output, f'{self.name} printed a traceback:\n{self.output}'
