"""Statistics over seeds (exact small cases) and the sweep report built from committed raw data."""

import json
import math
import os
import shutil

import numpy as np
import pytest
from scipy import stats

from sb3_skewfit.statistics import compare_arms, format_comparison, format_summary, proportion_interval, seed_summary
from sb3_skewfit.zoo.sweep import Sweep, report


def test_seed_summary_is_the_sample_std_and_the_t_interval():
    s = seed_summary([1.0, 2.0, 3.0, 4.0])
    assert s["n"] == 4 and s["mean"] == 2.5
    assert s["std"] == pytest.approx(math.sqrt(5 / 3))  # ddof = 1, not the population 1.118
    half = 3.182446305284263 * math.sqrt(5 / 3) / 2  # t(0.975, 3) * s / sqrt(n)
    assert (s["ci_low"], s["ci_high"]) == pytest.approx((2.5 - half, 2.5 + half))
    assert format_summary(s) == "2.500 ± 1.291 [0.446, 4.554] (n = 4)"
    one = seed_summary([0.8])
    assert one["n"] == 1 and math.isnan(one["std"]) and math.isnan(one["ci_low"])
    assert format_summary(one) == "0.800 (n = 1)"
    with pytest.raises(ValueError, match="finite"):
        seed_summary([1.0, float("nan")])
    with pytest.raises(ValueError, match="no values"):
        seed_summary([])


def test_proportion_interval_is_the_wilson_score_interval():
    # 8 of 10 at 95%: the textbook value (Wilson 1927; e.g. Newcombe 1998, method 3: 0.490-0.943).
    low, high = proportion_interval(8, 10)
    assert (round(low, 3), round(high, 3)) == (0.490, 0.943)
    # A share of 0 or 1 still gets an interval of positive width inside [0, 1].
    low, high = proportion_interval(0, 20)
    assert low == 0.0 and 0.15 < high < 0.17
    low, high = proportion_interval(20, 20)
    assert high == 1.0 and 0.83 < low < 0.85
    # Symmetric in successes and failures, and narrower with more draws.
    assert proportion_interval(3, 50) == pytest.approx(tuple(1 - v for v in reversed(proportion_interval(47, 50))))
    assert np.diff(proportion_interval(500, 1000))[0] < np.diff(proportion_interval(50, 100))[0]
    with pytest.raises(ValueError, match="successes <= n"):
        proportion_interval(11, 10)


def test_compare_arms_is_welchs_test():
    a, b = [0.83, 0.75, 0.89, 0.85, 0.84], [0.45, 0.48, 0.50, 0.38, 0.55]
    c = compare_arms(a, b)
    reference = stats.ttest_ind(a, b, equal_var=False)
    assert c["difference"] == pytest.approx(np.mean(a) - np.mean(b))
    assert c["t"] == pytest.approx(reference.statistic) and c["p_value"] == pytest.approx(reference.pvalue)
    interval = reference.confidence_interval(0.95)
    assert (c["ci_low"], c["ci_high"]) == pytest.approx((interval.low, interval.high))
    assert "Welch p = " in format_comparison(c) and "(n = 5 vs 5)" in format_comparison(c)
    same = compare_arms([1.0, 1.0], [1.0, 1.0])
    assert same["difference"] == 0 and same["p_value"] == 1.0
    few = compare_arms([1.0], [2.0, 3.0])
    assert few["difference"] == -1.5 and math.isnan(few["p_value"])


def _fake_run(out, run_id, env, seed, successes, alpha):
    """A finished sweep run as the runner leaves it: result.json, and in its rl_zoo3 folder the
    final evaluation with per-episode values, the saved config and the resolved config."""
    run_dir = out / "runs" / run_id
    folder = run_dir / "logs" / "sac" / f"{env.replace('/', '-')}_1"
    params = folder / env.replace("/", "-")
    params.mkdir(parents=True)
    resolved = run_dir / "logs" / "sac" / "resolved_configs" / "entry.py"
    resolved.parent.mkdir(parents=True)
    resolved.write_text(f"hyperparams = {{'{env}': dict(seed={seed})}}\n")
    (params / "config.yml").write_text(f"- - replay_buffer_class\n  - SkewFitReplayBuffer\n- - alpha: {alpha}\n")
    # As rl_zoo3 writes it: python-tagged YAML.
    (params / "args.yml").write_text(
        f"!!python/object/apply:collections.OrderedDict\n- - - algo\n    - sac\n  - - conf_file\n    - {resolved}\n"
        f"  - - seed\n    - {seed}\n"
    )
    final = {"n_episodes": len(successes), "success_rate": float(np.mean(successes)), "successes": successes}
    (folder / "final_evaluation.json").write_text(json.dumps(final))
    variant = run_id.split("_")[2]
    spec = {"algo": "sac", "env": env, "variant": None if variant == "default" else variant, "override": "default"}
    result = {
        "run_id": run_id,
        "spec": {**spec, "seed": seed, "n_timesteps": 100},
        "alpha": alpha,
        "final": {k: v for k, v in final.items() if not isinstance(v, list)},
        "evaluations": [{"step": 50, "success_rate": 0.1}, {"step": 100, "success_rate": final["success_rate"]}],
    }
    (run_dir / "result.json").write_text(json.dumps(result))
    (run_dir / "attempts.jsonl").write_text(json.dumps({"start": "fresh"}) + "\n")


def _fake_unfinished_run(out, run_id, env, steps, distances, saved_steps):
    """A run stopped part-way as the runner leaves it: attempts, the saved configs, rl_zoo3's
    evaluations.npz so far and a complete checkpoint set at ``saved_steps``; no result.json."""
    run_dir = out / "runs" / run_id
    folder = run_dir / "logs" / "sac" / f"{env.replace('/', '-')}_1"
    params = folder / env.replace("/", "-")
    params.mkdir(parents=True)
    (params / "config.yml").write_text("- - replay_buffer_class\n  - SkewFitReplayBuffer\n- - alpha: -1.0\n")
    (params / "args.yml").write_text("- - algo\n  - sac\n")
    episodes = np.array([[d - 0.01, d + 0.01] for d in distances])
    np.savez(folder / "evaluations.npz", timesteps=np.array(steps), results=-episodes, final_distance=episodes)
    (folder / f"rl_model_{saved_steps}_steps.zip").write_bytes(b"model")
    (folder / f"rl_model_{saved_steps}_steps.complete").write_text(json.dumps({"model": f"rl_model_{saved_steps}_steps.zip"}))
    lines = [{"start": "fresh"}, {"start": f"resumed at {steps[0]} steps"}]
    (run_dir / "attempts.jsonl").write_text("".join(json.dumps(a) + "\n" for a in lines))


def test_report_of_unfinished_runs_is_rebuilt_from_their_exported_partial_data(tmp_path):
    out = tmp_path / "sweep"
    env = "SkewFit/FourRooms-v0"
    sweep = Sweep(out=str(out), envs=[env], variants=[None, "her"], seeds=[0, 1], n_timesteps=100)
    runs = {(s.variant, s.seed): s for s in sweep.runs()}
    _fake_run(out, runs[(None, 0)].run_id, env, 0, [1, 1, 0, 1], -1.0)
    _fake_run(out, runs[("her", 0)].run_id, env, 0, [0, 1, 0, 0], 0.0)
    _fake_unfinished_run(out, runs[(None, 1)].run_id, env, [20, 40, 60], [0.30, 0.20, 0.125], saved_steps=60)
    (out / "runs" / runs[("her", 1)].run_id).mkdir(parents=True)  # started, nothing evaluated yet
    paths = report(sweep, table="partial.md")
    table = open(paths["table"]).read()
    exported = out / "report" / "runs" / runs[(None, 1)].run_id
    partial = json.loads((exported / "partial.json").read_text())
    assert not (exported / "result.json").exists() and (exported / "config.yml").is_file()
    assert [e["step"] for e in partial["evaluations"]] == [20, 40, 60] and partial["saved_steps"] == 60
    assert partial["evaluations"][-1]["final_distance"] == pytest.approx(0.125)  # the mean over episodes
    assert [a["start"] for a in partial["attempt_log"]] == ["fresh", "resumed at 20 steps"]
    assert not (out / "report" / "runs" / runs[("her", 1)].run_id).exists()
    # Listed as not finished, with its save and last evaluation; counted in no final cell.
    line = next(x for x in table.splitlines() if x.startswith(f"| {runs[(None, 1)].run_id} |"))
    assert line == f"| {runs[(None, 1)].run_id} | 60 | fresh; resumed at 20 | 20, 40, 60 | final distance 0.125 |"
    assert f"| {env} | sac default | -1 | 1 of 2 |" in table
    rows = json.loads(open(paths["json"]).read())
    assert {(r["seed"], r["finished"]) for r in rows if r["variant"] == "default"} == {(0, True), (1, False)}
    # The committed report alone (the runs are gone) gives the same table and evaluations.
    shutil.rmtree(out / "runs")
    again = report(sweep, table="partial.md")
    assert open(again["table"]).read() == table and json.loads(open(again["json"]).read()) == rows
    # Once the run finishes, its result replaces the partial record.
    _fake_run(out, runs[(None, 1)].run_id, env, 1, [1, 1, 1, 1], -1.0)
    done = open(report(sweep, table="partial.md")["table"]).read()
    assert not (exported / "partial.json").exists() and (exported / "result.json").is_file()
    assert f"| {env} | sac default | -1 | 2 of 2 |" in done and "Runs not finished" not in done


def test_report_is_rebuilt_from_the_exported_raw_data(tmp_path):
    out = tmp_path / "sweep"
    env = "SkewFit/FourRooms-v0"
    sweep = Sweep(out=str(out), envs=[env], variants=[None, "her"], seeds=[0, 1, 2], n_timesteps=100)
    rates = {None: [[1, 1, 0, 1], [1, 0, 0, 1], [1, 1, 1, 1]], "her": [[0, 0, 0, 1], [0, 1, 0, 0], [0, 0, 0, 0]]}
    for spec in sweep.runs():
        _fake_run(out, spec.run_id, env, spec.seed, rates[spec.variant][spec.seed], -2.0 if spec.variant is None else 0.0)
    paths = report(sweep)
    table = open(paths["table"]).read()
    skew = seed_summary([0.75, 0.5, 1.0])
    assert f"| {env} | sac default | -2 | 3 of 3 | {format_summary(skew)} |" in table
    comparison = compare_arms([0.25, 0.25, 0.0], [0.75, 0.5, 1.0])
    assert f"| {env} | sac her | sac default | final success rate | {format_comparison(comparison)} |" in table
    exported = out / "report" / "runs" / sweep.runs()[0].run_id
    raw = json.loads((exported / "result.json").read_text())
    assert raw["final"]["successes"] == [1, 1, 0, 1]  # per episode, not only the mean
    assert (exported / "config.yml").is_file() and "seed=0" in (exported / "resolved_config.py").read_text()
    # The committed report alone (the runs are gone) gives the same table.
    shutil.rmtree(out / "runs")
    again = report(sweep)
    assert open(again["table"]).read() == table
    assert json.loads(open(again["comparisons"]).read())[0]["p_value"] == pytest.approx(comparison["p_value"])
    # A table of some seeds only, beside the full one.
    first_two = Sweep(out=str(out), envs=[env], variants=[None, "her"], seeds=[0, 1], n_timesteps=100)
    part = report(first_two, table="results_seeds_0-1.md")
    assert part["table"].endswith("results_seeds_0-1.md") and open(paths["table"]).read() == table
    assert f"| {env} | sac default | -2 | 2 of 2 | {format_summary(seed_summary([0.75, 0.5]))} |" in open(part["table"]).read()
    # ... with its own evaluations and curves: the full table's are left as they were.
    assert part["json"].endswith("results_seeds_0-1_evaluations.json") and part["curves_success_rate"].endswith(
        "results_seeds_0-1_curves_success_rate.png"
    )
    assert {r["seed"] for r in json.loads(open(part["json"]).read())} == {0, 1}
    assert {r["seed"] for r in json.loads(open(paths["json"]).read())} == {0, 1, 2}
    later = Sweep(out=str(out), envs=[env], variants=[None, "her"], seeds=[5, 6], n_timesteps=100)
    assert "No run of seeds 5, 6 has finished yet." in open(report(later, table="later.md")["table"]).read()


def test_report_compares_the_sweeps_compare_pairs_with_each_other(tmp_path):
    """``compare: [[a, b]]`` adds a minus b to the comparisons with the first method; a pair naming
    a method the report does not have is refused with the methods it has."""
    from sb3_skewfit.zoo.sweep import SweepError

    out = tmp_path / "sweep"
    env = "SkewFit/FourRooms-v0"
    rates = {None: [[1, 1], [1, 0]], "her": [[0, 0], [0, 1]], "mle": [[0, 1], [1, 1]]}
    kwargs = dict(out=str(out), envs=[env], variants=[None, "her", "mle"], seeds=[0, 1], n_timesteps=100)
    sweep = Sweep(**kwargs, compare=[["sac mle", "sac her"]])
    for spec in sweep.runs():
        _fake_run(out, spec.run_id, env, spec.seed, rates[spec.variant][spec.seed], -1.0 if spec.variant is None else 0.0)
    table = open(report(sweep)["table"]).read()
    mle_vs_her = compare_arms([0.5, 1.0], [0.0, 0.5])
    assert f"| {env} | sac mle | sac her | final success rate | {format_comparison(mle_vs_her)} |" in table
    assert f"| {env} | sac mle | sac default | final success rate |" in table  # the first method's stay
    assert "then the sweep's `compare` pairs" in table
    with pytest.raises(SweepError, match=r"compare names \['sac td3', 'sac her'\]; the report's methods are"):
        report(Sweep(**kwargs, compare=[["sac td3", "sac her"]]))
    with pytest.raises(SweepError, match="pairs of two different methods"):
        Sweep(**kwargs, compare=[["sac her", "sac her"]])


def test_a_committed_report_lets_a_fresh_sweep_folder_go_on_with_the_runs_it_lacks(tmp_path, monkeypatch, capsys):
    """On another machine the run folders are gone: a sweep folder holding only a copy of the
    committed report trains none of the runs exported there, and its report keeps them."""
    from sb3_skewfit.zoo.sweep import execute_run, main

    env = "SkewFit/FourRooms-v0"
    first = tmp_path / "first"
    sweep = Sweep(out=str(first), envs=[env], variants=[None], seeds=[0, 1], n_timesteps=100)
    done, missing = sweep.runs()
    _fake_run(first, done.run_id, env, 0, [1, 0, 1, 1], -2.0)
    report(sweep)
    fresh = tmp_path / "fresh"
    shutil.copytree(first / "report", fresh / "report")
    trained = []
    monkeypatch.setattr("subprocess.Popen", lambda cmd, **kw: trained.append(cmd) or pytest.fail("trained a done run"))
    outcome = execute_run(done, str(fresh))
    assert outcome["status"] == "skipped" and outcome["result"]["final"]["success_rate"] == 0.75 and not trained
    assert not (fresh / "runs").exists()
    main(["--out", str(fresh), "--envs", env, "--variants", "default", "--seeds", "0", "1", "-n", "100", "--dry-run"])
    listed = capsys.readouterr().out
    assert f"{done.run_id}: done (in the report's raw data)" in listed and f"{missing.run_id}: to run" in listed
    again = report(Sweep(out=str(fresh), envs=[env], variants=[None], seeds=[0, 1], n_timesteps=100))
    assert "| 1 of 2 |" in open(again["table"]).read()
    assert missing.run_id not in os.listdir(fresh / "report" / "runs")
