"""
Keep a verb's data on stdout and the middleware's diagnostics off it.

Fast DDS writes its log lines (e.g. shared-memory port warnings) to the process's stdout with
ANSI colours, which breaks ``ros2 topic echo ... | <YAML reader>``. :func:`data_stdout` keeps the
real stdout for the verb's data and points file descriptor 1 (what C++ libraries write to) at
stderr while the verb runs.
"""

import contextlib
import os
import sys

#: Exit status of a command whose standard output was closed (128 + SIGPIPE, as a shell reports
#: a command that SIGPIPE ended).
EXIT_STDOUT_CLOSED = 141


def stdout_closed() -> int:
    """
    End quietly after the reader of standard output went away (``ros2 topic list | head``).

    Points file descriptor 1 at ``/dev/null``, so that the interpreter's last flush of
    ``sys.stdout`` finds a file to write to instead of printing ``Exception ignored ...
    BrokenPipeError``; returns :data:`EXIT_STDOUT_CLOSED`.
    """
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    finally:
        os.close(devnull)
    return EXIT_STDOUT_CLOSED


@contextlib.contextmanager
def data_stdout():
    """Yield a text stream on the original stdout; fd 1 goes to stderr meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    stream = os.fdopen(os.dup(saved), 'w', buffering=1)
    os.dup2(2, 1)
    try:
        yield stream
    finally:
        try:
            stream.flush()
        except (BrokenPipeError, ValueError):
            pass
        os.dup2(saved, 1)
        os.close(saved)
        try:
            stream.close()
        except BrokenPipeError:
            pass
