"""auditor.core.indexsets against numpy's own set routines, which it stands in for."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from auditor.core import indexsets

_INTS = hnp.arrays(np.int64, st.integers(0, 200), elements=st.integers(-50, 50))


@settings(max_examples=200, deadline=None)
@given(_INTS, _INTS)
def test_unique_and_union_are_numpys(a, b):
    for got, want in ((indexsets.unique(a), np.unique(a)), (indexsets.union(a, b), np.union1d(a, b))):
        assert got.dtype == want.dtype
        np.testing.assert_array_equal(got, want)


def test_the_inputs_are_left_alone_and_a_scalar_or_empty_array_works():
    a = np.array([3, 1, 3, 2])
    assert indexsets.unique(a).tolist() == [1, 2, 3]
    assert a.tolist() == [3, 1, 3, 2]
    assert indexsets.unique(np.zeros(0, dtype=np.int64)).shape == (0,)
    assert indexsets.unique(7).tolist() == [7]
    assert indexsets.union(np.zeros(0, dtype=np.int64), [5, 5, 4]).tolist() == [4, 5]
