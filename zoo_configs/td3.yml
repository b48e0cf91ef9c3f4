# sb3_skewfit hyperparameters for TD3 (rl_zoo3 format). App. B.1: Skew-Fit works with TD3 as with SAC;
# the entries mirror sac.yml, plus TD3's Gaussian exploration noise.
#
# One entry per env id is the Skew-Fit configuration (`sb3_skewfit train --env ID`); variants are
# keyed "ID#variant" (`--variant NAME`). Values cite the appendix (../shared paper: "App.", "Table");
# values the paper does not give are marked "not in the paper" with the reason for the choice.
#
# Four Rooms (App. D): the paper's RL results are for the visual tasks; for Four Rooms it reports the
# oracle experiment (App. C.2, `sb3_skewfit oracle`). This RL setting applies the visual tasks'
# shared choices (C.3, Table 2) where they carry over.

SkewFit/FourRooms-v0: &four_rooms
  n_timesteps: 30000               # not in the paper: enough for coverage to separate on a laptop
  policy: MultiInputPolicy
  policy_kwargs: "dict(net_arch=[400, 300])"   # C.3 / Table 2: [400, 300] ReLU policy and Q
  learning_rate: !!float 1e-3      # the 2019 code's learning rate
  gamma: 0.99                      # Table 2
  batch_size: 256                  # deviation: Table 2's 1024 is for the visual tasks; 256 keeps CPU runs short
  buffer_size: 100000              # Table 2
  learning_starts: 1000            # deviation: C.3 delays 10K steps for the visual tasks; Four Rooms needs less
  noise_type: normal               # not in the paper (its TD3 runs give no noise): SB3 zoo's usual TD3 setting
  noise_std: 0.1
  train_freq: 1
  gradient_steps: 1                # deviation: Table 2 uses 2 per env step
  replay_buffer_class: SkewFitReplayBuffer
  # C.3 / Alg. 2: 20% rollout goals, 30% future, 50% from the exploration goal distribution
  # (p_skewed over the buffer); alpha = -1 (Skew-Fit, Table 3); N = 10 latents for log q (C.1).
  replay_buffer_kwargs: "dict(alpha=-1.0, rollout_goal_fraction=0.2, future_goal_fraction=0.3, skewed_goal_fraction=0.5, prior_goal_fraction=0.0, n_importance_samples=10)"
  vec_env_wrapper:
    - sb3_skewfit.exploration.ExplorationGoalVecEnv:
        source: skewed             # Alg. 2 l. 6: exploration goals s_g ~ p_skewed
  callback:
    - sb3_skewfit.callbacks.VAETrainingCallback:
        schedule: four_rooms       # C.2: batches of 256, 1000 batches per training, every 1000 steps
        model_class: mlp
        vae_kwargs:                # C.2: [400, 300] ReLU encoder/decoder, latent 8, fixed-variance Gaussian decoder
          latent_dim: 8
          hidden_sizes: [400, 300]
          decoder_std: 0.1         # not in the paper: std in coordinates scaled to [-1, 1] (0.1 = 1 unit of 20)
          beta: 1.0                # not in the paper for Four Rooms: a plain VAE

# alpha = 0: the same system without skew (MLE density model, uniform buffer goals).
SkewFit/FourRooms-v0#mle:
  <<: *four_rooms
  replay_buffer_kwargs: "dict(alpha=0.0, rollout_goal_fraction=0.2, future_goal_fraction=0.3, skewed_goal_fraction=0.5, prior_goal_fraction=0.0, n_importance_samples=10)"

# Plain SAC + HER on the env's own goals (uniform over the free space): no exploration goals, no VAE.
SkewFit/FourRooms-v0#her:
  <<: *four_rooms
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(n_sampled_goal=4, goal_selection_strategy='future')"
  vec_env_wrapper: null
  callback: null
