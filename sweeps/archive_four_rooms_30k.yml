# Superseded setting (docs/archive.md, "Five seeds at the earlier setting"): Four Rooms RL before
# the entry's 40K steps and 250-batch skewed VAE trainings. 30K steps; every VAE training is C.2's
# 1000 batches of 256 (the "four_rooms" schedule); alpha = -1 (the entry's alpha then, #alpha-1)
# and alpha = 0 (#mle). The HER arm trains no VAE: it is four_rooms.yml's, run for 30K steps into
# the same folder:
#   sb3_skewfit sweep sweeps/archive_four_rooms_30k.yml            # resumable: the same command finishes it
#   sb3_skewfit sweep sweeps/four_rooms.yml --variants her -n 30000 --out logs/sweeps/archive_four_rooms_30k
#   sb3_skewfit sweep sweeps/archive_four_rooms_30k.yml --report
# The archived numbers were evaluated on the runs' own training goals; evaluations now draw their
# goals from a stream independent of training, so a rerun re-measures the setting.
name: archive_four_rooms_30k
algos: [sac]
envs: [SkewFit/FourRooms-v0]
variants: [alpha-1, mle]
seeds: [0, 1, 2, 3, 4]
n_timesteps: 30000
save_freq: 5000
overrides:
  vae1000: ["callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule='four_rooms', model_class='mlp', vae_kwargs=dict(latent_dim=8, hidden_sizes=[400, 300], decoder_std=0.1, beta=1.0))}]"]
train_args: ["--eval-freq", "5000", "--eval-episodes", "50", "--final-eval-episodes", "100", "--verbose", "0"]
