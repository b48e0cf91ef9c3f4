!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 256
  - - buffer_size
    - 100000
  - - callback
    - - sb3_skewfit.callbacks.VAETrainingCallback:
          batch_size: 256
          model_class: mlp
          schedule:
          - batches: 1000
            every: 1000
            skew: false
            until: 1000
          - batches: 250
            every: 1000
            skew: true
            until: null
          vae_kwargs:
            beta: 1.0
            decoder_std: 0.1
            hidden_sizes:
            - 400
            - 300
            latent_dim: 8
  - - env_kwargs
    - reward_type: dense
  - - gamma
    - 0.99
  - - gradient_steps
    - 1
  - - learning_rate
    - 0.001
  - - learning_starts
    - 1000
  - - monitor_kwargs
    - dict(info_keywords=('is_success', 'object_distance'))
  - - n_timesteps
    - 60000
  - - policy
    - MultiInputPolicy
  - - policy_kwargs
    - features_extractor_class: !!python/name:sb3_skewfit.policies.BoundedCombinedExtractor ''
      net_arch:
      - 256
      - 256
      use_sde: false
  - - replay_buffer_class
    - !!python/name:sb3_skewfit.buffers.skewfit_replay_buffer.SkewFitReplayBuffer ''
  - - replay_buffer_kwargs
    - alpha: -2.0
      future_goal_fraction: 0.3
      max_weight_ratio: 100
      n_importance_samples: 10
      prior_goal_fraction: 0.0
      rollout_goal_fraction: 0.2
      skewed_goal_fraction: 0.5
  - - train_freq
    - 1
  - - vec_env_wrapper
    - - sb3_skewfit.vec_env.ExplorationGoalVecEnv:
          source: skewed
