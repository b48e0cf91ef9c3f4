# sb3_skewfit hyperparameters for SAC (rl_zoo3 format).
#
# One entry per env id is the Skew-Fit configuration (`sb3_skewfit train --env ID`); variants are
# keyed "ID#variant" (`--variant NAME`). Values cite the appendix (../shared paper: "App.", "Table");
# values the paper does not give are marked "not in the paper" with the reason for the choice.
#
# Four Rooms (App. D): the paper's RL results are for the visual tasks; for Four Rooms it reports the
# oracle experiment (App. C.2, `sb3_skewfit oracle`). This RL setting applies the visual tasks'
# shared choices (C.3, Table 2) where they carry over.
#
# Visual tasks: log_prob_precision='auto' runs the decoder pass of the log q estimate (App. C.1) in
# bfloat16 where the device does so natively (CUDA, CPUs with AMX), float32 elsewhere.
# Not in the paper (a numerical choice): faster refreshes, with a per-state error far below the
# Monte-Carlo noise of the N = 10 estimate (measured: docs/measurements.md).
#
# Visual tasks, VAE: the ConvVAE trains on the identity-variance Gaussian NLL of App. C.5 (0.5 x the
# squared error summed over pixels) with beta = 1 (1.5 for pickup) instead of Table 3's 20 (30). Table 3's
# betas go with the 2019 code's per-pixel MEAN squared error; with either loss, beta 20 collapsed the
# posterior on these scenes (no latent used), and a policy on collapsed latents cannot learn
# (measured: docs/deviations.md).

SkewFit/FourRooms-v0: &four_rooms
  n_timesteps: 40000               # not in the paper: about a quarter of an hour on two CPU cores (docs/measurements.md)
  env_kwargs:
    # Not in the paper (it gives no Four Rooms RL reward): -1 until within the 0.5 success radius.
    # With the env's dense -distance the policy settled at the wall nearest a goal in the far room
    # (docs/deviations.md).
    reward_type: sparse
  policy: MultiInputPolicy
  # Deviation: [256, 256] instead of Table 2's [400, 300] (faster steps); inputs mapped from
  # the [-10, 10]^2 bounds onto [-1, 1] (fixed, not a running normaliser; not in the paper).
  policy_kwargs: "dict(net_arch=[256, 256], features_extractor_class=sb3_skewfit.policies.BoundedCombinedExtractor)"
  learning_rate: !!float 1e-3      # the 2019 code's SAC learning rate
  gamma: 0.95                      # deviation from Table 2's 0.99: a 20-step episode solved in 1-3 steps
  # Not in the paper: SAC's default target entropy -dim(A) = -2 kept the policy too noisy for the
  # 0.5 success radius (docs/deviations.md).
  target_entropy: -6.0
  batch_size: 256                  # deviation: Table 2's 1024 is for the visual tasks; 256 keeps CPU runs short
  buffer_size: 100000              # Table 2
  learning_starts: 1000            # deviation: C.3 delays 10K steps for the visual tasks; Four Rooms needs less
  train_freq: 1
  gradient_steps: 1                # deviation: Table 2 uses 2 per env step
  replay_buffer_class: SkewFitReplayBuffer
  # C.3 / Alg. 2: 20% rollout goals, 30% future, 50% from the exploration goal distribution
  # (p_skewed over the buffer); N = 10 latents for log q (C.1). Deviation: alpha = -2 instead of
  # the -1 of the App. C.2 oracle (Table 3: -1 / -0.5 for the visual tasks). With -1 the far room,
  # two doorways from the start, was reached late (docs/deviations.md; both side by side:
  # docs/results/four_rooms_rl.md).
  replay_buffer_kwargs: &four_rooms_buffer {alpha: -2.0, rollout_goal_fraction: 0.2, future_goal_fraction: 0.3, skewed_goal_fraction: 0.5, prior_goal_fraction: 0.0, n_importance_samples: 10}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.ExplorationGoalVecEnv:
        source: skewed             # Alg. 2 l. 6: exploration goals s_g ~ p_skewed
  callback:
    - sb3_skewfit.callbacks.VAETrainingCallback:
        # C.2: batches of 256, every 1000 steps, the first (MLE) training 1000 batches; after it each
        # batch is half uniform, half p_skewed (Alg. 2 l. 29-30). Deviation: the skewed trainings are
        # 250 batches instead of C.2's 1000 (the VAE is warm-started; the time saved pays for 40K
        # instead of 30K RL steps; docs/deviations.md).
        schedule:
          - {until: 1000, every: 1000, batches: 1000, skew: false}
          - {until: null, every: 1000, batches: 250, skew: true}
        batch_size: 256
        model_class: mlp
        vae_kwargs:                # C.2: [400, 300] ReLU encoder/decoder, latent 8, fixed-variance Gaussian decoder
          latent_dim: 8
          hidden_sizes: [400, 300]
          decoder_std: 0.1         # not in the paper: std in coordinates scaled to [-1, 1] (0.1 = 1 unit of 20)
          beta: 1.0                # not in the paper for Four Rooms: a plain VAE

# alpha = 0: the same system without skew (MLE density model, uniform buffer goals).
SkewFit/FourRooms-v0#mle:
  <<: *four_rooms
  replay_buffer_kwargs: {<<: *four_rooms_buffer, alpha: 0.0}

# alpha = -1, the App. C.2 oracle's value: the alternative the entry's alpha = -2 was chosen against.
SkewFit/FourRooms-v0#alpha-1:
  <<: *four_rooms
  replay_buffer_kwargs: {<<: *four_rooms_buffer, alpha: -1.0}

# Plain SAC + HER on the env's own goals (uniform over the free space): no exploration goals, no VAE.
SkewFit/FourRooms-v0#her:
  <<: *four_rooms
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: 'future'}
  vec_env_wrapper: null
  callback: null

# ---------------------------------------------------------------------------------------------
# Visual tasks from 48x48 pixels (App. C.4 Alg. 2, C.5, D): RIG + Skew-Fit (the env id entries),
# RIG (#rig) and RIG + Hazan et al. (#hazan, C.3).
# No smaller CPU profile: smaller batches with a short VAE schedule did not learn the door, these
# Table 2 settings do (docs/results/visual_door.md, docs/archive.md). Tests shrink them with -params.
# The policy sees VAE latents (LatentGoalVecEnv); the buffer stores the frames once and rewards are
# -||z' - z_g|| recomputed from the current latents (Alg. 2 l. 16). Relabelling (C.3, Alg. 2 l. 14-15):
# 20% rollout goals, 30% future, 50% from the task's exploration goal distribution (Table 3 "Sample
# Goals From": p_skewed buffer states, or q_phi^G = the VAE prior N(0, I)).
# Evaluation (--eval-freq N --eval-episodes K) runs on the env's presampled goal images
# (eval_env_kwargs) and logs eval/final_<metric> and eval/success_rate.

SkewFit/VisualDoor-v0: &visual_door
  n_timesteps: 100000              # not in the paper: about the 2019 code's door run (~95K steps)
  policy: MultiInputPolicy
  # Table 2: [400, 300] ReLU policy and Q-function. Adam with its fused kernel (the same update, one
  # kernel for all parameters): faster per SAC update (docs/measurements.md).
  policy_kwargs: "dict(net_arch=[400, 300], optimizer_kwargs=dict(fused=True))"
  learning_rate: !!float 1e-3      # not in the paper: the 2019 code's SAC learning rate
  tau: 0.001                       # not in the paper: the 2019 code's target smoothing
  gamma: 0.99                      # Table 2
  batch_size: 1024                 # Table 2
  buffer_size: 100000              # Table 2
  learning_starts: 10000           # C.3: no network is trained for the first 10K steps
  train_freq: 1
  gradient_steps: 2                # Table 2: 2 training batches per time step
  monitor_kwargs: "dict(info_keywords=('is_success', 'angle_difference'))"   # App. D metric in monitor.csv
  replay_buffer_class: LatentSkewFitReplayBuffer
  # Table 3: alpha = -1/2, goals from p_skewed; C.3: 20/30/50 relabelling; Table 2: N = 10 latents for log q.
  replay_buffer_kwargs: &visual_door_buffer {alpha: -0.5, rollout_goal_fraction: 0.2, future_goal_fraction: 0.3, skewed_goal_fraction: 0.5, prior_goal_fraction: 0.0, log_prob_precision: 'auto', n_importance_samples: 10}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.LatentGoalVecEnv: &door_wrapper
        latent_dim: 16             # Table 3
        beta: 1.0                  # deviation: Table 3's 20 collapses the VAE here (see the note at the top)
        source: skewed             # Table 3 "Sample Goals From p_skewed" (Alg. 2 l. 6)
  callback:
    - sb3_skewfit.callbacks.VAETrainingCallback: &door_vae
        schedule: c5_1             # Table 3: VAE training schedule 1 (App. C.5)
        batch_size: 64             # Table 2
        start_step: 10000          # C.3: delayed with the RL networks; schedule steps count from here
        model_class: conv          # C.5: the conv beta-VAE of the LatentGoalVecEnv
  eval_env_kwargs:
    eval_goals: true               # App. D: final angle difference on presampled goal images
    n_eval_goals: 100              # not in the paper: size of the presampled goal set

# RIG (Nair et al. 2018, as run in the paper: VAE trained alongside RL, C.3): alpha = 0 (the VAE is
# trained on uniform buffer samples), exploration and relabelling goals from the prior (Alg. 2 l. 5, 14).
SkewFit/VisualDoor-v0#rig: &visual_door_rig
  <<: *visual_door
  replay_buffer_kwargs: &visual_door_rig_buffer {<<: *visual_door_buffer, alpha: 0.0, skewed_goal_fraction: 0.0, prior_goal_fraction: 0.5}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.LatentGoalVecEnv:
        <<: *door_wrapper
        source: prior              # Alg. 2 l. 5: z_g ~ p(z)

# RIG with Alg. 2 l. 3's prior: a Gaussian fitted to the stored states' encodings (refreshed with
# the VAE) instead of N(0, I), for the exploration goals (l. 5) and the relabelling goals (l. 14).
SkewFit/VisualDoor-v0#rig-fitted:
  <<: *visual_door_rig
  replay_buffer_kwargs: {<<: *visual_door_rig_buffer, prior_goal_distribution: fitted}

# RIG + Hazan et al. (C.3): r = r_Skew-Fit + lambda * (-log q(s')). C.3: on the door every lambda in
# [100, 10, 1, 0.1, 0.01, 0.001] performed poorly; not in the paper: 0.1 taken (the pusher's best).
SkewFit/VisualDoor-v0#hazan:
  <<: *visual_door_rig
  replay_buffer_kwargs: {<<: *visual_door_rig_buffer, hazan_lambda: 0.1}

SkewFit/VisualPusher-v0: &visual_pusher
  <<: *visual_door
  n_timesteps: 500000              # not in the paper: about the 2019 code's pusher run (~510K steps)
  monitor_kwargs: "dict(info_keywords=('is_success', 'puck_distance'))"   # App. D metric in monitor.csv
  # Table 3: alpha = -1, goals from q_phi^G (the VAE prior; the VAE itself is trained on p_skewed).
  replay_buffer_kwargs: &visual_pusher_buffer {<<: *visual_door_buffer, alpha: -1.0, skewed_goal_fraction: 0.0, prior_goal_fraction: 0.5}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.LatentGoalVecEnv: &pusher_wrapper
        latent_dim: 4              # Table 3
        beta: 1.0                  # deviation: Table 3's 20 collapses the VAE here (see the note at the top)
        source: prior              # Table 3 "Sample Goals From q_phi^G"
  callback:
    - sb3_skewfit.callbacks.VAETrainingCallback:
        <<: *door_vae
        schedule: c5_2             # Table 3: VAE training schedule 2 (App. C.5)

SkewFit/VisualPusher-v0#rig: &visual_pusher_rig
  <<: *visual_pusher
  replay_buffer_kwargs: &visual_pusher_rig_buffer {<<: *visual_pusher_buffer, alpha: 0.0}

# The pusher's Skew-Fit and RIG entries draw goals from q_phi^G: here with Alg. 2 l. 3's fitted prior.
SkewFit/VisualPusher-v0#fitted:
  <<: *visual_pusher
  replay_buffer_kwargs: {<<: *visual_pusher_buffer, prior_goal_distribution: fitted}

SkewFit/VisualPusher-v0#rig-fitted:
  <<: *visual_pusher_rig
  replay_buffer_kwargs: {<<: *visual_pusher_rig_buffer, prior_goal_distribution: fitted}

# RIG + Hazan et al. (C.3): lambda = 0.1, the best of [1, 0.1, 0.01, 0.001, 0.0001] on pushing.
SkewFit/VisualPusher-v0#hazan:
  <<: *visual_pusher_rig
  replay_buffer_kwargs: {<<: *visual_pusher_rig_buffer, hazan_lambda: 0.1}

SkewFit/VisualPickup-v0: &visual_pickup
  <<: *visual_door
  n_timesteps: 400000              # not in the paper: about the 2019 code's pickup run (~385K steps)
  monitor_kwargs: "dict(info_keywords=('is_success', 'object_distance'))"   # App. D metric in monitor.csv
  # Table 3: alpha = -1, goals from p_skewed.
  replay_buffer_kwargs: &visual_pickup_buffer {<<: *visual_door_buffer, alpha: -1.0}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.LatentGoalVecEnv: &pickup_wrapper
        latent_dim: 16             # Table 3
        beta: 1.5                  # deviation: Table 3's 30, scaled as the door's and pusher's 20 -> 1
        source: skewed             # Table 3 "Sample Goals From p_skewed"
  callback:
    - sb3_skewfit.callbacks.VAETrainingCallback:
        <<: *door_vae
        schedule: c5_2             # Table 3: VAE training schedule 2 (App. C.5)

SkewFit/VisualPickup-v0#rig: &visual_pickup_rig
  <<: *visual_pickup
  replay_buffer_kwargs: &visual_pickup_rig_buffer {<<: *visual_pickup_buffer, alpha: 0.0, skewed_goal_fraction: 0.0, prior_goal_fraction: 0.5}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.LatentGoalVecEnv:
        <<: *pickup_wrapper
        source: prior              # Alg. 2 l. 5

# RIG + Hazan et al. (C.3): lambda = 0.01, the best of [1, 0.1, 0.01, 0.001, 0.0001] on picking.
SkewFit/VisualPickup-v0#hazan:
  <<: *visual_pickup_rig
  replay_buffer_kwargs: {<<: *visual_pickup_rig_buffer, hazan_lambda: 0.01}

# ---------------------------------------------------------------------------------------------
# State tasks: the App. D scenes on their true state vectors (hand and object coordinates), as
# references for the visual tasks. The paper reports these tasks from pixels only; the 2019 code
# also ran its door from the state ("door-env-from-state" sweeps). The env id entries are Skew-Fit
# on the state (MlpVAE over the achieved goals, exploration goals from p_skewed, as Four Rooms);
# #her is plain SAC + HER on the env's own goals (App. D goal boxes).
SkewFit/Door-v0: &door_state
  n_timesteps: 30000               # not in the paper: about 10 min on one CPU core
  # Reward: the env's default, minus the distance of the whole state vector (hand and object), the
  # state analogue of RIG's latent distance and of the 2019 door's "angle_diff_and_hand_distance".
  # Minus the task metric alone: #her-metric (docs/results/state_references.md).
  env_kwargs: {reward_type: dense}
  policy: MultiInputPolicy
  # Deviation: [256, 256] instead of Table 2's [400, 300]; inputs mapped from the goal boxes onto
  # [-1, 1] (fixed bounds, not in the paper): the hand box is centimetres wide; with raw coordinates
  # SAC + HER ended further from the goals (docs/deviations.md).
  policy_kwargs: "dict(net_arch=[256, 256], features_extractor_class=sb3_skewfit.policies.BoundedCombinedExtractor)"
  learning_rate: !!float 1e-3      # the 2019 code's SAC learning rate
  gamma: 0.99                      # Table 2
  batch_size: 256                  # deviation: Table 2's 1024 is for the visual tasks; 256 keeps CPU runs short
  buffer_size: 100000              # Table 2
  learning_starts: 1000            # deviation: C.3 delays 10K steps for the visual tasks; a state learner needs less
  train_freq: 1
  gradient_steps: 1                # deviation: Table 2 uses 2 per env step
  monitor_kwargs: "dict(info_keywords=('is_success', 'angle_difference'))"
  replay_buffer_class: SkewFitReplayBuffer
  # Table 3 (door): alpha = -1/2, goals from p_skewed; C.3: 20/30/50 relabelling; N = 10 (C.1).
  replay_buffer_kwargs: &state_buffer {alpha: -0.5, rollout_goal_fraction: 0.2, future_goal_fraction: 0.3, skewed_goal_fraction: 0.5, prior_goal_fraction: 0.0, n_importance_samples: 10}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.ExplorationGoalVecEnv:
        source: skewed             # Alg. 2 l. 6: exploration goals s_g ~ p_skewed
  callback:
    - sb3_skewfit.callbacks.VAETrainingCallback:
        # As Four Rooms (C.2 batches of 256 every 1000 steps; 1000 MLE batches, then 250 skewed,
        # half uniform and half p_skewed).
        schedule:
          - {until: 1000, every: 1000, batches: 1000, skew: false}
          - {until: null, every: 1000, batches: 250, skew: true}
        batch_size: 256
        model_class: mlp
        vae_kwargs:                # C.2: [400, 300] ReLU encoder/decoder, latent 8; inputs scaled from the goal box
          latent_dim: 8
          hidden_sizes: [400, 300]
          decoder_std: 0.1         # not in the paper: std in coordinates scaled to [-1, 1]
          beta: 1.0                # not in the paper for state tasks: a plain VAE

SkewFit/Door-v0#her: &door_state_her
  <<: *door_state
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: &state_her_buffer {n_sampled_goal: 4, goal_selection_strategy: 'future'}
  vec_env_wrapper: null
  callback: null

SkewFit/Door-v0#her-metric:
  <<: *door_state_her
  env_kwargs: {reward_type: metric}   # minus the angle difference only (the 2019 code's "angle_difference")

SkewFit/Pusher-v0: &pusher_state
  <<: *door_state
  monitor_kwargs: "dict(info_keywords=('is_success', 'puck_distance'))"
  # Table 3 (pusher): alpha = -1. Deviation (the paper has no clipping): p_skewed truncated so no
  # state gets more than 10x its uniform share. Untruncated, it sat on one state at the end of
  # training (a log q outlier), so every exploration goal and half of the relabelling were that
  # state (docs/deviations.md).
  replay_buffer_kwargs: {<<: *state_buffer, alpha: -1.0, max_weight_ratio: 10}

SkewFit/Pusher-v0#metric:
  <<: *pusher_state
  # Deviation using task knowledge: the reward is minus the puck distance alone, the evaluation
  # metric itself (the 2019 code's "puck_distance"; the env id entry's is minus the whole state's
  # distance, whose hand term dominates: p_skewed spreads the hand goals wider than the env's).
  # Results: docs/results/state_references.md.
  n_timesteps: 60000
  env_kwargs: {reward_type: metric}

SkewFit/Pusher-v0#prior:
  <<: *pusher_state
  # Table 3 (pusher): exploration goals and half of the relabelling from q_phi^G (samples of the
  # VAE, itself trained on p_skewed), not stored states: the 2019 push config's goal source
  # (results: docs/results/state_references.md).
  replay_buffer_kwargs: {<<: *state_buffer, alpha: -1.0, max_weight_ratio: 10, skewed_goal_fraction: 0.0, prior_goal_fraction: 0.5}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.ExplorationGoalVecEnv:
        source: prior              # Alg. 2 l. 5: goals from the generative model

SkewFit/Pusher-v0#her: &pusher_state_her
  <<: *pusher_state
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: *state_her_buffer
  vec_env_wrapper: null
  callback: null

SkewFit/Pusher-v0#her-metric:
  <<: *pusher_state_her
  env_kwargs: {reward_type: metric}   # minus the puck distance only (the 2019 code's "puck_distance")

SkewFit/Pickup-v0: &pickup_state
  <<: *door_state
  monitor_kwargs: "dict(info_keywords=('is_success', 'object_distance'))"
  # Table 3 (pickup): alpha = -1; truncated as the pusher's, for the same reason (docs/deviations.md).
  replay_buffer_kwargs: {<<: *state_buffer, alpha: -1.0, max_weight_ratio: 10}

SkewFit/Pickup-v0#alpha-2:
  <<: *pickup_state
  # Deviation designed from the heights of the missed evaluation goals (task knowledge): alpha = -2
  # (Table 3: -1) and p_skewed capped at 100x the uniform share (the env id entry: 10x). With the
  # entry's skew the buffer never held the cube as high as the highest evaluation goals, where all
  # its misses were (docs/results/state_references.md).
  n_timesteps: 60000
  replay_buffer_kwargs: {<<: *state_buffer, alpha: -2.0, max_weight_ratio: 100}

SkewFit/Pickup-v0#her: &pickup_state_her
  <<: *pickup_state
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: *state_her_buffer
  vec_env_wrapper: null
  callback: null

SkewFit/Pickup-v0#her-metric:
  <<: *pickup_state_her
  env_kwargs: {reward_type: metric}   # minus the object distance only

# ---------------------------------------------------------------------------------------------
# Ant (App. D, Table 4): state-based, goals are torso (x, y) positions; the VAE models the 2D
# achieved goals (MlpVAE) and exploration goals come from p_skewed over the buffer.
SkewFit/AntGoal-v0: &ant
  n_timesteps: 1000000             # not in the paper (its Ant budget is not stated)
  policy: MultiInputPolicy
  policy_kwargs: "dict(net_arch=[400, 300])"   # Table 4: [400, 300] ReLU policy and Q-function
  learning_rate: !!float 1e-3      # not in the paper: the 2019 code's SAC learning rate
  gamma: 0.9966666666666667        # Table 4: 299/300
  batch_size: 512                  # Table 4
  buffer_size: 1000000             # Table 4
  learning_starts: 10000           # C.3: training delayed for the first 10K steps
  train_freq: 4                    # Table 4: 0.25 training batches per time step ...
  gradient_steps: 1                # ... = 1 batch every 4 steps
  env_kwargs:
    reward_scale: 10.0             # Table 4: reward scaling 10 (inside compute_reward, so relabelled rewards too)
  monitor_kwargs: "dict(info_keywords=('is_success', 'xy_distance'))"
  replay_buffer_class: SkewFitReplayBuffer
  # Table 4: alpha = -2.5, N = 10; C.3: 20/30/50 relabelling with p_skewed goals.
  # max_weight_ratio: 10 is not in the paper (as the state Pusher's and Pickup's): over the buffer of a
  # 22K-step run, untruncated p_skewed holds 100% of its mass on one state, truncated at 10 its ESS is
  # 11% of the buffer (docs/results/ant.md, docs/deviations.md).
  replay_buffer_kwargs: &ant_buffer {alpha: -2.5, max_weight_ratio: 10, rollout_goal_fraction: 0.2, future_goal_fraction: 0.3, skewed_goal_fraction: 0.5, prior_goal_fraction: 0.0, n_importance_samples: 10}
  vec_env_wrapper:
    - sb3_skewfit.vec_env.ExplorationGoalVecEnv:
        source: skewed             # Table 4 "Sample Goals From p_skewed"
  callback:
    - sb3_skewfit.callbacks.VAETrainingCallback:
        schedule: c5_3             # Table 4: VAE training schedule 3 (App. C.5)
        batch_size: 64             # Table 4
        start_step: 10000          # C.3
        model_class: mlp
        vae_kwargs:
          latent_dim: 2            # Table 4
          beta: 10.0               # Table 4
          hidden_sizes: [400, 300] # not in Table 4: C.2's MLP VAE
          input_low: [-5.0, -5.0]  # not in the paper: affine scaling of torso positions to [-1, 1]
          input_high: [5.0, 5.0]
          decoder_std: 0.02        # not in the paper: 0.1 m in world units (docs/deviations.md)

# alpha = 0: the same system without skew (MLE density model, uniform buffer goals).
SkewFit/AntGoal-v0#mle:
  <<: *ant
  replay_buffer_kwargs: {<<: *ant_buffer, alpha: 0.0}

# Table 4's reference: plain SAC + HER on the env's own goals (uniform over the +-3 m goal box),
# no density model.
SkewFit/AntGoal-v0#her:
  <<: *ant
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: 'future'}
  vec_env_wrapper: null
  callback: null
