"""Features extractors for goal-conditioned policies on bounded state vectors.

SB3's :class:`~stable_baselines3.common.torch_layers.CombinedExtractor` flattens Dict observations
as they come. State goal envs such as Four Rooms report positions in their own units (up to 10 in
[-10, 10]^2), which slows the first layer's learning. :class:`BoundedCombinedExtractor` maps every
vector key with finite bounds affinely onto [-1, 1] with those fixed bounds (no running
statistics, unlike VecNormalize), and flattens the others as SB3 does. Pass it in ``policy_kwargs``:
``dict(features_extractor_class=BoundedCombinedExtractor)``.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.preprocessing import get_flattened_obs_dim, is_image_space
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor


class BoundedCombinedExtractor(BaseFeaturesExtractor):
    """Concatenates the keys of a Dict observation, each Box with finite bounds mapped onto [-1, 1].

    :param observation_space: a Dict of Box spaces (vectors; image keys are not supported here,
        use SB3's ``CombinedExtractor`` or a latent wrapper for images)
    """

    center: th.Tensor
    half_range: th.Tensor

    def __init__(self, observation_space: spaces.Dict) -> None:
        if not isinstance(observation_space, spaces.Dict):
            raise ValueError(f"BoundedCombinedExtractor needs a Dict observation space, got {observation_space}")
        total = 0
        centers, half_ranges = [], []
        for key, subspace in observation_space.spaces.items():
            if not isinstance(subspace, spaces.Box) or is_image_space(subspace):
                raise ValueError(
                    f"BoundedCombinedExtractor takes Box vector keys; {key!r} is {subspace}: "
                    "use SB3's CombinedExtractor for image observations"
                )
            low = np.asarray(subspace.low, dtype=np.float64).reshape(-1)
            high = np.asarray(subspace.high, dtype=np.float64).reshape(-1)
            bounded = np.isfinite(low) & np.isfinite(high) & (high > low)
            center, half_range = np.zeros_like(low), np.ones_like(low)
            center[bounded] = (high[bounded] + low[bounded]) / 2.0
            half_range[bounded] = (high[bounded] - low[bounded]) / 2.0
            centers.append(center)
            half_ranges.append(half_range)
            total += get_flattened_obs_dim(subspace)
        super().__init__(observation_space, features_dim=total)
        self.keys = list(observation_space.spaces)
        self.register_buffer("center", th.as_tensor(np.concatenate(centers), dtype=th.float32))
        self.register_buffer("half_range", th.as_tensor(np.concatenate(half_ranges), dtype=th.float32))

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        flat = th.cat([observations[key].flatten(start_dim=1).float() for key in self.keys], dim=1)
        return (flat - self.center) / self.half_range
