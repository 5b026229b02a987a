"""Numbers from users, checked once where they come in.

Two kinds of source, one set of rules:

- *text* (command-line options, coordinates, query lines, YAML values):
  plain decimal notation only. Python's ``int()`` and ``float()`` also take
  digit separators (``1_0`` is 10), ``inf``, ``nan`` and thousands of digits
  (then fail with their own error); here an integer is at most
  :data:`MAX_DIGITS` digits with an optional sign, a real number is a decimal
  with an optional exponent, and both must be finite and in range;
- *Python values* (the API): an integer where a count or a cell is meant (a
  Python or numpy integer, not ``True`` and not ``8.0``), a finite real
  number where a weight or a distance is.

Every check raises :class:`~vikpath.core.errors.InputError` naming the value.

>>> parse_int("-12", "--seed")
-12
>>> parse_int("1_0", "--seed")
Traceback (most recent call last):
...
vikpath.core.errors.InputError: bad --seed '1_0': expected an integer, e.g. 3
>>> parse_real("2.5e-1", "--w-o", low=0.0)
0.25
>>> check_int(8.0, "connectivity")
Traceback (most recent call last):
...
vikpath.core.errors.InputError: connectivity must be an integer, got 8.0
"""

from __future__ import annotations

import math
import re
from numbers import Integral, Real

import numpy as np

from .errors import InputError

#: The most digits an integer in text may have (int64 holds 18 in full).
MAX_DIGITS = 18
#: The longest number in text: more is not a number anyone meant.
MAX_NUMBER_CHARS = 64

_DIGITS = re.compile(r"[+-]?[0-9]+")
#: What may surround a number: the blanks a person types or a line ends with;
#: not the rest of what str.strip() takes (control characters such as \x1f,
#: which int() itself refuses, found by the hypothesis test of parse_int).
BLANKS = " \t\r\n"
_REAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,4})?")


def shown(text: str, limit: int = 40) -> str:
    """``text`` quoted for a message, cut short when long (a 5,000-digit
    value makes a one-line message, not a screenful)."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _range_text(low, high) -> str:
    if low is not None and high is not None:
        return f"in [{low:g}, {high:g}]"
    return f">= {low:g}" if low is not None else f"<= {high:g}"


def _in_range(number, what: str, low, high, given) -> None:
    """Refuse ``number`` outside [low, high], showing ``given`` (a string as
    typed, or the value itself, shown by its repr: made only on a refusal)."""
    if (low is not None and number < low) or (high is not None and number > high):
        shown_value = given if isinstance(given, str) else repr(given)
        raise InputError(f"{what} must be {_range_text(low, high)}, got {shown_value}")


_TOO_LONG = f"more than {MAX_DIGITS} digits"


def _integer_fault(body: str) -> str | None:
    """What keeps ``body`` from being an integer vikpath takes, or None."""
    if not _DIGITS.fullmatch(body):
        return "expected an integer, e.g. 3"
    if len(body.lstrip("+-")) > MAX_DIGITS:
        return _TOO_LONG
    return None


def parse_int(text: str, what: str, *, low: int | None = None, high: int | None = None) -> int:
    """An integer from ``text`` (surrounding blanks allowed), or :class:`InputError`."""
    body = text.strip(BLANKS)
    fault = _integer_fault(body)
    if fault is not None:
        raise InputError(f"bad {what} {shown(text)}: {fault}")
    number = int(body)
    _in_range(number, what, low, high, body)
    return number


def parse_real(text: str, what: str, *, low: float | None = None, high: float | None = None) -> float:
    """A finite real number from ``text`` (decimal, optional exponent), or :class:`InputError`."""
    body = text.strip(BLANKS)
    if len(body) > MAX_NUMBER_CHARS or not _REAL.fullmatch(body):
        raise InputError(f"bad {what} {shown(text)}: expected a number, e.g. 0.5")
    number = float(body)
    if not math.isfinite(number):  # 1e400
        raise InputError(f"bad {what} {shown(text)}: the number is too large")
    _in_range(number, what, low, high, body)
    return number


def parse_pair(text: str, what: str, *, integers: bool, example: str, unit: str | None = None) -> tuple:
    """``"X,Y"`` as two integers (cells) or two finite reals (metres);
    ``unit`` says what the two are in the message (default: "with two
    integers" or "with two numbers")."""
    parts = text.split(",")
    kind = unit or ("with two integers" if integers else "with two numbers")
    if len(parts) != 2:
        raise InputError(f"bad {what} {shown(text)}: expected X,Y {kind}, e.g. {example}")
    parse = parse_int if integers else parse_real
    try:
        return tuple(parse(part, what) for part in parts)
    except InputError:
        too_long = integers and any(_integer_fault(part.strip()) == _TOO_LONG for part in parts)
        reason = f"a coordinate has {_TOO_LONG}" if too_long else f"expected X,Y {kind}, e.g. {example}"
        raise InputError(f"bad {what} {shown(text)}: {reason}") from None


def is_integer(value) -> bool:
    """Whether ``value`` is an integer object (Python or numpy), not a bool."""
    return isinstance(value, (Integral, np.integer)) and not isinstance(value, (bool, np.bool_))


def whole_number(value) -> int | None:
    """``value`` as an int when it is an integer object or a finite float
    with no fraction (a cell from a float array), else ``None``."""
    if is_integer(value):
        return int(value)
    if isinstance(value, (float, np.floating)) and math.isfinite(value) and value == math.floor(value):
        return int(value)
    return None


def check_int(value, what: str, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as a Python int when it is an integer object in range."""
    if not is_integer(value):
        raise InputError(f"{what} must be an integer, got {value!r}")
    number = int(value)
    _in_range(number, what, low, high, value)  # never a str here: refused above
    return number


def check_real(value, what: str, *, low: float | None = None, high: float | None = None) -> float:
    """``value`` as a finite Python float when it is a real number in range
    (an int or float, Python or numpy; not a bool, a string or a complex)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (Real, np.integer, np.floating)):
        raise InputError(f"{what} must be a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an int of 400 digits
        number = math.inf
    if not math.isfinite(number):
        raise InputError(f"{what} must be a finite number, got {value!r}")
    _in_range(number, what, low, high, value)  # never a str here: refused above
    return number
