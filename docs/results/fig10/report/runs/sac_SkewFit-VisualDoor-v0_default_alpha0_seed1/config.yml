!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 1024
  - - buffer_size
    - 100000
  - - callback
    - - sb3_skewfit.callbacks.VAETrainingCallback:
          batch_size: 64
          model_class: conv
          schedule: c5_1
          start_step: 10000
  - - gamma
    - 0.99
  - - gradient_steps
    - 2
  - - learning_rate
    - 0.001
  - - learning_starts
    - 10000
  - - monitor_kwargs
    - dict(info_keywords=('is_success', 'angle_difference'))
  - - n_timesteps
    - 100000
  - - policy
    - MultiInputPolicy
  - - policy_kwargs
    - net_arch:
      - 400
      - 300
      optimizer_kwargs:
        fused: true
      use_sde: false
  - - replay_buffer_class
    - !!python/name:sb3_skewfit.buffers.latent_replay_buffer.LatentSkewFitReplayBuffer ''
  - - replay_buffer_kwargs
    - alpha: 0.0
      future_goal_fraction: 0.3
      log_prob_precision: auto
      n_importance_samples: 10
      prior_goal_fraction: 0.0
      rollout_goal_fraction: 0.2
      skewed_goal_fraction: 0.5
  - - tau
    - 0.001
  - - train_freq
    - 1
  - - vec_env_wrapper
    - - sb3_skewfit.vec_env.LatentGoalVecEnv:
          beta: 1.0
          latent_dim: 16
          source: skewed
