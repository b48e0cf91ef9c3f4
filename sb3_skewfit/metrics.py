"""Coverage and goal-reaching metrics on 2D state spaces (App. C.2, App. D).

The oracle experiment of App. C.2 reports the entropy of the distribution of generated goals and
visited states, discretised on a grid; the RL experiments report the final distance to the goal.
Histogram convention (as :func:`numpy.histogram2d`): ``counts[i, j]`` counts points in the
``i``-th bin along x and the ``j``-th bin along y.
"""

from __future__ import annotations

import numpy as np

__all__ = ["discrete_entropy", "final_distance", "grid_entropy", "histogram_2d"]


def _check_bins(bins: int) -> int:
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 1:
        raise ValueError(f"bins must be a positive integer, got {bins!r}")
    return int(bins)


def _check_bounds(low, high) -> tuple[np.ndarray, np.ndarray]:
    low_arr = np.broadcast_to(np.asarray(low, dtype=np.float64), (2,)).copy()
    high_arr = np.broadcast_to(np.asarray(high, dtype=np.float64), (2,)).copy()
    if not (np.all(np.isfinite(low_arr)) and np.all(np.isfinite(high_arr))):
        raise ValueError(f"low and high must be finite, got low={low!r}, high={high!r}")
    if np.any(low_arr >= high_arr):
        raise ValueError(f"low must be < high in every dimension, got low={low!r}, high={high!r}")
    return low_arr, high_arr


def _check_points(points) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points must be finite (found NaN or inf)")
    return pts


def histogram_2d(points, low, high, bins: int = 20) -> np.ndarray:
    """Counts of ``points`` (N, 2) on a ``bins x bins`` grid over the box ``[low, high]``.

    ``low``/``high`` are scalars or per-dimension pairs. Points outside the box are clipped into
    the edge cells (a state on the boundary belongs to the boundary cell). Returns int64
    ``(bins, bins)``, indexed ``[x_bin, y_bin]``.
    """
    bins = _check_bins(bins)
    low_arr, high_arr = _check_bounds(low, high)
    pts = _check_points(points)
    idx = np.floor((pts - low_arr) / (high_arr - low_arr) * bins).astype(np.int64)
    idx = np.clip(idx, 0, bins - 1)
    flat = idx[:, 0] * bins + idx[:, 1]
    return np.bincount(flat, minlength=bins * bins).reshape(bins, bins)


def discrete_entropy(p) -> float:
    """Shannon entropy (nats) of a discrete distribution given as probabilities or counts.

    Any array shape is accepted; it is normalised by its sum first, and ``0 log 0 = 0``.
    """
    arr = np.asarray(p, dtype=np.float64).ravel()
    if arr.size == 0:
        raise ValueError("p must contain at least one entry, got an empty array")
    if not np.all(np.isfinite(arr)):
        raise ValueError("p must be finite (found NaN or inf)")
    if np.any(arr < 0):
        raise ValueError(f"p must be non-negative, got minimum {arr.min()!r}")
    total = arr.sum()
    if total <= 0:
        raise ValueError("p must have a positive sum (cannot normalise an all-zero array)")
    q = arr[arr > 0] / total
    # max(., 0) removes a -0.0 / tiny negative from rounding when q is a point mass.
    return float(max(-np.sum(q * np.log(q)), 0.0))


def grid_entropy(points, low, high, bins: int = 20, valid_mask=None, normalise: bool = True) -> float:
    """Entropy of the distribution of ``points`` discretised on a ``bins x bins`` grid.

    With ``valid_mask`` (bool ``(bins, bins)``, indexed like :func:`histogram_2d`), only the valid
    cells form the support: points falling in invalid cells (e.g. entirely inside walls) are
    dropped. With ``normalise`` the entropy is divided by ``log(number of valid cells)``, so a
    uniform coverage of the valid cells gives 1.0 (App. C.2 reports normalised entropies).
    """
    bins = _check_bins(bins)
    counts = histogram_2d(points, low, high, bins)
    if counts.sum() == 0:
        raise ValueError("points must contain at least one point, got 0 points")
    if valid_mask is None:
        support = counts.ravel()
    else:
        mask = np.asarray(valid_mask)
        if mask.shape != (bins, bins):
            raise ValueError(f"valid_mask must have shape ({bins}, {bins}), got shape {mask.shape}")
        mask = mask.astype(bool)
        if not mask.any():
            raise ValueError("valid_mask must mark at least one cell as valid, got an all-False mask")
        support = counts[mask]
        if support.sum() == 0:
            raise ValueError("no point falls in a valid cell of valid_mask; the entropy is undefined")
    entropy = discrete_entropy(support)
    if not normalise:
        return entropy
    n_cells = support.size
    # A single valid cell has zero maximal entropy: every distribution on it has entropy 0.
    return float(entropy / np.log(n_cells)) if n_cells > 1 else 0.0


def final_distance(achieved, desired) -> np.ndarray | float:
    """Euclidean distance between ``achieved`` and ``desired`` over the last axis (broadcast)."""
    a = np.asarray(achieved, dtype=np.float64)
    d = np.asarray(desired, dtype=np.float64)
    if a.ndim == 0 or d.ndim == 0:
        raise ValueError(f"achieved and desired must have at least one dimension, got shapes {a.shape} and {d.shape}")
    try:
        a, d = np.broadcast_arrays(a, d)
    except ValueError:
        raise ValueError(f"achieved and desired must have broadcastable shapes, got {a.shape} and {d.shape}") from None
    dist = np.linalg.norm(a - d, axis=-1)
    return float(dist) if dist.ndim == 0 else dist
