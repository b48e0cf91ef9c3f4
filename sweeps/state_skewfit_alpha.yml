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
  # The pickup's high goals: in its 75K-step buffer (seed 0 of state_skewfit_long.yml) 0.25% of the
  # states hold the cube 6-9 cm up and none higher (the env's goals: 29% above 9 cm); alpha = -1 with
  # the 10x cap gives them 1.1% of p_skewed, alpha = -2 with a 100x cap 3.5% (ESS 0.04).
  #   sb3_skewfit sweep sweeps/state_skewfit_alpha.yml --envs SkewFit/Pickup-v0 --overrides alpha-2-cap100 -n 60000
  alpha-2-cap100: ["replay_buffer_kwargs.alpha:-2.0", "replay_buffer_kwargs.max_weight_ratio:100"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
