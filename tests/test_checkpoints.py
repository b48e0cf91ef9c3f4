"""Checkpoint sets: atomic files, completion markers, resume from the newest good set."""

import json
import os
import random
import signal
import subprocess
import sys
import time

import pytest
from cli_helpers import run_cli

from sb3_skewfit.checkpoint_files import atomic_write, complete_sets, final_save
from sb3_skewfit.zoo.resume import remove_leftovers, resolve_resume, set_is_readable

FAST = [
    "-params",
    "policy_kwargs:dict(net_arch=[32,32])",
    "learning_starts:100",
    "batch_size:32",
    "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=None, every=100, batches=5)], "
    "vae_kwargs=dict(latent_dim=4, hidden_sizes=[32, 32]), entropy_samples=0)}]",
]
RUN = ["--eval-freq", "-1", "--verbose", "0", "--final-eval-episodes", "0", "--no-progress", "--save-replay-buffer"]


def test_atomic_write_leaves_the_old_file_or_the_new_one(tmp_path):
    path = tmp_path / "model.zip"
    path.write_bytes(b"old")

    def dies_half_way(tmp):
        with open(tmp, "wb") as f:
            f.write(b"ne")
        raise OSError("killed")

    with pytest.raises(OSError, match="killed"):
        atomic_write(str(path), dies_half_way)
    assert path.read_bytes() == b"old" and sorted(os.listdir(tmp_path)) == ["model.zip"]
    atomic_write(str(path), lambda tmp: open(tmp, "wb").write(b"new"))
    assert path.read_bytes() == b"new" and sorted(os.listdir(tmp_path)) == ["model.zip"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sets")
    result = run_cli(["train", "-n", "600", "-f", "logs", "--save-freq", "200", "--keep-checkpoints", "2", *RUN, *FAST], tmp)
    assert result.returncode == 0, result.stderr[-3000:]
    return tmp / "logs" / "sac" / "SkewFit-FourRooms-v0_1"


def test_sets_are_complete_and_pruned(run_dir):
    sets = complete_sets(str(run_dir))
    assert [steps for steps, _ in sets] == [600, 400]  # keep_last 2: the set at 200 was pruned
    for steps, files in sets:
        assert set(files) == {"model", "replay_buffer", "vae"}
        assert files["vae"].endswith(f"rl_model_{steps}_steps_vae.pt")
    assert not (run_dir / "rl_model_200_steps.zip").exists() and not (run_dir / "rl_model_200_steps.complete").exists()
    assert not [n for n in os.listdir(run_dir) if ".partial" in n]
    marker = json.loads((run_dir / "rl_model_600_steps.complete").read_text())
    assert marker["model"] == "rl_model_600_steps.zip"
    # The save at the end is a set too, with its step count.
    steps, files = final_save(str(run_dir))
    assert steps == 600 and files == {
        "model": str(run_dir / "SkewFit-FourRooms-v0.zip"),
        "replay_buffer": str(run_dir / "replay_buffer.pkl"),
        "vae": str(run_dir / "vae.pt"),
    }
    assert json.loads((run_dir / "SkewFit-FourRooms-v0.complete").read_text())["num_timesteps"] == 600


def _copy_run(run_dir, folder):
    folder.mkdir()
    for name in os.listdir(run_dir):
        if os.path.isfile(run_dir / name):
            (folder / name).write_bytes((run_dir / name).read_bytes())
    return folder


def test_a_sweep_resumes_from_a_final_save_newer_than_its_sets(run_dir, tmp_path):
    from sb3_skewfit.zoo.sweep import newest_checkpoint

    (tmp_path / "run" / "logs" / "sac").mkdir(parents=True)
    folder = _copy_run(run_dir, tmp_path / "run" / "logs" / "sac" / "SkewFit-FourRooms-v0_1")
    # A tie at 600 steps: the checkpoint set.
    assert newest_checkpoint(str(tmp_path / "run"), "sac") == (str(folder / "rl_model_600_steps.zip"), 600)
    marker = folder / "SkewFit-FourRooms-v0.complete"
    marker.write_text(json.dumps({**json.loads(marker.read_text()), "num_timesteps": 620}))  # SIGTERM at 620
    assert newest_checkpoint(str(tmp_path / "run"), "sac") == (str(folder / "SkewFit-FourRooms-v0.zip"), 620)
    (folder / "replay_buffer.pkl").write_bytes(b"")  # a final save that does not open: the set again
    assert newest_checkpoint(str(tmp_path / "run"), "sac") == (str(folder / "rl_model_600_steps.zip"), 600)


def test_resume_takes_the_newest_complete_save_final_or_set(run_dir, tmp_path):
    folder = _copy_run(run_dir, tmp_path / "copy")
    final, marker = str(folder / "SkewFit-FourRooms-v0.zip"), folder / "SkewFit-FourRooms-v0.complete"
    # A tie (both at 600 steps): the checkpoint set; without final=True always a set.
    assert resolve_resume(str(folder), final=True)[0] == str(folder / "rl_model_600_steps.zip")
    data = json.loads(marker.read_text())
    marker.write_text(json.dumps({**data, "num_timesteps": 620}))  # as a save after SIGTERM at 620 steps
    assert resolve_resume(str(folder), final=True) == (final, f"resuming from the final save at 620 steps ({final})")
    assert resolve_resume(str(folder))[0] == str(folder / "rl_model_600_steps.zip")
    # A final save whose buffer does not open is skipped, with the reason.
    buffer = folder / "replay_buffer.pkl"
    good_buffer = buffer.read_bytes()
    buffer.write_bytes(b"")
    path, note = resolve_resume(str(folder), final=True)
    assert path == str(folder / "rl_model_600_steps.zip")
    assert "skipped the final save at 620 steps (replay_buffer.pkl: EOFError: Ran out of input)" in note
    # -i <run>/<ENV>.zip with that buffer beside it and no marker (a writer without atomic renames): the newest set.
    marker.unlink()
    path, note = resolve_resume(final, final=True)
    assert path == str(folder / "rl_model_600_steps.zip") and f"{final} is unusable (replay_buffer.pkl: EOFError" in note
    # No marker, files intact (killed just before it): -i RUN_FOLDER says the final save is incomplete.
    buffer.write_bytes(good_buffer)
    path, note = resolve_resume(str(folder), final=True)
    assert path == str(folder / "rl_model_600_steps.zip") and "the final save (SkewFit-FourRooms-v0.zip) is incomplete" in note
    assert resolve_resume(final, final=True) == (final, f"resuming from {final}")  # named, and its files open
    # Nothing else to resume from: one line.
    for name in os.listdir(folder):
        if name.startswith("rl_model_"):
            (folder / name).unlink()
    buffer.write_bytes(b"")
    with pytest.raises(ValueError, match=r"EOFError: Ran out of input, and no complete checkpoint set in"):
        resolve_resume(final, final=True)


def test_leftovers_of_dead_writers_are_removed(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid, live_pid = int(dead.stdout), os.getpid()
    (tmp_path / "sub").mkdir()
    names = {
        f"replay_buffer.partial.{dead_pid}.pkl": True,
        f"sub/vecnormalize.partial.{dead_pid}.pkl": True,
        f".vae.pt.partial.{dead_pid}.abc123.tmp": True,
        "rl_model_400_steps.partial.zip": True,  # an older version's name: no writer to wait for
        f"rl_model_400_steps.partial.{live_pid}.zip": False,  # being written
        "rl_model_400_steps.zip": False,
        "partial.txt": False,
    }
    for name in names:
        (tmp_path / name).write_bytes(b"x" * 10)
    removed = remove_leftovers(str(tmp_path))
    assert sorted(removed) == sorted((str(tmp_path / n), 10) for n, gone in names.items() if gone)
    assert {n for n in names if (tmp_path / n).exists()} == {n for n, gone in names.items() if not gone}


def test_resume_falls_back_over_an_incomplete_or_corrupt_set(run_dir, tmp_path):
    folder = tmp_path / "copy"
    folder.mkdir()
    for name in os.listdir(run_dir):
        if name.startswith("rl_model_"):
            (folder / name).write_bytes((run_dir / name).read_bytes())
    newest = str(folder / "rl_model_600_steps.zip")
    assert resolve_resume(newest)[0] == newest and resolve_resume(str(folder))[0] == newest
    # Killed while writing the buffer of the set at 600: a truncated file, with its marker (a writer
    # without atomic renames) -> skipped, with the reason.
    buffer = folder / "rl_model_replay_buffer_600_steps.pkl"
    buffer.write_bytes(buffer.read_bytes()[: buffer.stat().st_size // 2])
    path, note = resolve_resume(newest)
    assert path == str(folder / "rl_model_400_steps.zip") and "skipped the set at 600 steps" in note
    # Killed before its marker: the set is incomplete and never used.
    (folder / "rl_model_600_steps.complete").unlink()
    path, note = resolve_resume(str(folder))
    assert path == str(folder / "rl_model_400_steps.zip")
    # A corrupt VAE is a bad set too; nothing left -> one line.
    vae = folder / "rl_model_400_steps_vae.pt"
    vae.write_bytes(vae.read_bytes()[:300])
    with pytest.raises(ValueError, match="no complete checkpoint set"):
        resolve_resume(str(folder))
    # The CLI says it in one line and writes nothing.
    result = run_cli(["train", "-n", "100", "-f", "logs2", "-i", str(folder), *RUN, *FAST], tmp_path)
    assert result.returncode == 2 and "no complete checkpoint set" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "logs2").exists()


def test_resume_from_the_run_folder_continues(run_dir, tmp_path):
    result = run_cli(["train", "-n", "200", "-f", "logs", "-i", str(run_dir), *RUN, *FAST], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "resuming from the checkpoint set at 600 steps" in result.stdout


@pytest.mark.slow
def test_training_killed_at_random_moments_finishes(tmp_path):
    """SIGKILL a real training 5 times at random moments; each time resume from the run folder."""
    rng = random.Random(0)
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    cli = [sys.executable, "-m", "sb3_skewfit.cli", "train", "-f", "logs", "--save-freq", "150", *RUN, *FAST]
    runs = tmp_path / "logs" / "sac"

    def run_folders():  # <ENV>_<n>, by n (not resolved_configs/)
        folders = [p for p in runs.iterdir() if p.name.rsplit("_", 1)[-1].isdigit()] if runs.is_dir() else []
        return sorted(folders, key=lambda p: int(p.name.rsplit("_", 1)[1]))

    def newest_with_a_set():
        folders = run_folders()
        good = [f for f in folders if complete_sets(str(f))]
        return good[-1] if good else None

    steps_seen = []
    for attempt in range(6):
        last = newest_with_a_set()
        resume = ["-i", str(last)] if last is not None else []
        if last is not None:
            steps_seen.append(complete_sets(str(last))[0][0])
        proc = subprocess.Popen(
            [*cli, "-n", "1500", *resume], cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
        if attempt == 5:
            _, err = proc.communicate(timeout=600)
            assert proc.returncode == 0, err[-3000:]
            break
        time.sleep(rng.uniform(8.0, 20.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    final = run_folders()[-1]
    assert (final / "SkewFit-FourRooms-v0.zip").is_file()
    # Every resume started from a later set than the one before: no work was redone.
    assert len(steps_seen) >= 3 and steps_seen == sorted(steps_seen) and len(set(steps_seen)) == len(steps_seen)


@pytest.mark.parametrize("kind", ["replay_buffer", "vae", "model", "marker"])
def test_killed_during_a_write_resumes_from_the_previous_set(kind, tmp_path):
    """SIGKILL half-way through writing one file of the second set; resume continues from the first."""
    from stable_baselines3.common.save_util import load_from_zip_file

    env = dict(os.environ, PYTHONWARNINGS="ignore")
    helper = os.path.join(os.path.dirname(__file__), "kill_during_write.py")
    args = ["train", "-n", "600", "-f", "logs", "--save-freq", "200", *RUN, *FAST]
    proc = subprocess.run(
        [sys.executable, helper, kind, "2", *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-3000:]
    folder = tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_1"
    assert [steps for steps, _ in complete_sets(str(folder))] == [200]
    # The half-written file is under its temporary name: no final name holds a truncated file.
    assert not (folder / "rl_model_400_steps.complete").exists()
    written = {
        "model": folder / "rl_model_400_steps.zip",
        "replay_buffer": folder / "rl_model_replay_buffer_400_steps.pkl",
        "vae": folder / "rl_model_400_steps_vae.pt",
    }
    present = {k: str(p) for k, p in written.items() if p.exists()}
    if "model" in present:
        assert set_is_readable(present) is None
    else:
        for key, path in present.items():
            assert set_is_readable({"model": str(folder / "rl_model_200_steps.zip"), key: path}) is None
    result = run_cli(["train", "-n", "200", "-f", "logs", "-i", str(folder), *RUN, *FAST], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "resuming from the checkpoint set at 200 steps" in result.stdout
    data, _, _ = load_from_zip_file(str(tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_2" / "SkewFit-FourRooms-v0.zip"))
    assert data["num_timesteps"] == 400  # the step count went on from the set it resumed from


@pytest.mark.parametrize("kind", ["replay_buffer", "vae", "model", "marker"])
def test_killed_during_the_final_save_resumes_from_the_newest_complete_set(kind, tmp_path):
    """SIGKILL half-way through one file of the save at the end (sets at 200 and 400, the end at
    500): no final name holds a truncated file, and -i RUN_FOLDER resumes from the set at 400,
    saying so in one line, after removing the half-written temporary file."""
    from stable_baselines3.common.save_util import load_from_zip_file

    env = dict(os.environ, PYTHONWARNINGS="ignore")
    helper = os.path.join(os.path.dirname(__file__), "kill_during_write.py")
    args = ["train", "-n", "500", "-f", "logs", "--save-freq", "200", *RUN, *FAST]
    proc = subprocess.run(
        [sys.executable, helper, kind, "3", *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-3000:]
    folder = tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_1"
    assert [steps for steps, _ in complete_sets(str(folder))] == [400, 200] and final_save(str(folder)) is None
    present = {k: str(folder / n) for k, n in (("replay_buffer", "replay_buffer.pkl"), ("vae", "vae.pt"))}
    present = {k: p for k, p in present.items() if os.path.exists(p)}
    if (folder / "SkewFit-FourRooms-v0.zip").exists():
        present["model"] = str(folder / "SkewFit-FourRooms-v0.zip")
    assert set_is_readable({"model": str(folder / "rl_model_400_steps.zip"), **present}) is None
    leftovers = [n for n in os.listdir(folder) if ".partial." in n]
    assert len(leftovers) == 1  # the half-written file, under its temporary name
    result = run_cli(["train", "-n", "100", "-f", "logs", "-i", str(folder), *RUN, *FAST], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    said = [line for line in result.stdout.splitlines() if line.startswith("resuming from")]
    assert len(said) == 1 and said[0].startswith(
        f"resuming from the checkpoint set at 400 steps ({folder}/rl_model_400_steps.zip)"
    )
    assert ("the final save (SkewFit-FourRooms-v0.zip) is incomplete" in said[0]) == (kind == "marker")
    assert "removed 1 temporary file of an interrupted write" in result.stdout and not (folder / leftovers[0]).exists()
    data, _, _ = load_from_zip_file(str(tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_2" / "SkewFit-FourRooms-v0.zip"))
    assert data["num_timesteps"] == 500
