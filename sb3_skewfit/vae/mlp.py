"""The beta-VAE over state vectors, :class:`MlpVAE` (App. C.2)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from sb3_skewfit.vae.base import VAE, ArrayLike, _check_float, _check_int, as_tensor
import itertools


def _mlp(sizes: Sequence[int]) -> nn.Sequential:
    """Linear layers with ReLU after each; an empty ``nn.Sequential`` for a single size."""
    layers: list[nn.Module] = []
    for n_in, n_out in itertools.pairwise(sizes):
        layers += [nn.Linear(n_in, n_out), nn.ReLU()]
    return nn.Sequential(*layers)


class MlpVAE(VAE):
    """
    beta-VAE over state vectors (App. C.2).

    Encoder and decoder each have hidden layers ``hidden_sizes`` ([400, 300] in App. C.2, in
    that order for both, as the appendix states) with ReLU activations and linear outputs. The
    decoder is a Gaussian with the fixed standard deviation ``decoder_std``, so the
    reconstruction loss is sum_d (x_d - mean_d)^2 / (2 decoder_std^2).

    When ``input_low`` and ``input_high`` are given, inputs are affinely mapped to [-1, 1] per
    dimension before the networks (Four Rooms [-10, 10]^2: x / 10), so ``decoder_std`` is in
    those units. :meth:`log_prob` still returns the density in the data space (it adds the
    log-Jacobian of the map) and :meth:`sample` returns data-space points.

    Inputs: float arrays or tensors of shape (B, input_dim).

    :param input_dim: dimension of a state vector
    :param latent_dim: dimension of z (8 in App. C.2)
    :param hidden_sizes: hidden layer sizes of the encoder and of the decoder; may be empty
        (linear encoder and decoder)
    :param beta: weight of the KL term
    :param decoder_std: fixed standard deviation of the decoder, in the normalised space
    :param input_low: per-dimension (or scalar) lower bound of the data, or None
    :param input_high: per-dimension (or scalar) upper bound of the data, or None
    :param min_logvar: lower bound of the encoder's log variance
    :param max_logvar: upper bound of the encoder's log variance
    """

    input_low: list[float] | None
    input_high: list[float] | None
    _center: torch.Tensor
    _half_range: torch.Tensor

    def __init__(
        self,
        input_dim: int,
        latent_dim: int = 8,
        hidden_sizes: Sequence[int] = (400, 300),
        beta: float = 1.0,
        decoder_std: float = 0.1,
        input_low: float | Sequence[float] | np.ndarray | None = None,
        input_high: float | Sequence[float] | np.ndarray | None = None,
        min_logvar: float = -10.0,
        max_logvar: float = 2.0,
    ):
        super().__init__(latent_dim, beta, min_logvar, max_logvar)
        self.input_dim = _check_int("input_dim", input_dim, 1)
        self.input_shape = (self.input_dim,)
        self.hidden_sizes = [_check_int("hidden_sizes entries", h, 1) for h in hidden_sizes]
        self.decoder_std = _check_float("decoder_std", decoder_std, positive=True)

        if (input_low is None) != (input_high is None):
            raise ValueError("input_low and input_high must be given together or not at all")
        if input_low is None:
            self.input_low = self.input_high = None
            center, half_range = np.zeros(self.input_dim), np.ones(self.input_dim)
        else:
            assert input_high is not None  # given together, checked above
            low = self._bound_array("input_low", input_low)
            high = self._bound_array("input_high", input_high)
            if not np.all(high > low):
                raise ValueError(
                    f"input_high must be > input_low in every dimension, got input_low={low}, " f"input_high={high}"
                )
            self.input_low, self.input_high = low.tolist(), high.tolist()
            center, half_range = (high + low) / 2.0, (high - low) / 2.0
        # Not in the state dict: config() rebuilds them.
        self.register_buffer("_center", torch.as_tensor(center, dtype=torch.float32), persistent=False)
        self.register_buffer("_half_range", torch.as_tensor(half_range, dtype=torch.float32), persistent=False)
        # The density of x is the density of x_norm = (x - center) / half_range times
        # |det d x_norm / dx| = prod_d 1 / half_range_d.
        self._log_det_jacobian = -float(np.log(half_range).sum())

        enc_sizes = [self.input_dim, *self.hidden_sizes]
        self.encoder = _mlp(enc_sizes)
        self.mu_head = nn.Linear(enc_sizes[-1], self.latent_dim)
        self.logvar_head = nn.Linear(enc_sizes[-1], self.latent_dim)
        dec_sizes = [self.latent_dim, *self.hidden_sizes]
        self.decoder = nn.Sequential(*_mlp(dec_sizes), nn.Linear(dec_sizes[-1], self.input_dim))

    def _bound_array(self, name: str, value: float | Sequence[float] | np.ndarray) -> np.ndarray:
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 0:
            arr = np.full(self.input_dim, float(arr))
        if arr.shape != (self.input_dim,):
            raise ValueError(f"{name} must be a scalar or have shape ({self.input_dim},), got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {arr}")
        return arr

    def config(self) -> dict[str, Any]:
        return {
            "input_dim": self.input_dim,
            "latent_dim": self.latent_dim,
            "hidden_sizes": list(self.hidden_sizes),
            "beta": self.beta,
            "decoder_std": self.decoder_std,
            "input_low": None if self.input_low is None else list(self.input_low),
            "input_high": None if self.input_high is None else list(self.input_high),
            "min_logvar": self.min_logvar,
            "max_logvar": self.max_logvar,
        }

    @property
    def decoder_log_std(self) -> float:
        return math.log(self.decoder_std)

    @property
    def log_det_jacobian(self) -> float:
        return self._log_det_jacobian

    def normalize(self, x: ArrayLike) -> torch.Tensor:
        """
        Map states to the internal space: (x - center) / half_range (identity without bounds).

        :param x: float array or tensor of shape (B, input_dim)
        :return: float32 tensor (B, input_dim) on the model's device
        """
        x = as_tensor(x, device=self._center.device)
        if x.ndim != 2 or x.shape[1] != self.input_dim:
            raise ValueError(f"MlpVAE expects inputs of shape (B, {self.input_dim}), got {tuple(x.shape)}")
        return (x - self._center) / self._half_range

    def denormalize(self, x_norm: torch.Tensor) -> torch.Tensor:
        """
        Map internal-space points back to states.

        :param x_norm: tensor of shape (B, input_dim)
        :return: tensor of shape (B, input_dim)
        """
        return x_norm * self._half_range + self._center

    def _encoder_net(self, x_norm: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.encoder(x_norm)
        return self.mu_head(h), self.logvar_head(h)

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """
        Decoder mean in the normalised space.

        :param z: latents, shape (B, latent_dim)
        :return: shape (B, input_dim)
        """
        return self.decoder(z)

    def _recon_loss(self, x_norm: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
        # Fixed-variance Gaussian negative log-likelihood without its constant (App. C.2).
        return (x_norm - mean).pow(2).sum(dim=-1) / (2.0 * self.decoder_std**2)
