"""What a Skew-Fit buffer needs of its density model."""

from __future__ import annotations

from typing import Any, Protocol

import torch as th


class DensityModel(Protocol):
    """What the buffer needs of a density model (both VAEs of :mod:`sb3_skewfit.vae` are one)."""

    def log_prob(self, x: Any, n_samples: int = 10, estimator: str = "iwae") -> th.Tensor: ...

    def sample(self, n: int, noise: bool = True) -> th.Tensor: ...
