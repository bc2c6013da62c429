"""The filters' recursion as a numba kernel, for a process that has loaded numba already.

:func:`auditor.core.sosfilter.sosfilt` runs scipy's compiled loop, which filters each signal along
a row, so time-first columns cost it two transposed copies: on a one-hour flight's (n, 3) channels
this kernel, which walks the samples in place, is 5-10 % faster. It is taken only where numba is
loaded anyway (a long flight's reader, model or tilt loop loaded it): importing numba for it alone
would cost a short check more than its whole washout. The tests hold it, as they hold scipy's loop,
to ``scipy.signal.sosfilt`` bit for bit.
"""

import numba
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True)
def sosfilt_rows(sos: NDArray, x: NDArray, zi: NDArray) -> None:  # pragma: no cover - compiled; tested against scipy
    """Direct form II transposed along axis 0 of ``x`` (n, k), in place; ``zi`` (m, 2, k) left as the
    final states. The same operations, in the same order, as scipy's loop."""
    n, k = x.shape
    m = sos.shape[0]
    for i in range(n):
        for j in range(k):
            xc = x[i, j]
            for s in range(m):
                y = sos[s, 0] * xc + zi[s, 0, j]
                zi[s, 0, j] = sos[s, 1] * xc - sos[s, 4] * y + zi[s, 1, j]
                zi[s, 1, j] = sos[s, 2] * xc - sos[s, 5] * y
                xc = y
            x[i, j] = xc
