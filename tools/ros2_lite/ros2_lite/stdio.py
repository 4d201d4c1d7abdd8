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
