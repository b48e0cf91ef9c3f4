import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.env_util import make_vec_env

import sb3_skewfit.envs  # noqa: F401
from sb3_skewfit.policies import BoundedCombinedExtractor
import functools
import operator


def test_bounded_keys_map_onto_unit_box_and_unbounded_pass_through():
    space = spaces.Dict(
        {
            "observation": spaces.Box(-10.0, 10.0, shape=(2,)),
            "desired_goal": spaces.Box(np.array([0.0, -1.0]), np.array([4.0, 3.0])),
            "latent": spaces.Box(-np.inf, np.inf, shape=(1, 2)),
        }
    )
    extractor = BoundedCombinedExtractor(space)
    assert extractor.features_dim == 6
    obs = {
        "observation": th.tensor([[-10.0, 5.0]]),
        "desired_goal": th.tensor([[4.0, 1.0]]),
        "latent": th.tensor([[[7.0, -3.0]]]),
    }
    expected = {"observation": [-1.0, 0.5], "desired_goal": [1.0, 0.0], "latent": [7.0, -3.0]}
    np.testing.assert_allclose(
        extractor(obs).numpy(), [functools.reduce(operator.iadd, (expected[k] for k in space.spaces), [])]
    )


def test_rejects_images():
    space = spaces.Dict({"observation": spaces.Box(0, 255, shape=(48, 48, 3), dtype=np.uint8)})
    with pytest.raises(ValueError, match="CombinedExtractor for image"):
        BoundedCombinedExtractor(space)


def test_sac_trains_with_it_on_four_rooms():
    env = make_vec_env("SkewFit/FourRooms-v0", n_envs=1, seed=0)
    model = SAC(
        "MultiInputPolicy",
        env,
        learning_starts=50,
        batch_size=32,
        seed=0,
        policy_kwargs=dict(net_arch=[16, 16], features_extractor_class=BoundedCombinedExtractor),
    )
    model.learn(80)
    assert isinstance(model.actor.features_extractor, BoundedCombinedExtractor)
