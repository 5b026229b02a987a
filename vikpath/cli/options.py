"""The command line's option parsers, enums and one-line errors: every
option value is checked here, by :mod:`vikpath.core.numbers`'s strict
parsers, and a bad one is one line on stderr and exit 2."""

from __future__ import annotations

import functools
import sys
from enum import Enum
from pathlib import Path

import typer
from typer.core import TyperGroup

from ..core.defaults import MAX_WEIGHT
from ..core.errors import InputError, one_line
from ..core.numbers import parse_int, parse_pair, parse_real

# typer re-exports click's BadParameter only; its bases are click's usage
# error and click's error (from typer's own copy of click in typer >= 0.2x,
# from click before), whatever module they live in.
UsageError = typer.BadParameter.__base__
ClickException = UsageError.__base__
NoSuchOption = getattr(sys.modules[UsageError.__module__], "NoSuchOption", None)

#: Options users reach for that a command names otherwise: the hint replaces
#: click's guess by spelling (``--planner`` is not ``--clearance``).
OTHER_NAMES = {
    "plan": {name: "vikpath plan picks its P with --cost, e.g. --cost geometric (or model, target, a P file)"
             for name in ("--planner", "--planners", "--probmap", "--prob-map")},
}


def _usage_message(error) -> str:
    """Click's message for ``error``, with the hint of :data:`OTHER_NAMES`
    for an option another name covers."""
    if NoSuchOption is not None and isinstance(error, NoSuchOption) and error.ctx is not None:
        hint = OTHER_NAMES.get(error.ctx.command.name, {}).get(error.option_name)
        if hint is not None:
            return f"No such option: {error.option_name} ({hint})"
    return error.format_message()


class OneLineErrors(TyperGroup):
    """Click's usage errors (an unknown option, a missing argument, a value
    of the wrong type) as the one line on stderr and exit 2 that every other
    bad input gives, instead of a usage block and a framed box."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            status = super().main(*args, standalone_mode=False, **kwargs)
        except UsageError as error:
            command = error.ctx.command_path if error.ctx is not None else "vikpath"
            typer.echo(f"vikpath: error: {one_line(_usage_message(error))} "
                       f"({command} -h for help)", err=True)
            sys.exit(EXIT_BAD_INPUT)
        except ClickException as error:
            typer.echo(f"vikpath: error: {one_line(error.format_message())}", err=True)
            sys.exit(error.exit_code)
        except typer.Abort:
            typer.echo("vikpath: interrupted", err=True)
            sys.exit(130)
        sys.exit(status if isinstance(status, int) else 0)


def strict(parse, text, kind: type, expected: str):
    """``text`` through ``parse`` (:mod:`vikpath.core.numbers`), a click error saying ``expected`` otherwise."""
    if isinstance(text, kind):  # a default, already a number
        return text
    try:
        return parse(text, "value")
    except InputError:
        raise typer.BadParameter(f"{text!r} is not {expected}") from None


def REAL(text) -> float:
    """An option's number: finite, plain decimal notation (no ``1_0``, ``inf`` or ``nan``)."""
    return strict(parse_real, text, float, "a finite number in decimal notation, e.g. 0.5")


def SEED(text) -> int:
    """A seed: an integer in 0 .. 2^63 - 1 (what numpy's generators take)."""
    number = INT(text)
    if not 0 <= number < 2 ** 63:
        raise typer.BadParameter(f"{text!r} is not a seed: expected an integer >= 0")
    return number


def COUNT(text) -> int:
    """A count of at least one (epochs, batches)."""
    number = INT(text)
    if number < 1:
        raise typer.BadParameter(f"{text!r}: expected an integer >= 1")
    return number


def INT(text) -> int:
    """An option's integer: plain decimal notation (no ``1_0``, no ``8.0``)."""
    return strict(parse_int, text, int, "an integer, e.g. 3")


def WEIGHT(text) -> float:
    """A weight (``--w-h``, ``--w-o``, ``--w-s``): a number in [0, :data:`MAX_WEIGHT`]."""
    number = REAL(text)
    if not 0.0 <= number <= MAX_WEIGHT:
        raise typer.BadParameter(f"{text!r} is not a weight in [0, {MAX_WEIGHT:g}]")
    return number


def GREY(text) -> int:
    """A grey level (``--threshold``): an integer in 0..255."""
    number = INT(text)
    if not 0 <= number <= 255:
        raise typer.BadParameter(f"{text!r} is not a grey level in 0..255")
    return number


def PATH(text) -> Path:
    """A file name; an empty one is refused (``Path("")`` would be the current folder)."""
    if isinstance(text, Path):  # a default
        return text
    if not text:
        raise typer.BadParameter("an empty path")
    return Path(text)

EXIT_NO_PATH = 1
EXIT_BAD_INPUT = 2


def fail(message: str) -> None:
    typer.echo(f"vikpath: error: {message}", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


def user_errors(command):
    """Turn :class:`InputError` (and unreadable files) into one line and exit 2."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except InputError as error:
            fail(str(error))
        except OSError as error:  # e.g. an output folder we cannot write
            fail(f"{error.filename or ''}: {error.strerror or error}".lstrip(": "))

    return wrapper


def parse_xy(name: str, text: str) -> tuple[int, int]:
    """``"3,4"`` -> ``(3, 4)``; anything else is an :class:`InputError`."""
    return parse_pair(text, name, integers=True, example="3,4")


class OutputFormat(str, Enum):
    json = "json"
    csv = "csv"
    text = "text"


class Border(str, Enum):
    free = "free"
    obstacle = "obstacle"


class Connectivity(str, Enum):
    four = "4"
    eight = "8"


def number_list(name: str, text: str | None, count: int) -> tuple[float, ...] | None:
    """``"0.8,0.1,0.1"`` -> ``(0.8, 0.1, 0.1)``."""
    if text is None:
        return None
    parts = text.split(",")
    try:
        if len(parts) != count:
            raise InputError("")
        return tuple(parse_real(part, name) for part in parts)
    except InputError:
        raise InputError(f"bad {name} {text!r}: expected {count} comma-separated numbers") from None


def int_list(option: str, text: str | None) -> tuple | None:
    """``16,16,8,3`` -> (16, 16, 8, 3); None stays None."""
    if text is None:
        return None
    try:
        values = tuple(parse_int(part, option) for part in text.split(","))
    except InputError:
        raise InputError(f"{option} must be positive integers separated by commas, got {text!r}") from None
    if not values or min(values) < 1:
        raise InputError(f"{option} must be positive integers separated by commas, got {text!r}")
    return values


def real_pair(option: str, text: str | None) -> tuple | None:
    """``0.2,0.4`` -> (0.2, 0.4); None stays None (the ranges are checked with the settings)."""
    if text is None:
        return None
    parts = text.split(",")
    if len(parts) != 2:
        raise InputError(f"{option} must be two numbers separated by a comma, e.g. 0.2,0.4, got {text!r}")
    return tuple(parse_real(part, option) for part in parts)


def share_range(option: str, text: str | None) -> tuple | None:
    """``0.3`` -> (0.3, 0.3), ``0.25,0.3`` -> (0.25, 0.3); None stays None."""
    if text is None:
        return None
    return real_pair(option, text) if "," in text else (parse_real(text, option),) * 2

