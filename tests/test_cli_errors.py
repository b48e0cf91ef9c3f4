"""Every ordinary mistake, run as a user would: one line on stderr, a non-zero exit status and no
traceback (``SB3_SKEWFIT_DEBUG=1`` shows it); help pages in plain text that write nothing; a
full disk reported in one line that names the file and the save left intact."""

import ctypes
import os
import sys

import pytest
from cli_helpers import run_cli
from test_cli import FAST

from sb3_skewfit.checkpoint_files import complete_sets, final_save

# (arguments, part of the message). "{tmp}" is the test's folder, "{run}" a trained run folder.
CASES = [
    # Paths that are not what they should be.
    (["train", "-n", "10", "-f", "/etc/hostname"], "-f /etc/hostname is a file, not a folder"),
    (["train", "-n", "10", "-f", "/etc/hostname/logs"], "is inside a file (/etc/hostname)"),
    (["train", "-n", "10", "-i", "/etc/hostname"], "-i /etc/hostname: not a model (.zip) or a run folder"),
    (["train", "-n", "10", "-i", "{tmp}/notes.zip"], "not a zip archive (corrupt or truncated)"),
    (["train", "-n", "10", "-i", "{tmp}/missing.zip"], "no such model file or run folder"),
    (["train", "-n", "10", "-i", "{tmp}"], "no complete checkpoint set in"),
    (["enjoy", "--no-render", "-f", "/nonexistent"], "-f /nonexistent: no such log folder"),
    (["enjoy", "--no-render", "-f", "/etc/hostname"], "-f /etc/hostname: not a folder"),
    (["enjoy", "--no-render", "-f", "{run}"], "is a run folder; -f takes the log folder"),
    (["enjoy", "--no-render", "-f", "{tmp}"], "no sac run of SkewFit/FourRooms-v0 in it"),
    (["enjoy", "--no-render", "-f", "{logs}", "--exp-id", "7"], "--exp-id 7: no run folder"),
    # Values checked before training starts.
    (["train", "-n", "10", "-params", "buffer_size:-1"], "buffer_size must be an integer >= 1"),
    (["train", "-n", "10", "-params", "batch_size:0"], "batch_size must be an integer >= 1"),
    (["train", "-n", "10", "-params", "learning_starts:-5"], "learning_starts must be an integer >= 0"),
    (["train", "-n", "10", "-params", "gamma:1.5"], "gamma must be a number in [0, 1]"),
    (["train", "-n", "10", "-params", "train_freq:0"], "train_freq must be an integer >= 1"),
    (["train", "-n", "10", "-params", "learning_rate:-0.1"], "learning_rate must be > 0"),
    (["train", "-n", "10", "--num-threads", "0"], "--num-threads must be an integer >= 1"),
    (["train", "-n", "10", "--num-threads=-2"], "--num-threads must be an integer >= 1"),
    (["enjoy", "--no-render", "--num-threads", "0"], "--num-threads must be an integer >= 1"),
    (["enjoy", "--no-render", "-f", "{logs}", "--exp-id", "x"], "--exp-id must be an integer >= -1"),
    (["train", "-n", "abc"], "argument -n/--n-timesteps: invalid int value: 'abc'"),
    (["enjoy", "--algo", "ppo", "--no-render"], "this package trains SAC / TD3 / TQC"),
    (["train", "--algo", "ppo", "-n", "10"], "this package trains SAC / TD3 / TQC"),
    (["record-video", "--algo", "a2c"], "this package trains SAC / TD3 / TQC"),
    # Already one line before (kept as regression tests).
    (["train", "--env", "SkewFit/FourRoom-v0"], "unknown --env 'SkewFit/FourRoom-v0'"),
    (["train", "--algo", "sacc"], "unknown --algo 'sacc'"),
    (["train", "--variant", "nope", "-n", "10"], "no --variant 'nope'"),
    (["fly"], "unknown command 'fly'"),
    (["oracle", "--alpha", "1"], "alpha"),
    (["oracle", "--iterations", "0"], "--iterations 0 is not allowed"),
    (["train", "--final-eval-episodes", "-1"], "--final-eval-episodes must be >= 0"),
    (["train", "-n", "0"], "-n must be a number of env steps >= 1"),
    (["train", "-n", "-5"], "-n must be a number of env steps >= 1"),
    (["train", "-n", "50", "-params", "learning_starts:abc"], "a string without quotes"),
    # Found once training starts: HER-family buffers sample complete episodes only.
    (["train", "-n", "30", "-params", "learning_starts:5"], "set learning_starts above 20 steps of SkewFit/FourRooms-v0"),
    (["train", "-n", "30", "--variant", "her", "-params", "learning_starts:5"], "HerReplayBuffer samples complete episodes"),
    (["train", "-n", "50", "-params", "replay_buffer_class:SkewFitReplayBufferX"], "SkewFitReplayBufferX"),
    (
        ["train", "-n", "50", "-params", "callback:[{'sb3_skewfit.callbacks.VAETrainingCallbackX': dict()}]"],
        "VAETrainingCallbackX",
    ),
    (["train", "--keep-checkpoints", "0"], "--keep-checkpoints must be >= 1"),
    (["train", "-n", "10", "-conf", "missing.yml"], "cannot read config"),
    (["train", "-n", "10", "-conf", "x.py", "--variant", "mle"], "--variant mle needs a .yml config"),
    (["train", "-n", "10", "-params", "replay_buffer_kwargs.a.b:1"], "use NAME.KEYWORD:VALUE with one dot"),
    (["train", "-n", "10", "-params", "gamma.x:1"], "is 0.95, not a dict"),
    (["train", "-n", "10", "--env", "CartPole-v1"], "no hyperparameters for CartPole-v1"),
    (["enjoy", "--env", "SkewFit/Nope-v0"], "unknown --env 'SkewFit/Nope-v0'"),
    (["train", "--env", "SkewFit/FourRooms-v0#mle"], "use --env SkewFit/FourRooms-v0 --variant mle to train it"),
    (["record-video", "--env", "SkewFit/VisualDoor-v0#rig"], "--env SkewFit/VisualDoor-v0 to watch or record"),
    (["record-video", "--last-frames", "x.jpg"], "--last-frames must name a .png file"),
    (["record-video", "-f", "nowhere"], "The nowhere/sac folder was not found"),
    (["plot", "nothing"], "log folder nothing does not exist"),
    (["sweep"], "give a sweep file or --out FOLDER"),
    (["sweep", "missing.yml"], "sweep file missing.yml does not exist"),
    (["sweep", "--out", "o", "--jobs", "0"], "--jobs must be >= 1"),
]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A finished run (no replay buffer saved) and a folder of odd files."""
    tmp = tmp_path_factory.mktemp("errors")
    args = ["train", "-n", "200", "-f", "logs", "--eval-freq", "-1", "--verbose", "0", "--final-eval-episodes", "0"]
    result = run_cli([*args, "--no-progress", *FAST], tmp)
    assert result.returncode == 0, result.stderr[-3000:]
    odd = tmp / "odd"
    odd.mkdir()
    (odd / "notes.zip").write_text("not a zip")
    return {"run": tmp / "logs" / "sac" / "SkewFit-FourRooms-v0_1", "logs": tmp / "logs", "tmp": odd}


def assert_one_line(result, message, status=2):
    lines = result.stderr.strip().splitlines()
    assert result.returncode == status, result.stderr[-3000:]
    assert len(lines) == 1 and message in lines[0], result.stderr[-3000:]
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("args, message", CASES, ids=[" ".join(a)[:60] for a, _ in CASES])
def test_mistake_is_one_line(args, message, trained, tmp_path):
    for name, path in trained.items():
        args = [a.replace(f"{{{name}}}", str(path)) for a in args]
    result = run_cli(args, tmp_path, timeout=120)
    assert_one_line(result, message)
    if "must be" in message or "SAC / TD3 / TQC" in message or "-f /etc" in message:
        assert os.listdir(tmp_path) == []  # checked before anything is written


@pytest.mark.parametrize(
    "args",
    [
        ["train", "-n", "0"],
        ["train", "--algo", "sac", "--keep-checkpoints", "0"],
        ["train", "--env", "SkewFit/FourRoom-v0"],
        ["train", "-n", "10", "-f", "/etc/hostname"],
        ["train", "-n", "10", "-i", "{tmp}/missing.zip"],
        ["sweep", "--out", "o", "--jobs", "0"],
    ],
)
def test_flag_mistakes_are_caught_before_torch_is_imported(args, tmp_path):
    """The flags a user mistypes most are checked before torch, SB3 and rl_zoo3 load (seconds)."""
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    probe = (
        "import sys\nfrom sb3_skewfit.zoo.cli import main\ntry:\n    main(sys.argv[1:])\nexcept SystemExit as e:\n"
        "    print('exit', e.code, sorted(m for m in ('torch', 'stable_baselines3', 'rl_zoo3') if m in sys.modules))"
    )
    result = run_cli(["-c", probe, *args], tmp_path, timeout=120, command=[sys.executable])
    assert result.stdout.strip().splitlines()[-1] == "exit 2 []", result.stdout + result.stderr[-2000:]
    assert "error:" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["train", "-n", "10", "-f", "/etc/hostname"],
        ["train", "-n", "10", "-i", "/etc/hostname"],
        ["enjoy", "--algo", "ppo", "--no-render"],
        ["train", "-n", "10", "-params", "buffer_size:-1"],
        ["train", "-n", "50", "-params", "learning_starts:abc"],
    ],
)
def test_debug_shows_the_traceback(args, tmp_path):
    result = run_cli(args, tmp_path, timeout=120, env={"SB3_SKEWFIT_DEBUG": "1"})
    assert result.returncode != 0 and "Traceback" in result.stderr


def _drop_file_permission_override():
    """As root, lose the capability that writes through permissions (exec keeps it lost)."""
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    for capability in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
        if libc.prctl(24, capability, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            os._exit(97)


def test_read_only_log_folder_is_one_line(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    preexec = _drop_file_permission_override if os.geteuid() == 0 else None
    try:
        result = run_cli(["train", "-n", "10", "-f", str(folder / "logs")], tmp_path, timeout=120, preexec_fn=preexec)
        if result.returncode == 97:
            pytest.skip("cannot drop root's permission override here")
        assert_one_line(result, f"{folder} is read-only for this user")
    finally:
        folder.chmod(0o755)
    assert os.listdir(folder) == []


def test_enjoy_without_pygame_says_how_to_render(trained, tmp_path):
    hidden = tmp_path / "hidden"
    (hidden / "pygame").mkdir(parents=True)
    (hidden / "pygame" / "__init__.py").write_text("raise ImportError(\"No module named 'pygame'\")\n")
    env = {"PYTHONPATH": os.pathsep.join([str(hidden), *filter(None, [os.environ.get("PYTHONPATH")])])}
    result = run_cli(["enjoy", "-f", str(trained["logs"]), "-n", "5"], tmp_path, timeout=120, env=env)
    assert_one_line(result, "pip install pygame, or pass --no-render")


def test_resume_without_a_buffer_says_the_step_count_restarts(trained, tmp_path):
    model = trained["run"] / "SkewFit-FourRooms-v0.zip"
    args = ["train", "-n", "10", "-f", "logs", "--eval-freq", "-1", "--final-eval-episodes", "0", "--no-progress"]
    result = run_cli([*args, "-i", str(model), *FAST], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = result.stdout.splitlines()
    said = [i for i, line in enumerate(lines) if "the step count restarts at 0" in line]
    assert len(said) == 1 and f"no replay buffer saved with {model}" in lines[said[0]]
    assert said[0] < next(i for i, line in enumerate(lines) if line.startswith("Loading pretrained agent"))


@pytest.mark.parametrize("command", ["sweep", "plot", "train"])
def test_help_is_plain_text_and_writes_nothing(command, tmp_path):
    result = run_cli([command, "--help"], tmp_path, timeout=120)
    assert result.returncode == 0 and result.stderr == "", result.stderr[-2000:]
    assert "usage: sb3_skewfit" in result.stdout and "``" not in result.stdout and ":class:" not in result.stdout
    assert ":mod:" not in result.stdout and ":func:" not in result.stdout
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------------------ a full disk
KILL_HELPER = [sys.executable, os.path.join(os.path.dirname(__file__), "kill_during_write.py"), "--full"]
RUN = ["--eval-freq", "-1", "--verbose", "0", "--final-eval-episodes", "0", "--no-progress", "--save-replay-buffer"]


@pytest.mark.parametrize(
    "kind, call, failed",
    [
        ("replay_buffer", 2, "rl_model_replay_buffer_400_steps.pkl"),
        ("model", 2, "rl_model_400_steps.zip"),
        ("vae", 3, "vae.pt"),  # the final save's
        ("marker", 3, "SkewFit-FourRooms-v0.complete"),
    ],
)
def test_full_disk_is_one_line_naming_the_file_and_the_intact_save(kind, call, failed, tmp_path):
    """The file-size limit drops to 0 before one write (EFBIG from the kernel, as ENOSPC would be)."""
    args = ["train", "-n", "500", "-f", "logs", "--save-freq", "200", *RUN, *FAST]
    result = run_cli([kind, str(call), *args], tmp_path, command=KILL_HELPER)
    folder = "logs/sac/SkewFit-FourRooms-v0_1"
    newest = 200 if call == 2 else 400
    intact = f"the last complete save, the checkpoint set at {newest} steps ({folder}/rl_model_{newest}_steps.zip), is intact"
    assert_one_line(result, f"could not write {folder}/{failed} (File too large); {intact}", 1)
    folder = tmp_path / folder
    assert complete_sets(str(folder))[0][0] == newest and final_save(str(folder)) is None
    assert not [name for name in os.listdir(folder) if ".partial" in name or name.endswith(".tmp")]
