"""np.median and np.percentile (its default linear method), value for value, without the
first call importing numpy.ma: numpy 2.x's median checks for masked arrays and its
percentile goes through np.unique, which does too, and numpy.ma's import costs 10-30 ms
of every edit (issue 16). The same order statistics (a sort picks what numpy's partition
picks) and the same arithmetic as numpy's, so the results are bit-identical (tested)."""

from __future__ import annotations

import numpy as np


def median(a, axis: int | None = None):
    """np.median(a, axis) for a real array (NaN where a slice holds a NaN, as numpy)."""
    a = np.asarray(a, dtype=float)
    if axis is None:
        a, axis = a.reshape(-1), 0
    n = a.shape[axis]
    if n == 0:
        return np.median(a, axis=axis)
    s = np.moveaxis(np.sort(a, axis=axis), axis, 0)
    mid = n // 2
    out = np.mean(s[mid:mid + 1] if n % 2 else s[mid - 1:mid + 1], axis=0)
    return _nan_where_nan(out, s)


def percentile(a, q: float, axis: int | None = None):
    """np.percentile(a, q, axis) (method "linear") for a real array and a scalar q."""
    a = np.asarray(a, dtype=float)
    if axis is None:
        a, axis = a.reshape(-1), 0
    n = a.shape[axis]
    if n == 0 or np.ndim(q) != 0 or not 0.0 <= float(q) <= 100.0:
        return np.percentile(a, q, axis=axis)
    s = np.moveaxis(np.sort(a, axis=axis), axis, 0)
    virtual = (n - 1) * (float(q) / 100.0)
    previous = int(np.floor(virtual))
    if virtual >= n - 1:
        previous = following = -1
    elif virtual < 0:
        previous = following = 0
    else:
        following = previous + 1
    gamma = float(virtual - previous)
    low, high = s[previous], s[following]
    diff = high - low
    out = low + diff * gamma
    if gamma >= 0.5:
        out = high - diff * (1 - gamma)
    return _nan_where_nan(out, s)


def _nan_where_nan(out, s: np.ndarray):
    """NaN where the sorted slice ends in a NaN (NaN sorts last); numpy scalars as numpy
    returns them for a 0-d result."""
    nan = np.isnan(s[-1])
    if np.ndim(out) == 0:
        return np.float64(np.nan) if nan else np.float64(out)
    if nan.any():
        out = np.where(nan, np.nan, out)
    return out
