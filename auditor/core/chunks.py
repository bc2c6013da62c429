"""Evaluate a per-sample computation in cache-sized chunks, on all cores.

The model's arithmetic is elementwise over (n, 6) arrays; on whole long
trajectories its temporaries fall out of cache and the run is memory-bound.
Chunks of a few thousand samples stay in cache, and numpy releases the GIL
inside each operation, so two threads keep two cores busy.

Layout of the joined arrays: C-contiguous, except dataclass fields declared
with ``metadata=COMPONENT_MAJOR``, shape (n, ..., 3), which are stored
component-major (``x[..., k]`` is a contiguous array for each k, as the
model's component arithmetic writes them). The layout is the same at every
length, one chunk or many.
"""

import dataclasses
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray

from auditor.core import frames

#: Samples per chunk: (4096, 6) float64 temporaries are 192 KiB each.
CHUNK = 4096

#: Field metadata of an (n, ..., 3) array stored component-major.
COMPONENT_MAJOR = {"layout": "component-major"}


def map_chunks(fn: Callable[[slice], Any], n: int, chunk: int = CHUNK) -> Any:
    """Run ``fn(slice)`` over consecutive chunks of ``range(n)`` and join them.

    ``fn`` returns a dataclass or a dict whose arrays have the sample axis
    first (nested dataclasses and dicts too); the joined result has the same
    type, arrays filled chunk by chunk into arrays allocated once in the
    layout of the module docstring, other fields taken from the first chunk.
    Each chunk's result is dropped as soon as it is copied, so memory stays
    at the output plus a few chunks. A single chunk is returned as ``fn``
    made it where its arrays already have that layout (no copy), else copied.
    """
    slices = [slice(i, min(i + chunk, n)) for i in range(0, n, chunk)] or [slice(0, 0)]
    if len(slices) == 1:
        return _in_layout(fn(slices[0]), False)
    workers = min(len(slices), os.cpu_count() or 1)
    with ThreadPoolExecutor(workers) as pool:
        parts = pool.map(fn, slices)
        first = next(parts)
        out, fill = _allocate(first, n, False)
        fill(first, slices[0])
        for sl, part in zip(slices[1:], parts):
            fill(part, sl)
    return out()


class Rows:
    """Arrays for ``n`` samples, filled part by part: the joined result of
    parts made elsewhere (the blocks of a long flight), in the layout of
    :func:`map_chunks`, allocated once from the first part."""

    def __init__(self, n: int):
        self.n = n
        self._build: Callable[[], Any] | None = None
        self._fill: Callable[[Any, slice], None] | None = None

    def put(self, part: Any, sl: slice) -> None:
        """Copy ``part`` (arrays with the sample axis first) into rows ``sl``."""
        if self._fill is None:
            self._build, self._fill = _allocate(part, self.n, False)
        self._fill(part, sl)

    def result(self) -> Any:
        """The joined arrays (every row must have been put)."""
        if self._build is None:
            raise ValueError("no part was put")
        return self._build()


@cache
def _layouts(cls: type) -> tuple[tuple[str, bool], ...]:
    """Each field of a dataclass and whether it is declared component-major."""
    return tuple((f.name, f.metadata.get("layout") == COMPONENT_MAJOR["layout"]) for f in dataclasses.fields(cls))


def _has_layout(a: NDArray, component_major: bool) -> bool:
    if not component_major or a.ndim < 2:
        return bool(a.flags.c_contiguous)
    # component-major: the last axis outermost, the others C-ordered inside it
    step, want = a.itemsize, []
    for d in reversed(a.shape[:-1]):
        want.append(step)
        step *= d
    return a.strides == tuple(reversed(want)) + (step,) or a.size == 0


def _empty(shape: tuple, dtype: DTypeLike, component_major: bool) -> NDArray:
    if component_major:
        return np.moveaxis(np.empty((shape[-1],) + shape[:-1], dtype=dtype), 0, -1)
    return np.empty(shape, dtype=dtype)


def _conforms(part: Any, component_major: bool) -> bool:
    """Every array in ``part`` already has its declared layout."""
    if isinstance(part, np.ndarray):
        return part.ndim == 0 or _has_layout(part, component_major)
    if isinstance(part, dict):
        return all(_conforms(v, False) for v in part.values())
    if dataclasses.is_dataclass(part) and not isinstance(part, type):
        return all(_conforms(getattr(part, name), cm) for name, cm in _layouts(type(part)))
    return True


def _in_layout(part: Any, component_major: bool) -> Any:
    """``part`` with every array in its declared layout (copied only where it is not)."""
    if _conforms(part, component_major):
        return part
    if dataclasses.is_dataclass(part) and not isinstance(part, type):
        return type(part)(**{name: _in_layout(getattr(part, name), cm) for name, cm in _layouts(type(part))})
    if isinstance(part, dict):
        return {k: _in_layout(v, False) for k, v in part.items()}
    out = _empty(part.shape, part.dtype, component_major)
    out[...] = part
    return out


def _allocate(template: Any, n: int, component_major: bool) -> tuple[Callable[[], Any], Callable[[Any, slice], None]]:
    """Output arrays shaped like ``template``'s with n samples, and a filler.

    Returns ``(build, fill)``: ``fill(part, sl)`` copies a chunk's arrays
    into rows ``sl``; ``build()`` makes the joined result.
    """
    if dataclasses.is_dataclass(template) and not isinstance(template, type):
        subs = {name: _allocate(getattr(template, name), n, cm) for name, cm in _layouts(type(template))}

        def fill_fields(part: Any, sl: slice) -> None:
            for name, (_, f) in subs.items():
                f(getattr(part, name), sl)

        cls = type(template)
        return (lambda: cls(**{k: b() for k, (b, _) in subs.items()})), fill_fields
    if isinstance(template, dict):
        items = {k: _allocate(v, n, False) for k, v in template.items()}

        def fill_items(part: Any, sl: slice) -> None:
            for k, (_, f) in items.items():
                f(part[k], sl)

        return (lambda: {k: b() for k, (b, _) in items.items()}), fill_items
    if isinstance(template, np.ndarray) and template.ndim >= 1:
        arr = _empty((n,) + template.shape[1:], template.dtype, component_major)

        def fill_rows(part: Any, sl: slice) -> None:
            arr[sl] = part

        return (lambda: arr), fill_rows
    return (lambda: template), (lambda part, sl: None)


# --- the kernel of demand_about_point -------------------------------------------

#: Samples per chunk for light pointwise work (fewer, larger chunks than the model's).
POINTWISE_CHUNK = 16384


def about_point(
    rpy: NDArray, rpy_rate: NDArray, rpy_acc: NDArray, p_c: NDArray, v_c: NDArray, a_c: NDArray, c: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """:func:`auditor.core.demand.demand_about_point`'s position, velocity and
    acceleration of P's origin, in chunks on all cores (its reference is
    ``demand._about_point_reference``). Arrays (n, 3); c (3,)."""

    def chunk(sl: slice) -> dict:
        trig = frames.EulerTrig(rpy[sl])
        omega, alpha, rc = frames.rotate(
            trig,
            frames.body_rates_from_euler_rates(trig, rpy_rate[sl]),
            frames.body_accelerations_from_euler(trig, rpy_rate[sl], rpy_acc[sl]),
            c,
        )
        return {
            "p": p_c[sl] - rc,
            "v": v_c[sl] - _cross(omega, rc),
            "a": a_c[sl] - _cross(alpha, rc) - _cross(omega, _cross(omega, rc)),
        }

    out = map_chunks(chunk, rpy.shape[0], chunk=POINTWISE_CHUNK)
    return out["p"], out["v"], out["a"]


def _cross(a: NDArray, b: NDArray) -> NDArray:
    """Row-wise cross product of (n, 3) arrays (np.cross, without its checks)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)
