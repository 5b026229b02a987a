"""`--max-memory` sizes (vikpath/core/memory.py parse_size; issue 29, item 8):
a size too large says so, not that it is below one byte."""

import numpy as np
import pytest
from support import OCCUPANCY, assert_bad_input, run


@pytest.mark.parametrize("size, reason", [
    ("99999999999999999999T", "expected a size below 8 EiB (2^63 bytes)"),
    ("8E", None), ("0.5", "expected a size of at least one byte"),
])
def test_max_memory_out_of_range(tmp_path, size, reason):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    result = run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--max-memory", size)
    if reason is None:  # not a unit vikpath reads
        assert_bad_input(result, f"bad --max-memory '{size}': expected a size such as 8G")
    else:
        assert_bad_input(result, f"bad --max-memory '{size}': {reason}")
