"""Hyperparameter YAML files for ``sb3_skewfit train`` (rl_zoo3 format), shipped inside the package."""
