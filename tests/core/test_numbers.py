"""Numbers as users type them (:mod:`vikpath.core.numbers`): plain integers
and finite decimals only, pairs of them, refused in one line otherwise."""

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from vikpath.commands.plan import parse_metres
from vikpath.core.errors import InputError
from vikpath.core.numbers import parse_int, parse_pair, parse_real

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@FAST
@given(st.text(max_size=30))
@example("0\x1f")  # str.strip() took the control character, int() does not: refused now
def test_parse_int_takes_plain_integers_only(text):
    try:
        value = parse_int(text, "x")
    except InputError as error:
        assert "x" in str(error) and "\n" not in str(error)
        return
    assert re.fullmatch(r"[+-]?[0-9]{1,18}", text.strip()) and value == int(text)


@FAST
@given(st.one_of(st.text(max_size=30), st.floats().map(repr), st.integers().map(str)))
def test_parse_real_gives_finite_numbers_or_refuses(text):
    try:
        value = parse_real(text, "x")
    except InputError:
        return
    assert np.isfinite(value) and "_" not in text and value == float(text)


@pytest.mark.parametrize("text", ["1_0", "nan", "inf", "-inf", "1e400", "0x10", "١٢", "9" * 5000, "1,5", ""])
def test_parse_real_refuses_what_python_would_take_or_choke_on(text):
    with pytest.raises(InputError):
        parse_real(text, "--w-o")


@pytest.mark.parametrize("text", ["0_7,0.25", "１,2", "1,2,3", "1", "nan,1", "1e400,0", ""])
def test_a_pair_in_metres_is_parsed_as_strictly_as_any_number(text):
    """--world points and query lines take the same numbers (issue 29 #2: ``0_7`` was 7 m)."""
    with pytest.raises(InputError, match="expected X,Y in metres"):
        parse_metres("--goal", text)
    assert parse_metres("--goal", " 0.7 , -2.5 ") == (0.7, -2.5)


def test_pairs_of_cells_are_integers():
    assert parse_pair("3,4", "--start", integers=True, example="3,4") == (3, 4)
    with pytest.raises(InputError, match="bad --start '3.5,4': expected X,Y with two integers"):
        parse_pair("3.5,4", "--start", integers=True, example="3,4")
