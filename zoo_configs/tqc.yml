# sb3_skewfit hyperparameters for TQC (sb3-contrib; rl_zoo3 format). Not in the paper, an extra.
#
# TQC is SAC with a distributional critic ensemble (Kuznetsov et al., 2020), so every entry of
# sac.yml applies unchanged: `_inherit` takes them all (variants included, e.g.
# `sb3_skewfit train --algo tqc --env SkewFit/VisualDoor-v0 --variant rig`), `_overrides` adds the
# TQC settings to each, and entries written below would replace inherited ones.
_inherit: sac.yml
_overrides:
  top_quantiles_to_drop_per_net: 2   # not in the paper: TQC's default (2 critics x 25 quantiles, also defaults)
