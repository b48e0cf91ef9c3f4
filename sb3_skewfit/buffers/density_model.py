"""What a Skew-Fit buffer needs of its density model."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import torch as th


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
