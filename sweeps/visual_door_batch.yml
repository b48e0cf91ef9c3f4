# SAC's batch on Visual Door (Table 2: "1024 - smaller batch sizes work as well"): the RIG +
# Skew-Fit entry at batch 1024 (the paper's) against 512 and 256, everything else the entry's
# (2 updates per env step, [400, 300], the full refresh), 3 seeds, 30K env steps, 100 final
# episodes on the presampled goal images. A smaller batch is offered for CPU runs only if it matches
# 1024 within the seeds' spread. Cost per update at each batch: docs/measurements.md (at 100K
# stored frames).
# The batch-1024 arm is named "default": its run ids are those of the RIG + Skew-Fit seeds 0-2 of
# sweeps/visual_door_table2.yml (same entry, steps and flags), so in that sweep's folder the runs
# it has finished count here and only 512 and 256 are trained.
#   sb3_skewfit sweep sweeps/visual_door_batch.yml --out /work/sweeps/visual_door_table2            # resumable
#   sb3_skewfit sweep sweeps/visual_door_batch.yml --out /work/sweeps/visual_door_table2 --report --table results_batch.md
name: visual_door_batch
algos: [sac]
envs: [SkewFit/VisualDoor-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
overrides:
  default: []  # batch 1024, Table 2's
  batch512: ["batch_size:512"]
  batch256: ["batch_size:256"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
