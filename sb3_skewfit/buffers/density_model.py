"""What a Skew-Fit buffer needs of its density model."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import torch as th

from sb3_skewfit.skew import skew_weights


class DensityModel(Protocol):
    """What the buffer needs of a density model (both VAEs of :mod:`sb3_skewfit.vae` are one)."""

    def log_prob(self, x: Any, n_samples: int = 10, estimator: str = "iwae") -> th.Tensor: ...

    def sample(self, n: int, noise: bool = True) -> th.Tensor: ...


@th.no_grad()
def impute_log_density(
    points: np.ndarray, log_density: np.ndarray, queries: np.ndarray, k: int, chunk_size: int = 4096
) -> np.ndarray:
    """log q of ``queries`` as the mean of the estimates of their ``k`` nearest ``points`` (Euclidean).

    The log densities of the states a refresh did not estimate, from those it did (the buffers'
    ``density_neighbors``): an exact brute-force search, ``chunk_size`` queries at a time (a
    (chunk_size, M) distance block; about 4 s for 90K queries among 10K latents of 16 dimensions on
    one CPU core). Points whose estimate is NaN or infinite are left out; with none left every query
    gets NaN (no skew weight, as :func:`~sb3_skewfit.skew.skew_log_weights` treats it).

    :param points: (M, d) states (or latents) whose log q was estimated
    :param log_density: (M,) their estimates
    :param queries: (Q, d) states to impute
    :param k: neighbours averaged (at most the usable points)
    :param chunk_size: queries per distance block
    :return: (Q,) float64 log densities
    """
    log_q = np.asarray(log_density, dtype=np.float64)
    usable = np.isfinite(log_q)
    if not usable.any() or len(queries) == 0:
        return np.full(len(queries), np.nan)
    p = th.as_tensor(np.asarray(points, dtype=np.float32).reshape(len(log_q), -1)[usable])
    q = th.as_tensor(np.asarray(queries, dtype=np.float32).reshape(len(queries), p.shape[1]))
    values = th.as_tensor(log_q[usable])
    k = min(int(k), len(values))
    norms = (p * p).sum(1)
    out = np.empty(len(q), dtype=np.float64)
    for start in range(0, len(q), chunk_size):
        block = q[start : start + chunk_size]
        # ||q - p||^2 up to the query's own norm, which does not change its ranking.
        distance = th.addmm(norms.unsqueeze(0), block, p.T, alpha=-2.0)
        nearest = distance.topk(k, dim=1, largest=False).indices
        out[start : start + len(block)] = values[nearest].mean(1).numpy()
    return out


def draw_density_candidates(
    rng: np.random.Generator,
    previous_log_q: np.ndarray,
    m: int | None,
    skew: float = 0.0,
    alpha: float = -1.0,
    max_weight_ratio: float | None = None,
) -> np.ndarray:
    """Sorted positions of the M states (of ``previous_log_q.size``) whose log q a refresh
    estimates (the buffers' ``density_candidates``): all of them when M is None or at least their
    number, else M drawn without replacement from ``(1 - skew) * uniform + skew * p_skewed`` of the
    last estimates ``previous_log_q`` (q^alpha, truncated as the buffer does; a NaN estimate, a state
    stored since, has only the uniform part). Uniform with ``skew = 0`` or no estimate at all.

    :param rng: the buffer's generator
    :param previous_log_q: (N,) the last refresh's log q of each state, NaN where none
    :param m: M, or None for every state
    :param skew: the weight of the last p_skewed in the draw, in [0, 1]
    :param alpha: the skew exponent of that p_skewed
    :param max_weight_ratio: its truncation (None: none)
    :return: (min(M, N),) int positions, increasing
    """
    n = previous_log_q.size
    if m is None or m >= n:
        return np.arange(n)
    if skew == 0.0 or not np.isfinite(previous_log_q).any():
        return np.sort(rng.choice(n, size=m, replace=False))
    p = (1.0 - skew) / n + skew * skew_weights(previous_log_q, alpha, max_weight_ratio)
    return np.sort(rng.choice(n, size=m, replace=False, p=p / p.sum()))
