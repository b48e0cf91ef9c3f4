# State Skew-Fit on Pusher and Pickup with the reward of #her-metric: minus the task metric (puck or
# object distance) alone instead of the whole state's distance. p_skewed goals spread the hand over
# its whole box (pusher: hand std 0.10 m against 0.03 m in the env's goals), so the hand term
# dominates the whole-state reward.
# 30K steps (-n 60000 extends them), the evaluation of state_references.yml.
#   sb3_skewfit sweep sweeps/state_skewfit_metric_reward.yml     # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/state_skewfit_metric_reward.yml --report
name: state_skewfit_metric_reward
algos: [sac]
envs: [SkewFit/Pusher-v0, SkewFit/Pickup-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
overrides:
  metric: ["env_kwargs.reward_type:'metric'"]   # what SkewFit/Pusher-v0#metric sets
  # The same with the stronger skew that covered the pickup's heights (state_skewfit_alpha.yml,
  # alpha-2-cap100): alpha = -2, p_skewed capped at 100x the uniform share.
  #   sb3_skewfit sweep sweeps/state_skewfit_metric_reward.yml --envs SkewFit/Pusher-v0 --overrides metric-alpha-2-cap100 -n 60000
  metric-alpha-2-cap100: ["env_kwargs.reward_type:'metric'", "replay_buffer_kwargs.alpha:-2.0", "replay_buffer_kwargs.max_weight_ratio:100"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
