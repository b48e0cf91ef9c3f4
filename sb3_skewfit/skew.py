"""The skew math of Skew-Fit, as pure functions.

Skew-Fit samples states from the replay buffer with probability proportional to q(s)^alpha,
alpha <= 0 (Eq. 3 of the paper: p_skewed(s) = q(s)^alpha / Z_alpha), where q is the density
model's estimate (App. C.1). The buffer holds a finite set of states, so p_skewed is a categorical
distribution over buffer slots and is sampled by sampling-importance-resampling (SIR): draws with
replacement from the weights. Nothing here knows about SB3 or torch.
"""

from __future__ import annotations

import math

import numpy as np

# Alg. 2 l. 29-30: after the first (MLE) training, the VAE is fine-tuned on uniform buffer data and
# on p_skewed data; here one half of each batch each. 0 trains on p_skewed alone (Alg. 1's form).
SKEW_PHASE_UNIFORM_FRACTION = 0.5


def check_alpha(alpha: float) -> float:
    """Validate the skew exponent: Skew-Fit uses a finite alpha <= 0 (App. D uses -2.5 for Ant).

    :param alpha: skew exponent
    :return: alpha as a float
    :raises ValueError: alpha not a number, NaN, infinite or > 0 (-inf would make every weight NaN)
    """
    try:
        value = float(alpha)
    except (TypeError, ValueError):
        raise ValueError(f"alpha must be a number <= 0, got {alpha!r}") from None
    if not math.isfinite(value) or value > 0:
        raise ValueError(f"alpha must be a number <= 0 and finite (0 = MLE / RIG, -1 = Skew-Fit default), got {alpha!r}")
    return value


def skew_log_weights(log_density: np.ndarray, alpha: float) -> np.ndarray:
    """Normalised log skew weights log w_i with w_i proportional to exp(alpha * log q_i) (Eq. 3).

    Computed in log space with max-subtraction, so it neither overflows nor underflows to all-zero
    for log densities spanning any finite range. Non-finite log densities never become favourites:
    under alpha < 0, +inf (infinite density) gets weight 0 as the limit of q^alpha, NaN (no
    estimate) gets weight 0, and -inf (zero density) is the strongest pull but bounded: it gets
    the weight of the smallest finite log density. With no usable state (all NaN / +inf) the
    weights are uniform. :func:`count_unusable` counts the NaN and +inf entries.

    :param log_density: (N,) log q(s_i)
    :param alpha: skew exponent, <= 0
    :return: (N,) float64 log weights with logsumexp == 0 (-inf for weight 0)
    """
    alpha = check_alpha(alpha)
    log_q = np.asarray(log_density, dtype=np.float64).reshape(-1)
    if log_q.size == 0:
        raise ValueError("log_density is empty: need at least one state to build skew weights")
    if alpha == 0.0:
        return np.full(log_q.shape, -math.log(log_q.size))
    usable = ~(np.isnan(log_q) | (log_q == np.inf))
    finite = np.isfinite(log_q)
    if not finite.any():
        # Only -inf (all equally improbable) or nothing usable: uniform over what is usable.
        keep = usable if usable.any() else np.ones_like(usable)
        return np.where(keep, -math.log(int(keep.sum())), -np.inf)
    log_q = np.where(log_q == -np.inf, log_q[finite].min(), log_q)
    v = np.where(usable, alpha * log_q, -np.inf)
    v -= v[usable].max()
    return v - math.log(np.exp(v).sum())


def count_unusable(log_density: np.ndarray) -> int:
    """Number of NaN and +inf log densities (weight 0 in :func:`skew_log_weights`)."""
    log_q = np.asarray(log_density, dtype=np.float64)
    return int(np.count_nonzero(np.isnan(log_q) | (log_q == np.inf)))


def skew_weights(log_density: np.ndarray, alpha: float, max_weight_ratio: float | None = None) -> np.ndarray:
    """Normalised skew weights w_i = q_i^alpha / sum_j q_j^alpha (Eq. 3); alpha = 0 gives uniform.

    :param log_density: (N,) log q(s_i)
    :param alpha: skew exponent, <= 0
    :param max_weight_ratio: truncate them as :func:`truncate_weights` does, computed on the log
        weights (exact where the weights of rare-state-dominated p_skewed underflow to 0); None: Eq. 3
    :return: (N,) float64 weights, finite, summing to 1
    """
    log_w = skew_log_weights(log_density, alpha)
    if max_weight_ratio is not None:
        log_w = _truncate_log_weights(log_w, max_weight_ratio)
    w = np.exp(log_w)
    return w / w.sum()


def truncate_weights(weights: np.ndarray, max_weight_ratio: float | None) -> np.ndarray:
    """An optional stabiliser of p_skewed, a deviation from the paper (which has no clipping).

    Truncated importance weights (Ionides, 2008): w_i <- min(w_i, c) / sum_j min(w_j, c), with
    the threshold c chosen so that the largest weight AFTER renormalising is max_weight_ratio / N.
    Weights already below that bound are returned unchanged; max_weight_ratio = 1 gives uniform.
    Where fewer than N / max_weight_ratio weights are non-zero no c reaches the bound, and the
    result is uniform over them (the nearest to it). From log densities, ``skew_weights(log_q,
    alpha, max_weight_ratio)`` truncates before any weight underflows.

    :param weights: (N,) normalised skew weights
    :param max_weight_ratio: largest allowed N * w_i, >= 1; None returns ``weights`` itself
    """
    if max_weight_ratio is None:
        return weights
    w = np.asarray(weights, dtype=np.float64)
    if w.max() * w.size <= float(max_weight_ratio) * (1 + 1e-12):
        return w
    with np.errstate(divide="ignore"):
        log_w = _truncate_log_weights(np.log(w / w.sum()), max_weight_ratio)
    capped = np.exp(log_w)
    return capped / capped.sum()


def _truncate_log_weights(log_w: np.ndarray, max_weight_ratio: float) -> np.ndarray:
    """:func:`truncate_weights` on normalised log weights (-inf: weight 0); normalised log weights."""
    n, r = log_w.size, float(max_weight_ratio)
    if log_w.max() + math.log(n) <= math.log(r) + 1e-12:
        return log_w
    # With the k largest weights capped at c: c / (k c + tail_k) = r / n, i.e.
    # c = r tail_k / (n - r k); the right k is the first whose next weight is already <= c.
    desc = np.sort(log_w)[::-1]
    log_tail = np.logaddexp.accumulate(desc[::-1])[::-1][1:]  # log_tail[k - 1] = log sum of desc[k:]
    k = np.arange(1, n)
    room = n - r * k
    with np.errstate(divide="ignore", invalid="ignore"):
        log_c = np.where(room > 0, math.log(r) + log_tail - np.log(np.where(room > 0, room, 1.0)), np.inf)
    fits = (desc[1:] <= log_c + 1e-9) & np.isfinite(log_c)
    if not fits.any():  # fewer than n / r non-zero weights: uniform over them
        keep = np.isfinite(log_w)
        return np.where(keep, -math.log(int(keep.sum())), -np.inf)
    capped = np.minimum(log_w, log_c[int(np.argmax(fits))])
    top = capped.max()
    return capped - (top + math.log(np.exp(capped - top).sum()))


def total_variation(p: np.ndarray, q: np.ndarray) -> float:
    """Total variation distance 0.5 * sum |p_i - q_i| of two distributions over the same states.

    Both are renormalised to sum 1 first (so restrictions of p_skewed to a subset compare too).

    :param p: (N,) non-negative weights
    :param q: (N,) non-negative weights
    :return: a number in [0, 1]
    """
    p = np.asarray(p, dtype=np.float64).reshape(-1)
    q = np.asarray(q, dtype=np.float64).reshape(-1)
    if p.shape != q.shape or p.size == 0:
        raise ValueError(f"total_variation needs two non-empty weight vectors of one size, got {p.shape} and {q.shape}")
    if not (
        np.all(np.isfinite(p)) and np.all(np.isfinite(q)) and p.min() >= 0 and q.min() >= 0 and p.sum() > 0 and q.sum() > 0
    ):
        raise ValueError("total_variation needs finite non-negative weights with a positive sum")
    return float(0.5 * np.abs(p / p.sum() - q / q.sum()).sum())


def effective_sample_size(weights: np.ndarray) -> float:
    """Kish effective sample size 1 / sum w_i^2 of normalised weights (N for uniform, 1 for a spike)."""
    w = np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    return float(1.0 / np.square(w).sum())


def weight_entropy(weights: np.ndarray, normalise: bool = False) -> float:
    """Entropy (nats) of the categorical distribution given by the weights; log N for uniform.

    :param weights: non-negative weights (normalised inside)
    :param normalise: divide by log N so uniform weights give 1
    """
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    w = w / w.sum()
    nz = w[w > 0]
    h = float(-(nz * np.log(nz)).sum())
    if normalise:
        return h / math.log(w.size) if w.size > 1 else 1.0
    return h


def skew_iterate(p: np.ndarray, alpha: float) -> np.ndarray:
    """One step of the simple case of Lemma A.3 on a discrete set: p_{t+1} proportional to p_t^alpha.

    Lemma A.3 states it for alpha in [0, 1); the same iteration written with Skew-Fit's exponent
    (p_{t+1} proportional to p_t * p_t^alpha, alpha in (-1, 0]) is identical with alpha' = 1 + alpha.

    :param p: probability vector with full support
    :param alpha: exponent in [0, 1)
    """
    p = np.asarray(p, dtype=np.float64)
    log_p = alpha * np.log(p)
    log_p -= log_p.max()
    q = np.exp(log_p)
    return q / q.sum()


class SIRSampler:
    """Sampling-importance-resampling over a fixed set of items (buffer slots).

    The CDF is built once (per density refresh) in O(N); each call draws ``n`` items with
    replacement in O(n log N) with ``np.searchsorted``, instead of the O(N) per call of
    ``np.random.choice(N, n, p=w)``.

    :param items: (N,) the values to return (e.g. flat buffer slot indices)
    :param weights: (N,) non-negative weights, or None for uniform sampling (the fallback before
        the skew starts)
    """

    def __init__(self, items: np.ndarray, weights: np.ndarray | None = None):
        self.items = np.asarray(items).reshape(-1)
        if self.items.size == 0:
            raise ValueError("SIRSampler needs at least one item to sample from")
        if weights is None:
            self.cdf = None
        else:
            w = np.asarray(weights, dtype=np.float64).reshape(-1)
            if w.shape != self.items.shape:
                raise ValueError(f"weights shape {w.shape} does not match items shape {self.items.shape}")
            if not np.all(np.isfinite(w)) or (w < 0).any() or w.sum() <= 0:
                raise ValueError("weights must be finite, non-negative and not all zero")
            cdf = np.cumsum(w)
            self.cdf = cdf / cdf[-1]

    @property
    def uniform(self) -> bool:
        return self.cdf is None

    def __len__(self) -> int:
        return self.items.size

    def sample_positions(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Positions (into ``items``) of ``n`` draws with replacement."""
        if self.cdf is None:
            return rng.integers(0, self.items.size, size=n)
        u = rng.random(n)
        # side="right": an item with zero weight (a flat step of the CDF) is never drawn.
        return np.minimum(np.searchsorted(self.cdf, u, side="right"), self.items.size - 1)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` items drawn with replacement from the weights."""
        return self.items[self.sample_positions(n, rng)]


def skewed_tv(
    name: str, log_a: np.ndarray, log_b: np.ndarray, alpha: float, max_weight_ratio: float | None = None
) -> dict[str, float]:
    """How far apart p_skewed is under two log-density estimates of the same states.

    Restricted to the states finite in both (at least 2, else ``{}``), each estimate gives the
    (truncated) skew weights of Eq. 3; returns ``{name}_tv`` (their total variation),
    ``{name}_ess_fraction`` (the ESS of the first weights over those states, to read beside the TV:
    a p_skewed with all its mass on one state under both estimates also scores TV ~0) and
    ``{name}_slots`` (how many states were compared).

    :param name: prefix of the keys
    :param log_a: (N,) the first estimate
    :param log_b: (N,) the second estimate
    :param alpha: skew exponent
    :param max_weight_ratio: the truncation of :func:`truncate_weights`, or None
    """
    a, b = np.asarray(log_a, dtype=np.float64), np.asarray(log_b, dtype=np.float64)
    both = np.isfinite(a) & np.isfinite(b)
    if both.sum() < 2:
        return {}
    first = skew_weights(a[both], alpha, max_weight_ratio)
    second = skew_weights(b[both], alpha, max_weight_ratio)
    return {
        f"{name}_tv": total_variation(first, second),
        f"{name}_ess_fraction": effective_sample_size(first) / first.size,
        f"{name}_slots": float(both.sum()),
    }
