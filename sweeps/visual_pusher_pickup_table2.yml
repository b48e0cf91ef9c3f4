# Visual Pusher and Visual Pickup at the paper's settings (Tables 2-3, C.3; C.5 schedule 2), RIG +
# Skew-Fit (the env id entries) and RIG (#rig), 3 seeds, the first 100K env steps of each run. The
# 2019 code's curves: pickup 0.04 -> 0.01 m by ~240K steps, pusher 0.10 -> 0.04 m by ~450K, so 100K
# shows the start of both. Checkpoints every 5K steps; the report reads the evaluations of
# unfinished runs (partial).
# One deviation, for the cost: the refresh estimates log q of M = 10,000 stored frames, drawn half
# uniformly and half by the last refresh's p_skewed (density_candidate_skew=0.5), and gives every
# other frame its nearest candidate's (density_neighbors=1; every frame is still re-encoded, so the
# latent rewards stay exact). What it saves and how far its goals move from the full refresh's:
# docs/measurements.md, "At 100K stored frames", "At a spread p_skewed" and "On trained runs";
# listed on docs/deviations.md.
# A second one, for the cost too: SAC's batch is 256, the documented CPU variant (Table 2: "1024 -
# smaller batch sizes work as well"); on Visual Door 256 matched 1024 over 3 seeds
# (docs/results/visual_door.md, "SAC's batch"), and a 100K-step run fits a session side by side.
#   sb3_skewfit sweep sweeps/visual_pusher_pickup_table2.yml --seeds 0    # resumable; one seed first
# The pusher's fitted-prior arms (App. C.3): sweeps/visual_pusher_prior.yml, into the same --out folder.
#   sb3_skewfit sweep sweeps/visual_pusher_pickup_table2.yml --report
name: visual_pusher_pickup_table2
algos: [sac]
envs: [SkewFit/VisualPickup-v0, SkewFit/VisualPusher-v0]
variants: [null, rig]
seeds: [0, 1, 2]
params: ["replay_buffer_kwargs.density_candidates:10000", "replay_buffer_kwargs.density_neighbors:1", "replay_buffer_kwargs.density_candidate_skew:0.5", "batch_size:256"]  # every run
overrides:
  m10k_b256: []
n_timesteps: 100000
save_freq: 5000
train_args: ["--eval-freq", "10000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
