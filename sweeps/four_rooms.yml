# Four Rooms RL (the default run's setting, 40K steps), evaluated on goals from the evaluation stream
# (never a training goal): Skew-Fit (the entry, alpha = -2, goals from p_skewed), alpha = -1 (the
# value the entry was chosen against), alpha = 0 (mle) and SAC + HER on the env's own uniform goals.
# Seeds 0-4 are the seeds alpha = -2 and the 250-batch skewed VAE trainings were chosen on; seeds
# 5-9 confirm the choice on seeds it was not made on. Seed-major: a sweep stopped half-way has
# every arm at the same seeds.
#   sb3_skewfit sweep sweeps/four_rooms.yml            # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/four_rooms.yml --report   # table, raw data, curves in logs/sweeps/four_rooms/report
name: four_rooms
algos: [sac]
envs: [SkewFit/FourRooms-v0]
variants: [null, alpha-1, mle, her]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
n_timesteps: 40000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
