"""The 'SkewFit/VisualPickup-v0' entry of /work/main/zoo_configs/td3.yml, resolved into an ordinary rl_zoo3 config.

Plain rl_zoo3 trains it with

    python -m rl_zoo3.train --algo td3 --env SkewFit/VisualPickup-v0 --gym-packages sb3_skewfit -conf <this file> --eval-env-kwargs "eval_goals:True" "n_eval_goals:100"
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
    'SkewFit/VisualPickup-v0': {
        'n_timesteps': 400000,
        'policy': 'MultiInputPolicy',
        'policy_kwargs': dict(net_arch=[400, 300], optimizer_kwargs=dict(fused=True)),
        'learning_rate': 0.001,
        'tau': 0.001,
        'gamma': 0.99,
        'batch_size': 1024,
        'buffer_size': 100000,
        'learning_starts': 10000,
        'train_freq': 1,
        'gradient_steps': 2,
        'monitor_kwargs': "dict(info_keywords=('is_success', 'object_distance'))",
        'replay_buffer_class': LatentSkewFitReplayBuffer,
        'replay_buffer_kwargs':
            {'alpha': -1.0,
             'rollout_goal_fraction': 0.2,
             'future_goal_fraction': 0.3,
             'skewed_goal_fraction': 0.5,
             'prior_goal_fraction': 0.0,
             'log_prob_precision': 'auto',
             'n_importance_samples': 10,
             'density_candidates': 10000,
             'density_neighbors': 1,
             'density_candidate_skew': 0.5},
        'vec_env_wrapper': [{'sb3_skewfit.vec_env.LatentGoalVecEnv': {'latent_dim': 16, 'beta': 1.5, 'source': 'skewed'}}],
        'callback':
            [{'sb3_skewfit.callbacks.VAETrainingCallback': {'schedule': 'c5_2',
                                                            'batch_size': 64,
                                                            'start_step': 10000,
                                                            'model_class': 'conv'}}],
        'noise_type': 'normal',
        'noise_std': 0.1,
    },
}
