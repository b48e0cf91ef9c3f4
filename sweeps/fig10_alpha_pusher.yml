# Fig. 10 on Visual Pusher: alpha in {-1, -0.75, -0.5, -0.25, 0}, 2 seeds, the first 100K env steps
# (the budget of the pusher's Table 2 runs), 50 evaluation episodes every 10K and 100 final ones on
# the presampled goal images. The RIG + Skew-Fit entry of zoo_configs/sac.yml with only the buffer's
# alpha changed, and the two deviations of sweeps/visual_pusher_pickup_table2.yml (M = 10,000
# candidates, half by the last p_skewed, nearest-candidate imputation; SAC's batch 256;
# docs/deviations.md), set once in params. The arm named "m10k_b256"
# is the entry's alpha = -1 (Table 3): its run ids are the RIG + Skew-Fit pusher seeds 0-1 of
# sweeps/visual_pusher_pickup_table2.yml, so in that sweep's folder they count here.
#   sb3_skewfit sweep sweeps/fig10_alpha_pusher.yml --out /work/sweeps/visual_pusher_pickup       # resumable
#   sb3_skewfit sweep sweeps/fig10_alpha_pusher.yml --out /work/sweeps/visual_pusher_pickup --report --table results_fig10.md
name: fig10_alpha_pusher
algos: [sac]
envs: [SkewFit/VisualPusher-v0]
variants: [null]
seeds: [0, 1]
n_timesteps: 100000
save_freq: 5000
params: ["replay_buffer_kwargs.density_candidates:10000", "replay_buffer_kwargs.density_neighbors:1", "replay_buffer_kwargs.density_candidate_skew:0.5", "batch_size:256"]
overrides:
  alpha0: ["replay_buffer_kwargs.alpha:0.0"]
  m10k_b256: []  # alpha = -1, the entry's
  alpha-0.75: ["replay_buffer_kwargs.alpha:-0.75"]
  alpha-0.5: ["replay_buffer_kwargs.alpha:-0.5"]
  alpha-0.25: ["replay_buffer_kwargs.alpha:-0.25"]
train_args: ["--eval-freq", "10000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
gpus_per_run: 0
