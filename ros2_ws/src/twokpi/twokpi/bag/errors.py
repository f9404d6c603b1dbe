"""The one error type of the bag tools: a user-facing problem with a readable message.

The command-line tools print it and exit non-zero, never with a traceback.
"""


class BagError(Exception):
    """A bag cannot be written, read or recovered as asked (message says why)."""
