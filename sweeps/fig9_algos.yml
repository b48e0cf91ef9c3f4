# Fig. 9 / App. B.1: RIG + Skew-Fit with SAC and with TD3 on the three visual tasks, 3 seeds.
# The paper: TD3 close to SAC. At the paper's setting one CPU core runs about 4 env steps/s (7 h
# per 100K-step run); on a Ray cluster, gpus_per_run: 1 puts each run on a GPU.
#   sb3_skewfit sweep sweeps/fig9_algos.yml [--ray-address auto]
name: fig9_algos
algos: [sac, td3]
envs: [SkewFit/VisualDoor-v0, SkewFit/VisualPusher-v0, SkewFit/VisualPickup-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 100000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "20", "--final-eval-episodes", "50", "--verbose", "0"]
