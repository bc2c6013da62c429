"""Evaluate a per-sample model in cache-sized chunks, on all cores.

The model's arithmetic is elementwise over (n, 6) arrays; on whole long
trajectories its temporaries fall out of cache and the run is memory-bound.
Chunks of a few thousand samples stay in cache, and numpy releases the GIL
inside each operation, so two threads keep two cores busy.
"""

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

#: Samples per chunk: (4096, 6) float64 temporaries are 192 KiB each.
CHUNK = 4096


def map_chunks(fn, n: int, chunk: int = CHUNK):
    """Run ``fn(slice)`` over consecutive chunks of ``range(n)`` and join them.

    ``fn`` returns a dataclass or a dict whose arrays have the sample axis
    first (nested dataclasses and dicts too); the joined result has the same
    type, arrays filled chunk by chunk into
    arrays allocated once (vectors of shape (n, ..., 3) stored
    component-major), other fields taken from the first chunk. Each chunk's
    result is dropped as soon as it is copied, so memory stays at the output
    plus a few chunks.
    """
    slices = [slice(i, min(i + chunk, n)) for i in range(0, n, chunk)] or [slice(0, 0)]
    if len(slices) == 1:
        return fn(slices[0])
    workers = min(len(slices), os.cpu_count() or 1)
    with ThreadPoolExecutor(workers) as pool:
        parts = pool.map(fn, slices)
        first = next(parts)
        out, fill = _allocate(first, n)
        fill(first, slices[0])
        for sl, part in zip(slices[1:], parts):
            fill(part, sl)
    return out()


def _allocate(template, n: int):
    """Output arrays shaped like ``template``'s with n samples, and a filler.

    Returns ``(build, fill)``: ``fill(part, sl)`` copies a chunk's arrays
    into rows ``sl``; ``build()`` makes the joined result.
    """
    if dataclasses.is_dataclass(template):
        subs = {f.name: _allocate(getattr(template, f.name), n) for f in dataclasses.fields(template)}

        def fill(part, sl):
            for name, (_, f) in subs.items():
                f(getattr(part, name), sl)

        return (lambda: type(template)(**{k: b() for k, (b, _) in subs.items()})), fill
    if isinstance(template, dict):
        subs = {k: _allocate(v, n) for k, v in template.items()}

        def fill(part, sl):
            for k, (_, f) in subs.items():
                f(part[k], sl)

        return (lambda: {k: b() for k, (b, _) in subs.items()}), fill
    if isinstance(template, np.ndarray) and template.ndim >= 1:
        shape = (n,) + template.shape[1:]
        if template.ndim >= 3 and template.shape[-1] == 3 and template.shape[-2] != 3:
            arr = np.moveaxis(np.empty((3,) + shape[:-1], dtype=template.dtype), 0, -1)
        else:
            arr = np.empty(shape, dtype=template.dtype)

        def fill(part, sl):
            arr[sl] = part

        return (lambda: arr), fill
    return (lambda: template), (lambda part, sl: None)
