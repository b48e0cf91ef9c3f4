# SkewFit/Pickup-v0#alpha-2: alpha = -2 with p_skewed capped at 100x (designed from the heights of missed evaluation goals).
# The setting was chosen on seeds 0-2; seeds 0-4 re-measure it on evaluation goals from the
# independent stream, seeds 5-9 confirm it on seeds it was not chosen on. 60K steps, as chosen.
#   sb3_skewfit sweep sweeps/pickup_alpha2_confirm.yml --out /work/sweeps/pickup_alpha2_confirm            # resumable
#   sb3_skewfit sweep sweeps/pickup_alpha2_confirm.yml --out ... --seeds 5 6 7 8 9 --report --table results_seeds_5-9.md
name: pickup_alpha2_confirm
algos: [sac]
envs: [SkewFit/Pickup-v0]
variants: [alpha-2]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
n_timesteps: 60000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
