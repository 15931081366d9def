"""Bisection of a sorted array for one scalar, for compiled code: numba's own order (NaN last)
without compiling its generic ``np.searchsorted`` and comparison helpers (one per array layout;
≈ 0.5 s of first compile each where they are used)."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def search_left(a, v):
    """``np.searchsorted(a, v)`` (side "left") for a scalar ``v``."""
    lo = 0
    hi = a.size
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        x = a[mid]
        if x < v or (v != v and x == x):
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def search_right(a, v):
    """``np.searchsorted(a, v, side="right")`` for a scalar ``v``."""
    lo = 0
    hi = a.size
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        if v != v or a[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    return lo
