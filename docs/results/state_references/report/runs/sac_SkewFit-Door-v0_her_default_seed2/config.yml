!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 256
  - - buffer_size
    - 100000
  - - callback
    - null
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
    - dict(info_keywords=('is_success', 'angle_difference'))
  - - n_timesteps
    - 30000
  - - policy
    - MultiInputPolicy
  - - policy_kwargs
    - features_extractor_class: !!python/name:sb3_skewfit.policies.BoundedCombinedExtractor ''
      net_arch:
      - 256
      - 256
      use_sde: false
  - - replay_buffer_class
    - !!python/name:stable_baselines3.her.her_replay_buffer.HerReplayBuffer ''
  - - replay_buffer_kwargs
    - goal_selection_strategy: future
      n_sampled_goal: 4
  - - train_freq
    - 1
  - - vec_env_wrapper
    - null
