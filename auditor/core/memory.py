"""Giving freed memory back to the operating system.

A long log is decoded into many arrays of a few hundred kB that the C
allocator (glibc's malloc) carves from its heap, between the temporaries of
each window. Once they are joined into the flight's columns and freed, the
heap is full of free holes that a later large array cannot use, and the
process keeps them: on a ten-hour tlog about 250 MB of the reader's peak
was such holes. :func:`release_freed` asks the allocator to return every
free page to the system, so the peak that follows starts from what is in use.
"""

import ctypes
import ctypes.util
import functools
from typing import Any


@functools.cache
def _malloc_trim() -> Any:
    """glibc's ``malloc_trim``, or None where the C library has none (musl, macOS, Windows)."""
    name = ctypes.util.find_library("c")
    try:
        fn = ctypes.CDLL(name).malloc_trim
    except (OSError, AttributeError, TypeError):
        return None
    fn.argtypes = [ctypes.c_size_t]
    fn.restype = ctypes.c_int
    return fn


def release_freed() -> bool:
    """Return the heap's free pages to the operating system; whether the C library could.

    Costs a walk over the allocator's free lists (about a millisecond); the
    pages come back zeroed, on first touch, when they are needed again.
    """
    fn = _malloc_trim()
    if fn is None:
        return False
    fn(0)
    return True


#: glibc's mallopt parameter for the number of malloc arenas (malloc.h).
_M_ARENA_MAX = -8


def limit_arenas(n: int = 1) -> bool:
    """Let glibc's malloc make at most ``n`` arenas from now on; whether the C library could.

    Each thread that allocates otherwise gets an arena of its own, which
    reserves 64 MB of address space: under an address-space limit
    (``RLIMIT_AS``) that counts threads rather than data. What
    ``MALLOC_ARENA_MAX`` does for a process started with it.
    """
    try:
        fn = ctypes.CDLL(ctypes.util.find_library("c")).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_int]
    fn.restype = ctypes.c_int
    return bool(fn(_M_ARENA_MAX, int(n)))
