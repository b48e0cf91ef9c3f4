# Fig. 10 on Visual Door: the skew exponent alpha (the RIG + Skew-Fit entry of zoo_configs/sac.yml,
# only the buffer's alpha changed), 3 seeds, 30K env steps (the door is solved by then), 50
# evaluation episodes every 5K and 100 final ones on the presampled goal images. The paper: every
# alpha < 0 beats 0. The arm named "default" is the entry (alpha = -1/2): its run ids are the RIG +
# Skew-Fit seeds of sweeps/visual_door_table2.yml (same entry, steps and flags), so in that sweep's
# folder its runs count here. About 85 min per run on one core of the AMD EPYC VM.
# Visual Pusher's Fig. 10: sweeps/fig10_alpha_pusher.yml.
#   sb3_skewfit sweep sweeps/fig10_alpha.yml --out /work/sweeps/visual_door_table2            # resumable
#   sb3_skewfit sweep sweeps/fig10_alpha.yml --out /work/sweeps/visual_door_table2 --report --table results_fig10.md
name: fig10_alpha
algos: [sac]
envs: [SkewFit/VisualDoor-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
# Runs go in this order (alpha = 0, the baseline every alpha < 0 must beat, first).
overrides:
  alpha0: ["replay_buffer_kwargs.alpha:0.0"]
  alpha-1: ["replay_buffer_kwargs.alpha:-1.0"]
  alpha-0.75: ["replay_buffer_kwargs.alpha:-0.75"]
  default: []  # alpha = -1/2, the entry's (Table 3)
  alpha-0.25: ["replay_buffer_kwargs.alpha:-0.25"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
gpus_per_run: 0
