"""The exceptions of exo_bag: :class:`BagError` and its write-failure case."""

import errno as _errno


class BagError(Exception):
    """A bag cannot be written or read; the message is one line naming the path and the problem."""


class BagWriteError(BagError):
    """
    A write to a bag's file failed (disk full, I/O error, read-only file system).

    The message names the file and the operating system's reason, e.g.
    ``runs/x/x_0.mcap: write failed: No space left on device (ENOSPC)``; ``errno`` is the
    error number (None if unknown).
    """

    def __init__(self, message: str, errno=None):
        super().__init__(message)
        self.errno = errno


def describe_os_error(err: OSError) -> str:
    """
    Return the reason of an ``OSError`` as one short text.

    The operating system's text and the symbolic errno, e.g.
    ``No space left on device (ENOSPC)``; ``str(err)`` if the error carries no errno.
    """
    if err.errno is None:
        return str(err) or type(err).__name__
    name = _errno.errorcode.get(err.errno, str(err.errno))
    return f'{err.strerror or str(err)} ({name})'
