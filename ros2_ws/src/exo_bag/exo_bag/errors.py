"""The one exception of exo_bag."""


class BagError(Exception):
    """A bag cannot be written or read; the message is one line naming the path and the problem."""
