# Skew-Fit on the true state of Pusher and Pickup: the relabelling mix. The entries relabel as C.3
# does (20% rollout goals, 30% future, 50% p_skewed); SAC + HER (#her), which meets the targets,
# relabels 20% rollout / 80% future. Here the exploration goals stay p_skewed (truncated at 10x, the
# entries' value) and only the relabelling changes: 80% future (HER's mix) and 50% future / 30%
# p_skewed. 3 seeds, 30K steps, the evaluation of state_references.yml.
#   sb3_skewfit sweep sweeps/state_skewfit_relabel.yml            # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/state_skewfit_relabel.yml --report
name: state_skewfit_relabel
algos: [sac]
envs: [SkewFit/Pusher-v0, SkewFit/Pickup-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
overrides:
  future80: ["replay_buffer_kwargs.future_goal_fraction:0.8", "replay_buffer_kwargs.skewed_goal_fraction:0.0"]
  future50: ["replay_buffer_kwargs.future_goal_fraction:0.5", "replay_buffer_kwargs.skewed_goal_fraction:0.3"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
