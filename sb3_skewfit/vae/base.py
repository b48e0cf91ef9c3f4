"""The base class of the beta-VAE density models, :class:`VAE`: the beta-VAE loss, the encoder,
prior sampling and the importance-sampling log density of App. C.1, shared by every model.

A concrete model (:class:`~sb3_skewfit.vae.MlpVAE`, :class:`~sb3_skewfit.vae.ConvVAE`) provides
its networks, the map between the data space and its internal space, and its decoder variance.
Every concrete class registers itself by name, so a checkpoint can name the class to rebuild
(:func:`build_vae`).
"""

from __future__ import annotations

import abc
import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from sb3_skewfit.vae.precision import resolve_precision

ArrayLike = np.ndarray | torch.Tensor

#: Estimators accepted by :meth:`VAE.log_prob`.
LOG_PROB_ESTIMATORS = ("iwae", "elbo")

_LOG_2PI = math.log(2.0 * math.pi)
# Every concrete VAE class by name, so a checkpoint can name the class to rebuild.
_VAE_CLASSES: dict[str, type[VAE]] = {}


def as_tensor(
    x: ArrayLike, device: torch.device | str | None = None, dtype: torch.dtype | None = torch.float32
) -> torch.Tensor:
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


def _check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_float(name: str, value: Any, *, positive: bool = False, non_negative: bool = False) -> float:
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
    #: Inputs per encoder call of :meth:`encode_mean` on CPU when ``chunk_size`` is not given
    #: (``None``: ``8 * default_chunk_size``, as on other devices).
    cpu_encode_chunk_size: int | None = None
    #: Inputs per chunk of :meth:`log_prob` on CPU when ``chunk_size`` is not given (``None``:
    #: ``default_chunk_size``, as on other devices).
    cpu_chunk_size: int | None = None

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
            raise ValueError(f"min_logvar must be < max_logvar, got {self.min_logvar} >= {self.max_logvar}")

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
        :param chunk_size: inputs per encoder call (``None``: ``cpu_encode_chunk_size`` on CPU where
            set, else ``8 * default_chunk_size``)
        :return: shape (B, latent_dim), float32, on the model's device
        """
        if chunk_size is None:
            chunk_size = self._device_chunk_size(self.cpu_encode_chunk_size, 8 * self.default_chunk_size)
        step = _check_int("chunk_size", chunk_size, 1)
        if len(x) == 0:
            return torch.zeros(0, self.latent_dim, device=self.device)
        return torch.cat([self.encode(x[start : start + step])[0] for start in range(0, len(x), step)])

    def _device_chunk_size(self, cpu_size: int | None, default: int) -> int:
        """A method's default chunk: ``cpu_size`` where the model is on CPU and it is set, else ``default``."""
        return cpu_size if cpu_size is not None and self.device.type == "cpu" else default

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
    def sample(self, n: int, noise: bool = True, generator: torch.Generator | None = None) -> torch.Tensor:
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

    def log_prob(
        self,
        x: ArrayLike,
        n_samples: int = 10,
        estimator: str = "iwae",
        chunk_size: int | None = None,
        *,
        eps: torch.Tensor | None = None,
        generator: torch.Generator | None = None,
        precision: str = "float32",
    ) -> torch.Tensor:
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
            :func:`~sb3_skewfit.vae.resolve_precision`). benchmarks/RESULTS.md measures speed and error.
        :return: shape (B,), float32, on the model's device
        """
        n_samples = _check_int("n_samples", n_samples, 1)
        squared_error = self._squared_error_fn(resolve_precision(precision, self.device))
        if estimator not in LOG_PROB_ESTIMATORS:
            raise ValueError(f"estimator must be one of {LOG_PROB_ESTIMATORS}, got {estimator!r}")
        if chunk_size is None:
            # On CPU smaller decoder batches stay in cache (ConvVAE: 2x faster at 32 than 256).
            chunk_size = self._device_chunk_size(self.cpu_chunk_size, self.default_chunk_size)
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
                    chunk_eps = torch.randn(n_samples, stop - start, self.latent_dim, device=self.device, generator=generator)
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


def build_vae(class_name: str, config: dict[str, Any]) -> VAE:
    """
    Build a VAE from its class name and :meth:`VAE.config`.

    :param class_name: name of a :class:`VAE` subclass, e.g. ``"MlpVAE"``
    :param config: constructor keyword arguments
    """
    if class_name not in _VAE_CLASSES:
        raise ValueError(f"unknown VAE class {class_name!r}, known: {', '.join(sorted(_VAE_CLASSES))}")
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
