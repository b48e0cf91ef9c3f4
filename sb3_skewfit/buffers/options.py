"""The options of the Skew-Fit replay buffers: :class:`SkewFitReplayBufferOptions` and
:class:`LatentSkewFitReplayBufferOptions`.

The buffers take these options as keyword arguments (``replay_buffer_kwargs``, as SB3 and rl_zoo3
pass them), build one options object from them and keep it as ``buffer.options``. Each field
names its check next to it (``option(default, check)``); ``__post_init__`` runs the checks in field
order, stores each value normalised (an int, a float, ...), then computes the goal mix
(:func:`~sb3_skewfit.buffers.arguments.goal_mix`). A bad value raises a one-line ValueError that
names the option and says what it must be.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any, Generic, TypeVar, overload

import numpy as np

from sb3_skewfit.buffers.arguments import GOAL_SOURCES, check_n_sampled_goal, goal_mix
from sb3_skewfit.skew import check_alpha
from sb3_skewfit.vae import LOG_PROB_PRECISIONS

T = TypeVar("T")

PRIOR_GOAL_DISTRIBUTIONS = ("standard", "fitted")
DENSITY_ESTIMATORS = ("iwae", "elbo")
GOAL_FRACTIONS = tuple(f"{source}_goal_fraction" for source in GOAL_SOURCES)

# A check takes the option's name and value and returns the value normalised, or raises ValueError.
Check = Callable[[str, Any], Any]


def option(default: T, check: Check) -> T:
    """A field of an options dataclass: its default and its check (run by ``__post_init__``)."""
    return field(default=default, metadata={"check": check})


def _integer(name: str, value: Any, minimum: int, what: str) -> int:
    """``value`` as an int (``int(value)``, as the buffers always took it) >= ``minimum``."""
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {what}, got {value!r}") from None
    if v < minimum:
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return v


def _strict_integer(name: str, value: Any, minimum: int, what: str) -> int:
    """``value``, an int (not a bool, not a float) >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return int(value)


def _one_of(choices: tuple[str, ...]) -> Check:
    def check(name: str, value: Any) -> str:
        if value not in choices:
            raise ValueError(f"{name} must be one of {choices}, got {value!r}")
        return value

    return check


def _check_alpha(name: str, value: Any) -> float:
    """A finite number <= 0 (:func:`~sb3_skewfit.skew.check_alpha`)."""
    return check_alpha(value)


def _check_goal_fraction(name: str, value: Any) -> float | None:
    """None (not passed) or a number in [0, 1]; that the fractions sum to 1 is the goal mix's check."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in [0, 1], got {value!r}") from None
    if math.isnan(v) or not 0.0 <= v <= 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {value!r}")
    return v


def _check_n_importance_samples(name: str, value: Any) -> int:
    return _integer(name, value, 1, "an integer >= 1")


def _check_refresh_chunk_size(name: str, value: Any) -> int:
    return _integer(name, value, 1, "an integer >= 1 (states per density-model call)")


def _check_prior_pool_size(name: str, value: Any) -> int:
    """An integer; <= 0 draws no pool."""
    try:
        return int(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an integer (generative-model samples per refresh, 0: none), got {value!r}") from None


def _check_max_weight_ratio(name: str, value: Any) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not v >= 1.0:
        raise ValueError(f"{name} must be None or >= 1 (1 = uniform), got {value!r}")
    return v


def _check_estimator_noise_samples(name: str, value: Any) -> int:
    return _strict_integer(name, value, 0, "an integer >= 0 (0 disables the diagnostic)")


def _check_density_candidates(name: str, value: Any) -> int | None:
    if value is None:
        return None
    return _strict_integer(name, value, 2, "None (every stored state) or an integer >= 2 (states per refresh)")


def _check_density_neighbors(name: str, value: Any) -> int | None:
    if value is None:
        return None
    return _strict_integer(name, value, 1, "None (p_skewed over the candidates alone) or an integer >= 1 (neighbours)")


def _check_density_candidate_skew(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(value, bool) or not 0.0 <= v <= 1.0:
        raise ValueError(f"{name} must be a number in [0, 1] (0: candidates drawn uniformly), got {value!r}")
    return v


def _check_seed(name: str, value: Any) -> Any:
    """None or anything :func:`numpy.random.default_rng` takes as a seed (an integer >= 0, ...)."""
    if value is not None:
        try:
            np.random.default_rng(value)
        except (TypeError, ValueError):
            raise ValueError(
                f"{name} must be None or a seed of numpy.random.default_rng (an integer >= 0), got {value!r}"
            ) from None
    return value


def _check_hazan_lambda(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number >= 0, got {value!r}") from None
    if not v >= 0 or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number >= 0 (C.3 tunes 100 ... 0.0001), got {value!r}")
    return v


def _check_n_sampled_goal(name: str, value: Any) -> int | None:
    """None (not passed) or an integer >= 0 (:func:`~sb3_skewfit.buffers.arguments.check_n_sampled_goal`)."""
    return check_n_sampled_goal(value)


@dataclass(frozen=True)
class SkewFitReplayBufferOptions:
    """The options of :class:`~sb3_skewfit.buffers.SkewFitReplayBuffer` beyond HerReplayBuffer's
    arguments, checked when built (a one-line ValueError per bad value, in field order).

    The buffer takes each field as a keyword argument of the same name and keeps them as
    ``buffer.options`` (``buffer.alpha`` reads ``buffer.options.alpha``, ...).

    The goal mix (:func:`~sb3_skewfit.buffers.arguments.goal_mix`, :attr:`goal_fractions`): with
    no goal fraction passed, the paper's 0.2 / 0.3 / 0.5 / 0, or with ``n_sampled_goal=k`` HER's mix
    (rollout ``1/(k+1)``, future ``k/(k+1)``); passed fractions must sum to 1 (those not passed take
    the paper's values, the rollout one ``1/(k+1)`` when ``n_sampled_goal`` is passed) and agree with
    ``n_sampled_goal`` (``rollout_goal_fraction = 1/(k+1)``), else one ValueError says what to change.
    """

    alpha: float = option(-1.0, _check_alpha)
    """skew exponent, a finite number <= 0 (-1 in the paper; 0 is MLE / RIG)"""
    rollout_goal_fraction: float | None = option(None, _check_goal_fraction)
    """fraction of each batch keeping the rollout goal (App. C.3: 0.2); None: not passed"""
    future_goal_fraction: float | None = option(None, _check_goal_fraction)
    """fraction relabelled with ``goal_selection_strategy`` goals (0.3); None: not passed"""
    skewed_goal_fraction: float | None = option(None, _check_goal_fraction)
    """fraction relabelled with achieved goals drawn from p_skewed over the whole buffer (0.5: the
    exploration goal distribution of Skew-Fit, Alg. 2 l. 15); None: not passed"""
    prior_goal_fraction: float | None = option(None, _check_goal_fraction)
    """fraction relabelled with samples of the generative model (RIG's exploration goal
    distribution, Alg. 2 l. 14); None: not passed (0)"""
    n_importance_samples: int = option(10, _check_n_importance_samples)
    """N of the App. C.1 density estimate used by the buffer's ``refresh``"""
    density_estimator: str = option("iwae", _one_of(DENSITY_ESTIMATORS))
    """``"iwae"`` (App. C.1) or ``"elbo"`` (the 2019 code's mean of log-weights)"""
    log_prob_precision: str = option("float32", _one_of(LOG_PROB_PRECISIONS))
    """decoder dtype of the density estimate, passed to the model's ``log_prob(precision=...)``:
    ``"float32"`` (default), ``"bfloat16"``, or ``"auto"`` (bfloat16 where the device runs it
    natively; :func:`~sb3_skewfit.vae.resolve_precision`). bfloat16 is faster on CUDA and on CPUs
    with AMX, at a per-state error far below the Monte-Carlo noise of the N-sample estimate"""
    refresh_chunk_size: int = option(4096, _check_refresh_chunk_size)
    """states per density-model call in ``refresh``"""
    prior_pool_size: int = option(10_000, _check_prior_pool_size)
    """generative-model samples drawn at each refresh for ``prior`` goals (<= 0: none)"""
    max_weight_ratio: float | None = option(None, _check_max_weight_ratio)
    """optional stabiliser, a deviation from the paper (which has no clipping): truncate p_skewed so
    no slot gets more than ``max_weight_ratio / N`` of it (:func:`~sb3_skewfit.skew.truncate_weights`);
    None (default) is the paper's Eq. 3"""
    estimator_noise_samples: int = option(1024, _check_estimator_noise_samples)
    """at each skewed refresh, this many random slots get a second, independent estimate of log q
    from the same model; ``refresh_stats`` then holds ``estimator_noise_tv``, the total variation
    between p_skewed restricted to those slots under the two estimates: the Monte-Carlo noise of the
    log q estimator for one fixed model (0: the skew is density; 1: it is noise), not a change
    between refreshes. Read it beside ``estimator_noise_ess_fraction`` (the ESS of those weights over
    the slots): a p_skewed with all its mass on one state under both estimates also scores ~0. Also
    ``log_density_noise``, the mean absolute difference of the estimates in nats. 0 disables it (its
    cost per refresh: the "Diagnostics at a full buffer" section of the measurements page)"""
    density_candidates: int | None = option(None, _check_density_candidates)
    """M: a skewed refresh estimates log q of M stored states drawn uniformly and builds p_skewed by
    SIR over them (consistent with Eq. 3 over the whole buffer as M grows; latents are still
    re-encoded for every frame); the others keep their last estimate. None (default): every stored
    state, as the paper"""
    density_neighbors: int | None = option(None, _check_density_neighbors)
    """k, with ``density_candidates``: every stored state that is not a candidate gets as log q the
    mean of the estimates of its k nearest candidates (Euclidean, in the achieved-goal space: the
    state, or the latent of the frame), and p_skewed is built by SIR over every stored state, not
    over the candidates alone (:func:`~sb3_skewfit.buffers.density_model.impute_log_density`). Not in the paper: it
    brings the goal distribution of a refresh with M candidates to within a few times the
    estimator's own noise of the full refresh's, from 3-64x without it ("A refresh whose log q cost
    does not grow" and "On trained runs" on the measurements page).
    None (default): p_skewed over the M candidates"""
    density_candidate_skew: float = option(0.0, _check_density_candidate_skew)
    """f, with ``density_candidates`` and ``density_neighbors``: the M candidates are drawn without
    replacement from ``(1 - f) * uniform + f * p_skewed of the last refresh`` (a slot stored since
    then has only the uniform part), so that the states the skew weighs most get an estimate of
    their own rather than a neighbour's; p_skewed itself is still q^alpha of every stored state's
    (own or imputed) log q. Not in the paper. 0 (default): uniform candidates"""
    seed: int | None = option(None, _check_seed)
    """seed of the buffer's random generator (SIR draws, skewed and prior goals); None derives one
    from the state of numpy's global RNG (which SB3 seeds from the model's seed before it builds the
    buffer) without drawing from it (:func:`~sb3_skewfit.seeding.make_generator`). A buffer loaded
    from a pickle keeps its generator's state"""
    hazan_lambda: float = option(0.0, _check_hazan_lambda)
    """weight lambda of the Hazan et al. reward -log q(s') added to every reward (C.3); 0 disables
    it. Slots stored since the last refresh have no estimate yet and get the mean log density of
    that refresh"""
    n_sampled_goal: int | None = option(None, _check_n_sampled_goal)
    """HerReplayBuffer's ``n_sampled_goal`` as the buffer was given it (None: not passed), held here
    because it sets the goal mix with the fractions (``buffer.n_sampled_goal`` is HerReplayBuffer's
    own attribute, 4 when not passed)"""
    goal_fractions: dict[str, float] = field(init=False, repr=False, compare=False)
    """the goal mix: ``rollout_goal_fraction``, ``future_goal_fraction``, ``skewed_goal_fraction``,
    ``prior_goal_fraction`` -> the fraction of each batch (computed from the fields above)"""

    def __post_init__(self) -> None:
        for f in fields(self):
            if "check" in f.metadata:
                object.__setattr__(self, f.name, f.metadata["check"](f.name, getattr(self, f.name)))
        if self.density_candidate_skew > 0 and (self.density_candidates is None or self.density_neighbors is None):
            raise ValueError(
                f"density_candidate_skew={self.density_candidate_skew:g} needs density_candidates and density_neighbors: "
                "without imputation p_skewed over skew-drawn candidates would count their weight twice; pass both or 0"
            )
        passed = {name: getattr(self, name) for name in GOAL_FRACTIONS}
        object.__setattr__(self, "goal_fractions", goal_mix(self.n_sampled_goal, **passed))

    @classmethod
    def from_attributes(cls, state: dict[str, Any]) -> SkewFitReplayBufferOptions:
        """The options of a buffer pickled when it held each option as an attribute of its own,
        taken (popped) from its pickled ``state``; an option it did not have yet gets its default.

        The goal mix is the buffer's: its four fractions, with ``n_sampled_goal`` not passed
        (``state``'s ``n_sampled_goal`` is HerReplayBuffer's and stays); ``seed`` is None (the
        buffer's generator keeps its pickled state)."""
        if "stability_samples" in state:  # the earlier name of estimator_noise_samples
            state.setdefault("estimator_noise_samples", state.pop("stability_samples"))
        values: dict[str, Any] = dict(state.pop("goal_fractions", {}))
        for f in fields(cls):
            if f.init and f.name not in ("n_sampled_goal", "seed", *GOAL_FRACTIONS) and f.name in state:
                values[f.name] = state.pop(f.name)
        return cls(**values)


@dataclass(frozen=True)
class LatentSkewFitReplayBufferOptions(SkewFitReplayBufferOptions):
    """The options of :class:`~sb3_skewfit.buffers.LatentSkewFitReplayBuffer`: those of
    :class:`SkewFitReplayBufferOptions`, then the one below."""

    prior_goal_distribution: str = option("standard", _one_of(PRIOR_GOAL_DISTRIBUTIONS))
    """where ``prior`` goals come from: ``"standard"`` (z ~ N(0, I), Alg. 2 l. 14) or ``"fitted"``
    (a diagonal Gaussian fitted to the encodings of the stored states at each refresh, Alg. 2 l. 3
    "fit prior p(z) to latent encodings"; the 2019 code's ``dist_mu`` / ``dist_std``). N(0, I) until
    the first refresh"""


class OptionAttribute(Generic[T]):
    """A buffer attribute that reads the option of the same name in the buffer's ``options``;
    assigning it replaces ``options`` by a copy with the new value (checked as when built)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name
        self.__doc__ = f"``options.{name}``; assigning it checks the value and replaces ``options``"

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> OptionAttribute[T]: ...

    @overload
    def __get__(self, obj: object, owner: type | None = None) -> T: ...

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        return getattr(obj.options, self.name)

    def __set__(self, obj: Any, value: T) -> None:
        obj.options = replace(obj.options, **{self.name: value})
