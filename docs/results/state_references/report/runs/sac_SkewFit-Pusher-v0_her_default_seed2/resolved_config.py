"""The 'SkewFit/Pusher-v0#her' entry of /work/main/zoo_configs/sac.yml, resolved into an ordinary rl_zoo3 config.

Plain rl_zoo3 trains it with

    python -m rl_zoo3.train --algo sac --env SkewFit/Pusher-v0 --gym-packages sb3_skewfit -conf <this file> --eval-env-kwargs "reward_type:'dense'"
"""

import numpy as np
import torch
import torch as th
from stable_baselines3 import HerReplayBuffer
from torch import nn

import sb3_skewfit
import sb3_skewfit.policies
from sb3_skewfit.buffers import LatentSkewFitReplayBuffer, SkewFitReplayBuffer

hyperparams = {
    'SkewFit/Pusher-v0': {
        'n_timesteps': 30000,
        'env_kwargs': {'reward_type': 'dense'},
        'policy': 'MultiInputPolicy',
        'policy_kwargs': dict(net_arch=[256, 256], features_extractor_class=sb3_skewfit.policies.BoundedCombinedExtractor),
        'learning_rate': 0.001,
        'gamma': 0.99,
        'batch_size': 256,
        'buffer_size': 100000,
        'learning_starts': 1000,
        'train_freq': 1,
        'gradient_steps': 1,
        'monitor_kwargs': "dict(info_keywords=('is_success', 'puck_distance'))",
        'replay_buffer_class': HerReplayBuffer,
        'replay_buffer_kwargs': {'n_sampled_goal': 4, 'goal_selection_strategy': 'future'},
        'vec_env_wrapper': None,
        'callback': None,
    },
}
