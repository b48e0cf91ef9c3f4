# Skew-Fit on the true state of Pusher and Pickup with p_skewed truncated (max_weight_ratio = 10:
# no stored state gets more than 10x its uniform share, a named deviation; the paper has no clipping),
# 3 seeds, 30K steps, Table 3's alpha = -1. Same evaluation as state_references.yml. The pusher and
# pickup entries of zoo_configs/sac.yml now set this value; the override names it in the run ids. The
# untruncated runs are state_references.yml's (-params replay_buffer_kwargs.max_weight_ratio:None).
#   sb3_skewfit sweep sweeps/state_skewfit_truncation.yml            # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/state_skewfit_truncation.yml --report
name: state_skewfit_truncation
algos: [sac]
envs: [SkewFit/Pusher-v0, SkewFit/Pickup-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
overrides:
  ratio10: ["replay_buffer_kwargs.max_weight_ratio:10"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
