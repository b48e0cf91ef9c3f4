# Visual Door at the paper's settings (Tables 2-3, C.3: batch 1024, 2 updates per env step, 10K
# steps before any network is trained, VAE schedule 1 of C.5): RIG + Skew-Fit (the env id entry)
# and RIG (#rig), 3 seeds, 30K env steps (the target: <= 0.1 rad final angle difference by 30K).
# One torch thread per run, two runs at a time on two cores; every run checkpoints every 5K steps.
#   sb3_skewfit sweep sweeps/visual_door_table2.yml            # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/visual_door_table2.yml --report   # table, CSV/JSON, curves
name: visual_door_table2
algos: [sac]
envs: [SkewFit/VisualDoor-v0]
variants: [null, rig]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
