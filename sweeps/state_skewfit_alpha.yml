# Skew-Fit on the true state of Pusher and Pickup with a stronger skew (alpha = -2, as the Four
# Rooms entry) against Table 3's alpha = -1 (the env id entries, run by state_references.yml), 3 seeds,
# 30K steps. Same evaluation as state_references.yml. Seed 0 was run (benchmarks/RESULTS.md, "p_skewed
# on the state tasks"): alpha = -2 sharpened the collapse of p_skewed onto one state; the entries
# truncate it instead (state_skewfit_truncation.yml); this sweep pins the untruncated p_skewed it measured.
#   sb3_skewfit sweep sweeps/state_skewfit_alpha.yml            # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/state_skewfit_alpha.yml --report
name: state_skewfit_alpha
algos: [sac]
envs: [SkewFit/Pusher-v0, SkewFit/Pickup-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
overrides:
  alpha-2: ["replay_buffer_kwargs.alpha:-2.0", "replay_buffer_kwargs.max_weight_ratio:None"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
