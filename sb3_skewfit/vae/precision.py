"""Decoder precision of :meth:`~sb3_skewfit.vae.VAE.log_prob`: float32, bfloat16, or bfloat16 where
the device runs it natively."""

from __future__ import annotations

import torch

#: Decoder precisions accepted by :meth:`~sb3_skewfit.vae.VAE.log_prob` (see :func:`resolve_precision`).
LOG_PROB_PRECISIONS = ("float32", "bfloat16", "auto")


def native_bfloat16(device: torch.device | str) -> bool:
    """
    Whether ``device`` runs bfloat16 convolutions natively (and so faster than float32).

    CUDA: ``torch.cuda.is_bf16_supported()``. CPU: the AMX tile units (with oneDNN), where
    bfloat16 convolutions and matmuls run on the matrix units. AVX-512 BF16 alone does not count:
    there oneDNN runs bfloat16, but the ConvVAE's decoder was measured slower in it than in float32
    (benchmarks/RESULTS.md); on other CPUs bfloat16 is emulated. Anything else: False.

    :param device: the device
    """
    device = torch.device(device)
    try:
        if device.type == "cuda":
            return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
        if device.type == "cpu":
            return bool(torch.backends.mkldnn.is_available() and torch.cpu._is_amx_tile_supported())
    except (AttributeError, RuntimeError):  # private CPU feature check missing in this torch build
        return False
    return False


def resolve_precision(precision: str, device: torch.device | str) -> torch.dtype:
    """
    The decoder dtype of :meth:`~sb3_skewfit.vae.VAE.log_prob` for a precision name.

    :param precision: ``"float32"``; ``"bfloat16"``; or ``"auto"``: bfloat16 where the device
        runs it natively (:func:`native_bfloat16`), float32 elsewhere
    :param device: the model's device
    """
    if precision not in LOG_PROB_PRECISIONS:
        raise ValueError(f"precision must be one of {LOG_PROB_PRECISIONS}, got {precision!r}")
    if precision == "auto":
        return torch.bfloat16 if native_bfloat16(device) else torch.float32
    return torch.float32 if precision == "float32" else torch.bfloat16
