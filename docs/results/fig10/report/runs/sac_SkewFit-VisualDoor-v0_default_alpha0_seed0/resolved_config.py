"""The 'SkewFit/VisualDoor-v0' entry of /work/main/zoo_configs/sac.yml, resolved into an ordinary rl_zoo3 config.

Plain rl_zoo3 trains it with

    python -m rl_zoo3.train --algo sac --env SkewFit/VisualDoor-v0 --gym-packages sb3_skewfit -conf <this file> --eval-env-kwargs "eval_goals:True" "n_eval_goals:100"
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
    'SkewFit/VisualDoor-v0': {
        'n_timesteps': 100000,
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
        'monitor_kwargs': "dict(info_keywords=('is_success', 'angle_difference'))",
        'replay_buffer_class': LatentSkewFitReplayBuffer,
        'replay_buffer_kwargs':
            {'alpha': 0.0,
             'rollout_goal_fraction': 0.2,
             'future_goal_fraction': 0.3,
             'skewed_goal_fraction': 0.5,
             'prior_goal_fraction': 0.0,
             'log_prob_precision': 'auto',
             'n_importance_samples': 10},
        'vec_env_wrapper': [{'sb3_skewfit.vec_env.LatentGoalVecEnv': {'latent_dim': 16, 'beta': 1.0, 'source': 'skewed'}}],
        'callback':
            [{'sb3_skewfit.callbacks.VAETrainingCallback': {'schedule': 'c5_1',
                                                            'batch_size': 64,
                                                            'start_step': 10000,
                                                            'model_class': 'conv'}}],
    },
}
