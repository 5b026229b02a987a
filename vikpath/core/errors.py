"""The one exception type for bad input from a user."""


class InputError(ValueError):
    """A bad value, file or option from the user.

    The command line prints its message as one line on stderr and exits 2;
    the Python API lets it propagate (it is a ``ValueError``). Messages name
    the offending value or file.
    """
