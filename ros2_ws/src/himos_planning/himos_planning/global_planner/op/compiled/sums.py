"""Route lengths and rewards of SolveOP's ILS summed as numpy sums them (numba).

A plain loop would differ from ``float(a.sum())`` in the last bits; the ILS compares lengths
against the budget and rewards against each other, so the compiled search sums in numpy's own
pairwise order (:func:`pairwise_sum`) to take the numpy search's path.
"""
from __future__ import annotations

import numba as nb
import numpy as np

#: The production compile: cached, numpy's error model, no fastmath (test_kernel_numerics.py).
_JIT = dict(cache=True, error_model="numpy")


@nb.njit(**_JIT)
def _block_sum(a, lo, n):
    """numpy's pairwise_sum on a[lo:lo + n] for n <= 128: a plain loop from 0.0 below 8 elements,
    else eight interleaved partial sums, combined as a tree, then the rest in order."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    stop = n - n % 8
    while i < stop:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@nb.njit(**_JIT)
def pairwise_sum(a):
    """numpy's sum of a contiguous float64 vector, operation for operation: numpy's pairwise
    summation splits a vector longer than 128 into halves at a multiple of 8 and adds the two
    halves' sums; blocks of <= 128 are summed by :func:`_block_sum`.  The recursion runs on an
    explicit stack (numba's cache does not keep recursive functions safely), so a route length or
    reward summed here has the bits ``float(a.sum())`` has."""
    n = a.size
    if n <= 128:
        return _block_sum(a, 0, n)
    seg_lo = np.empty(64, dtype=np.int64)
    seg_n = np.empty(64, dtype=np.int64)
    stage = np.zeros(64, dtype=np.int64)
    vals = np.empty(64)
    top, nv = 0, 0
    seg_lo[0], seg_n[0], stage[0] = 0, n, 0
    while top >= 0:
        lo, m = seg_lo[top], seg_n[top]
        if m <= 128:
            vals[nv] = _block_sum(a, lo, m)
            nv += 1
            top -= 1
            continue
        half = m // 2
        half -= half % 8
        if stage[top] == 0:            # left half first
            stage[top] = 1
            top += 1
            seg_lo[top], seg_n[top], stage[top] = lo, half, 0
        elif stage[top] == 1:          # then the right half
            stage[top] = 2
            top += 1
            seg_lo[top], seg_n[top], stage[top] = lo + half, m - half, 0
        else:                          # left + right
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
    return vals[0]


@nb.njit(**_JIT)
def route_length(E, seq):
    """``SearchState.length`` (op/problem.py): float(E[seq[:-1], seq[1:]].sum()), numpy's summation order."""
    el = np.empty(seq.size - 1)
    for e in range(seq.size - 1):
        el[e] = E[seq[e], seq[e + 1]]
    return pairwise_sum(el)


@nb.njit(**_JIT)
def route_reward(r, seq):
    """``SearchState.reward`` (op/problem.py): float(r[seq].sum()), numpy's summation order."""
    v = np.empty(seq.size)
    for e in range(seq.size):
        v[e] = r[seq[e]]
    return pairwise_sum(v)
