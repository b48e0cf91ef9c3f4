!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 512
  - - buffer_size
    - 1000000
  - - callback
    - - sb3_skewfit.callbacks.VAETrainingCallback:
          batch_size: 64
          model_class: mlp
          schedule: c5_3
          start_step: 10000
          vae_kwargs:
            beta: 10.0
            decoder_std: 0.02
            hidden_sizes:
            - 400
            - 300
            input_high:
            - 5.0
            - 5.0
            input_low:
            - -5.0
            - -5.0
            latent_dim: 2
  - - env_kwargs
    - reward_scale: 10.0
  - - gamma
    - 0.9966666666666667
  - - gradient_steps
    - 1
  - - learning_rate
    - 0.001
  - - learning_starts
    - 10000
  - - monitor_kwargs
    - dict(info_keywords=('is_success', 'xy_distance'))
  - - n_timesteps
    - 1000000
  - - policy
    - MultiInputPolicy
  - - policy_kwargs
    - net_arch:
      - 400
      - 300
  - - replay_buffer_class
    - !!python/name:sb3_skewfit.buffers.skewfit_replay_buffer.SkewFitReplayBuffer ''
  - - replay_buffer_kwargs
    - alpha: -2.5
      future_goal_fraction: 0.3
      max_weight_ratio: 10
      n_importance_samples: 10
      prior_goal_fraction: 0.0
      rollout_goal_fraction: 0.2
      skewed_goal_fraction: 0.5
  - - train_freq
    - 4
  - - vec_env_wrapper
    - - sb3_skewfit.vec_env.ExplorationGoalVecEnv:
          source: skewed
