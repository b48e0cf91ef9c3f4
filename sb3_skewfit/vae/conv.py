"""The beta-VAE over 48x48x3 images, :class:`ConvVAE` (App. C.5), and the sub-pixel form of its last
deconvolution that :meth:`~sb3_skewfit.vae.VAE.log_prob` runs."""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any, cast

import torch
from torch import nn

from sb3_skewfit.vae.base import VAE, ArrayLike, as_tensor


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

    The default is beta = 1 with the sum, a deviation from Table 3 (named in the zoo configs): on
    the scenes of this package Table 3's beta = 20 collapses the posterior with either reduction.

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
    # encode_mean on CPU: 2x faster than 2048 frames per call on 1 and 2 threads (docs/measurements.md,
    # "Re-encoding the stored frames: the encoder's chunk on CPU").
    cpu_encode_chunk_size = 256

    def __init__(
        self,
        image_shape: Sequence[int] = (48, 48, 3),
        latent_dim: int = 16,
        # Not Table 3's 20: on random-exploration door frames beta = 20 leaves every latent unused
        # and beta = 1 most of them active (benchmarks/RESULTS.md, "The VAE's latents").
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
                f"image_shape must be (48, 48, 3): the App. C.5 architecture supports 48x48x3 " f"images only, got {shape}"
            )
        self.image_shape = shape
        self.input_shape = shape
        channels = shape[2]
        self.encoder = nn.Sequential(
            nn.Conv2d(channels, 16, kernel_size=5, stride=3),
            nn.ReLU(),  # 48 -> 15
            nn.Conv2d(16, 32, kernel_size=3, stride=2),
            nn.ReLU(),  # 15 -> 7
            nn.Conv2d(32, 64, kernel_size=3, stride=2),
            nn.ReLU(),  # 7 -> 3
            nn.Flatten(),
        )
        self.mu_head = nn.Linear(576, self.latent_dim)
        self.logvar_head = nn.Linear(576, self.latent_dim)
        self.decoder = nn.Sequential(
            nn.Linear(self.latent_dim, 576),
            nn.ReLU(),
            nn.Unflatten(1, (64, 3, 3)),
            nn.ConvTranspose2d(64, 32, kernel_size=3, stride=2),
            nn.ReLU(),  # 3 -> 7
            nn.ConvTranspose2d(32, 16, kernel_size=3, stride=2),
            nn.ReLU(),  # 7 -> 15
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
    def sample(self, n: int, noise: bool = False, generator: torch.Generator | None = None) -> torch.Tensor:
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
    the taps of that phase, flipped.

    ``forward`` returns shape (B, H / s, W / s, s, s, C): output pixel (s * j + rh, s * i + rw, c)
    is at [b, j, i, rh, rw, c].
    """

    body: nn.Sequential
    conv: nn.Conv2d
    dtype: torch.dtype
    stride: int
    channels: int

    # oneDNN runs the sub-pixel convolution much faster than the transposed one, whose 3 output
    # channels it handles poorly (benchmarks/RESULTS.md).
    def __init__(self, vae: ConvVAE, dtype: torch.dtype):
        super().__init__()
        # The type is checked below, with the layout.
        body, last = list(vae.decoder)[:-1], cast(nn.ConvTranspose2d, vae.decoder[-1])
        k, s = last.kernel_size[0], last.stride[0]
        height = vae.image_shape[0]
        taps = -(-k // s)
        if (
            not isinstance(last, nn.ConvTranspose2d)
            or last.padding != (0, 0)
            or height % s
            or height != s * ((height - k) // s + taps)
        ):
            raise ValueError("_SubPixelDecoder needs a last ConvTranspose2d without padding whose output fills s x s blocks")
        # Module.to takes memory_format at runtime; torch's overloads of it leave it out.
        self.body = copy.deepcopy(nn.Sequential(*body)).to(dtype).to(memory_format=torch.channels_last)  # type: ignore[call-overload]
        c_in, c_out = last.in_channels, last.out_channels
        w = last.weight.detach().new_zeros(c_in, c_out, s * taps, s * taps)
        w[:, :, :k, :k] = last.weight.detach()
        # (c_in, c_out, m_h, r_h, m_w, r_w) -> flip the taps -> (r_h, r_w, c_out, c_in, m_h, m_w)
        w = w.reshape(c_in, c_out, taps, s, taps, s).flip(2).flip(4).permute(3, 5, 1, 0, 2, 4)
        self.conv = nn.Conv2d(c_in, s * s * c_out, taps, padding=taps - 1)
        self.conv.weight.data = w.reshape(s * s * c_out, c_in, taps, taps).contiguous()
        assert self.conv.bias is not None and last.bias is not None  # both built with a bias
        self.conv.bias.data = last.bias.detach().repeat(s * s)
        self.conv.to(dtype).to(memory_format=torch.channels_last)  # type: ignore[call-overload]  # as above
        self.requires_grad_(False)
        self.dtype, self.stride, self.channels = dtype, s, c_out

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        y = self.conv(self.body(z.to(self.dtype)))  # (B, s * s * C, H / s, W / s)
        s = self.stride
        return y.permute(0, 2, 3, 1).reshape(*y.shape[:1], y.shape[2], y.shape[3], s, s, self.channels)
