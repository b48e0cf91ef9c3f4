# sb3_skewfit hyperparameters for TD3 (rl_zoo3 format). App. B.1: Skew-Fit works with TD3 as with SAC.
#
# Every entry of sac.yml applies (`_inherit` takes them all, variants included, e.g.
# `sb3_skewfit train --algo td3 --env SkewFit/VisualDoor-v0 --variant rig`; the values and their
# sources are written there once), with TD3's differences below: `_drop` removes SAC's own settings
# from each inherited entry, `_overrides` adds TD3's, and entries written below would replace
# inherited ones.
_inherit: sac.yml
_drop:
  - target_entropy                 # SAC's entropy target (Four Rooms): TD3 has no entropy term
_overrides:
  # Not in the paper (B.1 gives no TD3 exploration noise): SB3 zoo's usual TD3 setting.
  noise_type: normal
  noise_std: 0.1
