# Four Rooms RL (the main job's setting, 40K steps): Skew-Fit (alpha = -2, goals from p_skewed),
# alpha = 0 (mle) and SAC + HER on the env's own uniform goals, 5 seeds.
#   sb3_skewfit sweep sweeps/four_rooms.yml            # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/four_rooms.yml --report   # table, CSV/JSON, curves in logs/sweeps/four_rooms/report
name: four_rooms
algos: [sac]
envs: [SkewFit/FourRooms-v0]
variants: [null, mle, her]
seeds: [0, 1, 2, 3, 4]
n_timesteps: 40000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
