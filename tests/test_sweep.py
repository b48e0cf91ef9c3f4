"""``sb3_skewfit sweep``: the sweep file, run locks, and a real sweep killed mid-run and run again."""

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
import yaml
from cli_helpers import CLI, run_cli

from sb3_skewfit.zoo.sweep import LOCK_STALE_S, RunLock, Sweep, SweepError, newest_checkpoint, report
from sb3_skewfit.zoo.sweep.runs import _lock_is_stale

# A tiny network and VAE schedule: a 600-step run takes seconds.
TINY_PARAMS = [
    "policy_kwargs:dict(net_arch=[32,32])",
    "learning_starts:100",
    "batch_size:64",
    "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=None, every=100, batches=5)], "
    "vae_kwargs=dict(hidden_sizes=[32, 32]), entropy_samples=200)}]",
]


def tiny_sweep(tmp_path, **changes):
    spec = {
        "name": "tiny",
        "envs": ["SkewFit/FourRooms-v0"],
        "variants": [None, "mle"],
        "seeds": [0],
        "n_timesteps": 600,
        "save_freq": 200,
        "overrides": {"default": TINY_PARAMS},
        "train_args": ["--eval-freq", "200", "--eval-episodes", "5", "--final-eval-episodes", "10", "--verbose", "0"],
        **changes,
    }
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_sweep_file_gives_every_combination(tmp_path):
    path = tiny_sweep(tmp_path, algos=["sac", "td3"], seeds=[0, 1, 2], overrides={"a": [], "b": ["gamma:0.9"]})
    sweep = Sweep.from_file(str(path))
    runs = sweep.runs()
    assert len(runs) == 2 * 2 * 3 * 2  # algos x variants x seeds x overrides (one env)
    assert len({r.run_id for r in runs}) == len(runs)
    assert [r.seed for r in runs[:8]] == [0] * 8  # seed-major
    assert sweep.out == os.path.join("logs", "sweeps", "tiny")
    b = next(r for r in runs if r.override == "b" and r.variant == "mle" and r.algo == "td3")
    cmd = b.train_command("LOGS")
    assert cmd[cmd.index("-params") + 1 :] == ["gamma:0.9"]
    assert ["--variant", "mle"] == cmd[cmd.index("--variant") : cmd.index("--variant") + 2]
    assert cmd[cmd.index("-n") + 1] == "600" and cmd[cmd.index("-f") + 1] == "LOGS"
    resumed = b.train_command("LOGS", resume_from="m.zip", steps=200)
    assert resumed[resumed.index("-i") + 1] == "m.zip" and resumed[resumed.index("-n") + 1] == "200"


def test_sweep_wide_params_come_before_each_overrides_own(tmp_path):
    path = tiny_sweep(tmp_path, params=["gamma:0.95", "batch_size:32"], overrides={"a": [], "b": ["gamma:0.9"]})
    runs = {r.override: r for r in Sweep.from_file(str(path)).runs() if r.variant is None}
    assert runs["a"].params == ("gamma:0.95", "batch_size:32")
    cmd = runs["b"].train_command("LOGS")
    assert cmd[cmd.index("-params") + 1 :] == ["gamma:0.95", "batch_size:32", "gamma:0.9"]
    from sb3_skewfit.zoo.config import parse_store_dict

    assert parse_store_dict(list(runs["b"].params)) == {"gamma": 0.9, "batch_size": 32}  # the override's key wins


def test_overrides_flag_selects_points_of_a_sweep(tmp_path):
    path = tiny_sweep(tmp_path, overrides={"alpha0": ["gamma:0.9"], "alpha-1": [], "alpha-0.5": []})
    result = run_cli(["sweep", str(path), "--overrides", "alpha-1", "alpha0", "--dry-run"], tmp_path)
    assert result.returncode == 0, result.stderr
    listed = [line.split(":")[0] for line in result.stdout.splitlines()]
    assert listed == [f"sac_SkewFit-FourRooms-v0_{v}_{o}_seed0" for v in ("default", "mle") for o in ("alpha-1", "alpha0")]
    result = run_cli(["sweep", str(path), "--overrides", "alpha-2", "--dry-run"], tmp_path)
    assert result.returncode == 2 and result.stderr.strip().count("\n") == 0
    assert "no override named 'alpha-2' (this sweep has ['alpha-0.5', 'alpha-1', 'alpha0'])" in result.stderr


def test_a_listing_piped_into_a_reader_that_left_exits_quietly(tmp_path):
    """``sb3_skewfit sweep FILE --dry-run | head``: the reader closes the pipe, and the listing stops
    as a shell tool's does (exit 128 + SIGPIPE, nothing on stderr), not with an error line."""
    path = tiny_sweep(tmp_path, seeds=[0, 1, 2])
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the first line: deterministic, no race with the pipe's buffer
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    env.pop("SB3_SKEWFIT_DEBUG", None)
    result = subprocess.run(
        [*CLI, "sweep", str(path), "--dry-run"],
        cwd=tmp_path,
        stdout=write_end,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        timeout=120,
    )
    os.close(write_end)
    assert result.returncode == 128 + signal.SIGPIPE and result.stderr == "", result.stderr


@pytest.mark.parametrize(
    "change, message",
    [
        ({"seeds": []}, "seeds is empty"),
        ({"seeds": [0, "one"]}, "seeds must be integers"),
        ({"n_timesteps": 0}, "n_timesteps must be an integer >= 1"),
        ({"overrides": {"bad name": []}}, "override name 'bad name'"),
        ({"overrides": {"a": ["gamma=0.9"]}}, "list of -params values 'key:value'"),
        ({"params": "gamma:0.9"}, "params must be a list of -params values 'key:value'"),
        ({"train_args": ["--seed", "3"]}, "train_args may not set --seed"),
        ({"colour": "red"}, r"unknown keys \['colour'\]"),
    ],
)
def test_bad_sweep_files_are_refused_in_one_line(tmp_path, change, message):
    with pytest.raises(SweepError, match=message):
        Sweep.from_file(str(tiny_sweep(tmp_path, **change)))


def test_cli_reports_a_bad_sweep_file_in_one_line(tmp_path):
    (tmp_path / "bad.yml").write_text("seeds: [0\n")
    result = run_cli(["sweep", "bad.yml"], tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "is not YAML" in result.stderr
    result = run_cli(["sweep", "missing.yml"], tmp_path)
    assert result.returncode == 2 and "missing.yml does not exist" in result.stderr


def test_run_lock_is_exclusive_and_stale_once_its_holder_is_gone(tmp_path):
    lock = RunLock(str(tmp_path))
    assert lock.acquire()
    assert not RunLock(str(tmp_path)).acquire()  # held by this live process
    lock.release()
    # A holder on this host whose processes are gone: taken over at once.
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / ".lock").write_text(json.dumps({"host": socket.gethostname(), "pids": [dead.pid]}))
    assert _lock_is_stale(str(tmp_path / ".lock"))
    assert RunLock(str(tmp_path)).acquire()
    # A holder on another host: live while it refreshes the lock, stale after LOCK_STALE_S.
    (tmp_path / ".lock").write_text(json.dumps({"host": "elsewhere", "pids": [1]}))
    assert not _lock_is_stale(str(tmp_path / ".lock"))
    old = time.time() - LOCK_STALE_S - 1
    os.utime(tmp_path / ".lock", (old, old))
    assert _lock_is_stale(str(tmp_path / ".lock"))


def attempts(run_dir):
    with open(run_dir / "attempts.jsonl") as f:
        return [json.loads(line)["start"] for line in f]


def test_sweep_killed_mid_run_finishes_on_rerun_with_each_run_done_once(tmp_path):
    path = tiny_sweep(tmp_path)
    out = tmp_path / "out"
    cmd = [*CLI, "sweep", str(path), "--out", str(out), "--jobs", "2"]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    runs = [out / "runs" / r.run_id for r in Sweep.from_file(str(path), out=str(out)).runs()]

    # A stopped machine: the sweep and its trainings are killed at once, after the first checkpoint set.
    sweep = subprocess.Popen(
        cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True
    )
    deadline = time.time() + 300
    while time.time() < deadline and not (
        all(list(r.glob("logs/sac/*/rl_model_200_steps.complete")) for r in runs)
        and any(list(r.glob("logs/sac/*/evaluations.npz")) for r in runs)  # for the partial report below
    ):
        assert sweep.poll() is None, sweep.stdout.read().decode()[-3000:]
        time.sleep(0.2)
    os.killpg(sweep.pid, signal.SIGKILL)
    sweep.wait()
    interrupted = [r for r in runs if not (r / "result.json").exists()]
    assert interrupted, "the sweep finished before it was killed: nothing was tested"
    assert all(newest_checkpoint(str(r), "sac") is not None for r in interrupted)
    # A report now lists the interrupted runs with what they reached: their curve so far and the
    # step of the save they resume from.
    table = open(report(Sweep.from_file(str(path), out=str(out)), table="partial.md")["table"]).read()
    evaluated = [r for r in interrupted if list(r.glob("logs/sac/*/evaluations.npz"))]
    assert evaluated, "no interrupted run had evaluated yet: the partial report was not tested"
    for r in evaluated:
        partial = json.loads((out / "report" / "runs" / r.name / "partial.json").read_text())
        assert partial["saved_steps"] == newest_checkpoint(str(r), "sac")[1] >= 200
        assert partial["evaluations"] and partial["attempt_log"][0]["start"] == "fresh"
        assert f"| {r.name} | {partial['saved_steps']:,} | fresh |" in table

    result = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    for r in runs:
        done = json.loads((r / "result.json").read_text())
        assert done["final"]["num_timesteps"] == 600
        starts = attempts(r)
        assert starts[0] == "fresh" and starts.count("fresh") == 1  # never started again from nothing
        if r in interrupted:
            assert len(starts) == 2 and starts[1].startswith("resumed at ")
        steps = [e["step"] for e in done["evaluations"]]
        # One evaluation per step over both attempts (a kill may lose the one at the step it saved).
        assert steps in ([200, 400, 600], [400, 600])
        assert not (r / ".lock").exists()
    assert f"{len(interrupted)} trained, {len(runs) - len(interrupted)} already done" in result.stdout

    # A finished sweep runs nothing again.
    stamps = {r: (r / "result.json").stat().st_mtime_ns for r in runs}
    again = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and f"0 trained, {len(runs)} already done" in again.stdout
    assert all((r / "result.json").stat().st_mtime_ns == stamps[r] and len(attempts(r)) <= 2 for r in runs)

    # The same sweep with more steps extends the finished runs from their last checkpoint; the
    # shorter results are kept aside.
    longer = [*cmd, "-n", "800"]
    dry = subprocess.run([*longer, "--dry-run"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert dry.stdout.count("done at 600 steps: extended to 800") == len(runs), dry.stdout
    extended = subprocess.run(longer, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert extended.returncode == 0, extended.stdout[-3000:] + extended.stderr[-3000:]
    assert f"{len(runs)} trained, 0 already done" in extended.stdout
    for r in runs:
        done = json.loads((r / "result.json").read_text())
        assert done["final"]["num_timesteps"] == 800 and done["spec"]["n_timesteps"] == 800
        assert json.loads((r / "result_600_steps.json").read_text())["final"]["num_timesteps"] == 600
        assert attempts(r)[-1] == "resumed at 600 steps" and attempts(r).count("fresh") == 1
        assert [e["step"] for e in done["evaluations"]][-2:] == [600, 800]

    # The report: every evaluation, curves and the table of final metrics.
    paths = report(Sweep.from_file(str(path), out=str(out)))
    assert not list((out / "report" / "runs").glob("*/partial.json"))  # every run finished
    rows = json.loads(open(paths["json"]).read())
    assert {(row["variant"], row["alpha"]) for row in rows} == {("default", -2.0), ("mle", 0.0)}
    assert {400, 600} <= {row["step"] for row in rows}
    assert {"success_rate", "final_distance"} <= {row["metric"] for row in rows}
    assert open(paths["csv"]).readline().strip().startswith("run_id,algo,env,variant,override,alpha,seed,step")
    assert os.path.getsize(paths["curves_success_rate"]) > 10_000
    table = open(paths["table"]).read()
    assert "| SkewFit/FourRooms-v0 | sac default | -2 | 1 of 1 |" in table
    assert "| SkewFit/FourRooms-v0 | sac mle | 0 | 1 of 1 |" in table
    # Every run was resumed (extended from 600): its attempts and evaluation steps are listed.
    for r in runs:
        line = next(x for x in table.splitlines() if x.startswith(f"| {r.name} |"))
        assert line.split(" | ")[1].startswith("fresh;") and "resumed at 600" in line, line
        assert line.endswith("400, 600, 800 |") or line.endswith("600, 800 |"), line


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_ray_sweep_finishes_after_its_worker_node_is_killed(tmp_path):
    """A real two-node Ray cluster on 127.0.0.1 (``ray start --head`` and a second node process);
    the second node is killed mid-sweep; the sweep still finishes, the lost run resumed elsewhere."""
    pytest.importorskip("ray", reason="the Ray path needs pip install 'sb3_skewfit[ray]'")
    import secrets
    import shutil
    import tempfile

    ray_bin = os.path.join(os.path.dirname(sys.executable), "ray")
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # Ray's socket paths must be short
    token = tmp_path / "ray_token"
    token.write_text(secrets.token_hex(32))
    env = dict(os.environ, RAY_AUTH_TOKEN_PATH=str(token), RAY_USAGE_STATS_ENABLED="0", PYTHONWARNINGS="ignore")
    address = f"127.0.0.1:{port}"
    node = ["--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--disable-usage-stats"]
    worker = None
    try:
        head = subprocess.run(
            [ray_bin, "start", "--head", "--port", str(port), "--include-dashboard", "false", "--temp-dir", temp, *node],
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert head.returncode == 0, head.stdout[-2000:] + head.stderr[-2000:]
        worker = subprocess.Popen(
            [ray_bin, "start", "--address", address, "--block", *node],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        deadline = time.time() + 120
        while True:  # `ray status` lists each active node as " 1 node_<id>"
            status = subprocess.run([ray_bin, "status", "--address", address], env=env, capture_output=True, text=True)
            if status.stdout.split("Pending:")[0].count(" node_") >= 2:
                break
            assert time.time() < deadline, status.stdout[-2000:] + status.stderr[-2000:]
            time.sleep(2)

        path = tiny_sweep(tmp_path, variants=[None], seeds=[0, 1, 2], n_timesteps=1200, save_freq=200)
        out = tmp_path / "out"
        runs = [out / "runs" / r.run_id for r in Sweep.from_file(str(path), out=str(out)).runs()]
        sweep = subprocess.Popen(
            [*CLI, "sweep", str(path), "--out", str(out), "--ray-address", address],
            cwd=tmp_path,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        # Both nodes busy, each run past a checkpoint: then the second node dies (with its trainings).
        deadline = time.time() + 600
        while sum(bool(list(r.glob("logs/sac/*/rl_model_*_steps.complete"))) and (r / ".lock").exists() for r in runs) < 2:
            assert sweep.poll() is None and time.time() < deadline, sweep.stdout.read()[-3000:]
            time.sleep(0.5)
        os.killpg(worker.pid, signal.SIGKILL)
        worker.wait()
        output, _ = sweep.communicate(timeout=900)
        assert sweep.returncode == 0, output[-3000:]
        assert "3 trained" in output, output[-3000:]
        starts = [attempts(r) for r in runs]
        for r, s in zip(runs, starts, strict=False):
            assert json.loads((r / "result.json").read_text())["final"]["num_timesteps"] == 1200
            assert s.count("fresh") == 1, s
        assert any(len(s) == 2 and s[1].startswith("resumed at ") for s in starts), starts  # the run on the lost node
    finally:
        if worker is not None and worker.poll() is None:
            os.killpg(worker.pid, signal.SIGKILL)
        subprocess.run([ray_bin, "stop", "--force"], env=env, capture_output=True, timeout=120)
        shutil.rmtree(temp, ignore_errors=True)


def test_bundled_sweeps_name_existing_configs():
    from sb3_skewfit.zoo.config import config_dir, load_config, variant_key

    folder = os.path.join(os.path.dirname(__file__), "..", "sweeps")
    files = sorted(f for f in os.listdir(folder) if f.endswith(".yml"))
    assert {"four_rooms.yml", "fig10_alpha.yml", "fig9_algos.yml"} <= set(files)
    for name in files:
        sweep = Sweep.from_file(os.path.join(folder, name))
        for spec in sweep.runs():
            entries = load_config(os.path.join(config_dir(), f"{spec.algo}.yml"))
            assert variant_key(spec.env, spec.variant) in entries, (name, spec.run_id)
            for p in spec.params:  # dotted overrides name a dict-valued entry
                key = p.split(":")[0].split(".")[0]
                assert key in entries[variant_key(spec.env, spec.variant)], (name, p)


def test_mean_curve_aligns_seeds_evaluated_at_different_steps():
    """A seed resumed off the evaluation grid (17,404 instead of 15,000 / 20,000) is interpolated
    onto the other seeds' steps, not averaged index by index with them."""
    from sb3_skewfit.zoo.sweep.report import mean_curve

    on_grid = ([5000, 10000, 15000, 20000], [1.0, 2.0, 3.0, 4.0])
    resumed = ([5000, 10000, 17404], [1.0, 2.0, 3.4])
    steps, mean, std = mean_curve([on_grid, resumed])
    assert steps.tolist() == [5000, 10000, 15000, 17404]  # within the steps both reached
    resumed_at_15000 = 2.0 + 1.4 * 5000 / 7404
    on_grid_at_17404 = 3.0 + 2404 / 5000
    assert mean.tolist() == pytest.approx([1.0, 2.0, (3.0 + resumed_at_15000) / 2, (on_grid_at_17404 + 3.4) / 2])
    assert std[0] == 0.0 and std[2] == pytest.approx(abs(3.0 - resumed_at_15000) / 2**0.5)
    one_steps, one_mean, one_std = mean_curve([on_grid])
    assert one_steps.tolist() == on_grid[0] and one_mean.tolist() == on_grid[1] and not one_std.any()
