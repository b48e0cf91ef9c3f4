"""Four Rooms: a 20 x 20 2D point mass in four rooms (App. D; Sutton et al., 1999).

The agent picks a target position; it is teleported toward it and then perturbed by Gaussian
noise of std 0.0605, and both moves are stopped by walls (App. D). The dynamics are pure,
vectorised numpy functions so that the oracle experiment of App. C.2 can move many points at once
with exactly the environment's dynamics.

Walls are axis-aligned boxes ``[x_min, y_min, x_max, y_max]``, treated as OPEN sets: a point is
inside a wall only if it is strictly inside a box, so wall faces are free. Boxes of one wall
overlap (never merely abut) so that faces cannot form a crack a point could slide through, and
boxes touching the arena boundary extend past it for the same reason.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_skewfit.metrics import grid_entropy

__all__ = [
    "ARENA_LOW",
    "ARENA_HIGH",
    "ACTION_SCALE",
    "WALL_EPS",
    "four_rooms_walls",
    "WALL_MAPS",
    "named_walls",
    "in_wall",
    "move_with_walls",
    "project_to_free",
    "sample_free",
    "step_dynamics",
    "free_cell_mask",
    "FourRoomsEnv",
]

# App. D: a 20 x 20 environment.
ARENA_LOW = -10.0
ARENA_HIGH = 10.0
# Actions in [-1, 1] are target positions divided by this, so SB3's action scaling stays standard.
ACTION_SCALE = 10.0
# Distance kept between a stopped point and a wall face; large enough that float32 rounding of a
# position near 10 (ulp ~1e-6) cannot put it back inside the wall.
WALL_EPS = 1e-5
# App. D: std of the Gaussian change in position.
DEFAULT_NOISE_STD = 0.0605
# Default doorway centres (left, right, bottom, top), off-centre as in Sutton et al.'s rooms; all
# multiples of 0.25 so the door edges are exact in float32.
DEFAULT_DOOR_CENTERS = (-5.5, 3.5, -4.0, 6.0)
# Rewards: "dense" = -distance, "sparse" = -1 outside the success radius, 0 inside.
REWARD_TYPES = ("dense", "sparse")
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
            f"walls must be an array of shape (W, 4) of boxes [x_min, y_min, x_max, y_max], "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("walls must contain only finite coordinates (found NaN or inf)")
    bad = (arr[:, 0] >= arr[:, 2]) | (arr[:, 1] >= arr[:, 3])
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"walls[{i}] = {arr[i].tolist()} is not a box: need x_min < x_max and y_min < y_max"
        )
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


def _check_number(name: str, value, positive: bool) -> float:
    allowed = "a finite number > 0" if positive else "a finite number >= 0"
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {allowed}, got {value!r}") from None
    if not np.isfinite(number) or number < 0 or (positive and number == 0):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return number


def _check_noise_std(noise_std) -> float:
    return _check_number("noise_std", noise_std, positive=False)


def _as_points(points, name: str) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return arr


# --------------------------------------------------------------------------------------------
# Layout
# --------------------------------------------------------------------------------------------
def _point_pair(a, a_name: str, b, b_name: str) -> tuple[np.ndarray, np.ndarray]:
    """Two point arrays broadcast against each other (e.g. positions and their targets)."""
    a, b = _as_points(a, a_name), _as_points(b, b_name)
    try:
        return np.broadcast_arrays(a, b)
    except ValueError:
        raise ValueError(f"{a_name} and {b_name} must have broadcastable shapes, got {a.shape} and {b.shape}") from None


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
WALL_MAPS = {"four_rooms": four_rooms_walls, "u_shape": u_shape_walls, "serpentine": serpentine_walls, "open": lambda: np.zeros((0, 4))}


def named_walls(name: str) -> np.ndarray:
    """The wall boxes of a named map of :data:`WALL_MAPS`."""
    if name not in WALL_MAPS:
        raise ValueError(f"unknown wall map {name!r}: use one of {sorted(WALL_MAPS)} or an array of boxes (W, 4)")
    return np.asarray(WALL_MAPS[name](), dtype=np.float64)


# --------------------------------------------------------------------------------------------
# Vectorised dynamics
# --------------------------------------------------------------------------------------------
def _in_wall(pts: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """:func:`in_wall` for validated float64 ``(M, 2)`` points; all walls at once."""
    x, y = pts[:, 0, None], pts[:, 1, None]
    inside = (x > boxes[:, 0]) & (x < boxes[:, 2]) & (y > boxes[:, 1]) & (y < boxes[:, 3])
    return inside.any(axis=1)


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


def _dynamics(pos, target, gen, boxes, noise_std, lo, hi) -> np.ndarray:
    teleported = _move(pos, target, boxes, lo, hi, WALL_EPS)
    if noise_std == 0:
        return teleported
    noisy = teleported + gen.normal(0.0, noise_std, size=teleported.shape)
    return _move(teleported, noisy, boxes, lo, hi, WALL_EPS)


def step_dynamics(
    position, target, rng, walls, noise_std: float = DEFAULT_NOISE_STD, low=ARENA_LOW, high=ARENA_HIGH
) -> np.ndarray:
    """The Four Rooms transition (App. D) for ``(N, 2)`` positions and target positions.

    Teleport toward the target, stopped by walls; then add Gaussian noise of std ``noise_std`` and
    move to the noisy position, again stopped by walls.
    """
    noise_std = _check_noise_std(noise_std)
    boxes = _as_walls(walls)
    lo, hi = _as_bounds(low, high)
    pos, tgt = _point_pair(position, "position", target, "target")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    out = _dynamics(pos.reshape(-1, 2), tgt.reshape(-1, 2), gen, boxes, noise_std, lo, hi)
    return out.reshape(pos.shape)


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


# --------------------------------------------------------------------------------------------
# Environment
# --------------------------------------------------------------------------------------------
class FourRoomsEnv(gym.Env):
    """Goal-conditioned Four Rooms point mass (App. D), a GoalEnv with Dict observations.

    Observation ``{"observation", "achieved_goal", "desired_goal"}``, each a 2D position in
    ``[-10, 10]^2`` (``achieved_goal == observation``). The action is the TARGET POSITION divided
    by 10 (``target = 10 * action``, action in ``[-1, 1]^2``). Reward: negative Euclidean distance
    to the goal (``reward_type="dense"``), or -1 until the goal is within ``distance_threshold`` and
    0 there (``"sparse"``, as Gymnasium-Robotics' goal envs). Episodes never terminate; the
    registered ``SkewFit/FourRooms-v0`` truncates after 20 steps.

    :param walls: wall boxes ``(W, 4)`` ``[x_min, y_min, x_max, y_max]``, the name of a map of
        :data:`WALL_MAPS` (``"four_rooms"``, ``"u_shape"``, ``"serpentine"``, ``"open"``), ``None``
        for :func:`four_rooms_walls`, or ``[]`` for an open room.
    :param noise_std: std of the Gaussian change in position after the teleport (App. D: 0.0605).
    :param distance_threshold: ``info["is_success"]`` is ``distance < distance_threshold``.
    :param reward_type: ``"dense"`` (negative distance) or ``"sparse"`` (``-1`` unless successful).
    :param start_center: centre of the start box (App. C.2: bottom-left corner).
    :param start_radius: half-width of the square start box; starts are uniform in it.
    :param render_mode: ``None`` or ``"rgb_array"``.
    :param render_size: side in pixels of the rendered square image.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        walls=None,
        noise_std: float = DEFAULT_NOISE_STD,
        distance_threshold: float = 0.5,
        reward_type: str = "dense",
        start_center: tuple[float, float] = (-8.5, -8.5),
        start_radius: float = 0.5,
        render_mode: str | None = None,
        render_size: int = 84,
    ) -> None:
        super().__init__()
        self.low = np.full(2, ARENA_LOW, dtype=np.float64)
        self.high = np.full(2, ARENA_HIGH, dtype=np.float64)
        if isinstance(walls, str):
            walls = named_walls(walls)
        self.walls = four_rooms_walls() if walls is None else _as_walls(walls)
        self.noise_std = _check_noise_std(noise_std)
        self.distance_threshold = _check_number("distance_threshold", distance_threshold, positive=True)
        if reward_type not in REWARD_TYPES:
            raise ValueError(f"reward_type must be one of {REWARD_TYPES}, got {reward_type!r}")
        self.reward_type = reward_type
        self.start_radius = _check_number("start_radius", start_radius, positive=False)
        center = np.asarray(start_center, dtype=np.float64)
        if center.shape != (2,) or not np.all(np.isfinite(center)):
            raise ValueError(f"start_center must be a finite point (x, y), got {start_center!r}")
        if np.any(center < self.low) or np.any(center > self.high) or in_wall(center, self.walls):
            raise ValueError(
                f"start_center must be a free point in [-10, 10]^2 (not inside a wall), got {start_center!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        if isinstance(render_size, bool) or not isinstance(render_size, (int, np.integer)) or render_size < 8:
            raise ValueError(f"render_size must be an integer >= 8, got {render_size!r}")
        self.start_center = center
        # Start box (App. C.2: the bottom-left corner); samples overlapping a wall are projected out.
        self.start_low = np.clip(center - self.start_radius, self.low, self.high)
        self.start_high = np.clip(center + self.start_radius, self.low, self.high)
        self.render_mode = render_mode
        self.render_size = int(render_size)

        low32, high32 = self.low.astype(np.float32), self.high.astype(np.float32)
        self.observation_space = spaces.Dict(
            {
                key: spaces.Box(low32, high32, dtype=np.float32)
                for key in ("observation", "achieved_goal", "desired_goal")
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

        self._position = self.start_center.copy()
        self._goal = np.zeros(2, dtype=np.float64)
        self._mask_cache: dict[int, np.ndarray] = {}
        self._background: np.ndarray | None = None

    # ----------------------------------------------------------------------------------------
    def _get_obs(self) -> dict[str, np.ndarray]:
        pos = self._position.astype(np.float32)
        return {
            "observation": pos.copy(),
            "achieved_goal": pos.copy(),
            "desired_goal": self._goal.astype(np.float32),
        }

    def _get_info(self, obs: dict[str, np.ndarray]) -> dict[str, Any]:
        distance = float(np.linalg.norm(obs["achieved_goal"].astype(np.float64) - obs["desired_goal"]))
        return {"distance": distance, "is_success": bool(distance < self.distance_threshold)}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start uniform in the start box, goal uniform over free space.

        ``options`` may fix ``"goal"`` and/or ``"position"`` (2D points, projected to free space).
        """
        super().reset(seed=seed)
        options = options or {}
        if options.get("position") is not None:
            start = _as_points(options["position"], "options['position']").reshape(1, 2)
        else:
            start = self.np_random.uniform(self.start_low, self.start_high, size=(1, 2))
        self._position = project_to_free(start, self.walls, self.low, self.high)[0]
        if options.get("goal") is not None:
            goal = _as_points(options["goal"], "options['goal']").reshape(1, 2)
            self._goal = project_to_free(goal, self.walls, self.low, self.high)[0]
        else:
            self._goal = sample_free(1, self.np_random, self.walls, self.low, self.high)[0]
        obs = self._get_obs()
        return obs, self._get_info(obs)

    def step(self, action):
        act = np.asarray(action, dtype=np.float64)
        if act.size != 2:
            raise ValueError(f"action must have 2 entries (target position / 10), got shape {act.shape}")
        if not np.all(np.isfinite(act)):
            raise ValueError(f"action must be finite, got {action!r}")
        target = ACTION_SCALE * np.clip(act.reshape(1, 2), -1.0, 1.0)
        self._position = _dynamics(
            self._position.reshape(1, 2), target, self.np_random, self.walls, self.noise_std, self.low, self.high
        )[0]
        obs = self._get_obs()
        info = self._get_info(obs)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, False, False, info

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray | np.float32:
        """Negative Euclidean distance over the last axis (dense), or -1 / 0 for outside / inside
        ``distance_threshold`` (sparse); float32 scalar or ``(B,)``."""
        a = np.asarray(achieved_goal, dtype=np.float64)
        d = np.asarray(desired_goal, dtype=np.float64)
        distance = np.linalg.norm(a - d, axis=-1)
        if self.reward_type == "sparse":
            reward = -(distance >= self.distance_threshold).astype(np.float32)
        else:
            reward = -distance.astype(np.float32)
        return reward if reward.ndim else np.float32(reward)

    def compute_success(self, achieved_goal, desired_goal, info) -> np.ndarray | bool:
        """``info["is_success"]`` for any goal pair: distance below ``distance_threshold``."""
        a = np.asarray(achieved_goal, dtype=np.float64)
        d = np.asarray(desired_goal, dtype=np.float64)
        success = np.linalg.norm(a - d, axis=-1) < self.distance_threshold
        return success if success.ndim else bool(success)

    def compute_terminated(self, achieved_goal, desired_goal, info) -> np.ndarray | bool:
        """Never terminates (App. D tasks run for a fixed horizon)."""
        shape = np.broadcast_shapes(np.shape(achieved_goal), np.shape(desired_goal))[:-1]
        return np.zeros(shape, dtype=bool) if shape else False

    def compute_truncated(self, achieved_goal, desired_goal, info) -> np.ndarray | bool:
        """Truncation comes only from the TimeLimit wrapper."""
        return self.compute_terminated(achieved_goal, desired_goal, info)

    # ----------------------------------------------------------------------------------------
    def valid_cell_mask(self, bins: int = 20) -> np.ndarray:
        """Bool ``(bins, bins)`` mask of grid cells over ``[-10, 10]^2`` not entirely inside walls."""
        if bins not in self._mask_cache:
            self._mask_cache[bins] = free_cell_mask(self.walls, self.low, self.high, bins)
        return self._mask_cache[bins].copy()

    def coverage_entropy(self, points, bins: int = 20, normalise: bool = True) -> float:
        """Entropy of the histogram of ``points`` ``(N, 2)`` on a ``bins x bins`` grid (App. C.2).

        Restricted to the valid cells and, with ``normalise``, divided by log(number of valid cells).
        """
        return grid_entropy(points, self.low, self.high, bins, self.valid_cell_mask(bins), normalise)

    # ----------------------------------------------------------------------------------------
    def _to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """World coordinates -> (column, row) pixel coordinates, y axis pointing up."""
        size = self.render_size
        col = (xy[..., 0] - self.low[0]) / (self.high[0] - self.low[0]) * size
        row = (self.high[1] - xy[..., 1]) / (self.high[1] - self.low[1]) * size
        return np.stack([col, row], axis=-1)

    def _render_background(self) -> np.ndarray:
        size = self.render_size
        img = np.full((size, size, 3), 235, dtype=np.uint8)
        for x0, y0, x1, y1 in self.walls:
            (c0, r1), (c1, r0) = self._to_pixels(np.array([[x0, y0], [x1, y1]]))
            c0, c1 = int(np.clip(np.floor(c0), 0, size)), int(np.clip(np.ceil(c1), 0, size))
            r0, r1 = int(np.clip(np.floor(r0), 0, size)), int(np.clip(np.ceil(r1), 0, size))
            img[r0:r1, c0:c1] = (60, 60, 60)
        return img

    def render(self) -> np.ndarray | None:
        """``rgb_array``: uint8 ``(render_size, render_size, 3)``; walls dark grey, goal green, agent blue."""
        if self.render_mode != "rgb_array":
            return None
        import cv2

        if self._background is None:
            self._background = self._render_background()
        img = self._background.copy()
        radius = max(1, int(round(self.render_size / 40)))
        for point, colour in ((self._goal, (30, 170, 60)), (self._position, (40, 80, 220))):
            col, row = self._to_pixels(point)
            centre = (int(np.clip(col, 0, self.render_size - 1)), int(np.clip(row, 0, self.render_size - 1)))
            cv2.circle(img, centre, radius, colour, thickness=-1, lineType=cv2.LINE_AA)
        return img
