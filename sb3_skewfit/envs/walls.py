"""The walls of the Four Rooms arena: named wall maps and the vectorised geometry of a point among
them (inside tests, projection to free space, motion stopped by walls, uniform sampling of the free
space, free grid cells).

Walls are axis-aligned boxes ``[x_min, y_min, x_max, y_max]``, treated as OPEN sets: a point is
inside a wall only if it is strictly inside a box, so wall faces are free. Boxes of one wall
overlap (never merely abut) so that faces cannot form a crack a point could slide through, and
boxes touching the arena boundary extend past it for the same reason. All functions are pure numpy
and take many points at once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np

__all__ = [
    "ARENA_HIGH",
    "ARENA_LOW",
    "DEFAULT_DOOR_CENTERS",
    "WALL_EPS",
    "WALL_MAPS",
    "four_rooms_walls",
    "free_cell_mask",
    "in_wall",
    "move_with_walls",
    "named_walls",
    "project_to_free",
    "sample_free",
    "serpentine_walls",
    "u_shape_walls",
]

# App. D: a 20 x 20 environment.
ARENA_LOW = -10.0
ARENA_HIGH = 10.0
# Distance kept between a stopped point and a wall face; large enough that float32 rounding of a
# position near 10 (ulp ~1e-6) cannot put it back inside the wall.
WALL_EPS = 1e-5
# Default doorway centres (left, right, bottom, top), off-centre as in Sutton et al.'s rooms; all
# multiples of 0.25 so the door edges are exact in float32.
DEFAULT_DOOR_CENTERS = (-5.5, 3.5, -4.0, 6.0)
# How far wall boxes touching the arena boundary extend beyond it.
_OUTSIDE_EXTENSION = 1.0


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------
def _as_walls(walls) -> np.ndarray:
    arr = np.asarray(walls, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 4), dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(
            f"walls must be an array of shape (W, 4) of boxes [x_min, y_min, x_max, y_max], " f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("walls must contain only finite coordinates (found NaN or inf)")
    bad = (arr[:, 0] >= arr[:, 2]) | (arr[:, 1] >= arr[:, 3])
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"walls[{i}] = {arr[i].tolist()} is not a box: need x_min < x_max and y_min < y_max")
    return arr


def _as_bounds(low, high) -> tuple[np.ndarray, np.ndarray]:
    try:
        low_arr = np.broadcast_to(np.asarray(low, dtype=np.float64), (2,)).copy()
        high_arr = np.broadcast_to(np.asarray(high, dtype=np.float64), (2,)).copy()
    except ValueError:
        raise ValueError(f"low and high must be scalars or pairs, got low={low!r}, high={high!r}") from None
    if not (np.all(np.isfinite(low_arr)) and np.all(np.isfinite(high_arr))):
        raise ValueError(f"low and high must be finite, got low={low!r}, high={high!r}")
    if np.any(low_arr >= high_arr):
        raise ValueError(f"low must be < high in every dimension, got low={low!r}, high={high!r}")
    return low_arr, high_arr


def _as_points(points, name: str) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return arr


def _point_pair(a, a_name: str, b, b_name: str) -> tuple[np.ndarray, np.ndarray]:
    """Two point arrays broadcast against each other (e.g. positions and their targets)."""
    a, b = _as_points(a, a_name), _as_points(b, b_name)
    try:
        a, b = np.broadcast_arrays(a, b)
    except ValueError:
        raise ValueError(f"{a_name} and {b_name} must have broadcastable shapes, got {a.shape} and {b.shape}") from None
    return a, b


# --------------------------------------------------------------------------------------------
# Wall maps
# --------------------------------------------------------------------------------------------
def four_rooms_walls(
    half_thickness: float = 0.25,
    door_width: float = 1.5,
    door_centers: tuple[float, float, float, float] = DEFAULT_DOOR_CENTERS,
    low: float = ARENA_LOW,
    high: float = ARENA_HIGH,
) -> np.ndarray:
    """The default wall map: a central cross of walls with one doorway in each of its four arms.

    ``door_centers = (left, right, bottom, top)``: the x of the doorways in the left and right arms
    of the horizontal wall (y = 0), then the y of those in the bottom and top arms of the vertical
    wall (x = 0). Each doorway (width ``door_width``) must lie within its arm, so every room is
    reachable from every other. Returns float64 ``(6, 4)`` boxes ``[x_min, y_min, x_max, y_max]``.
    """
    h = float(half_thickness)
    w = float(door_width)
    lo, hi = float(low), float(high)
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"half_thickness must be a positive finite number, got {half_thickness!r}")
    if not (np.isfinite(w) and w > 0):
        raise ValueError(f"door_width must be a positive finite number, got {door_width!r}")
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < -h and hi > h):
        raise ValueError(
            f"low and high must be finite with low < -half_thickness and high > half_thickness, "
            f"got low={low!r}, high={high!r}"
        )
    centers = np.asarray(door_centers, dtype=np.float64)
    if centers.shape != (4,) or not np.all(np.isfinite(centers)):
        raise ValueError(f"door_centers must be 4 finite numbers (left, right, bottom, top), got {door_centers!r}")
    c_left, c_right, c_bottom, c_top = (float(c) for c in centers)
    arms = {
        "left": (c_left, lo, -h),
        "right": (c_right, h, hi),
        "bottom": (c_bottom, lo, -h),
        "top": (c_top, h, hi),
    }
    for name, (c, a, b) in arms.items():
        if not (a <= c - w / 2 and c + w / 2 <= b):
            raise ValueError(
                f"door_centers: the {name} doorway centred at {c!r} with door_width={w!r} must lie "
                f"within its wall arm [{a!r}, {b!r}]"
            )
    ext_lo, ext_hi = lo - _OUTSIDE_EXTENSION, hi + _OUTSIDE_EXTENSION
    w2 = w / 2
    boxes = [
        # Horizontal wall (y = 0): its middle box spans the junction, overlapping the vertical wall.
        [ext_lo, -h, c_left - w2, h],
        [c_left + w2, -h, c_right - w2, h],
        [c_right + w2, -h, ext_hi, h],
        # Vertical wall (x = 0).
        [-h, ext_lo, h, c_bottom - w2],
        [-h, c_bottom + w2, h, c_top - w2],
        [-h, c_top + w2, h, ext_hi],
    ]
    return np.asarray(boxes, dtype=np.float64)


def u_shape_walls(half_thickness: float = 0.25, gap: float = 4.0) -> np.ndarray:
    """A U-shaped corridor: one wall down the middle (x = 0) from the top edge to ``gap`` above
    the bottom edge, so the way from the left half to the right half runs round its lower end."""
    h, e = float(half_thickness), _OUTSIDE_EXTENSION
    return np.asarray([[-h, ARENA_LOW + gap, h, ARENA_HIGH + e]], dtype=np.float64)


def serpentine_walls(half_thickness: float = 0.25, gap: float = 4.0) -> np.ndarray:
    """A serpentine corridor: three horizontal walls at y = -5, 0, 5, open by ``gap`` at the right,
    left and right end in turn, so the way up from the bottom strip zig-zags through all four."""
    h, e, lo, hi = float(half_thickness), _OUTSIDE_EXTENSION, ARENA_LOW, ARENA_HIGH
    return np.asarray(
        [
            [lo - e, -5.0 - h, hi - gap, -5.0 + h],
            [lo + gap, -h, hi + e, h],
            [lo - e, 5.0 - h, hi - gap, 5.0 + h],
        ],
        dtype=np.float64,
    )


#: Named wall maps (``FourRoomsEnv(walls="serpentine")``, ``--env-kwargs walls:serpentine``); each
#: leaves the default start (-8.5, -8.5) free and every free point reachable.
WALL_MAPS: dict[str, Callable[[], np.ndarray]] = {
    "four_rooms": four_rooms_walls,
    "u_shape": u_shape_walls,
    "serpentine": serpentine_walls,
    "open": lambda: np.zeros((0, 4)),
}


def named_walls(name: str) -> np.ndarray:
    """The wall boxes of a named map of :data:`WALL_MAPS`."""
    if name not in WALL_MAPS:
        raise ValueError(f"unknown wall map {name!r}: use one of {sorted(WALL_MAPS)} or an array of boxes (W, 4)")
    return np.asarray(WALL_MAPS[name](), dtype=np.float64)


# --------------------------------------------------------------------------------------------
# Vectorised geometry
# --------------------------------------------------------------------------------------------
def _in_wall(pts: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """:func:`in_wall` for validated float64 ``(M, 2)`` points; all walls at once."""
    x, y = pts[:, 0, None], pts[:, 1, None]
    inside = (x > boxes[:, 0]) & (x < boxes[:, 2]) & (y > boxes[:, 1]) & (y < boxes[:, 3])
    return cast(np.ndarray, inside.any(axis=1))  # (M, W) -> (M,); numpy types it as a scalar or an array


def in_wall(points, walls) -> np.ndarray:
    """Bool mask of the points ``(..., 2)`` strictly inside some wall box; shape ``(...)``."""
    pts = _as_points(points, "points")
    boxes = _as_walls(walls)
    return _in_wall(pts.reshape(-1, 2), boxes).reshape(pts.shape[:-1])


def _project(pts: np.ndarray, boxes: np.ndarray, lo: np.ndarray, hi: np.ndarray, eps: float) -> np.ndarray:
    """:func:`project_to_free` for validated float64 ``(M, 2)`` points; returns a new array."""
    out = np.clip(pts, lo, hi)
    inside = _in_wall(out, boxes)
    if not inside.any():
        return out
    face_x = np.clip(np.concatenate([boxes[:, 0] - eps, boxes[:, 2] + eps]), lo[0], hi[0])
    face_y = np.clip(np.concatenate([boxes[:, 1] - eps, boxes[:, 3] + eps]), lo[1], hi[1])
    idx = np.flatnonzero(inside)
    kx, ky = face_x.size + 1, face_y.size + 1
    # Chunks bound the (chunk, Kx, Ky, W) work arrays when many points are inside walls.
    chunk = max(1, 4_000_000 // (kx * ky * max(1, boxes.shape[0])))
    for begin in range(0, idx.size, chunk):
        sel = idx[begin : begin + chunk]
        p = out[sel]
        m = p.shape[0]
        cx = np.concatenate([p[:, :1], np.broadcast_to(face_x, (m, face_x.size))], axis=1)
        cy = np.concatenate([p[:, 1:], np.broadcast_to(face_y, (m, face_y.size))], axis=1)
        gx = np.broadcast_to(cx[:, :, None], (m, kx, ky))
        gy = np.broadcast_to(cy[:, None, :], (m, kx, ky))
        cand = np.stack([gx, gy], axis=-1).reshape(m, kx * ky, 2)
        dist2 = ((cand - p[:, None, :]) ** 2).sum(axis=-1)
        dist2[_in_wall(cand.reshape(-1, 2), boxes).reshape(m, -1)] = np.inf
        best = np.argmin(dist2, axis=1)
        if np.isinf(dist2[np.arange(m), best]).any():
            raise ValueError("walls leave no free space within the bounds to project points onto")
        out[sel] = cand[np.arange(m), best]
    return out


def project_to_free(points, walls, low=ARENA_LOW, high=ARENA_HIGH, eps: float = WALL_EPS) -> np.ndarray:
    """Clip ``points`` ``(N, 2)`` to the bounds and move those inside a wall to the nearest free point.

    The nearest point outside the union of boxes lies on a box face or at a corner formed by the
    faces of two boxes, so it is found exactly among the candidates ``(x, y)`` with x in {the
    point's x, every box's x faces} and y likewise, each face pushed ``eps`` to its free side.
    """
    boxes = _as_walls(walls)
    lo, hi = _as_bounds(low, high)
    pts = _as_points(points, "points")
    return _project(pts.reshape(-1, 2), boxes, lo, hi, eps).reshape(pts.shape)


def _move(s: np.ndarray, t: np.ndarray, boxes: np.ndarray, lo: np.ndarray, hi: np.ndarray, eps: float) -> np.ndarray:
    """:func:`move_with_walls` for validated float64 ``(N, 2)`` starts and targets."""
    s = _project(s, boxes, lo, hi, eps)
    d = t - s
    moving = d != 0.0
    safe_d = np.where(moving, d, 1.0)

    # The arena boundary: largest fraction of the segment that stays inside [low, high].
    t_bound = np.where(d > 0, (hi - s) / safe_d, np.where(d < 0, (lo - s) / safe_d, np.inf))
    t_stop = np.minimum(1.0, t_bound.min(axis=1))
    blocked = t_stop < 1.0

    if boxes.shape[0]:
        # Slab method, all walls at once: arrays (N, W, 2).
        box_lo, box_hi = boxes[None, :, :2], boxes[None, :, 2:]
        s3, d3, moving3 = s[:, None, :], safe_d[:, None, :], moving[:, None, :]
        t1 = (box_lo - s3) / d3
        t2 = (box_hi - s3) / d3
        # Axis with no motion: inside the open slab for all t, or never.
        in_slab = (s3 > box_lo) & (s3 < box_hi)
        t_near = np.where(moving3, np.minimum(t1, t2), np.where(in_slab, -np.inf, np.inf))
        t_far = np.where(moving3, np.maximum(t1, t2), np.where(in_slab, np.inf, -np.inf))
        axis = np.argmax(t_near, axis=2)
        t_enter = np.take_along_axis(t_near, axis[..., None], axis=2)[..., 0]
        t_exit = t_far.min(axis=2)
        # Open box: the segment must overlap its interior over a positive length within [0, 1].
        hit = (t_enter < t_exit) & (t_enter < 1.0) & (t_exit > 0.0)
        if hit.any():
            # Back off so the stopped point is eps from the entered face along that face's normal.
            d_axis = np.abs(np.take_along_axis(np.broadcast_to(d3, t1.shape), axis[..., None], axis=2)[..., 0])
            t_back = np.where(hit, np.maximum(t_enter - eps / d_axis, 0.0), np.inf).min(axis=1)
            blocked |= hit.any(axis=1)
            t_stop = np.minimum(t_stop, t_back)

    out = np.where(blocked[:, None], s + t_stop[:, None] * d, t)
    # Clip, and guard against rounding for grazing segments: the result is free by construction.
    return _project(out, boxes, lo, hi, eps)


def move_with_walls(start, target, walls, low=ARENA_LOW, high=ARENA_HIGH, eps: float = WALL_EPS) -> np.ndarray:
    """Move points along the segments ``start -> target`` (``(N, 2)`` each), stopping at walls.

    App. D: "if the action would result in the agent moving through or into a wall, then the agent
    will be stopped at the wall instead". The first wall crossed (slab method for segment/box
    intersection) stops the point ``eps`` before the face it enters; the arena boundary stops it on
    the boundary. The result is clipped to ``[low, high]``. Starts inside a wall are first moved out
    with :func:`project_to_free`. Segments that hit nothing end exactly at the target.
    """
    boxes = _as_walls(walls)
    lo, hi = _as_bounds(low, high)
    s, t = _point_pair(start, "start", target, "target")
    return _move(s.reshape(-1, 2), t.reshape(-1, 2), boxes, lo, hi, eps).reshape(s.shape)


def sample_free(n: int, rng, walls, low=ARENA_LOW, high=ARENA_HIGH, max_batches: int = 1000) -> np.ndarray:
    """``n`` points uniform over the free space (bounds minus walls), float64 ``(n, 2)``.

    Rejection sampling in vectorised batches; ``rng`` is a :class:`numpy.random.Generator` (or a
    seed for one).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    boxes = _as_walls(walls)
    lo, hi = _as_bounds(low, high)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    chunks, have = [], 0
    for _ in range(max_batches):
        if have >= n:
            break
        # Oversample so one batch usually suffices (the default walls cover ~5% of the arena).
        cand = gen.uniform(lo, hi, size=(max(2 * (n - have), 16), 2))
        cand = cand[~in_wall(cand, boxes)]
        chunks.append(cand)
        have += cand.shape[0]
    if have < n:
        raise ValueError("walls leave (almost) no free space within the bounds: rejection sampling failed")
    return np.concatenate(chunks, axis=0)[:n] if chunks else np.zeros((0, 2))


def free_cell_mask(walls, low=ARENA_LOW, high=ARENA_HIGH, bins: int = 20) -> np.ndarray:
    """Bool ``(bins, bins)`` mask (``[x_bin, y_bin]``) of grid cells not entirely inside walls.

    Exact: the cell edges and the wall faces cut the arena into rectangles, each either inside
    some box or free; a cell is valid when one of its rectangles of positive area is free.
    """
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 1:
        raise ValueError(f"bins must be a positive integer, got {bins!r}")
    boxes = _as_walls(walls)
    lo, hi = _as_bounds(low, high)
    axes = []
    for k in range(2):
        edges = np.linspace(lo[k], hi[k], bins + 1)
        faces = boxes[:, [k, k + 2]].ravel()
        faces = faces[(faces > lo[k]) & (faces < hi[k])]
        # Faces within rounding of a cell edge would only cut zero-area slivers.
        near_edge = np.abs(faces[:, None] - edges[None, :]).min(axis=1, initial=np.inf) < 1e-9 * (hi[k] - lo[k])
        faces = faces[~near_edge]
        axes.append(np.unique(np.concatenate([edges, faces])))
    cx = 0.5 * (axes[0][1:] + axes[0][:-1])
    cy = 0.5 * (axes[1][1:] + axes[1][:-1])
    gx, gy = np.meshgrid(cx, cy, indexing="ij")
    free = ~in_wall(np.stack([gx, gy], axis=-1), boxes)
    ix = np.clip(np.floor((cx - lo[0]) / (hi[0] - lo[0]) * bins).astype(np.int64), 0, bins - 1)
    iy = np.clip(np.floor((cy - lo[1]) / (hi[1] - lo[1]) * bins).astype(np.int64), 0, bins - 1)
    mask = np.zeros((bins, bins), dtype=bool)
    fi, fj = np.nonzero(free)
    mask[ix[fi], iy[fj]] = True
    return mask
