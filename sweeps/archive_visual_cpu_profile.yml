# Superseded setting (docs/archive.md, "Learning from pixels with the CPU profiles"): the removed
# two-core CPU profiles of the visual entries (#cpu, #rig-cpu) as -params over today's RIG + Skew-Fit
# and #rig entries: batch 128, 1 gradient step per env step, 1K steps before training, a 20K buffer,
# N = 4 latents for log q, a VAE batch of 32 trained 200 batches every 500 steps (MLE) for 2K steps,
# then 100 skewed batches every 500; 20 presampled evaluation goal images, 10 episodes every 2,500
# steps. They did not learn the door in 20K-50K steps; the paper's settings do (visual_door_table2.yml).
#   sb3_skewfit sweep sweeps/archive_visual_cpu_profile.yml --envs SkewFit/VisualDoor-v0             # 20K steps, seeds 0-2
#   sb3_skewfit sweep sweeps/archive_visual_cpu_profile.yml --envs SkewFit/VisualPusher-v0 -n 10000  # 10K steps, seeds 0-2
#   sb3_skewfit sweep sweeps/archive_visual_cpu_profile.yml --report
# The package has changed since (evaluation goals independent of training, fused Adam): a rerun
# re-measures the setting, not the archived numbers.
name: archive_visual_cpu_profile
algos: [sac]
envs: [SkewFit/VisualDoor-v0, SkewFit/VisualPusher-v0]
variants: [rig, null]
seeds: [0, 1, 2]
n_timesteps: 20000
save_freq: 5000
overrides:
  cpu:
    - "batch_size:128"
    - "gradient_steps:1"
    - "buffer_size:20000"
    - "learning_starts:1000"
    - "replay_buffer_kwargs.n_importance_samples:4"
    - "eval_env_kwargs.n_eval_goals:20"
    - "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=2000, every=500, batches=200, skew=False), dict(until=None, every=500, batches=100, skew=True)], batch_size=32, start_step=1000, model_class='conv')}]"
train_args: ["--eval-freq", "2500", "--eval-episodes", "10", "--verbose", "0"]
