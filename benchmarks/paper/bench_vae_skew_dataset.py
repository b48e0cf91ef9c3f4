"""App. B.2: a VAE trained on an imbalanced Visual Door dataset, with and without Skew-Fit.

Two experiments of the paper, one command each:

- ``table1`` (Table 1, Fig. 7): three ConvVAEs, evaluated by their negative log-likelihood on a
  uniform dataset of door images: MLE on uniform door images (the oracle), Skew-Fit on the
  imbalanced dataset, and MLE on the imbalanced dataset. The paper: 20175.4 / 20175.9 / 20178.03.
- ``fig11`` (Fig. 11): gradient variance, averaged over the parameters, over the last epoch of VAE
  training on the imbalanced data: Skew-Fit with SIR (batches drawn from p_skewed), Skew-Fit with
  importance sampling (uniform batches, each sample's loss weighted by p_skewed / uniform) and MLE,
  for several alpha. The paper: IS explodes for large |alpha| (numerically unstable below -1), SIR
  stays close to MLE.

Data (App. B.2): the imbalanced dataset is the observations of a random policy in
``SkewFit/VisualDoor-v0`` (mostly closed door); the uniform dataset is the env's goal images, hand
position and door angle drawn uniformly (``generate_goal_set``), a training set and a separate
test set. The model is the package's visual VAE: ConvVAE (App. C.5), latent 16, beta 1, Adam 1e-3,
batches of 64. Skew-Fit recomputes log q of every training image (IWAE, N = 10, App. C.1) every
``--refresh-every`` batches and draws batches with weight q^alpha (Eq. 3, SIR); its first
``--refresh-every`` batches are MLE, since log q needs a model. The NLL is -log q on the test set,
IWAE with ``--eval-samples`` latents, in nats per image under the ConvVAE's Gaussian decoder in its
normalised pixel space (the paper's NLL is a different pixel likelihood and scale: compare the
ordering, not the value).

Usage: python benchmarks/paper/bench_vae_skew_dataset.py table1 [--batches 1500] [--seeds 0 1] [--alpha -0.5]
       python benchmarks/paper/bench_vae_skew_dataset.py fig11 [--alphas -0.25 -0.5 -1 -1.5 -2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import torch as th

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit

RESULTS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "results")  # benchmarks/results
IMAGES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "docs", "images")

OPEN_ANGLE = 0.05  # rad: a frame shows an open door above this


def datasets(
    n_imbalanced: int, n_uniform: int, n_test: int, seed: int = 0, open_fraction: float | None = None
) -> dict[str, np.ndarray]:
    """Random-policy frames (imbalanced) and uniform goal images (train, test), with door angles.

    ``open_fraction``: keep every closed-door frame of the ``n_imbalanced`` rendered and only as many
    open-door frames (angle > OPEN_ANGLE, the first ones) as make that fraction of the dataset,
    for a dataset as imbalanced as the paper's ("most images closed"); None keeps them all.
    """
    import gymnasium as gym
    from bench_vae_latents import door_frames

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit.envs.goal_sets import generate_goal_set

    frames, states = door_frames(n_imbalanced, seed)
    if open_fraction is not None:
        is_open = states[:, 3] > OPEN_ANGLE
        n_open = round(float(open_fraction) * int((~is_open).sum()) / (1.0 - open_fraction))
        if n_open > is_open.sum():
            raise ValueError(
                f"--open-fraction {open_fraction:g} needs {n_open} open-door frames, "
                f"{int(is_open.sum())} were rendered: raise --imbalanced"
            )
        keep = np.flatnonzero(~is_open | (np.cumsum(is_open) <= n_open))
        frames, states = frames[keep], states[keep]
    env = gym.make("SkewFit/VisualDoor-v0")
    train = generate_goal_set(env, n_uniform, seed=seed + 1000)
    test = generate_goal_set(env, n_test, seed=seed + 2000)
    env.close()
    return {
        "imbalanced": frames,
        "imbalanced_angle": states[:, 3],
        "uniform": train.images,
        "uniform_angle": train.states[:, 3],
        "test": test.images,
        "test_angle": test.states[:, 3],
    }


def per_sample_loss(vae, x: th.Tensor) -> th.Tensor:
    """The beta-VAE loss of each sample (what ``vae.loss`` averages), for importance weighting."""
    terms = vae.sample_losses(x)
    return terms["recon"] + vae.beta * terms["kl"]


def skew_probabilities(vae, data: th.Tensor, alpha: float) -> np.ndarray:
    from sb3_skewfit.skew import skew_weights

    vae.eval()
    log_q = vae.log_prob(data, n_samples=10).numpy().astype(np.float64)
    vae.train()
    return skew_weights(log_q, alpha)


def train(
    vae,
    data: th.Tensor,
    batches: int,
    method: str,
    alpha: float,
    refresh_every: int,
    rng: np.random.Generator,
    record_last: int = 0,
    batch_size: int = 64,
    optimizer=None,
    warmup: bool = True,
) -> dict[str, float]:
    """Train ``vae`` on ``data`` by ``mle``, ``sir`` or ``is``; the gradient variance of the last ``record_last`` batches."""
    optimizer = optimizer or th.optim.Adam(vae.parameters(), lr=1e-3)
    n = len(data)
    p = None
    grads = []
    max_weight = 1.0
    for b in range(batches):
        if method != "mle" and b % refresh_every == 0 and (b > 0 or not warmup):
            p = skew_probabilities(vae, data, alpha)
            max_weight = max(max_weight, float(p.max() * n))
        if method == "sir" and p is not None:
            idx = rng.choice(n, size=batch_size, p=p)
            loss = vae.loss(data[idx])["loss"]
        elif method == "mix" and p is not None:  # Alg. 2 l. 29-30, the package's default: half uniform
            half = batch_size // 2
            idx = np.concatenate([rng.integers(0, n, size=half), rng.choice(n, size=batch_size - half, p=p)])
            loss = vae.loss(data[idx])["loss"]
        elif method == "is" and p is not None:
            idx = rng.integers(0, n, size=batch_size)
            weights = th.as_tensor(p[idx] * n, dtype=th.float32)  # p_skewed / uniform
            loss = (weights * per_sample_loss(vae, data[idx])).mean()
        else:
            idx = rng.integers(0, n, size=batch_size)
            loss = vae.loss(data[idx])["loss"]
        optimizer.zero_grad()
        loss.backward()
        if b >= batches - record_last:
            grads.append(th.cat([q.grad.reshape(-1) for q in vae.parameters() if q.grad is not None]).numpy().copy())
        optimizer.step()
    out = {"max_weight_ratio": max_weight}
    if grads:
        g = np.stack(grads).astype(np.float64)
        out["grad_variance"] = float(g.var(axis=0).mean()) if np.isfinite(g).all() else float("inf")
        out["finite"] = bool(np.isfinite(g).all())
    return out


def nll(vae, images: np.ndarray, n_samples: int) -> np.ndarray:
    vae.eval()
    return -vae.log_prob(th.as_tensor(images), n_samples=n_samples).numpy().astype(np.float64)


# ------------------------------------------------------------------------------------- Table 1
TABLE1 = {
    "mle_uniform": ("MLE on uniform (oracle)", "uniform", "mle"),
    "skewfit_imbalanced": ("Skew-Fit on imbalanced", "imbalanced", "sir"),
    "skewfit_mix_imbalanced": (
        "Skew-Fit on imbalanced, batches half uniform (Alg. 2 l. 29-30, the package's default)",
        "imbalanced",
        "mix",
    ),
    "mle_imbalanced": ("MLE on imbalanced", "imbalanced", "mle"),
}
PAPER_TABLE1 = {
    "mle_uniform": 20175.4,
    "skewfit_imbalanced": 20175.9,
    "skewfit_mix_imbalanced": "-",
    "mle_imbalanced": 20178.03,
}


def table1_run(key: str, seed: int, data: dict[str, np.ndarray], args_dict: dict) -> dict:
    from sb3_skewfit.vae import ConvVAE

    th.set_num_threads(1)
    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    _, dataset, method = TABLE1[key]
    vae = ConvVAE(latent_dim=16, beta=1.0)
    start = time.perf_counter()
    stats = train(
        vae, th.as_tensor(data[dataset]), args_dict["batches"], method, args_dict["alpha"], args_dict["refresh_every"], rng
    )
    test_nll = nll(vae, data["test"], args_dict["eval_samples"])
    is_open = data["test_angle"] > OPEN_ANGLE
    samples = goal_samples(vae, 256, seed)
    angles = nearest_angles(samples, data["uniform"], data["uniform_angle"])
    return {
        "key": key,
        "seed": seed,
        "nll": float(test_nll.mean()),
        "nll_open": float(test_nll[is_open].mean()),
        "nll_closed": float(test_nll[~is_open].mean()),
        "seconds": time.perf_counter() - start,
        "sample_angle_std": float(angles.std()),
        "sample_open_fraction": float((angles > OPEN_ANGLE).mean()),
        "samples": samples[:10].tolist(),
        **stats,
    }


def goal_samples(vae, n: int, seed: int) -> np.ndarray:
    """Goals the VAE proposes (App. B.3): decoded z ~ N(0, I), as uint8 frames."""
    vae.eval()
    generator = th.Generator().manual_seed(seed)
    frames = vae.sample(n, noise=False, generator=generator).numpy()
    return np.clip(np.rint(frames), 0, 255).astype(np.uint8)


def nearest_angles(samples: np.ndarray, images: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """``angles[i]`` of each sample's nearest image ``images[i]`` (pixel L2): the door angle (or any
    per-image state) a proposed goal shows."""
    a = samples.reshape(len(samples), -1).astype(np.float32)
    b = images.reshape(len(images), -1).astype(np.float32)
    d = (a * a).sum(1)[:, None] - 2.0 * a @ b.T + (b * b).sum(1)[None, :]
    return angles[d.argmin(axis=1)]


def dataset_suffix(open_fraction: float | None) -> str:
    """The file-name suffix of one Table 1 dataset: ``""`` (the random policy's frames) or ``_open<f>``."""
    return "" if open_fraction is None else f"_open{open_fraction:g}"


def table1_json_path(open_fraction: float | None) -> str:
    """The raw results of one Table 1 dataset: ``vae_skew_table1[_open<f>].json`` in benchmarks/results."""
    return os.path.join(RESULTS, f"vae_skew_table1{dataset_suffix(open_fraction)}.json")


def table1(args) -> list[str]:
    """Train the VAEs of Table 1 (``args.methods`` x ``args.seeds``), save the raw results, report them."""
    json_path = table1_json_path(args.open_fraction)
    if args.report_only:
        return table1_report(json_path)
    data = datasets(args.imbalanced, args.uniform, args.test, seed=0, open_fraction=args.open_fraction)
    runs = [(k, s) for s in args.seeds for k in args.methods]
    kept = []  # the (VAE, seed) runs of an earlier invocation with the same settings that this one does not redo
    if os.path.isfile(json_path):
        with open(json_path) as f:
            earlier = json.load(f)
        same = all(
            earlier["args"].get(k) == getattr(args, k)
            for k in ("batches", "alpha", "refresh_every", "imbalanced", "uniform", "test", "eval_samples", "open_fraction")
        )
        kept = [r for r in earlier["results"] if same and (r["key"], r["seed"]) not in runs]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = kept + list(pool.map(table1_run, *zip(*runs, strict=False), [data] * len(runs), [vars(args)] * len(runs)))
    # Goal samples live beside the JSON (binary): those of kept runs come from the earlier file.
    samples_path = json_path.replace(".json", "_samples.npz")
    samples = dict(np.load(samples_path)) if kept and os.path.isfile(samples_path) else {}
    for r in results:
        if "samples" in r:
            samples[f"{r['key']}_seed{r['seed']}"] = np.asarray(r.pop("samples"), dtype=np.uint8)
    np.savez_compressed(samples_path, **samples)
    grid_seed = min(r["seed"] for r in results)
    shown = [k for k in TABLE1 if f"{k}_seed{grid_seed}" in samples]
    save_goal_grid([samples[f"{k}_seed{grid_seed}"] for k in shown], table1_grid_path(args.open_fraction))
    earlier_commands = earlier.get("data", {}).get("commands", []) if kept else []
    summary = {
        "commands": [c for c in earlier_commands if c] + [command_line(sys.argv[1:])],
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch {th.__version__} (CPU, "
        f"1 thread per run, {args.jobs} runs at a time)",
        "imbalanced_size": len(data["imbalanced"]),
        "imbalanced_open_fraction": float((data["imbalanced_angle"] > OPEN_ANGLE).mean()),
        "test_open_fraction": float((data["test_angle"] > OPEN_ANGLE).mean()),
        "uniform_angle_std": float(data["uniform_angle"].std()),
        "grid_seed": grid_seed,
    }
    with open(json_path, "w") as f:
        json.dump({"args": vars(args), "data": summary, "results": results}, f, indent=1)
    return table1_report(json_path)


def table1_grid_path(open_fraction: float | None) -> str:
    return os.path.join(IMAGES, f"vae_skew_goal_samples{dataset_suffix(open_fraction)}.png")


# The paper's ordering (oracle < Skew-Fit < MLE on imbalanced), one difference of NLLs per pair.
TABLE1_COMPARISONS = [
    ("skewfit_imbalanced", "mle_imbalanced"),
    ("skewfit_mix_imbalanced", "mle_imbalanced"),
    ("mle_uniform", "skewfit_imbalanced"),
    ("mle_uniform", "skewfit_mix_imbalanced"),
]


def table1_report(json_path: str) -> list[str]:
    """The Markdown report of Table 1 and of Fig. 12 on its dataset, built from the raw results alone.

    Each table between ``<!-- name -->`` and ``<!-- /name -->`` markers, so a docs page includes it.
    Over seeds: mean, sample std, 95% t interval, n (:mod:`sb3_skewfit.statistics`).
    """
    from sb3_skewfit.statistics import compare_arms, format_comparison, format_summary, seed_summary

    with open(json_path) as f:
        raw = json.load(f)
    args, data, results = raw["args"], raw["data"], raw["results"]
    by_vae = {key: [r for r in results if r["key"] == key] for key in TABLE1}
    by_vae = {key: sorted(rs, key=lambda r: r["seed"]) for key, rs in by_vae.items() if rs}
    seeds = sorted({r["seed"] for r in results})

    def cell(rs: list[dict], k: str, digits: int = 1) -> str:
        s = seed_summary([r[k] for r in rs])
        return f"{s['mean']:.{digits}f}" if s["n"] < 2 else f"{s['mean']:.{digits}f} ± {s['std']:.{digits}f}"

    lines = [
        "# Table 1: NLL on uniform Visual Door images of VAEs trained on uniform and imbalanced data",
        "",
        "Commands: " + "; ".join(f"`{c}`" for c in data["commands"]),
        "",
        f"Machine: {data['machine']}.",
        "",
        f"Data: {data['imbalanced_size']} random-policy frames (door open > {OPEN_ANGLE} rad in "
        f"{100 * data['imbalanced_open_fraction']:.0f}%), {args['uniform']} uniform training images, {args['test']} "
        f"uniform test images ({100 * data['test_open_fraction']:.0f}% open). ConvVAE latent 16, beta 1, "
        f"{args['batches']} batches of 64. Skew-Fit: alpha = {args['alpha']}, log q by IWAE N = 10 every "
        f"{args['refresh_every']} batches, SIR batches. NLL: IWAE N = {args['eval_samples']} on the test images, nats "
        f"per image (Gaussian decoder, normalised pixels). Seeds {', '.join(map(str, seeds))}: the mean ± the sample std "
        "[95% t interval of the mean] (n seeds); the open- and closed-door columns give mean ± sample std.",
        "",
        "<!-- nll -->",
        "| VAE | NLL (test, uniform) | NLL, open-door images | NLL, closed-door images | per seed | paper (Table 1) |",
        "|---|---|---|---|---|---|",
    ]
    for key, rs in by_vae.items():
        lines.append(
            f"| {TABLE1[key][0]} | {format_summary(seed_summary([r['nll'] for r in rs]), digits=1)} | "
            f"{cell(rs, 'nll_open')} | {cell(rs, 'nll_closed')} | "
            + ", ".join(f"{r['nll']:.1f}" for r in rs)
            + f" | {PAPER_TABLE1[key]} |"
        )
    lines += [
        "",
        "The paper's ordering, pair by pair: the difference of mean test NLLs (negative: the first VAE is better), "
        "its Welch 95% interval and Welch's t-test.",
        "",
        "| first VAE | second VAE | NLL difference |",
        "|---|---|---|",
    ]
    for a, b in TABLE1_COMPARISONS:
        if a in by_vae and b in by_vae:
            comparison = compare_arms([r["nll"] for r in by_vae[a]], [r["nll"] for r in by_vae[b]])
            lines.append(f"| {TABLE1[a][0]} | {TABLE1[b][0]} | {format_comparison(comparison, digits=1)} |")
    lines += [
        "<!-- /nll -->",
        "",
        "Goals each VAE proposes (App. B.3, Fig. 12 on this dataset): 256 decoded prior samples z ~ N(0, I) per VAE, "
        "each read as the door angle of its nearest uniform training image (pixel L2). The uniform images' angles "
        f"have std {data['uniform_angle_std']:.3f} rad.",
        "",
        "<!-- goals -->",
        "| VAE | door angle std of its goals, rad | goals showing an open door |",
        "|---|---|---|",
    ]
    for key, rs in by_vae.items():
        lines.append(
            f"| {TABLE1[key][0]} | {format_summary(seed_summary([r['sample_angle_std'] for r in rs]))} | "
            f"{cell(rs, 'sample_open_fraction', digits=2)} |"
        )
    grid = os.path.basename(table1_grid_path(args.get("open_fraction")))
    lines += [
        "<!-- /goals -->",
        "",
        f"![Goal samples of seed {data['grid_seed']}, one row per VAE: {'; '.join(TABLE1[k][0] for k in by_vae)}]"
        f"(../../docs/images/{grid})",
        "",
    ]
    return lines


def save_goal_grid(rows: list[np.ndarray], path: str) -> None:
    import cv2

    from sb3_skewfit.callbacks import image_grid

    grid = image_grid(rows)
    grid = cv2.resize(grid, (grid.shape[1] * 2, grid.shape[0] * 2), interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(path, cv2.cvtColor(grid, cv2.COLOR_RGB2BGR))


# ------------------------------------------------------------------------------------- Fig. 11
FIG11_LABELS = {"mle": "MLE", "sir": "Skew-Fit, SIR", "is": "Skew-Fit, IS"}


def fig11_run(method: str, alpha: float, data: dict[str, np.ndarray], args_dict: dict, state: dict) -> dict:
    from sb3_skewfit.vae import ConvVAE

    th.set_num_threads(1)
    seed = args_dict["seed"]
    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    vae = ConvVAE(latent_dim=16, beta=1.0)
    vae.load_state_dict(state)  # the shared MLE-pretrained model
    start = time.perf_counter()
    stats = train(
        vae,
        th.as_tensor(data["imbalanced"]),
        args_dict["batches"],
        method,
        alpha,
        args_dict["refresh_every"],
        rng,
        record_last=args_dict["epoch"],
        warmup=False,
    )
    return {"method": method, "alpha": alpha, "seconds": time.perf_counter() - start, **stats}


def fig11(args) -> list[str]:
    from sb3_skewfit.vae import ConvVAE

    th.set_num_threads(1)
    data = datasets(args.imbalanced, 1, 1, seed=0)
    th.manual_seed(args.seed)
    vae = ConvVAE(latent_dim=16, beta=1.0)
    train(
        vae, th.as_tensor(data["imbalanced"]), args.pretrain, "mle", 0.0, args.refresh_every, np.random.default_rng(args.seed)
    )
    state = {k: v.clone() for k, v in vae.state_dict().items()}
    runs = [("mle", 0.0)] + [(m, a) for a in args.alphas for m in ("sir", "is")]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(
            pool.map(fig11_run, *zip(*runs, strict=False), [data] * len(runs), [vars(args)] * len(runs), [state] * len(runs))
        )
    mle = results[0]["grad_variance"]
    lines = [
        "# Fig. 11: gradient variance of VAE training on imbalanced Visual Door data (SIR vs IS vs MLE)",
        "",
        f"Command: `{command_line(sys.argv[1:])}`",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch {th.__version__} (CPU, "
        f"1 thread per run).",
        "",
        f"{args.imbalanced} random-policy frames; one ConvVAE (latent 16, beta 1) pretrained by MLE for {args.pretrain} "
        f"batches of 64, then each method continues from it for {args.batches} batches (log q by IWAE N = 10 every "
        f"{args.refresh_every}). Gradient variance: the variance over the last {args.epoch} batches (the last epoch) "
        "of each parameter's gradient, averaged over the parameters. Max weight ratio: the largest p_skewed / uniform "
        "seen (the largest IS weight).",
        "",
        "| method | alpha | gradient variance | / MLE | max weight ratio |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        ratio = r["grad_variance"] / mle if np.isfinite(r["grad_variance"]) else float("inf")
        lines.append(
            f"| {FIG11_LABELS[r['method']]} | "
            f"{r['alpha'] if r['method'] != 'mle' else '-'} | {r['grad_variance']:.3g} | {ratio:.3g} | "
            f"{r['max_weight_ratio']:.3g} |"
        )
    figure = os.path.join(IMAGES, "vae_skew_fig11.png")
    plot_fig11(results, figure)
    lines += ["", "![Gradient variance against alpha](../../docs/images/vae_skew_fig11.png)", ""]
    json_path = os.path.join(RESULTS, "vae_skew_fig11.json")
    with open(json_path, "w") as f:
        json.dump({"args": vars(args), "results": results}, f, indent=1)
    return lines


def plot_fig11(results: list[dict], path: str) -> None:
    """Gradient variance against alpha, log scale: SIR and IS lines, MLE as a horizontal line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for method in ("sir", "is"):
        rs = sorted((r for r in results if r["method"] == method), key=lambda r: -r["alpha"])
        ax.plot([r["alpha"] for r in rs], [r["grad_variance"] for r in rs], "o-", label=FIG11_LABELS[method])
    ax.axhline(next(r["grad_variance"] for r in results if r["method"] == "mle"), color="k", ls="--", label="MLE")
    ax.set_yscale("log")
    ax.invert_xaxis()
    ax.set_xlabel("alpha")
    ax.set_ylabel("gradient variance (last epoch)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="experiment", required=True)
    t1 = sub.add_parser("table1", help="Table 1: NLL on uniform door images")
    t1.add_argument("--batches", type=int, default=1500)
    t1.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    t1.add_argument("--alpha", type=float, default=-0.5, help="Skew-Fit's alpha (not given for Table 1; Table 3's door value)")
    t1.add_argument("--refresh-every", type=int, default=250)
    t1.add_argument("--imbalanced", type=int, default=3000)
    t1.add_argument(
        "--open-fraction", type=float, default=None, help="drop open-door frames until this fraction is open (paper: a few %%)"
    )
    t1.add_argument("--uniform", type=int, default=3000)
    t1.add_argument("--test", type=int, default=1000)
    t1.add_argument("--eval-samples", type=int, default=100)
    t1.add_argument(
        "--methods",
        nargs="+",
        choices=list(TABLE1),
        default=list(TABLE1),
        help="VAEs to train; the runs not redone here are kept from the earlier raw results with the same settings",
    )
    t1.add_argument("--jobs", type=int, default=2)
    t1.add_argument(
        "--report-only",
        action="store_true",
        help="train nothing: rebuild the report from the raw results in benchmarks/results/vae_skew_table1*.json",
    )
    f11 = sub.add_parser("fig11", help="Fig. 11: gradient variance of SIR, IS and MLE")
    f11.add_argument("--alphas", type=float, nargs="+", default=[-0.25, -0.5, -1.0, -1.5, -2.0])
    f11.add_argument("--pretrain", type=int, default=1000)
    f11.add_argument("--batches", type=int, default=200)
    f11.add_argument("--epoch", type=int, default=47, help="batches of the last epoch (3000 frames / 64)")
    f11.add_argument("--refresh-every", type=int, default=100)
    f11.add_argument("--imbalanced", type=int, default=3000)
    f11.add_argument("--seed", type=int, default=0)
    f11.add_argument("--jobs", type=int, default=2)
    for p in (t1, f11):
        add_output_args(p)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    lines = table1(args) if args.experiment == "table1" else fig11(args)
    emit(lines, args)


if __name__ == "__main__":
    main()
