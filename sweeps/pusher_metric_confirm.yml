# SkewFit/Pusher-v0#metric: minus the puck distance as reward (the evaluation metric itself: task knowledge Skew-Fit is meant to do without).
# The setting was chosen on seeds 0-2; seeds 0-4 re-measure it on evaluation goals from the
# independent stream, seeds 5-9 confirm it on seeds it was not chosen on. 60K steps, as chosen.
#   sb3_skewfit sweep sweeps/pusher_metric_confirm.yml --out /work/sweeps/pusher_metric_confirm            # resumable
#   sb3_skewfit sweep sweeps/pusher_metric_confirm.yml --out ... --seeds 5 6 7 8 9 --report --table results_seeds_5-9.md
name: pusher_metric_confirm
algos: [sac]
envs: [SkewFit/Pusher-v0]
variants: [metric]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
n_timesteps: 60000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
