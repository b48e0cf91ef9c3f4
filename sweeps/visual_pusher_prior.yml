# Visual Pusher, the prior of the goals drawn from q_phi^G (App. C.3; Alg. 2 l. 3 fits it to the
# encodings): RIG + Skew-Fit and RIG, each with N(0, I) (the env id, #rig) and with the fitted prior
# (#fitted, #rig-fitted), 3 seeds, 100K env steps, the settings and the two deviations (the refresh,
# SAC's batch 256) of sweeps/visual_pusher_pickup_table2.yml. Its N(0, I) runs are that sweep's pusher runs (same run
# ids): with the same --out folder each run trains once, and this report holds all four arms.
#   sb3_skewfit sweep sweeps/visual_pusher_prior.yml --out /work/sweeps/visual_pusher_pickup    # resumable
#   sb3_skewfit sweep sweeps/visual_pusher_prior.yml --out /work/sweeps/visual_pusher_pickup --report
name: visual_pusher_prior
algos: [sac]
envs: [SkewFit/VisualPusher-v0]
variants: [null, fitted, rig, rig-fitted]
seeds: [0, 1, 2]
params: ["replay_buffer_kwargs.density_candidates:10000", "replay_buffer_kwargs.density_neighbors:1", "replay_buffer_kwargs.density_candidate_skew:0.5", "batch_size:256"]
overrides:
  m10k_b256: []
n_timesteps: 100000
save_freq: 5000
train_args: ["--eval-freq", "10000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
