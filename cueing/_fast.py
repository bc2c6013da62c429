"""The cueing's speed machinery: pointwise work in cache-sized chunks, on all cores.

The washout's per-sample rotations (``R(beta) f`` on a whole flight) are
elementwise; on a long flight their temporaries fall out of cache. Chunks of
a few thousand samples stay in cache, and numpy releases the GIL inside each
operation, so two threads keep two cores busy. The reference of each kernel
is the plain call on the whole arrays (:func:`auditor.core.frames.rotate`),
which the tests hold it to; compiled kernels can replace this module.
"""

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray

from auditor.core.frames import rotate

#: Samples per chunk: a few (16384, 3) float64 temporaries (384 KiB each).
CHUNK = 16384


def rotated(rpy: NDArray, v: NDArray, chunk: int = CHUNK) -> NDArray:
    """``R(rpy) v`` per sample (body to reference axes, Eq 2), chunk by chunk.

    Parameters
    ----------
    rpy : ndarray, shape (n, 3)
        ZYX Euler angles, rad.
    v : ndarray, shape (n, 3)
        Vectors in body axes.

    Returns
    -------
    ndarray, shape (n, 3), C-contiguous
        The vectors in reference axes; equal to ``rotate(rpy, v)[0]``.
    """
    n = rpy.shape[0]
    out = np.empty((n, 3))
    slices = [slice(i, min(i + chunk, n)) for i in range(0, n, chunk)]

    def fill(sl: slice) -> None:
        out[sl] = rotate(rpy[sl], v[sl])[0]

    if len(slices) <= 1:
        for sl in slices:
            fill(sl)
        return out
    with ThreadPoolExecutor(min(len(slices), os.cpu_count() or 1)) as pool:
        list(pool.map(fill, slices))
    return out
