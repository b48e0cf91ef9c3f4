# Fig. 10: the skew exponent alpha on Visual Door and Visual Pusher (RIG + Skew-Fit entries of
# zoo_configs/sac.yml; only the buffer's alpha changes), 3 seeds. The paper: every alpha < 0 beats 0.
# At the paper's setting (Table 2: batch 1024, 2 updates per step) one CPU core runs about 4 env
# steps/s, 85 min per 30K steps: the door (solved by 30K, sweeps/visual_door_table2.yml) at
# n_timesteps 30000 is ~21 core-hours for the 15 runs. On a Ray cluster, gpus_per_run: 1 puts each
# run on a GPU.
#   sb3_skewfit sweep sweeps/fig10_alpha.yml [--ray-address auto]
#   sb3_skewfit sweep sweeps/fig10_alpha.yml --envs SkewFit/VisualDoor-v0 --seeds 0 --overrides alpha-1 -n 30000   # one point
name: fig10_alpha
algos: [sac]
envs: [SkewFit/VisualDoor-v0, SkewFit/VisualPusher-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 100000
save_freq: 5000
# Runs go in this order (alpha = 0, the baseline every alpha < 0 must beat, first).
overrides:
  alpha0: ["replay_buffer_kwargs.alpha:0.0"]
  alpha-1: ["replay_buffer_kwargs.alpha:-1.0"]
  alpha-0.75: ["replay_buffer_kwargs.alpha:-0.75"]
  alpha-0.5: ["replay_buffer_kwargs.alpha:-0.5"]
  alpha-0.25: ["replay_buffer_kwargs.alpha:-0.25"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "20", "--final-eval-episodes", "50", "--verbose", "0"]
gpus_per_run: 0
