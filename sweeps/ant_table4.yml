# Ant (App. D, Table 4): Skew-Fit (the env id entry, alpha = -2.5) against alpha = 0 (#mle), with
# SAC + HER on the env's own goals (#her) as the reference, 2 seeds, the first 500K of the entries'
# 1M steps. Final torso distance and success on 100 goals uniform over the +-3 m goal box, drawn
# from the evaluation stream (never training goals). About 50 env steps/s per core once SAC
# trains (docs/results/ant.md), so a run is about 3 h of one core and spans sessions: checkpoints
# (buffer included) every 10K steps, the same command resumes.
#   sb3_skewfit sweep sweeps/ant_table4.yml --out /work/sweeps/ant_table4 --jobs 2    # resumable
#   sb3_skewfit sweep sweeps/ant_table4.yml --out /work/sweeps/ant_table4 --report
name: ant_table4
algos: [sac]
envs: [SkewFit/AntGoal-v0]
variants: [null, mle, her]
seeds: [0, 1]
n_timesteps: 500000
save_freq: 10000
train_args: ["--eval-freq", "25000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
