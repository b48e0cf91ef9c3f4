# Where state Skew-Fit's pusher takes its goals from: Table 3's q_phi^G (VAE samples, the
# #prior entry) against stored states from p_skewed (the env id entry, as the door and pickup).
# 30K steps, the evaluation of state_references.yml. The env id entry's 3 seeds at 30K are in
# state_skewfit_truncation.yml / state_skewfit_long.yml.
#   sb3_skewfit sweep sweeps/state_skewfit_goal_source.yml     # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/state_skewfit_goal_source.yml --report
name: state_skewfit_goal_source
algos: [sac]
envs: [SkewFit/Pusher-v0]
variants: [prior]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
