"""The project's ``ros2`` command for tests: run it, check one-line errors, start processes.

Shared by the tests of tools/ros2_lite (tests/tools) and of the ``ros2 bag`` verb (tests/exo_bag),
whose conftests import the ``ros2`` and ``start_process`` fixtures from here.
"""

import contextlib
import pathlib
import subprocess
import sys

import pytest

from procs import Process

DATA = pathlib.Path(__file__).resolve().parent.parent / 'tools' / 'data'
# The project's ros2 command, whatever `ros2` is first on PATH.
ROS2 = [sys.executable, '-m', 'ros2_lite.cli']
# Upper bound for a subprocess to do what the test waits for (failure detection only).
DEADLINE_S = 60.0


def run_ros2(*args, timeout=DEADLINE_S, **kwargs):
    """Run ``ros2 ARGS...`` to completion; text stdout/stderr captured."""
    return subprocess.run(ROS2 + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout, **kwargs)


#: A node with typed parameters, publishers, a subscription and services (tests/tools).
PARAM_TALKER = DATA.parent / 'param_talker.py'


@contextlib.contextmanager
def param_talker(*ros_args):
    """Run the param talker (``--ros-args`` + ``ros_args`` if given) until the block ends.

    Yields the Process once it is ready; at the end it must exit 0 on SIGINT, no traceback.
    """
    cmd = [sys.executable, str(PARAM_TALKER)] + (['--ros-args', *ros_args] if ros_args else [])
    process = Process(cmd, name='param_talker', new_session=True)
    try:
        process.wait_for_line('^ready$')
        yield process
        assert process.stop() == 0, process.output
        process.assert_no_traceback()
    finally:
        process.kill_group()


def run_all(*commands):
    """Run several ``ros2`` commands at the same time; their CompletedProcess, in order."""
    procs = [subprocess.Popen(ROS2 + [str(a) for a in cmd], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for cmd in commands]
    try:
        results = []
        for proc in procs:
            out, err = proc.communicate(timeout=DEADLINE_S)
            results.append(subprocess.CompletedProcess(proc.args, proc.returncode, out, err))
        return results
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def assert_one_line_error(result, *fragments, code=2):
    """Exit ``code``, one line on stderr containing every fragment, no traceback."""
    assert result.returncode == code, (result.returncode, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    assert 'Traceback' not in result.stdout + result.stderr


@pytest.fixture
def start_process():
    """``start_process(cmd, **popen_kwargs) -> Process``; leftovers are killed afterwards."""
    started = []

    def start(cmd, **kwargs):
        process = Process(cmd, **kwargs)
        started.append(process)
        return process
    yield start
    for process in started:
        process.kill()


def python_script(body: str) -> str:
    """An executable Python script text run by this test interpreter."""
    return f'#!{sys.executable}\n{body}'


class Ros2Cli:
    """What the tests need to run the project's ``ros2`` command."""

    cmd = ROS2
    data = DATA
    deadline = DEADLINE_S

    @staticmethod
    def run(*args, **kwargs):
        return run_ros2(*args, **kwargs)

    @staticmethod
    def assert_one_line_error(result, *fragments, code=2):
        assert_one_line_error(result, *fragments, code=code)

    @staticmethod
    def python_script(body):
        return python_script(body)


@pytest.fixture
def ros2():
    """:class:`Ros2Cli`: ``ros2.run(...)``, ``ros2.cmd``, ``ros2.data`` ..."""
    return Ros2Cli()
