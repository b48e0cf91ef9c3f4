"""The Skew-Fit buffers' options: SkewFitReplayBufferOptions / LatentSkewFitReplayBufferOptions, their
checks, the buffers' keyword arguments that build them, and buffers pickled before they existed."""

import dataclasses
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.save_util import load_from_pkl
from test_buffer import N_BITS, QuadraticDensity, fill, make_buffer, make_venv

from sb3_skewfit.buffers import (
    LatentSkewFitReplayBuffer,
    LatentSkewFitReplayBufferOptions,
    SkewFitReplayBuffer,
    SkewFitReplayBufferOptions,
)

DATA = Path(__file__).resolve().parent / "data"

# Every option of SkewFitReplayBuffer's that is also an attribute of the buffer.
OPTION_ATTRIBUTES = (
    "alpha",
    "n_importance_samples",
    "density_estimator",
    "log_prob_precision",
    "refresh_chunk_size",
    "prior_pool_size",
    "max_weight_ratio",
    "estimator_noise_samples",
    "density_candidates",
    "density_neighbors",
    "density_candidate_skew",
    "hazan_lambda",
)

BAD_OPTIONS = [
    ("alpha", 0.5, r"alpha must be a number <= 0 and finite"),
    ("alpha", float("nan"), r"alpha must be a number <= 0 and finite"),
    ("alpha", "minus one", r"alpha must be a number <= 0, got 'minus one'"),
    ("rollout_goal_fraction", 1.5, r"rollout_goal_fraction must be in \[0, 1\], got 1.5"),
    ("future_goal_fraction", "a third", r"future_goal_fraction must be a number in \[0, 1\]"),
    ("skewed_goal_fraction", -0.1, r"skewed_goal_fraction must be in \[0, 1\]"),
    ("prior_goal_fraction", float("nan"), r"prior_goal_fraction must be in \[0, 1\]"),
    ("n_importance_samples", 0, r"n_importance_samples must be an integer >= 1, got 0"),
    ("n_importance_samples", "many", r"n_importance_samples must be an integer >= 1"),
    ("density_estimator", "mc", r"density_estimator must be one of \('iwae', 'elbo'\), got 'mc'"),
    ("log_prob_precision", "fp16", r"log_prob_precision must be one of \('float32', 'bfloat16', 'auto'\)"),
    ("refresh_chunk_size", 0, r"refresh_chunk_size must be an integer >= 1"),
    ("prior_pool_size", "big", r"prior_pool_size must be an integer"),
    ("max_weight_ratio", 0.5, r"max_weight_ratio must be None or >= 1 \(1 = uniform\), got 0.5"),
    ("max_weight_ratio", "x", r"max_weight_ratio must be None or >= 1"),
    ("estimator_noise_samples", -1, r"estimator_noise_samples must be an integer >= 0"),
    ("estimator_noise_samples", 1.5, r"estimator_noise_samples must be an integer >= 0"),
    ("density_candidates", 1, r"density_candidates must be None \(every stored state\) or an integer >= 2"),
    ("density_candidates", True, r"density_candidates must be None"),
    ("density_neighbors", 0, r"density_neighbors must be None \(p_skewed over the candidates alone\) or an integer >= 1"),
    ("density_neighbors", 2.0, r"density_neighbors must be None"),
    ("density_candidate_skew", 1.5, r"density_candidate_skew must be a number in \[0, 1\] \(0: candidates drawn uniformly\)"),
    ("density_candidate_skew", "half", r"density_candidate_skew must be a number in \[0, 1\]"),
    ("seed", -1, r"seed must be None or a seed of numpy.random.default_rng"),
    ("seed", 1.5, r"seed must be None or a seed of numpy.random.default_rng"),
    ("hazan_lambda", -1.0, r"hazan_lambda must be a finite number >= 0"),
    ("hazan_lambda", math.inf, r"hazan_lambda must be a finite number >= 0"),
    ("hazan_lambda", "x", r"hazan_lambda must be a number >= 0"),
    ("n_sampled_goal", -1, r"n_sampled_goal must be an integer >= 0"),
    ("n_sampled_goal", 2.0, r"n_sampled_goal must be an integer >= 0"),
]


def test_every_option_has_a_bad_value_case():
    names = {f.name for f in dataclasses.fields(SkewFitReplayBufferOptions) if f.init}
    assert names == {name for name, _, _ in BAD_OPTIONS}


@pytest.mark.parametrize("name, value, match", BAD_OPTIONS)
def test_each_option_check_raises_one_line_naming_it(name, value, match):
    with pytest.raises(ValueError, match="^" + match) as error:
        SkewFitReplayBufferOptions(**{name: value})
    assert "\n" not in str(error.value)
    # The buffer's keyword of the same name raises the same error.
    with pytest.raises(ValueError, match="^" + match) as from_buffer:
        make_buffer(**{name: value})
    assert str(from_buffer.value) == str(error.value)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(rollout_goal_fraction=0.5), r"^goal fractions must sum to 1, got rollout_goal_fraction=0.5, "),
        (dict(n_sampled_goal=2, skewed_goal_fraction=0.0), r"^goal fractions must sum to 1"),
        (
            dict(n_sampled_goal=2, rollout_goal_fraction=0.2, future_goal_fraction=0.8, skewed_goal_fraction=0.0),
            r"^n_sampled_goal=2 and rollout_goal_fraction=0.2 disagree .*, or n_sampled_goal=4, or leave out n_sampled_goal$",
        ),
    ],
)
def test_the_goal_mix_is_checked_with_the_options(kwargs, match):
    with pytest.raises(ValueError, match=match) as error:
        SkewFitReplayBufferOptions(**kwargs)
    assert "\n" not in str(error.value)


def test_prior_goal_distribution_is_an_option_of_the_latent_buffer():
    assert LatentSkewFitReplayBufferOptions(prior_goal_distribution="fitted").prior_goal_distribution == "fitted"
    with pytest.raises(ValueError, match=r"^prior_goal_distribution must be one of \('standard', 'fitted'\), got 'buffer'$"):
        LatentSkewFitReplayBufferOptions(prior_goal_distribution="buffer")
    assert "prior_goal_distribution" not in {f.name for f in dataclasses.fields(SkewFitReplayBufferOptions)}


def test_options_are_normalised_frozen_and_hashable():
    options = SkewFitReplayBufferOptions(alpha=-1, n_importance_samples=np.int64(5), max_weight_ratio=2, hazan_lambda=1)
    assert (options.alpha, options.n_importance_samples, options.max_weight_ratio, options.hazan_lambda) == (-1.0, 5, 2.0, 1.0)
    assert type(options.alpha) is float and type(options.n_importance_samples) is int
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.alpha = -0.5  # type: ignore[misc]
    assert hash(options) == hash(
        SkewFitReplayBufferOptions(alpha=-1.0, n_importance_samples=5, max_weight_ratio=2.0, hazan_lambda=1)
    )
    # replace() checks again and recomputes the goal mix.
    assert (
        dataclasses.replace(options, n_sampled_goal=1, skewed_goal_fraction=0.2).goal_fractions["rollout_goal_fraction"] == 0.5
    )
    with pytest.raises(ValueError, match=r"^alpha must be"):
        dataclasses.replace(options, alpha=1.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(),
        dict(n_sampled_goal=2),
        dict(n_sampled_goal=4, skewed_goal_fraction=0.5),
        dict(
            alpha=-0.5,
            rollout_goal_fraction=0.25,
            future_goal_fraction=0.25,
            prior_goal_fraction=0.1,
            skewed_goal_fraction=0.4,
        ),
        dict(
            n_importance_samples=3,
            density_estimator="elbo",
            log_prob_precision="bfloat16",
            refresh_chunk_size=7,
            prior_pool_size=0,
            max_weight_ratio=5.0,
            estimator_noise_samples=0,
            density_candidates=12,
            seed=3,
            hazan_lambda=0.5,
        ),
    ],
)
def test_the_buffer_keeps_the_options_its_keywords_make(kwargs):
    buffer, _ = make_buffer(**kwargs)
    options = SkewFitReplayBufferOptions(**kwargs)
    assert type(buffer.options) is SkewFitReplayBufferOptions
    assert buffer.options == options
    assert buffer.goal_fractions == options.goal_fractions
    for name in OPTION_ATTRIBUTES:
        assert getattr(buffer, name) == getattr(options, name), name
    # HerReplayBuffer's own n_sampled_goal: 4 when not passed.
    assert buffer.n_sampled_goal == (4 if options.n_sampled_goal is None else options.n_sampled_goal)


def latent_buffer(**kwargs):
    box = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float32)
    space = spaces.Dict({"observation": box, "achieved_goal": box, "desired_goal": box})
    action_space = spaces.Box(-1, 1, shape=(2,), dtype=np.float32)
    return LatentSkewFitReplayBuffer(100, space, action_space, env=None, frame_shape=(48, 48, 3), **kwargs)


def test_the_latent_buffer_keeps_the_options_its_keywords_make():
    kwargs = dict(alpha=-0.25, n_sampled_goal=3, prior_goal_distribution="fitted", density_candidates=4, seed=1)
    buffer = latent_buffer(**kwargs)
    assert buffer.options == LatentSkewFitReplayBufferOptions(**kwargs)
    assert buffer.prior_goal_distribution == "fitted" and buffer.alpha == -0.25
    assert latent_buffer().options == LatentSkewFitReplayBufferOptions()
    with pytest.raises(ValueError, match=r"^prior_goal_distribution must be one of"):
        latent_buffer(prior_goal_distribution="buffer")


def test_assigning_an_option_attribute_checks_it_and_replaces_the_options():
    buffer, _ = make_buffer(alpha=-1.0, seed=0)
    before = buffer.options
    buffer.density_candidates = 8
    buffer.log_prob_precision = "bfloat16"
    assert buffer.options == dataclasses.replace(before, density_candidates=8, log_prob_precision="bfloat16")
    with pytest.raises(ValueError, match=r"^density_candidates must be None"):
        buffer.density_candidates = 1
    assert buffer.density_candidates == 8
    assert "alpha" not in vars(buffer)  # one copy of each option: the options'


def test_a_pickled_buffer_keeps_its_options():
    buffer, venv = make_buffer(alpha=-0.5, n_sampled_goal=1, skewed_goal_fraction=0.2, seed=0, hazan_lambda=0.1)
    fill([buffer], venv, 30)
    loaded = pickle.loads(pickle.dumps(buffer))
    assert loaded.options == buffer.options and loaded.goal_fractions == buffer.goal_fractions
    latent = latent_buffer(prior_goal_distribution="fitted", alpha=-2.0)
    assert pickle.loads(pickle.dumps(latent)).options == latent.options


def test_a_buffer_pickled_with_each_option_an_attribute_loads():
    # Written by save_replay_buffer (sb3_skewfit 0.1.0, when the buffer held each option as an
    # attribute): a filled, refreshed SkewFitReplayBuffer with every option set; the draws file
    # holds what that code drew from it after loading (same seeds, same calls as below).
    buffer = load_from_pkl(DATA / "skewfit_replay_buffer_v0.1.0.pkl")
    assert isinstance(buffer, SkewFitReplayBuffer)
    assert buffer.options == SkewFitReplayBufferOptions(
        alpha=-0.5,
        rollout_goal_fraction=0.3,
        future_goal_fraction=0.2,
        skewed_goal_fraction=0.4,
        prior_goal_fraction=0.1,
        n_importance_samples=3,
        density_estimator="elbo",
        refresh_chunk_size=7,
        prior_pool_size=20,
        max_weight_ratio=5.0,
        estimator_noise_samples=16,
        density_candidates=12,
        hazan_lambda=0.25,
    )
    assert not set((*OPTION_ATTRIBUTES, "goal_fractions")) & set(vars(buffer))
    assert buffer.n_sampled_goal == 4  # HerReplayBuffer's own, unchanged

    expected = np.load(DATA / "skewfit_replay_buffer_v0.1.0_draws.npz")
    buffer.set_env(make_venv())
    np.random.seed(3)
    batch = buffer.sample(20)
    np.testing.assert_array_equal(batch.observations["desired_goal"].numpy(), expected["desired_goal"])
    np.testing.assert_array_equal(batch.rewards.numpy(), expected["rewards"])
    np.testing.assert_array_equal(buffer.sample_skewed_goals(10), expected["skewed_goals"])
    np.testing.assert_array_equal(buffer.sample_prior_goals(5), expected["prior_goals"])
    stats = buffer.refresh(QuadraticDensity((N_BITS,), scale=0.5, prior_value=0.25))
    assert sorted(stats) == list(expected["refresh_stat_names"])
    np.testing.assert_array_equal([stats[k] for k in sorted(stats)], expected["refresh_stats"])
    np.testing.assert_array_equal(buffer.log_density, expected["log_density"])
    np.random.seed(4)
    np.testing.assert_array_equal(buffer.sample(20).rewards.numpy(), expected["rewards_after_refresh"])
    np.testing.assert_array_equal(buffer.sample_skewed_goals(10), expected["skewed_goals_after_refresh"])


def attribute_state(buffer):
    """``buffer``'s pickled state as it was when each option was an attribute of the buffer."""
    state = buffer.__getstate__()
    options = state.pop("options")
    for f in dataclasses.fields(options):
        if f.name not in ("seed", "n_sampled_goal") and not f.name.endswith("_goal_fraction"):
            state[f.name] = getattr(options, f.name)
    return state


def loaded_from(cls, state):
    buffer = cls.__new__(cls)
    buffer.__setstate__(state)
    return buffer


def test_a_latent_buffer_pickled_with_each_option_an_attribute_loads():
    latent = latent_buffer(alpha=-0.5, n_sampled_goal=1, prior_goal_distribution="fitted", prior_pool_size=3)
    loaded = loaded_from(LatentSkewFitReplayBuffer, attribute_state(latent))
    assert loaded.options == LatentSkewFitReplayBufferOptions(
        alpha=-0.5, prior_goal_distribution="fitted", prior_pool_size=3, **latent.goal_fractions
    )
    assert (
        loaded.goal_fractions
        == latent.goal_fractions
        == {
            "rollout_goal_fraction": 0.5,
            "future_goal_fraction": 0.5,
            "skewed_goal_fraction": 0.0,
            "prior_goal_fraction": 0.0,
        }
    )


def test_an_older_pickle_gets_the_defaults_of_the_options_it_lacks():
    buffer, _ = make_buffer(estimator_noise_samples=7, density_candidates=5)
    state = attribute_state(buffer)
    state["stability_samples"] = state.pop("estimator_noise_samples")  # its earlier name
    del state["density_candidates"]
    loaded = loaded_from(SkewFitReplayBuffer, state)
    assert loaded.estimator_noise_samples == 7 and loaded.density_candidates is None
    assert "stability_samples" not in vars(loaded)
