"""The 'SkewFit/Pickup-v0#alpha-2' entry of /work/main/zoo_configs/sac.yml, resolved into an ordinary rl_zoo3 config.

Plain rl_zoo3 trains it with

    python -m rl_zoo3.train --algo sac --env SkewFit/Pickup-v0 --gym-packages sb3_skewfit -conf <this file> --eval-env-kwargs "reward_type:'dense'"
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
    'SkewFit/Pickup-v0': {
        'n_timesteps': 60000,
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
        'monitor_kwargs': "dict(info_keywords=('is_success', 'object_distance'))",
        'replay_buffer_class': SkewFitReplayBuffer,
        'replay_buffer_kwargs':
            {'alpha': -2.0,
             'rollout_goal_fraction': 0.2,
             'future_goal_fraction': 0.3,
             'skewed_goal_fraction': 0.5,
             'prior_goal_fraction': 0.0,
             'n_importance_samples': 10,
             'max_weight_ratio': 100},
        'vec_env_wrapper': [{'sb3_skewfit.vec_env.ExplorationGoalVecEnv': {'source': 'skewed'}}],
        'callback':
            [{'sb3_skewfit.callbacks.VAETrainingCallback': {'schedule': [{'until': 1000,
                                                                          'every': 1000,
                                                                          'batches': 1000,
                                                                          'skew': False},
                                                                         {'until': None,
                                                                          'every': 1000,
                                                                          'batches': 250,
                                                                          'skew': True}],
                                                            'batch_size': 256,
                                                            'model_class': 'mlp',
                                                            'vae_kwargs': {'latent_dim': 8,
                                                                           'hidden_sizes': [400, 300],
                                                                           'decoder_std': 0.1,
                                                                           'beta': 1.0}}}],
    },
}
