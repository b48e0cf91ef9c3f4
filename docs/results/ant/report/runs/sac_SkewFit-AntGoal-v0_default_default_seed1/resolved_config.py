"""The 'SkewFit/AntGoal-v0' entry of /work/main/zoo_configs/sac.yml, resolved into an ordinary rl_zoo3 config.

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
        'replay_buffer_class': SkewFitReplayBuffer,
        'replay_buffer_kwargs':
            {'alpha': -2.5,
             'max_weight_ratio': 10,
             'rollout_goal_fraction': 0.2,
             'future_goal_fraction': 0.3,
             'skewed_goal_fraction': 0.5,
             'prior_goal_fraction': 0.0,
             'n_importance_samples': 10},
        'vec_env_wrapper': [{'sb3_skewfit.vec_env.ExplorationGoalVecEnv': {'source': 'skewed'}}],
        'callback':
            [{'sb3_skewfit.callbacks.VAETrainingCallback': {'schedule': 'c5_3',
                                                            'batch_size': 64,
                                                            'start_step': 10000,
                                                            'model_class': 'mlp',
                                                            'vae_kwargs': {'latent_dim': 2,
                                                                           'beta': 10.0,
                                                                           'hidden_sizes': [400, 300],
                                                                           'input_low': [-5.0, -5.0],
                                                                           'input_high': [5.0, 5.0],
                                                                           'decoder_std': 0.02}}}],
    },
}
