# State references: the App. D scenes on their true state, SAC + HER (#her) and Skew-Fit on the
# state (the env id entries), 3 seeds, 30K steps.
#   sb3_skewfit sweep sweeps/state_references.yml            # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/state_references.yml --report   # table, CSV/JSON, curves in logs/sweeps/state_references/report
# The reward comparison (minus the task metric alone instead of the whole state distance), seed 0:
#   sb3_skewfit sweep sweeps/state_references.yml --variants her-metric --seeds 0
name: state_references
algos: [sac]
envs: [SkewFit/Door-v0, SkewFit/Pusher-v0, SkewFit/Pickup-v0]
variants: [her, null]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
