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
with ``torch.load(weights_only=True)``; :func:`find_vae_checkpoint` finds the one saved with a
model.

Modules: :mod:`~sb3_skewfit.vae.base` (:class:`VAE`, the loss and the log density),
:mod:`~sb3_skewfit.vae.mlp`, :mod:`~sb3_skewfit.vae.conv`, :mod:`~sb3_skewfit.vae.checkpoint`
and :mod:`~sb3_skewfit.vae.precision` (the decoder dtype of :meth:`VAE.log_prob`).
"""

from sb3_skewfit.vae.base import (
    LOG_PROB_ESTIMATORS,
    VAE,
    ArrayLike,
    as_tensor,
    build_vae,
    check_input_shape,
    gaussian_kl,
)
from sb3_skewfit.vae.checkpoint import CHECKPOINT_FORMAT, find_vae_checkpoint, load_vae, save_vae
from sb3_skewfit.vae.conv import ConvVAE
from sb3_skewfit.vae.mlp import MlpVAE
from sb3_skewfit.vae.precision import LOG_PROB_PRECISIONS, native_bfloat16, resolve_precision

__all__ = [
    "CHECKPOINT_FORMAT",
    "LOG_PROB_ESTIMATORS",
    "LOG_PROB_PRECISIONS",
    "VAE",
    "ArrayLike",
    "ConvVAE",
    "MlpVAE",
    "as_tensor",
    "build_vae",
    "check_input_shape",
    "find_vae_checkpoint",
    "gaussian_kl",
    "load_vae",
    "native_bfloat16",
    "resolve_precision",
    "save_vae",
]
