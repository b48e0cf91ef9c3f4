"""beta-VAE density models for Skew-Fit: q_phi^G(x) of the paper.

Two models share one base class :class:`VAE`:

- :class:`MlpVAE` over state vectors (the oracle 2D navigation experiment, App. C.2),
- :class:`ConvVAE` over 48x48x3 images (the vision-based experiments, App. C.5).

Both have a Gaussian decoder with a fixed variance, a diagonal Gaussian encoder q(z|x) and the
unit Gaussian prior p(z) = N(0, I). :meth:`VAE.log_prob` is the importance-sampling estimate of
App. C.1, the log density that Skew-Fit raises to the power alpha (Eq. 3).

Each model works in an internal, normalised space (MlpVAE: inputs affinely mapped to [-1, 1];
ConvVAE: float CHW pixels in [0, 1]). :meth:`VAE.normalize` and :meth:`VAE.denormalize` map
between the data space (what a replay buffer stores) and that space.

Checkpoints (:func:`save_vae`, :func:`load_vae`) hold only plain data and tensors, so they load
with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import abc
import copy
import math
import os
import re
import tempfile
from collections.abc import Sequence
from typing import Any, Union

import numpy as np
import torch
from torch import nn

ArrayLike = Union[np.ndarray, torch.Tensor]

#: Value of the ``"format"`` key of a checkpoint written by :func:`save_vae`.
CHECKPOINT_FORMAT = "sb3_skewfit.vae/1"
#: Estimators accepted by :meth:`VAE.log_prob`.
LOG_PROB_ESTIMATORS = ("iwae", "elbo")
#: Decoder precisions accepted by :meth:`VAE.log_prob` (see :func:`resolve_precision`).
LOG_PROB_PRECISIONS = ("float32", "bfloat16", "auto")

_LOG_2PI = math.log(2.0 * math.pi)
# Every concrete VAE class by name, so a checkpoint can name the class to rebuild.
_VAE_CLASSES: dict[str, type[VAE]] = {}


def as_tensor(x: ArrayLike, device: torch.device | str | None = None,
              dtype: torch.dtype | None = torch.float32) -> torch.Tensor:
    """
    Convert a numpy array (or anything ``np.asarray`` accepts) or a tensor to a tensor.

    :param x: the data
    :param device: device of the result (``None``: keep a tensor's device, CPU for numpy)
    :param dtype: dtype of the result (``None``: keep the dtype)
    :return: a tensor; shares memory with ``x`` where no conversion is needed
    """
    if isinstance(x, torch.Tensor):
        return x.to(device=device, dtype=dtype)
    return torch.as_tensor(np.asarray(x), dtype=dtype, device=device)


def native_bfloat16(device: torch.device | str) -> bool:
    """
    Whether ``device`` runs bfloat16 convolutions natively (and so faster than float32).

    CUDA: ``torch.cuda.is_bf16_supported()``. CPU: oneDNN's check for AVX-512 BF16 or AMX (on
    other CPUs bfloat16 is emulated and slower than float32). Anything else: False.
    """
    device = torch.device(device)
    try:
        if device.type == "cuda":
            return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
        if device.type == "cpu":
            return bool(torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # private oneDNN check missing in this torch build
        return False
    return False


def resolve_precision(precision: str, device: torch.device | str) -> torch.dtype:
    """
    The decoder dtype of :meth:`VAE.log_prob` for a precision name.

    :param precision: ``"float32"``; ``"bfloat16"``; or ``"auto"``: bfloat16 where the device
        runs it natively (:func:`native_bfloat16`), float32 elsewhere
    :param device: the model's device
    """
    if precision not in LOG_PROB_PRECISIONS:
        raise ValueError(f"precision must be one of {LOG_PROB_PRECISIONS}, got {precision!r}")
    if precision == "auto":
        return torch.bfloat16 if native_bfloat16(device) else torch.float32
    return torch.float32 if precision == "float32" else torch.bfloat16


def _check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_float(name: str, value: Any, *, positive: bool = False,
                 non_negative: bool = False) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    if positive and value <= 0:
        raise ValueError(f"{name} must be > 0, got {value}")
    if non_negative and value < 0:
        raise ValueError(f"{name} must be >= 0, got {value}")
    return value


def _mlp(sizes: Sequence[int]) -> nn.Sequential:
    """Linear layers with ReLU after each; an empty ``nn.Sequential`` for a single size."""
    layers: list[nn.Module] = []
    for n_in, n_out in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(n_in, n_out), nn.ReLU()]
    return nn.Sequential(*layers)


def gaussian_kl(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """
    KL(N(mu, exp(logvar)) || N(0, I)) summed over the last dimension.

    :param mu: posterior means, shape (..., latent_dim)
    :param logvar: posterior log variances, same shape
    :return: shape (...)
    """
    return 0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar).sum(dim=-1)


class VAE(nn.Module, abc.ABC):
    """
    Base class of the beta-VAE density models.

    A subclass provides the data <-> internal space maps (:meth:`normalize`,
    :meth:`denormalize`), the networks (:meth:`_encoder_net`, :meth:`decode`), the fixed
    decoder standard deviation and the per-sample reconstruction loss. Everything the rest of the
    package uses (loss, log density, sampling, checkpoints) is implemented here once.

    :param latent_dim: dimension of z
    :param beta: weight of the KL term of the beta-VAE loss
    :param min_logvar: lower bound of the encoder's log variance
    :param max_logvar: upper bound of the encoder's log variance
    """

    #: Shape of one sample in the data space (what a replay buffer stores).
    input_shape: tuple[int, ...]
    #: Number of inputs per chunk in :meth:`log_prob` when ``chunk_size`` is not given.
    default_chunk_size: int = 4096

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _VAE_CLASSES[cls.__name__] = cls

    def __init__(self, latent_dim: int, beta: float, min_logvar: float, max_logvar: float):
        super().__init__()
        self.latent_dim = _check_int("latent_dim", latent_dim, 1)
        self.beta = _check_float("beta", beta, non_negative=True)
        self.min_logvar = _check_float("min_logvar", min_logvar)
        self.max_logvar = _check_float("max_logvar", max_logvar)
        if self.min_logvar >= self.max_logvar:
            raise ValueError(
                f"min_logvar must be < max_logvar, got {self.min_logvar} >= {self.max_logvar}"
            )

    # ----------------------------------------------------------------- subclass hooks
    @abc.abstractmethod
    def normalize(self, x: ArrayLike) -> torch.Tensor:
        """
        Map a batch from the data space to the model's internal space (float32, model device).

        :param x: a batch in the data space
        """

    @abc.abstractmethod
    def denormalize(self, x_norm: torch.Tensor) -> torch.Tensor:
        """
        Map a batch from the model's internal space back to the data space.

        :param x_norm: a batch in the internal space
        """

    @abc.abstractmethod
    def _encoder_net(self, x_norm: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mu, unbounded logvar) of q(z|x) for a normalised batch."""

    @abc.abstractmethod
    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """
        Mean of the Gaussian decoder p(x|z), in the model's internal (normalised) space.

        :param z: latents, shape (B, latent_dim)
        """

    @property
    @abc.abstractmethod
    def decoder_log_std(self) -> float:
        """Log standard deviation of the (fixed variance) decoder, in the internal space."""

    @property
    def log_det_jacobian(self) -> float:
        """log |det d normalize(x) / dx|: converts internal-space densities to data space."""
        return 0.0

    @abc.abstractmethod
    def _recon_loss(self, x_norm: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
        """Per-sample reconstruction loss, shape (B,)."""

    @abc.abstractmethod
    def config(self) -> dict[str, Any]:
        """
        Constructor keyword arguments as plain data (ints, floats, strings, lists, None).

        ``type(model).from_config(model.config())`` builds an identical, freshly initialised
        model.
        """

    # ----------------------------------------------------------------- shared API
    @classmethod
    def from_config(cls, config: dict[str, Any]) -> VAE:
        """
        Build a model from :meth:`config`'s output.

        :param config: constructor keyword arguments
        """
        return cls(**config)

    @property
    def device(self) -> torch.device:
        """Device of the model's parameters."""
        return next(self.parameters()).device

    def encode(self, x: ArrayLike) -> tuple[torch.Tensor, torch.Tensor]:
        """
        Parameters of the encoder q(z|x).

        :param x: a batch in the data space
        :return: (mu, logvar), each of shape (B, latent_dim)
        """
        return self._encode(self.normalize(x))

    @torch.no_grad()
    def encode_mean(self, x: ArrayLike, chunk_size: int | None = None) -> torch.Tensor:
        """
        Encoder means mu(x): the latent state of RIG (Alg. 2 "mean encoder q_phi"), without
        gradients, in chunks.

        :param x: a batch in the data space
        :param chunk_size: inputs per encoder call (``None``: ``8 * default_chunk_size``)
        :return: shape (B, latent_dim), float32, on the model's device
        """
        step = _check_int("chunk_size", 8 * self.default_chunk_size if chunk_size is None else chunk_size, 1)
        if len(x) == 0:
            return torch.zeros(0, self.latent_dim, device=self.device)
        return torch.cat([self.encode(x[start : start + step])[0] for start in range(0, len(x), step)])

    def _encode(self, x_norm: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mu, logvar = self._encoder_net(x_norm)
        # Bounded log variance (as SB3 bounds SAC's log_std): a collapsing posterior variance
        # makes log q(z|x) blow up, and far out-of-distribution inputs would otherwise give
        # exp(logvar) = inf and a non-finite App. C.1 estimate.
        return mu, logvar.clamp(self.min_logvar, self.max_logvar)

    def forward(self, x: ArrayLike) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """
        Encode, draw one reparametrised latent and decode.

        :param x: a batch in the data space
        :return: (decoder mean in the internal space, mu, logvar)
        """
        mu, logvar = self.encode(x)
        z = mu + torch.randn_like(mu) * (0.5 * logvar).exp()
        return self.decode(z), mu, logvar

    def loss(self, x: ArrayLike) -> dict[str, torch.Tensor]:
        """
        beta-VAE loss: reconstruction (Gaussian decoder negative log-likelihood up to a constant)
        plus ``beta`` times KL(q(z|x) || N(0, I)), each averaged over the batch.

        :param x: a batch in the data space
        :return: ``{"loss": recon + beta * kl, "recon": ..., "kl": ...}`` (scalar tensors;
            ``loss`` carries gradients)
        """
        terms = self.sample_losses(x)
        recon, kl = terms["recon"].mean(), terms["kl"].mean()
        return {"loss": recon + self.beta * kl, "recon": recon, "kl": kl}

    def sample_losses(self, x: ArrayLike) -> dict[str, torch.Tensor]:
        """
        The two terms of :meth:`loss` for each sample, before the batch mean (e.g. to weight
        samples by importance weights).

        :param x: a batch in the data space
        :return: ``{"recon": ..., "kl": ...}``, each of shape (B,), carrying gradients
        """
        x_norm = self.normalize(x)
        mu, logvar = self._encode(x_norm)
        z = mu + torch.randn_like(mu) * (0.5 * logvar).exp()
        return {"recon": self._recon_loss(x_norm, self.decode(z)), "kl": gaussian_kl(mu, logvar)}

    def sample_prior(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """
        Latents from the prior p(z) = N(0, I).

        :param n: number of latents
        :param generator: random generator on the model's device (``None``: the global one)
        :return: shape (n, latent_dim), on the model's device
        """
        n = _check_int("n", n, 0)
        return torch.randn(n, self.latent_dim, device=self.device, generator=generator)

    @torch.no_grad()
    def sample(self, n: int, noise: bool = True,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """
        Samples of the generative model q_phi^G: z ~ N(0, I), then x ~ p(x|z).

        :param n: number of samples
        :param noise: add the decoder's Gaussian noise to its mean. For state vectors this
            matters: sampling only the decoder mean can collapse every sample onto one point when
            the data spread is smaller than the decoder's fixed variance.
        :param generator: random generator on the model's device (``None``: the global one)
        :return: n samples in the data space
        """
        x_norm = self.decode(self.sample_prior(n, generator))
        if noise:
            eps = torch.randn(x_norm.shape, device=x_norm.device, generator=generator)
            x_norm = x_norm + math.exp(self.decoder_log_std) * eps
        return self.denormalize(x_norm)

    def log_prob(self, x: ArrayLike, n_samples: int = 10, estimator: str = "iwae",
                 chunk_size: int | None = None, *, eps: torch.Tensor | None = None,
                 generator: torch.Generator | None = None, precision: str = "float32") -> torch.Tensor:
        """
        Estimated log density log q_phi^G(x) (App. C.1).

        With z_i ~ q(z|x), i = 1..N, and log-weights w_i = log p(z_i) + log p(x|z_i) -
        log q(z_i|x):

        - ``"iwae"`` (the App. C.1 formula): log (1/N sum_i exp(w_i)), a lower bound of
          log q(x) in expectation that tightens as N grows;
        - ``"elbo"``: (1/N) sum_i w_i, what the 2019 code computed (a Monte-Carlo ELBO).

        p(x|z) is the full Gaussian density including its normalisation constant, so the result
        is a real log density in the data space (see the subclass for what that space is). The N
        latents of a chunk go through the decoder in one call. Runs without gradients. The
        encoder, the latents and every sum are float32; ``precision`` sets only the decoder pass,
        which is where the time goes (N decoded images per input).

        :param x: a batch in the data space, B samples
        :param n_samples: N, the number of latents per sample (App. C.1 uses 10)
        :param estimator: ``"iwae"`` or ``"elbo"``
        :param chunk_size: inputs per chunk; the decoder runs once per chunk, on
            N * chunk_size latents
            (``None``: ``default_chunk_size`` of the model, ``cpu_chunk_size`` on CPU where set)
        :param eps: optional standard normal noise of shape (n_samples, B, latent_dim):
            z_i = mu + std * eps[i]; for reproducible estimates
        :param generator: random generator on the model's device, used when ``eps`` is None
        :param precision: decoder dtype: ``"float32"`` (default), ``"bfloat16"`` (a bfloat16 copy
            of the decoder; the decoded images are cast back to float32 before the squared
            errors), or ``"auto"`` (bfloat16 where the device runs it natively, see
            :func:`resolve_precision`). benchmarks/RESULTS.md measures speed and error.
        :return: shape (B,), float32, on the model's device
        """
        n_samples = _check_int("n_samples", n_samples, 1)
        squared_error = self._squared_error_fn(resolve_precision(precision, self.device))
        if estimator not in LOG_PROB_ESTIMATORS:
            raise ValueError(f"estimator must be one of {LOG_PROB_ESTIMATORS}, got {estimator!r}")
        if chunk_size is None:
            # On CPU smaller decoder batches stay in cache (ConvVAE: 2x faster at 32 than 256).
            on_cpu = self.device.type == "cpu"
            chunk_size = getattr(self, "cpu_chunk_size", None) if on_cpu else None
            chunk_size = self.default_chunk_size if chunk_size is None else chunk_size
        chunk_size = _check_int("chunk_size", chunk_size, 1)
        n_total = len(x)
        if eps is not None and tuple(eps.shape) != (n_samples, n_total, self.latent_dim):
            raise ValueError(
                "eps must have shape (n_samples, B, latent_dim) = "
                f"{(n_samples, n_total, self.latent_dim)}, got {tuple(eps.shape)}"
            )
        out = []
        with torch.no_grad():
            for start in range(0, n_total, chunk_size):
                stop = min(start + chunk_size, n_total)
                x_norm = self.normalize(x[start:stop])
                if eps is None:
                    chunk_eps = torch.randn(n_samples, stop - start, self.latent_dim,
                                            device=self.device, generator=generator)
                else:
                    chunk_eps = as_tensor(eps[:, start:stop], device=self.device)
                log_w = self._log_weights(x_norm, chunk_eps, squared_error)
                if estimator == "iwae":
                    out.append(torch.logsumexp(log_w, dim=0) - math.log(n_samples))
                else:
                    out.append(log_w.mean(dim=0))
        if not out:
            return torch.zeros(0, device=self.device)
        return torch.cat(out) + self.log_det_jacobian

    def _decoder_in(self, dtype: torch.dtype):
        """A function z (float32) -> decoder mean (float32) that runs the decoder in ``dtype``."""
        if dtype == torch.float32:
            return self.decode
        # A fresh copy per call: the copy is small and can never hold stale weights.
        low = copy.deepcopy(self).to(dtype)
        low.requires_grad_(False)
        return lambda z: low.decode(z.to(dtype)).float()

    def _squared_error_fn(self, dtype: torch.dtype):
        """
        A function (z, x_norm) -> sum_d (decoder_mean(z)_d - x_d)^2, for the N latents of each
        input: z has shape (N * B, latent_dim), x_norm (B, ...), the result (N, B), float32.
        Subclasses may compute it without materialising the decoded images in the data layout.
        """
        decode = self._decoder_in(dtype)

        def squared_error(z: torch.Tensor, x_norm: torch.Tensor) -> torch.Tensor:
            # In place: the decoder output is a fresh tensor, and one fewer N x B temporary.
            sq = decode(z).unflatten(0, (-1, len(x_norm))).sub_(x_norm.unsqueeze(0)).square_()
            return sq.sum(dim=tuple(range(2, sq.ndim)))

        return squared_error

    def _log_weights(self, x_norm: torch.Tensor, eps: torch.Tensor, squared_error) -> torch.Tensor:
        """log p(z_i) + log p(x|z_i) - log q(z_i|x) in the internal space, shape (N, B);
        ``squared_error`` is a function of :meth:`_squared_error_fn`."""
        n_samples, batch = eps.shape[:2]
        mu, logvar = self._encode(x_norm)
        z = mu + (0.5 * logvar).exp() * eps  # (N, B, L)
        # With z = mu + std * eps, log q(z|x) = sum(-eps^2 / 2 - logvar / 2) - L/2 log 2pi; the
        # 2pi terms of log p(z) and log q(z|x) cancel.
        log_prior_ratio = 0.5 * (eps.pow(2) + logvar - z.pow(2)).sum(dim=-1)
        sq_err = squared_error(z.reshape(n_samples * batch, self.latent_dim), x_norm)
        dim = math.prod(x_norm.shape[1:])
        log_std = self.decoder_log_std
        log_px_z = -0.5 * math.exp(-2.0 * log_std) * sq_err - dim * (log_std + 0.5 * _LOG_2PI)
        return log_prior_ratio + log_px_z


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

    def __init__(
        self,
        input_dim: int,
        latent_dim: int = 8,
        hidden_sizes: Sequence[int] = (400, 300),
        beta: float = 1.0,
        decoder_std: float = 0.1,
        input_low: float | Sequence[float] | None = None,
        input_high: float | Sequence[float] | None = None,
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
            low = self._bound_array("input_low", input_low)
            high = self._bound_array("input_high", input_high)
            if not np.all(high > low):
                raise ValueError(
                    f"input_high must be > input_low in every dimension, got input_low={low}, "
                    f"input_high={high}"
                )
            self.input_low, self.input_high = low.tolist(), high.tolist()
            center, half_range = (high + low) / 2.0, (high - low) / 2.0
        # Not in the state dict: config() rebuilds them.
        self.register_buffer("_center", torch.as_tensor(center, dtype=torch.float32),
                             persistent=False)
        self.register_buffer("_half_range", torch.as_tensor(half_range, dtype=torch.float32),
                             persistent=False)
        # The density of x is the density of x_norm = (x - center) / half_range times
        # |det d x_norm / dx| = prod_d 1 / half_range_d.
        self._log_det_jacobian = -float(np.log(half_range).sum())

        enc_sizes = [self.input_dim, *self.hidden_sizes]
        self.encoder = _mlp(enc_sizes)
        self.mu_head = nn.Linear(enc_sizes[-1], self.latent_dim)
        self.logvar_head = nn.Linear(enc_sizes[-1], self.latent_dim)
        dec_sizes = [self.latent_dim, *self.hidden_sizes]
        self.decoder = nn.Sequential(*_mlp(dec_sizes), nn.Linear(dec_sizes[-1], self.input_dim))

    def _bound_array(self, name: str, value: float | Sequence[float]) -> np.ndarray:
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 0:
            arr = np.full(self.input_dim, float(arr))
        if arr.shape != (self.input_dim,):
            raise ValueError(
                f"{name} must be a scalar or have shape ({self.input_dim},), got shape {arr.shape}"
            )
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
            raise ValueError(
                f"MlpVAE expects inputs of shape (B, {self.input_dim}), got {tuple(x.shape)}"
            )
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


class ConvVAE(VAE):
    """
    beta-VAE over 48x48x3 images (App. C.5).

    Encoder: conv(3->16, 5x5, stride 3), conv(16->32, 3x3, stride 2), conv(32->64, 3x3,
    stride 2), ReLU after each, flatten (64 x 3 x 3 = 576), then linear heads for the mean and
    log variance of z. Decoder, the reverse: linear(latent -> 576) + ReLU, reshape to 64 x 3 x 3,
    deconv(64->32, 3x3, s2) + ReLU, deconv(32->16, 3x3, s2) + ReLU, deconv(16->3, 6x6, s3) ->
    3 x 48 x 48, identity output. (The 2019 code had an extra 576 -> 576 linear layer before the
    heads and clamped the decoder output to [0, 1]; App. C.5 has neither.)

    The decoder is a Gaussian with identity variance over the 48*48*3 pixel values in [0, 1]
    (App. C.5). Training minimises its negative log-likelihood, 0.5 * sum over pixels of the
    squared error, plus ``beta`` times the KL (``recon_reduction="sum"``); the 2019 code used the
    per-pixel MEAN squared error instead (``recon_reduction="mean"``), a reconstruction term
    6,912 / 2 times weaker for the same ``beta``. :meth:`log_prob` is the density of the image as
    float pixels in [0, 1]: unit variance per pixel, normalisation constants included, no
    Jacobian to the uint8 scale.

    On the scenes of this package Table 3's beta = 20 collapses the posterior with either
    reduction (every latent unused: KL 0.0001 nats after 2,000 batches of random-exploration door
    frames; benchmarks/RESULTS.md), so the default is beta = 1 with the sum, which keeps 15 of
    16 latents active (a deviation from Table 3, named in the zoo configs).

    Inputs, chosen by dtype: uint8 images HWC of shape (B, 48, 48, 3), what a replay buffer
    stores; or float images CHW of shape (B, 3, 48, 48) with values in [0, 1], the internal
    format. The data space is uint8 HWC: :meth:`sample` and :meth:`denormalize` return uint8
    (B, 48, 48, 3) tensors.

    :param image_shape: (height, width, channels); only (48, 48, 3) is supported
    :param latent_dim: dimension of z (16 for Visual Door and Pickup, 4 for Pusher, App. C.5)
    :param beta: weight of the KL term (Table 3: 20 or 30 with the 2019 loss; see above)
    :param min_logvar: lower bound of the encoder's log variance (the 2019 code's variance
        floor was 1e-3)
    :param max_logvar: upper bound of the encoder's log variance
    :param recon_reduction: ``"sum"`` (the identity-variance Gaussian negative log-likelihood)
        or ``"mean"`` (the 2019 code's per-pixel mean squared error)
    """

    default_chunk_size = 256  # 10 x 256 decoded images of 48x48x3 floats: about 70 MB per call
    cpu_chunk_size = 32  # log_prob on CPU: smaller decoder batches stay in cache (benchmarks/RESULTS.md)

    def __init__(
        self,
        image_shape: Sequence[int] = (48, 48, 3),
        latent_dim: int = 16,
        beta: float = 1.0,
        min_logvar: float = math.log(1e-3),
        max_logvar: float = 2.0,
        recon_reduction: str = "sum",
    ):
        super().__init__(latent_dim, beta, min_logvar, max_logvar)
        if recon_reduction not in ("sum", "mean"):
            raise ValueError(f"recon_reduction must be 'sum' or 'mean', got {recon_reduction!r}")
        self.recon_reduction = recon_reduction
        shape = tuple(int(s) for s in image_shape)
        if shape != (48, 48, 3):
            raise ValueError(
                f"image_shape must be (48, 48, 3): the App. C.5 architecture supports 48x48x3 "
                f"images only, got {shape}"
            )
        self.image_shape = shape
        self.input_shape = shape
        channels = shape[2]
        self.encoder = nn.Sequential(
            nn.Conv2d(channels, 16, kernel_size=5, stride=3), nn.ReLU(),  # 48 -> 15
            nn.Conv2d(16, 32, kernel_size=3, stride=2), nn.ReLU(),  # 15 -> 7
            nn.Conv2d(32, 64, kernel_size=3, stride=2), nn.ReLU(),  # 7 -> 3
            nn.Flatten(),
        )
        self.mu_head = nn.Linear(576, self.latent_dim)
        self.logvar_head = nn.Linear(576, self.latent_dim)
        self.decoder = nn.Sequential(
            nn.Linear(self.latent_dim, 576), nn.ReLU(),
            nn.Unflatten(1, (64, 3, 3)),
            nn.ConvTranspose2d(64, 32, kernel_size=3, stride=2), nn.ReLU(),  # 3 -> 7
            nn.ConvTranspose2d(32, 16, kernel_size=3, stride=2), nn.ReLU(),  # 7 -> 15
            nn.ConvTranspose2d(16, channels, kernel_size=6, stride=3),  # 15 -> 48
        )

    def config(self) -> dict[str, Any]:
        return {
            "image_shape": list(self.image_shape),
            "latent_dim": self.latent_dim,
            "beta": self.beta,
            "min_logvar": self.min_logvar,
            "max_logvar": self.max_logvar,
            "recon_reduction": self.recon_reduction,
        }

    @property
    def decoder_log_std(self) -> float:
        return 0.0  # identity variance (App. C.5)

    def normalize(self, x: ArrayLike) -> torch.Tensor:
        """
        Images to float32 CHW in [0, 1] on the model's device.

        :param x: uint8 (B, 48, 48, 3) or float (B, 3, 48, 48) in [0, 1]
        :return: float32 tensor (B, 3, 48, 48)
        """
        x = as_tensor(x, dtype=None)
        h, w, c = self.image_shape
        if x.dtype == torch.uint8 and x.ndim == 4 and tuple(x.shape[1:]) == (h, w, c):
            # Convert after the transfer: uint8 is 4x fewer bytes to move to the device.
            return x.to(self.device).permute(0, 3, 1, 2).float().div_(255.0)
        if x.is_floating_point() and x.ndim == 4 and tuple(x.shape[1:]) == (c, h, w):
            return x.to(device=self.device, dtype=torch.float32)
        raise ValueError(
            f"ConvVAE expects uint8 images of shape (B, {h}, {w}, {c}) or float images of shape "
            f"(B, {c}, {h}, {w}) in [0, 1], got dtype {x.dtype} and shape {tuple(x.shape)}"
        )

    def denormalize(self, x_norm: torch.Tensor) -> torch.Tensor:
        """
        Float CHW images to uint8 HWC, clipping to [0, 1] first.

        :param x_norm: float tensor (B, 3, 48, 48)
        :return: uint8 tensor (B, 48, 48, 3)
        """
        pixels = (x_norm.clamp(0.0, 1.0) * 255.0).round().to(torch.uint8)
        return pixels.permute(0, 2, 3, 1).contiguous()

    def _encoder_net(self, x_norm: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.encoder(x_norm)
        return self.mu_head(h), self.logvar_head(h)

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """
        Decoder mean: float CHW images (not clipped to [0, 1]).

        :param z: latents, shape (B, latent_dim)
        :return: shape (B, 3, 48, 48)
        """
        return self.decoder(z)

    def _squared_error_fn(self, dtype: torch.dtype):
        # The decoder mean is compared with the image without being laid out as one: the last
        # deconvolution runs as its sub-pixel convolution (_SubPixelDecoder), whose output is
        # matched against a strided view of the input. Same sums up to float rounding.
        net = _SubPixelDecoder(self, dtype)
        s, (h, w, c) = net.stride, self.image_shape

        def squared_error(z: torch.Tensor, x_norm: torch.Tensor) -> torch.Tensor:
            y = net(z)  # (N * B, h / s, w / s, s, s, c) in ``dtype``
            # The B inputs in the decoder's layout, made contiguous once (a strided operand
            # makes the N x B subtraction 3x slower).
            x = x_norm.permute(0, 2, 3, 1).reshape(-1, h // s, s, w // s, s, c).permute(0, 1, 3, 2, 4, 5)
            x = x.reshape(1, len(x_norm), -1)
            diff = torch.sub(y.reshape(-1, len(x_norm), x.shape[-1]), x)  # float32 result
            return diff.square_().sum(dim=-1)

        return squared_error

    def _recon_loss(self, x_norm: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
        # Identity-variance Gaussian decoder (App. C.5): its NLL up to a constant, or the 2019
        # code's per-pixel mean.
        sq = (x_norm - mean).pow(2).flatten(1)
        return 0.5 * sq.sum(dim=1) if self.recon_reduction == "sum" else sq.mean(dim=1)

    @torch.no_grad()
    def sample(self, n: int, noise: bool = False,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """
        Images from the generative model: decoder means of z ~ N(0, I).

        :param n: number of images
        :param noise: add the identity-variance decoder noise, N(0, 1) per pixel on a [0, 1]
            scale; this is the model's density but visually meaningless, hence off by default
        :param generator: random generator on the model's device (``None``: the global one)
        :return: uint8 tensor (n, 48, 48, 3)
        """
        return super().sample(n, noise=noise, generator=generator)


class _SubPixelDecoder(nn.Module):
    """
    A no-gradient copy of a :class:`ConvVAE` decoder, in ``dtype`` and channels-last, whose last
    transposed convolution (kernel k = 6, stride s = 3) runs as the equivalent sub-pixel
    convolution: a 2 x 2 convolution to s * s * 3 channels over the padded input.

    Output position s * j + r of a stride-s transposed convolution sums input j - m with kernel
    tap s * m + r (m = 0 .. ceil(k / s) - 1), so each phase r is an ordinary convolution with
    the taps of that phase, flipped. oneDNN runs it several times faster than the transposed
    convolution, whose 3 output channels it handles poorly (benchmarks/RESULTS.md).

    ``forward`` returns shape (B, H / s, W / s, s, s, C): output pixel (s * j + rh, s * i + rw, c)
    is at [b, j, i, rh, rw, c].
    """

    def __init__(self, vae: "ConvVAE", dtype: torch.dtype):
        super().__init__()
        body, last = list(vae.decoder)[:-1], vae.decoder[-1]
        k, s = last.kernel_size[0], last.stride[0]
        height = vae.image_shape[0]
        taps = -(-k // s)
        if not isinstance(last, nn.ConvTranspose2d) or last.padding != (0, 0) or height % s or height != s * (
                (height - k) // s + taps):
            raise ValueError("_SubPixelDecoder needs a last ConvTranspose2d without padding whose output fills s x s blocks")
        self.body = copy.deepcopy(nn.Sequential(*body)).to(dtype).to(memory_format=torch.channels_last)
        c_in, c_out = last.in_channels, last.out_channels
        w = last.weight.detach().new_zeros(c_in, c_out, s * taps, s * taps)
        w[:, :, :k, :k] = last.weight.detach()
        # (c_in, c_out, m_h, r_h, m_w, r_w) -> flip the taps -> (r_h, r_w, c_out, c_in, m_h, m_w)
        w = w.reshape(c_in, c_out, taps, s, taps, s).flip(2).flip(4).permute(3, 5, 1, 0, 2, 4)
        self.conv = nn.Conv2d(c_in, s * s * c_out, taps, padding=taps - 1)
        self.conv.weight.data = w.reshape(s * s * c_out, c_in, taps, taps).contiguous()
        self.conv.bias.data = last.bias.detach().repeat(s * s)
        self.conv.to(dtype).to(memory_format=torch.channels_last)
        self.requires_grad_(False)
        self.dtype, self.stride, self.channels = dtype, s, c_out

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        y = self.conv(self.body(z.to(self.dtype)))  # (B, s * s * C, H / s, W / s)
        s = self.stride
        return y.permute(0, 2, 3, 1).reshape(*y.shape[:1], y.shape[2], y.shape[3], s, s, self.channels)


def build_vae(class_name: str, config: dict[str, Any]) -> VAE:
    """
    Build a VAE from its class name and :meth:`VAE.config`.

    :param class_name: name of a :class:`VAE` subclass, e.g. ``"MlpVAE"``
    :param config: constructor keyword arguments
    """
    if class_name not in _VAE_CLASSES:
        raise ValueError(
            f"unknown VAE class {class_name!r}, known: {', '.join(sorted(_VAE_CLASSES))}"
        )
    return _VAE_CLASSES[class_name].from_config(config)


def check_input_shape(model: VAE, shape: Sequence[int], what: str = "data") -> None:
    """
    Raise a ValueError if a density model does not take samples of the given shape.

    :param model: the density model
    :param shape: shape of one sample of the data (no batch dimension)
    :param what: name of the data in the message, e.g. ``"achieved_goal"``
    """
    got = tuple(int(s) for s in shape)
    if got != tuple(model.input_shape):
        raise ValueError(
            f"density model {type(model).__name__} takes samples of shape "
            f"{tuple(model.input_shape)}, but {what} has shape {got}"
        )


# Exact types: subclasses such as np.float64 (a float) are refused by weights_only loading.
_PLAIN_SCALARS = (type(None), bool, int, float, str)


def _check_plain(obj: Any, where: str) -> None:
    """Raise TypeError for anything ``torch.load(weights_only=True)`` would refuse."""
    if type(obj) in _PLAIN_SCALARS or isinstance(obj, torch.Tensor):
        return
    if isinstance(obj, dict):
        for key, value in obj.items():
            if not isinstance(key, (str, int)):
                raise TypeError(f"{where}: keys must be str or int, got {type(key).__name__}")
            _check_plain(value, f"{where}[{key!r}]")
        return
    if isinstance(obj, (list, tuple)):
        for i, value in enumerate(obj):
            _check_plain(value, f"{where}[{i}]")
        return
    raise TypeError(
        f"{where} is a {type(obj).__name__}; a VAE checkpoint holds only None, bool, int, float, "
        "str, tensors, lists, tuples and dicts (so it loads with weights_only=True)"
    )


def save_vae(path: str | os.PathLike, model: VAE, optimizer: torch.optim.Optimizer | None = None,
             extra: dict[str, Any] | None = None) -> None:
    """
    Save a VAE, its optimizer state and extra plain data to one file.

    The file is written next to ``path`` under a temporary name and then renamed over it, so an
    interrupted save never leaves a half-written file in place of a good one.

    :param path: file to write; missing parent folders are created
    :param model: the VAE
    :param optimizer: optimizer whose state to save, or None
    :param extra: plain data to store with the model (ints, floats, strings, tensors, lists,
        tuples, dicts), e.g. training counters
    """
    if not isinstance(model, VAE):
        raise TypeError(f"model must be a sb3_skewfit VAE, got {type(model).__name__}")
    checkpoint = {
        "format": CHECKPOINT_FORMAT,
        "class": type(model).__name__,
        "config": model.config(),
        "state_dict": dict(model.state_dict()),
        "optimizer": None if optimizer is None else optimizer.state_dict(),
        "extra": extra,
    }
    # Checked before writing: a checkpoint that weights_only loading refuses is useless.
    _check_plain(checkpoint, "checkpoint")

    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp_path = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(path)}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(checkpoint, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        if os.path.exists(tmp_path):
            os.remove(tmp_path)
        raise


def _one_line(error: BaseException) -> str:
    # torch's messages can span many lines and carry terminal colour codes.
    lines = re.sub(r"\x1b\[[0-9;]*m", "", str(error)).strip().splitlines()
    return f"{type(error).__name__}: {lines[0] if lines else ''}".rstrip(": ")


def load_vae(path: str | os.PathLike,
             device: torch.device | str = "cpu") -> tuple[VAE, dict[str, Any]]:
    """
    Load a file written by :func:`save_vae` (with ``torch.load(weights_only=True)``).

    :param path: the checkpoint file
    :param device: device to put the model (and the loaded tensors) on
    :return: (model, checkpoint dict with keys ``format``, ``class``, ``config``,
        ``state_dict``, ``optimizer`` (an optimizer state dict or None) and ``extra``)
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"VAE checkpoint {path} does not exist")
    try:
        checkpoint = torch.load(path, map_location=device, weights_only=True)
    except Exception as e:
        raise ValueError(
            f"{path} is not a sb3_skewfit VAE checkpoint (corrupt or truncated): {_one_line(e)}"
        ) from e
    found = checkpoint.get("format") if isinstance(checkpoint, dict) else type(checkpoint).__name__
    if found != CHECKPOINT_FORMAT:
        raise ValueError(
            f"{path} is not a sb3_skewfit VAE checkpoint: format {found!r}, expected "
            f"{CHECKPOINT_FORMAT!r}"
        )
    missing = [k for k in ("class", "config", "state_dict") if k not in checkpoint]
    if missing:
        raise ValueError(f"{path} is an incomplete sb3_skewfit VAE checkpoint: no {missing}")
    class_name = checkpoint["class"]
    if class_name not in _VAE_CLASSES:
        raise ValueError(
            f"{path} holds an unknown VAE class {class_name!r}, known: "
            f"{', '.join(sorted(_VAE_CLASSES))}"
        )
    try:
        model = build_vae(class_name, checkpoint["config"])
        model.load_state_dict(checkpoint["state_dict"])
    except (TypeError, ValueError, RuntimeError) as e:
        raise ValueError(f"{path}: cannot rebuild {class_name} from it: {_one_line(e)}") from e
    return model.to(device), checkpoint
