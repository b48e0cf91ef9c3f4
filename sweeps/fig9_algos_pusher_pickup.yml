# Fig. 9 / App. B.1 on Visual Pusher and Visual Pickup: RIG + Skew-Fit with TD3 against SAC, 2 seeds,
# the first 100K env steps, 50 evaluation episodes every 10K and 100 final ones, the two deviations of
# sweeps/visual_pusher_pickup_table2.yml (M = 10,000 candidates, batch 256; docs/deviations.md). The SAC runs
# are that sweep's RIG + Skew-Fit seeds 0-1 (same run ids), so in its folder they count here and
# only TD3 is trained.
#   sb3_skewfit sweep sweeps/fig9_algos_pusher_pickup.yml --out /work/sweeps/visual_pusher_pickup       # resumable
#   sb3_skewfit sweep sweeps/fig9_algos_pusher_pickup.yml --out /work/sweeps/visual_pusher_pickup --report --table results_fig9.md
name: fig9_algos_pusher_pickup
algos: [sac, td3]
envs: [SkewFit/VisualPickup-v0, SkewFit/VisualPusher-v0]
variants: [null]
seeds: [0, 1]
params: ["replay_buffer_kwargs.density_candidates:10000", "replay_buffer_kwargs.density_neighbors:1", "replay_buffer_kwargs.density_candidate_skew:0.5", "batch_size:256"]
overrides:
  m10k_b256: []
n_timesteps: 100000
save_freq: 5000
train_args: ["--eval-freq", "10000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
gpus_per_run: 0
