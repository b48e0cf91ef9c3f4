"""Can a refresh reuse the log q of an older VAE? p_skewed from stale estimates, on trained runs.

A refresh that estimates log q for only M of the N stored states (``density_candidates``) needs a
value for the others. This script measures, on the replay buffer and VAEs of finished Skew-Fit
sweep runs, how far p_skewed moves when those values come from

- ``stale``: the log q every stored state had under the run's VAE ``--age`` steps before its end
  (the same states, an older model: the worst case of a refresh that re-estimates M states per
  refresh in rotation, N / M refreshes apart);
- ``M fresh, rest stale``: M states re-estimated under the final VAE, the others keeping the older
  model's estimate (a rotation whose stale states are all as old as ``--age``);
- the same with the stale estimates shifted by the mean change of the M re-estimated ones;
- ``M fresh, k = 1``: the others get their nearest candidate's log q in the buffer's achieved-goal
  space (latents from pixels; ``density_neighbors=1``, the long pixel runs' setting);
- ``M fresh only``: p_skewed over the M candidates alone (``density_candidates`` without neighbours);
- ``M by the older p_skewed, k = 1``: the M candidates drawn (without replacement) from half the
  uniform distribution and half the older VAE's p_skewed, so that the states the skew weighs most
  get their own estimate, the others their nearest candidate's;
- ``M by the older M-candidate p_skewed, k = 1``: the same as the buffer does it
  (``density_candidate_skew=0.5``, the buffers' own ``draw_density_candidates``), the older
  p_skewed itself from an M-candidate, k = 1 refresh of the older VAE (its imputation in the final
  VAE's latents);
- ``every state, N = n`` (``--fewer-samples``): every state estimated by the final VAE with fewer
  importance samples (IWAE N = n; n = 1 is the ELBO), which at N = 10 / n times the states costs as
  much as M = n / 10 of them at N = 10;

against the full refresh of the final VAE (every state estimated, IWAE with the run's N), and
against a second full refresh of the same VAE: the estimator's own noise, the level to meet. Each
variant's p_skewed is the exact distribution SIR draws from (no sampling noise), binned by the
true state of each stored state: on a visual task the task object's coordinates (door angle, 20
bins; puck xy / cube yz, 8 x 8) of its nearest (pixel L2) reference image with a known state
(``bench_goal_proposals.reference_set``), on a state task the stored state itself (8 bins per
coordinate). Reported at the run's own alpha and at the alpha whose p_skewed has ESS
``--spread-ess`` of the states under the first full refresh.

Each M-candidate variant is drawn ``--draws`` times independently (a row per draw), so that the
spread of one candidate draw shows beside the spread of the runs.

``--summarize REPORT ...`` reads reports this script wrote and gives, per way of building p_skewed,
the range over their rows (runs x draws) of its TV and of that TV as a multiple of the run's
"full (again)", and the mean of that multiple.

Usage: python benchmarks/perf/bench_refresh_staleness.py --sweep /work/sweeps/visual_door_table2 \\
    --runs sac_SkewFit-VisualDoor-v0_default_default_seed0 --age 5000 --candidates 5000 10000
       python benchmarks/perf/bench_refresh_staleness.py --summarize benchmarks/results/refresh_candidates/*_staleness.md
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "paper"))  # its helpers
from _report import add_output_args, command_line, emit, machine
from bench_goal_proposals import OBJECT_DIMS, reference_set
from bench_refresh_candidates import alpha_for_ess, state_cells
from bench_vae_skew_dataset import nearest_angles


def run_paths(run_dir: str) -> tuple[str, str, str, int]:
    """(env id, final VAE, final replay buffer, final step) of a finished sweep run."""
    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint
    from sb3_skewfit.zoo.sweep.runs import experiment_folders, read_result

    result = read_result(run_dir)
    if result is None:
        raise SystemExit(f"{run_dir} is not a finished sweep run: pick one whose sweep wrote result.json")
    env_id, algo = result["spec"]["env"], result["spec"]["algo"]
    folder = experiment_folders(run_dir, algo)[-1]
    model = os.path.join(folder, env_id.replace("/", "-") + ".zip")
    buffer = os.path.join(folder, "replay_buffer.pkl")
    if not os.path.isfile(buffer):
        raise SystemExit(f"{folder} has no replay_buffer.pkl: the run was trained without --save-replay-buffer")
    return env_id, find_vae_checkpoint(model), buffer, int(result["final"]["num_timesteps"])


def older_vae(run_dir: str, final_steps: int, age: int) -> tuple[str, int]:
    """The newest VAE checkpoint of a run (any of its experiment folders) saved at least ``age``
    steps before ``final_steps``, and its step."""
    found = []
    for path in glob.glob(os.path.join(run_dir, "logs", "*", "*", "rl_model_*_steps_vae.pt")):
        m = re.search(r"rl_model_(\d+)_steps_vae\.pt$", path)
        if m and int(m.group(1)) <= final_steps - age:
            found.append((int(m.group(1)), path))
    if not found:
        raise SystemExit(f"{run_dir} keeps no VAE checkpoint {age} or more steps before {final_steps}: lower --age")
    steps, path = max(found)
    return path, steps


def true_cells(buffer, env_id: str, states: np.ndarray, references: dict, args) -> tuple[np.ndarray, int]:
    """The histogram cell of each stored state (``states``: the buffer's density inputs), and the
    number of cells: by the nearest reference image's object coordinates from pixels, by the state
    itself otherwise."""
    if buffer.stores_env_frames:
        if env_id not in OBJECT_DIMS:
            raise SystemExit(f"{env_id}: no true-state coordinates known; this script knows {sorted(OBJECT_DIMS)}")
        if env_id not in references:
            references[env_id] = reference_set(env_id, args.reference, args.reference_rollout, args.seed)
        ref = references[env_id]
        states = nearest_angles(states, ref["images"], ref["states"])[:, OBJECT_DIMS[env_id]]
    states = states.reshape(len(states), -1)
    bins = 20 if states.shape[1] == 1 else 8
    return state_cells(states, bins), bins ** states.shape[1]


def distribution(log_q: np.ndarray, alpha: float, cells: np.ndarray, n_cells: int, max_ratio: float | None):
    """True-state histogram of p_skewed (q^alpha over the given states, truncated as the buffer
    does) and its ESS as a fraction of those states."""
    from sb3_skewfit.skew import effective_sample_size, skew_weights

    w = skew_weights(log_q, alpha, max_ratio)
    hist = np.bincount(cells, weights=w, minlength=n_cells)
    return hist / hist.sum(), effective_sample_size(w) / w.size


NOISE = "full (again)"


def summarize(paths: list[str]) -> list[str]:
    """Per env, ``--age`` and way of building p_skewed (rows of the reports at ``paths``): the range
    over rows (runs x candidate draws) of its TV to the full refresh and of that TV over the run's
    noise, and the mean of the latter."""
    rows: dict[tuple[str, str, str], list[tuple[float, float, float, float]]] = {}
    ess: dict[tuple[str, str, str], list[float]] = {}  # ESS fraction minus the run's "full (again)"'s
    runs: dict[tuple[str, str, str], set[str]] = {}
    ages: dict[tuple[str, str], set[int]] = {}
    noise: dict[str, tuple[float, float]] = {}
    order: list[tuple[str, str, str]] = []
    for path in paths:
        age_arg = "?"
        with open(path) as f:
            for line in f:
                if (m := re.search(r"bench_refresh_staleness\.py .*--age (\d+)", line)) is not None:
                    age_arg = m.group(1)  # the report block that follows ran with this --age
                cells = [c.strip() for c in line.strip().strip("|").split("|")]
                if len(cells) != 10 or not cells[5].replace(".", "", 1).isdigit():
                    continue  # not a data row
                run, label, tv, spread_tv = f"{path}:{cells[0]}", cells[3], float(cells[5]), float(cells[8])
                ess_fraction = float(cells[6])
                env = cells[0].split("_")[1] if cells[0].count("_") >= 2 else cells[0]
                if label == NOISE:
                    noise[run] = (tv, spread_tv, ess_fraction)
                key = (env, age_arg, label)
                if key not in rows:
                    order.append(key)
                ages.setdefault((env, age_arg), set()).add(int(re.sub(r"^\d+ \((\d+)\)$", r"\1", cells[2])))
                rows.setdefault(key, []).append((tv, tv / noise[run][0], spread_tv, spread_tv / noise[run][1]))
                runs.setdefault(key, set()).add(run)
                ess.setdefault(key, []).append(ess_fraction - noise[run][2])
    if not rows:
        raise SystemExit(f"no report rows in {paths}: pass files this script wrote with --out")

    def span(values: list[float] | set[int], fmt: str) -> str:
        low, high = min(values), max(values)
        return f"{low:{fmt}}" if f"{low:{fmt}}" == f"{high:{fmt}}" else f"{low:{fmt}}-{high:{fmt}}"

    lines = [
        f"Summary of {', '.join(f'`{p}`' for p in paths)}: per env, older VAE and way of building p_skewed, the range",
        "over rows (runs x candidate draws) of its TV to the full refresh and of that TV as a multiple of the run's",
        "'full (again)' (the estimator's noise), and the multiple's mean over the rows; the older VAE's age in steps",
        "before the end of each run; ESS: its ESS fraction minus the run's 'full (again)', mean (min, max) over the rows.",
        "",
        "| env | older VAE: steps before the end | p_skewed from | runs | rows | TV to full | x the noise | mean x "
        "| spread: TV to full | spread: x the noise | spread: mean x | ESS minus full's |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for env, age_arg, label in order:
        v, e = rows[(env, age_arg, label)], ess[(env, age_arg, label)]
        lines.append(
            f"| {env} | {span(ages[(env, age_arg)], 'd')} | {label} | {len(runs[(env, age_arg, label)])} | {len(v)} | "
            f"{span([r[0] for r in v], '.4f')} | {span([r[1] for r in v], '.1f')} | {np.mean([r[1] for r in v]):.1f} | "
            f"{span([r[2] for r in v], '.4f')} | {span([r[3] for r in v], '.1f')} | {np.mean([r[3] for r in v]):.1f} | "
            f"{np.mean(e):+.3f} ({min(e):+.3f}, {max(e):+.3f}) |"
        )
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sweep", default=None, help="the sweep folder")
    parser.add_argument("--runs", nargs="+", default=[], help="finished Skew-Fit runs (folders under <sweep>/runs)")
    parser.add_argument("--summarize", nargs="+", default=[], metavar="REPORT", help="summarize reports of this script")
    parser.add_argument("--age", type=int, default=5000, help="the older VAE: at least this many steps before the end")
    parser.add_argument("--candidates", type=int, nargs="+", default=[5000, 10000], help="values of M")
    parser.add_argument("--draws", type=int, default=1, help="independent candidate draws per M (a row each)")
    parser.add_argument("--fewer-samples", type=int, nargs="*", default=[1, 2], help="also every state at these IWAE N")
    parser.add_argument("--spread-ess", type=float, default=0.35, help="also at the alpha giving this ESS fraction")
    parser.add_argument("--reference", type=int, default=3000, help="visual tasks: reference goal images, known states")
    parser.add_argument("--reference-rollout", type=int, default=3000, help="visual tasks: random-action reference frames")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    add_output_args(parser)
    args = parser.parse_args(argv)
    if args.summarize:
        if args.runs or args.sweep:
            parser.error("--summarize reads reports only: pass it without --sweep / --runs")
        emit([f"Command: `{command_line(argv)}`", "", *summarize(args.summarize)], args)
        return
    if not (args.sweep and args.runs):
        parser.error("pass --sweep and --runs (or --summarize REPORT ...)")

    import torch as th
    from stable_baselines3.common.save_util import load_from_pkl

    import sb3_skewfit.envs  # noqa: F401  (registers the envs)
    from sb3_skewfit.buffers.density_model import draw_density_candidates, impute_log_density
    from sb3_skewfit.skew import total_variation
    from sb3_skewfit.vae import load_vae

    th.set_num_threads(args.threads)
    th.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    lines = [
        "### p_skewed from stale log q estimates, on trained Skew-Fit runs",
        "",
        f"`{command_line(argv)}`; {machine()}; {args.threads} torch thread(s), float32.",
        "TV: total variation of the true-state histogram of p_skewed (exact, no sampling) to the full refresh",
        "of the final VAE; 'full (again)': a second full refresh of it (the estimator's noise). 'stale': every",
        "state's log q from the older VAE; 'M fresh, rest stale': M states re-estimated by the final VAE, the",
        "others the older VAE's ('+ shift': shifted by the mean change of the M); 'M fresh, k = 1': the others",
        "their nearest candidate's (achieved-goal space); 'M fresh only': p_skewed over the M alone; 'by the",
        "older p_skewed': the M drawn half uniformly, half by the older VAE's p_skewed ('M-candidate': by",
        "the buffers' density_candidate_skew=0.5 draw, from an M-candidate, k = 1 refresh of it); 'every state,",
        "N = n': every state by the final VAE with n importance samples (the full refresh: the run's N).",
        "",
        "| run | states | older VAE (steps before the end) | p_skewed from | alpha | TV to full | ESS fraction |"
        " spread: alpha | spread: TV to full | spread: ESS fraction |",
        "|---|---:|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    references: dict[str, dict[str, np.ndarray]] = {}
    for run_id in args.runs:
        run_dir = os.path.join(args.sweep, "runs", run_id)
        env_id, vae_path, buffer_path, final_steps = run_paths(run_dir)
        old_path, old_steps = older_vae(run_dir, final_steps, args.age)
        buffer = load_from_pkl(buffer_path)
        buffer.rng = rng
        vae, _ = load_vae(vae_path, device="cpu")
        old, _ = load_vae(old_path, device="cpu")
        vae.eval()
        old.eval()
        valid = buffer.valid_slots()
        b_idx, e_idx = np.unravel_index(valid, buffer.ep_length.shape)
        cells, n_cells = true_cells(buffer, env_id, buffer.density_inputs(b_idx, e_idx), references, args)
        t = time.perf_counter()
        full = buffer._estimate_log_density(vae, b_idx, e_idx)
        seconds = time.perf_counter() - t
        again = buffer._estimate_log_density(vae, b_idx, e_idx)
        stale = buffer._estimate_log_density(old, b_idx, e_idx)
        if hasattr(buffer, "reencode"):
            buffer.reencode(vae)  # latents of the final VAE, for the nearest-candidate search
        points = buffer._stored("achieved_goal", b_idx, e_idx, next_obs=True).reshape(valid.size, -1)
        alpha, max_ratio = buffer.options.alpha, buffer.options.max_weight_ratio
        spread_alpha = alpha_for_ess(full, args.spread_ess)
        every = np.arange(valid.size)
        variants = [("full (again)", every, again), ("stale (every state)", every, stale)]
        n_full = buffer.options.n_importance_samples
        for n in (n for n in args.fewer_samples if n < n_full):
            buffer.n_importance_samples = n
            variants.append((f"every state, N = {n}", every, buffer._estimate_log_density(vae, b_idx, e_idx)))
        buffer.n_importance_samples = n_full
        for m, _draw in ((m, d) for m in args.candidates if m < valid.size for d in range(args.draws)):
            pick = np.sort(rng.choice(valid.size, size=m, replace=False))
            rest = np.setdiff1d(every, pick)
            mixed = stale.copy()
            mixed[pick] = again[pick]
            shifted = mixed.copy()
            shifted[rest] += float(np.mean(again[pick] - stale[pick]))
            near = again.copy()
            near[rest] = impute_log_density(points[pick], again[pick], points[rest], 1)
            by_weight = draw_density_candidates(rng, stale, m, 0.5, alpha, max_ratio)  # half by the older p_skewed
            weighted = again.copy()
            others = np.setdiff1d(every, by_weight)
            weighted[others] = impute_log_density(points[by_weight], again[by_weight], points[others], 1)
            # As the buffer does it (density_candidate_skew=0.5): the last refresh an M-candidate one
            # (k = 1) of the older VAE, the draw the buffers' own.
            old_pick = np.sort(rng.choice(valid.size, size=m, replace=False))
            last = stale.copy()
            old_rest = np.setdiff1d(every, old_pick)
            last[old_rest] = impute_log_density(points[old_pick], stale[old_pick], points[old_rest], 1)
            chained_pick = draw_density_candidates(rng, last, m, 0.5, alpha, max_ratio)
            chained = again.copy()
            chained_rest = np.setdiff1d(every, chained_pick)
            chained[chained_rest] = impute_log_density(points[chained_pick], again[chained_pick], points[chained_rest], 1)
            variants += [
                (f"M = {m} fresh, rest stale", every, mixed),
                (f"M = {m} fresh, rest stale + shift", every, shifted),
                (f"M = {m} fresh, k = 1", every, near),
                (f"M = {m} fresh only", pick, again[pick]),
                (f"M = {m} by the older p_skewed, k = 1", every, weighted),
                (f"M = {m} by the older M-candidate p_skewed, k = 1", every, chained),
            ]
        reference, _ = distribution(full, alpha, cells, n_cells, max_ratio)
        spread_reference, _ = distribution(full, spread_alpha, cells, n_cells, max_ratio)
        age = f"{old_steps} ({final_steps - old_steps})"
        for label, slots, log_q in variants:
            hist, ess = distribution(log_q, alpha, cells[slots], n_cells, max_ratio)
            spread, spread_ess = distribution(log_q, spread_alpha, cells[slots], n_cells, max_ratio)
            lines.append(
                f"| {run_id} | {valid.size} | {age} | {label} | {alpha:g} | {total_variation(hist, reference):.4f} | "
                f"{ess:.3f} | {spread_alpha:.3g} | {total_variation(spread, spread_reference):.4f} | {spread_ess:.3f} |"
            )
        lines.append(
            f"| {run_id} | {valid.size} | - | (log q of the final VAE: {seconds:.0f} s for the {valid.size} states; "
            f"mean change from the older VAE {float(np.mean(full - stale)):+.1f} nats, mean abs "
            f"{float(np.mean(np.abs(full - stale))):.1f}; between two estimates {float(np.mean(np.abs(full - again))):.1f}) "
            "| | | | | | |"
        )
        print(lines[-1], flush=True)
    emit(lines, args)


if __name__ == "__main__":
    main()
