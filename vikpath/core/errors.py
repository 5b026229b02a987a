"""The one exception type for bad input from a user, and the one-line form of a message."""


class InputError(ValueError):
    """A bad value, file or option from the user.

    The command line prints its message as one line on stderr and exits 2;
    the Python API lets it propagate (it is a ``ValueError``). Messages name
    the offending value or file.
    """


def one_line(message) -> str:
    """``message`` (any object's text) on one line, its runs of white space
    one space each: how every error reaches a user."""
    return " ".join(str(message).split())
