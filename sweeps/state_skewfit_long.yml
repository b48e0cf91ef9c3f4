# Skew-Fit on the true state of Pusher and Pickup for 90K steps: the bundled entries unchanged
# (Table 3's alpha = -1, p_skewed truncated at 10x the uniform share), 3 seeds, to find the steps
# they need for the targets (pusher 0.04 m, pickup 0.01 m). At 30K they end at 0.050 m / 0.013 m
# (seed 0). The 2019 code needed ~450K (pusher) and ~240K (pickup) steps from pixels. Same
# evaluation as state_references.yml (50 episodes every 5K steps, 100 at the end). About 35 min
# per run on one core.
#   sb3_skewfit sweep sweeps/state_skewfit_long.yml --jobs 2        # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/state_skewfit_long.yml --report
name: state_skewfit_long
algos: [sac]
envs: [SkewFit/Pusher-v0, SkewFit/Pickup-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 90000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
