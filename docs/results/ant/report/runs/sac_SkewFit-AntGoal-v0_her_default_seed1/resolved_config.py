"""The 'SkewFit/AntGoal-v0#her' entry of /work/main/zoo_configs/sac.yml, resolved into an ordinary rl_zoo3 config.

Plain rl_zoo3 trains it with

    python -m rl_zoo3.train --algo sac --env SkewFit/AntGoal-v0 --gym-packages sb3_skewfit -conf <this file> --eval-env-kwargs "reward_scale:10.0"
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
    'SkewFit/AntGoal-v0': {
        'n_timesteps': 1000000,
        'policy': 'MultiInputPolicy',
        'policy_kwargs': dict(net_arch=[400, 300]),
        'learning_rate': 0.001,
        'gamma': 0.9966666666666667,
        'batch_size': 512,
        'buffer_size': 1000000,
        'learning_starts': 10000,
        'train_freq': 4,
        'gradient_steps': 1,
        'env_kwargs': {'reward_scale': 10.0},
        'monitor_kwargs': "dict(info_keywords=('is_success', 'xy_distance'))",
        'replay_buffer_class': HerReplayBuffer,
        'replay_buffer_kwargs': {'n_sampled_goal': 4, 'goal_selection_strategy': 'future'},
        'vec_env_wrapper': None,
        'callback': None,
    },
}
