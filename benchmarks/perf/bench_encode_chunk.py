"""Encoder means of stored frames by chunk size: the re-encoding half of a pixel refresh.

Every refresh of a latent frame buffer re-encodes every distinct stored frame with the current
VAE (``LatentSkewFitReplayBuffer.reencode``, through :meth:`VAE.encode_mean`), so the latent
rewards stay exact. This times ``ConvVAE.encode_mean`` on ``--frames`` uint8 48x48x3 frames for
each ``--chunk-sizes`` value (inputs per encoder call) and each ``--threads`` value, the sizes
interleaved within each repeat, and reports the best and the median of ``--repeats`` runs, the
frames per second and the ratio to the largest size (the encoder chunk of the GPU default). The
frames are uniform noise and the VAE untrained: the cost of a convolution does not depend on the
values. The means of every size are checked equal to the first size's.

Usage: python benchmarks/perf/bench_encode_chunk.py [--frames 8192] [--chunk-sizes 64 128 256 512 1024 2048]
    [--threads 1 2] [--repeats 5] [--out FILE [--append]]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import torch as th

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit, machine

from sb3_skewfit.vae import ConvVAE


def time_sizes(vae: ConvVAE, frames: th.Tensor, sizes: list[int], repeats: int) -> dict[int, list[float]]:
    """Seconds of ``encode_mean`` over all ``frames`` for each chunk size, ``repeats`` times, interleaved."""
    vae.encode_mean(frames[:256], chunk_size=256)  # warm-up (oneDNN primitive creation)
    times: dict[int, list[float]] = {size: [] for size in sizes}
    for _ in range(repeats):
        for size in sizes:
            start = time.perf_counter()
            vae.encode_mean(frames, chunk_size=size)
            times[size].append(time.perf_counter() - start)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=8192, help="frames encoded per timing (default 8192)")
    parser.add_argument("--chunk-sizes", type=int, nargs="+", default=[64, 128, 256, 512, 1024, 2048])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=5, help="timed runs of each size (default 5)")
    parser.add_argument("--latent-dim", type=int, default=16)
    add_output_args(parser)
    args = parser.parse_args()
    if args.frames < 1 or args.repeats < 1 or min(args.chunk_sizes) < 1 or min(args.threads) < 1:
        parser.error("--frames, --repeats, --chunk-sizes and --threads must be positive")

    th.manual_seed(0)
    vae = ConvVAE(latent_dim=args.latent_dim)
    vae.requires_grad_(False)
    frames = th.randint(0, 256, (args.frames, 48, 48, 3), dtype=th.uint8)
    reference = vae.encode_mean(frames, chunk_size=args.chunk_sizes[0])
    max_diff = max(float((vae.encode_mean(frames, chunk_size=s) - reference).abs().max()) for s in args.chunk_sizes)

    largest = max(args.chunk_sizes)
    lines = [
        "```bash",
        command_line(None),
        "```",
        "",
        f"Machine: {machine()}. torch {th.__version__}. {args.frames:,} uint8 48x48x3 frames, untrained ConvVAE "
        f"(latent {args.latent_dim}), {args.repeats} interleaved runs per size; the ratio is to chunk {largest:,}.",
        f"Check: max |mu - mu(chunk {args.chunk_sizes[0]})| over all sizes = {max_diff:.2e}.",
        "",
        f"| threads | chunk | best, s | median, s | frames/s (best) | vs chunk {largest} |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for threads in args.threads:
        th.set_num_threads(threads)
        times = time_sizes(vae, frames, args.chunk_sizes, args.repeats)
        base = min(times[largest])
        for size in args.chunk_sizes:
            best, median = min(times[size]), float(np.median(times[size]))
            lines.append(
                f"| {threads} | {size:,} | {best:.3f} | {median:.3f} | {args.frames / best:,.0f} | {base / best:.2f}x |"
            )
    emit(lines, args)


if __name__ == "__main__":
    main()
