# Visual Door at the paper's settings (Tables 2-3, C.3: batch 1024, 2 updates per env step, 10K
# steps before any network is trained, VAE schedule 1 of C.5): RIG + Skew-Fit (the env id entry),
# RIG with the N(0, I) prior (#rig) and RIG with Alg. 2 l. 3's prior fitted to the encodings
# (#rig-fitted), 5 seeds, 30K env steps, 100 final episodes on the presampled goal images.
# One torch thread per run, two runs at a time on two cores; every run checkpoints every 5K steps.
#   sb3_skewfit sweep sweeps/visual_door_table2.yml --out /work/sweeps/visual_door_table2   # resumable
#   sb3_skewfit sweep sweeps/visual_door_table2.yml --out ... --report                        # table, raw data, curves
name: visual_door_table2
algos: [sac]
envs: [SkewFit/VisualDoor-v0]
variants: [null, rig, rig-fitted]
seeds: [0, 1, 2, 3, 4]
n_timesteps: 30000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
compare: [[sac rig-fitted, sac rig]]   # --report: RIG's two priors against each other
