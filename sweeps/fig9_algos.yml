# Fig. 9 / App. B.1 on Visual Door: RIG + Skew-Fit with TD3 (zoo_configs/td3.yml, every setting of
# the SAC entry but the algorithm's own), 3 seeds, 30K env steps, 50 evaluation episodes every 5K
# and 100 final ones, as the SAC runs of sweeps/visual_door_table2.yml it is compared with (equal
# evaluation sizes). The paper: TD3 close to SAC. Pusher and pickup: sweeps/fig9_algos_pusher_pickup.yml.
#   sb3_skewfit sweep sweeps/fig9_algos.yml --out /work/sweeps/visual_door_table2            # resumable
#   sb3_skewfit sweep sweeps/fig9_algos.yml --out /work/sweeps/visual_door_table2 --report --table results_fig9.md
name: fig9_algos
algos: [sac, td3]
envs: [SkewFit/VisualDoor-v0]
variants: [null]
seeds: [0, 1, 2]
n_timesteps: 30000
save_freq: 5000
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
gpus_per_run: 0
