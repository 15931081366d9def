"""backend.physics.bisect: the compiled code's bisections give what numpy's searchsorted gives,
ties, ends, NaN (sorted last, as numpy sorts it) and empty arrays included."""

from __future__ import annotations

import numpy as np
import pytest

from backend.physics.bisect import search_left, search_right


@pytest.mark.parametrize("array", [
    np.array([]),
    np.array([1.0]),
    np.array([0.0, 1.0, 1.0, 1.0, 2.5, 7.0]),
    np.array([-3.0, 0.0, 0.0, 4.0, np.nan, np.nan]),
    np.sort(np.random.default_rng(7).normal(size=101)),
])
def test_bisections_match_numpys_searchsorted(array):
    values = [-np.inf, -5.0, -3.0, 0.0, 1.0, 1.5, 2.5, 7.0, 9.0, np.inf, np.nan]
    values += list(array[np.isfinite(array)])
    for v in values:
        assert search_left(array, v) == np.searchsorted(array, v, side="left"), v
        assert search_right(array, v) == np.searchsorted(array, v, side="right"), v
