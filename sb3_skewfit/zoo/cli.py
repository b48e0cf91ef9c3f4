"""``sb3_skewfit`` command line: ``train`` and ``enjoy`` through rl_zoo3 with the bundled configs,
``sweep`` (many ``train`` runs, resumable, locally or on Ray: :mod:`sb3_skewfit.zoo.sweep`),
``record-video`` (an MP4 of a trained agent, observation beside goal), ``oracle`` (the Four
Rooms entropy experiment of App. C.2) and ``plot`` (learning curves).

``sb3_skewfit train --algo sac --env SkewFit/FourRooms-v0 [--variant mle] [rl_zoo3 flags...]``
runs rl_zoo3's training with ``zoo_configs/<algo>.yml``, with a progress bar (``--no-progress``
turns it off) and one torch thread unless ``--num-threads N`` says otherwise, then evaluates the
trained policy on the env's own goals (``--final-eval-episodes N``, 100 by default, 0 skips it):
it prints the success rate and the final distances and writes them to ``final_evaluation.json``
in the run folder. A config file holds one entry per env id (the Skew-Fit configuration) and
variants keyed ``"<env id>#<variant>"`` (e.g. the alpha = 0 /
RIG baselines); ``--variant`` picks one. Every other flag is rl_zoo3's own (-n, --seed, -f,
--tensorboard-log, -params, --progress, -conf, --eval-freq, ...).

The chosen entry is resolved into an ordinary rl_zoo3 config (a python config module under
``<log folder>/<algo>/resolved_configs/``, see :func:`sb3_skewfit.zoo.config.resolve_entry`) and
passed to rl_zoo3 with ``-conf``; plain ``python -m rl_zoo3.train ... -conf <that file>`` trains
the same thing. An entry may hold ``eval_env_kwargs`` (keyword arguments of the evaluation env on
top of ``env_kwargs``, e.g. ``eval_goals: true`` for the presampled goal images): they become
rl_zoo3's ``--eval-env-kwargs``, which, given, overrides them. The zoo's evaluation callback is a
:class:`~sb3_skewfit.callbacks.GoalEvalCallback` (true-state final metrics, the training VAE).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
from typing import Any

from sb3_skewfit.zoo.config import (
    CLIError,
    OneLineParser,
    check_algo,
    check_env_id,
    check_hyperparams,
    check_writable_folder,
    default_config,
    int_flag,
    parse_store_dict,
    plain_text,
    resolve_entry,
    split_dotted_params,
)

DEFAULT_ENV = "SkewFit/FourRooms-v0"
DEFAULT_ALGO = "sac"
ENV_PACKAGE = "sb3_skewfit.envs"


TRAIN_HELP = """usage: sb3_skewfit train [--algo ALGO] [--env ENV_ID] [--variant NAME] [--final-eval-episodes N]
                         [--no-progress] [rl_zoo3 flags ...]

Train with rl_zoo3 and the bundled configs (zoo_configs/<algo>.yml), then evaluate the trained
policy on the env's own goals.

sb3_skewfit flags:
  --algo ALGO               sac (default), td3, tqc
  --env ENV_ID              a registered SkewFit/ env (default SkewFit/FourRooms-v0)
  --variant NAME            the config entry "<env id>#NAME" (e.g. mle, her, rig, hazan);
                            without it, the env id's entry (RIG + Skew-Fit / Skew-Fit)
  --final-eval-episodes N   episodes of the final evaluation on the env's goals (default 100; 0 skips);
                            success and final distances are printed and written to final_evaluation.json
  --no-progress             no progress bar (on by default)
  --num-threads N           torch threads (default here 1: faster for these small networks on few cores)
  --save-freq N             a checkpoint set every N steps: model, VAE, VecNormalize and (with
                            --save-replay-buffer) the buffer, each file atomic, then a .complete marker
  --keep-checkpoints K      keep only the K newest complete sets (default: all)
  -i PATH                   resume: a run folder (its newest complete save: a checkpoint set, or the
                            save at the end where it is newer), rl_model_<N>_steps.zip (that set, or
                            the newest good one before it if it is incomplete or corrupt) or <ENV>.zip

The save at the end (also after SIGTERM or Ctrl-C) is a set as the checkpoints are. Exit status: 0
done, 2 a usage error (one line; SB3_SKEWFIT_DEBUG=1 shows the traceback), 1 a write that failed for
lack of room (one line: the file and the last complete save, which is intact), 143 after SIGTERM and
130 after Ctrl-C, once saved (one line says where); 141 when the reader of stdout went away (a
listing piped into head: quietly).
"""


def cmd_train(argv: list[str]) -> None:
    pre = OneLineParser(add_help=False)
    pre.add_argument("--algo", default=DEFAULT_ALGO)
    pre.add_argument("--env", default=DEFAULT_ENV)
    pre.add_argument("--variant", default=None)
    pre.add_argument("--final-eval-episodes", type=int, default=100)
    pre.add_argument("-n", "--n-timesteps", type=int, default=-1)
    pre.add_argument("--no-progress", action="store_true")
    pre.add_argument("--keep-checkpoints", type=int, default=None)
    pre.add_argument("-i", "--trained-agent", default="")
    pre.add_argument("-conf", "--conf-file", default=None)
    pre.add_argument("-params", "--hyperparams", nargs="+", action="extend", default=[])
    pre.add_argument("--env-kwargs", nargs="+", action="extend", default=None)
    pre.add_argument("--eval-env-kwargs", nargs="+", action="extend", default=None)
    pre.add_argument("-f", "--log-folder", default="logs")
    pre.add_argument("--gym-packages", nargs="+", action="extend", default=None)
    pre.add_argument("-h", "--help", action="store_true")
    args, rest = pre.parse_known_args(argv)
    if args.help:  # rl_zoo3's help follows ours; nothing is resolved or written
        from sb3_skewfit.zoo import _zoo_compat
        from sb3_skewfit.zoo.exp_manager import SkewFitExperimentManager

        print(TRAIN_HELP)
        print("rl_zoo3 flags (all accepted):\n")
        _zoo_compat.run_train(SkewFitExperimentManager, ["sb3_skewfit train", "--help"])
        return
    # The flags are checked before torch, SB3 and rl_zoo3 are imported: a mistake costs no wait.
    if args.keep_checkpoints is not None and args.keep_checkpoints < 1:
        raise CLIError(f"--keep-checkpoints must be >= 1 (complete checkpoint sets kept), got {args.keep_checkpoints}")
    if args.n_timesteps == 0 or args.n_timesteps < -1:
        raise CLIError(
            f"-n must be a number of env steps >= 1 (or left out for the config's n_timesteps), got {args.n_timesteps}"
        )
    if args.n_timesteps != -1:
        rest = [*rest, "-n", str(args.n_timesteps)]
    if args.final_eval_episodes < 0:
        raise CLIError(f"--final-eval-episodes must be >= 0 (0 skips the final evaluation), got {args.final_eval_episodes}")
    if not args.no_progress and not any(a in ("-P", "--progress") for a in rest):
        rest = [*rest, "--progress"]
    if int_flag(rest, "--num-threads", 1, "torch threads") is None:
        # One torch thread: these small-batch networks ran 5x slower with torch's default of one
        # thread per core on a 2-core machine (threads fight over the cores with the env and VAE).
        rest = [*rest, "--num-threads", "1"]
    check_algo(args.algo)
    check_env_id(args.env)
    check_writable_folder(args.log_folder, "-f")
    _check_optimize_dependencies(rest)
    if args.trained_agent:
        from sb3_skewfit.zoo.resume import resume_from

        rest = [*rest, "-i", resume_from(args.trained_agent)]
    from sb3_skewfit.zoo import _zoo_compat
    from sb3_skewfit.zoo.exp_manager import (
        RunRecord,
        SkewFitExperimentManager,
        signals_stop_training,
        stopped_line,
    )

    _zoo_compat.name_package_in_params()
    zoo_argv = ["--algo", args.algo, "--env", args.env, "-f", args.log_folder, *rest]
    zoo_argv += ["--gym-packages", *(args.gym_packages or [ENV_PACKAGE]), *_config_argv(args)]
    global _run
    _run = RunRecord()
    manager = functools.partial(
        SkewFitExperimentManager,
        final_eval_episodes=args.final_eval_episodes,
        keep_checkpoints=args.keep_checkpoints,
        record=_run,
    )
    with signals_stop_training(_run):
        _zoo_compat.run_train(manager, ["sb3_skewfit train", *zoo_argv])
    if _run.signal is not None:  # stopped by a signal, then saved: say where, exit as a signalled process
        print(f"sb3_skewfit train: {stopped_line(_run, _run.signal)}", file=sys.stderr)
        sys.exit(128 + _run.signal)


# The training run of this process (its folder, a signal that stopped it, its final save).
_run: Any = None


def _config_argv(args: argparse.Namespace) -> list[str]:
    """rl_zoo3's ``-conf`` (the entry resolved into a python config), ``-params``, ``--env-kwargs``
    and ``--eval-env-kwargs`` for ``train``."""
    plain_params, dotted = split_dotted_params(args.hyperparams)
    argv = ["-params", *plain_params] if plain_params else []
    if args.env_kwargs:
        argv += ["--env-kwargs", *args.env_kwargs]
    conf = args.conf_file or default_config(args.algo)
    if conf.endswith((".yml", ".yaml")):
        resolved = resolve_entry(conf, args.env, args.variant, dotted, args.algo)
        # Checked before anything is written (the experiment manager checks again, after rl_zoo3 merges).
        check_hyperparams({**resolved.hyperparams, **(parse_store_dict(plain_params) or {})}, f"the {resolved.key} entry")
        conf = resolved.write(os.path.join(args.log_folder, args.algo, "resolved_configs"))
        eval_kwargs = args.eval_env_kwargs or resolved.eval_env_kwargs_args(parse_store_dict(args.env_kwargs))
        print(f"Resolved config: {conf} ({resolved.key} of {resolved.source}); plain rl_zoo3 trains it with")
        print(f"  {resolved.plain_command(conf)}")
    else:  # a python config (file or module) goes to rl_zoo3 as it is
        if args.variant or dotted:
            what = f"--variant {args.variant}" if args.variant else "-params NAME.KEYWORD:VALUE"
            raise CLIError(f"{what} needs a .yml config; -conf {conf} is a python config: set the entry there")
        eval_kwargs = args.eval_env_kwargs
    argv += ["-conf", conf]
    return argv + (["--eval-env-kwargs", *eval_kwargs] if eval_kwargs else [])


def _check_optimize_dependencies(rest: list[str]) -> None:
    """``--optimize`` (rl_zoo3's Optuna search) needs pandas for its report and a driver for a
    PostgreSQL ``--storage``: say so before the search starts, not after its trials."""
    if not any(a == "-optimize" or a.startswith("--optimize") for a in rest):
        return
    import importlib.util

    if importlib.util.find_spec("pandas") is None:
        raise CLIError("--optimize writes its report with pandas: pip install 'sb3_skewfit[optimize]'")
    storage = next((rest[i + 1] for i, a in enumerate(rest[:-1]) if a == "--storage"), "")
    if storage.startswith("postgresql") and importlib.util.find_spec("psycopg") is None:
        raise CLIError(
            f"--storage {storage.split('@')[-1]}: PostgreSQL storage needs psycopg: pip install 'sb3_skewfit[optimize]'"
        )


def cmd_enjoy(argv: list[str]) -> None:
    pre = OneLineParser(add_help=False)
    pre.add_argument("--algo", default=DEFAULT_ALGO)
    pre.add_argument("--env", default=DEFAULT_ENV)
    pre.add_argument("-f", "--folder", default="logs")
    args, rest = pre.parse_known_args(argv)
    check_algo(args.algo)
    check_env_id(args.env)
    int_flag(rest, "--num-threads", 1, "torch threads")
    exp_id = int_flag(rest, "--exp-id", -1, "the run number; 0: the latest, -1: no run folder")
    _check_enjoy_folder(args.folder, args.algo, args.env, 0 if exp_id is None else exp_id)
    if "--no-render" not in rest:
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        try:
            import pygame  # noqa: F401  (gymnasium's human rendering draws with it)
        except ImportError:
            raise CLIError("enjoy renders into a pygame window: pip install pygame, or pass --no-render") from None
    from sb3_skewfit.latent import frame_sender
    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint
    from sb3_skewfit.zoo import _zoo_compat

    def fix_hyperparams(hyperparams):
        # rl_zoo3 passes the env to ``load`` only for "HerReplayBuffer" configs; ours are subclasses.
        if "SkewFitReplayBuffer" in str(hyperparams.get("replay_buffer_class", "")):
            hyperparams["replay_buffer_class"] = "HerReplayBuffer"
        return hyperparams

    model_paths: list[str] = []

    def on_test_env(env):
        latent = frame_sender(env)
        if latent is not None:
            # The policy acts on latents: encode with the VAE trained alongside it.
            model_path = model_paths[-1] if model_paths else "the model"
            checkpoint = find_vae_checkpoint(model_path, required=False) if model_paths else None
            if checkpoint is None:
                raise CLIError(f"no VAE checkpoint (vae.pt or <model>_vae.pt) beside {model_path}: the policy needs its VAE")
            latent.load_vae_weights(checkpoint)
        return env

    zoo_argv = ["sb3_skewfit enjoy", "--algo", args.algo, "--env", args.env, "-f", args.folder, *rest]
    if "--gym-packages" not in rest:
        zoo_argv += ["--gym-packages", ENV_PACKAGE]
    _zoo_compat.run_enjoy(zoo_argv, fix_hyperparams, model_paths.append, on_test_env)


def _check_enjoy_folder(folder: str, algo: str, env_id: str, exp_id: int) -> None:
    """A one-line CLIError unless ``folder`` is a log folder holding the ``<algo>/<ENV>_<n>/`` run
    that ``enjoy --exp-id`` names (and a hint where it is a run folder itself)."""
    from rl_zoo3.utils import EnvironmentName, get_latest_run_id

    if not os.path.isdir(folder):
        raise CLIError(f"-f {folder}: {'not a folder' if os.path.exists(folder) else 'no such log folder'}")
    env_name = str(EnvironmentName(env_id))
    algo_dir = os.path.join(folder, algo)
    latest = get_latest_run_id(algo_dir, EnvironmentName(env_id)) if os.path.isdir(algo_dir) else 0
    if exp_id >= 0 and latest == 0:
        names = os.listdir(folder)
        if f"{env_name}.zip" in names or any(n.endswith((".monitor.csv", ".complete")) for n in names):
            run_name = os.path.basename(os.path.normpath(os.path.abspath(folder)))
            number = run_name.rsplit("_", 1)[-1] if run_name.rsplit("_", 1)[-1].isdigit() else "N"
            log_folder = os.path.dirname(os.path.dirname(os.path.normpath(folder))) or "."
            raise CLIError(
                f"-f {folder} is a run folder; -f takes the log folder that holds <algo>/<env>_<n>/: "
                f"-f {log_folder} --exp-id {number}"
            )
        raise CLIError(f"-f {folder}: no {algo} run of {env_id} in it (train writes them to {algo_dir}/{env_name}_<n>/)")
    if exp_id > 0 and not os.path.isdir(os.path.join(algo_dir, f"{env_name}_{exp_id}")):
        raise CLIError(f"--exp-id {exp_id}: no run folder {os.path.join(algo_dir, f'{env_name}_{exp_id}')}")


def cmd_record_video(argv: list[str]) -> None:
    parser = OneLineParser(
        prog="sb3_skewfit record-video",
        description="Write an MP4 of a trained agent (from pixels, or on the state of a MuJoCo scene): each frame is the "
        "observation beside its goal image.",
    )
    parser.add_argument("--algo", default=DEFAULT_ALGO)
    parser.add_argument("--env", default="SkewFit/VisualDoor-v0")
    parser.add_argument("-f", "--folder", default="logs", help="rl_zoo3 log folder")
    parser.add_argument("--exp-id", type=int, default=0, help="run id (0: the latest)")
    parser.add_argument("--load-best", action="store_true")
    parser.add_argument("--load-checkpoint", default=None, help="steps of an rl_model_<steps>_steps.zip checkpoint")
    parser.add_argument("--load-last-checkpoint", action="store_true")
    parser.add_argument("-n", "--n-episodes", type=int, default=1)
    parser.add_argument("-o", "--output", default=None, help="the .mp4 (default: <run>/videos/<model name>.mp4)")
    parser.add_argument("--scale", type=int, default=4, help="upscaling of the frames")
    parser.add_argument(
        "--image-size",
        type=int,
        default=None,
        help="side in pixels of the frames of a model trained on the state (default 48; e.g. 128 for SkewFit/AntGoal-v0)",
    )
    parser.add_argument("--fps", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-kwargs", type=str, nargs="+", default=None, help="env keyword arguments key:value")
    parser.add_argument(
        "--last-frames", default=None, help="also write a PNG of each episode's last frame beside its goal, with its metric"
    )
    args = parser.parse_args(argv)
    check_algo(args.algo)
    check_env_id(args.env)
    if args.last_frames is not None and not args.last_frames.lower().endswith(".png"):
        raise CLIError(f"--last-frames must name a .png file, got {args.last_frames!r}")
    import numpy as np
    from rl_zoo3.utils import EnvironmentName, get_model_path

    from sb3_skewfit.evaluation import DEFAULT_METRICS
    from sb3_skewfit.seeding import evaluation_seed
    from sb3_skewfit.zoo.video import record_video, save_last_frames

    env_kwargs: dict[str, Any] = parse_store_dict(args.env_kwargs) or {}
    try:
        name_prefix, model_path, log_path = get_model_path(
            args.exp_id,
            args.folder,
            args.algo,
            EnvironmentName(args.env),
            args.load_best,
            args.load_checkpoint,
            args.load_last_checkpoint,
        )
    except (AssertionError, ValueError) as e:
        raise CLIError(
            str(e).strip().splitlines()[0] if str(e).strip() else f"no trained {args.algo} model for {args.env}"
        ) from None
    output = args.output or os.path.join(log_path, "videos", f"{name_prefix}.mp4")
    result = record_video(
        model_path,
        args.env,
        output,
        algo=args.algo,
        n_episodes=args.n_episodes,
        env_kwargs=env_kwargs,
        scale=args.scale,
        fps=args.fps,
        seed=int(evaluation_seed(args.seed) or 0),  # goals the agent never trained on, whatever --seed
        image_size=args.image_size,
    )
    episodes = result["episodes"]
    metrics = ", ".join(
        f"{k} {np.mean([e[k] for e in episodes]):.4f}"
        for k, v in episodes[0].items()
        if k != "length" and isinstance(v, float)  # the goal vectors are lists
    )
    print(f"wrote {result['n_frames']} frames of {len(episodes)} episodes to {result['path']} ({result['kind']})")
    if metrics:
        print(f"final metrics (mean over episodes): {metrics}")
    # Each episode's final metrics and true goal vectors, the raw data of what the video shows.
    episodes_path = os.path.splitext(output)[0] + "_episodes.json"
    record = {"model": model_path, "env": args.env, "seed": args.seed, "episodes": episodes}
    with open(episodes_path, "w") as f:
        json.dump(record, f, indent=1)
    print(f"wrote the final metrics of each episode to {episodes_path}")
    if args.last_frames is not None:
        metric = next((k for k in DEFAULT_METRICS if k in episodes[0]), None)
        titles = [f"episode {i + 1}" + (f": {metric} {e[metric]:.3f}" if metric else "") for i, e in enumerate(episodes)]
        save_last_frames(result["last_frames"], titles, args.last_frames)
        print(f"wrote the last frames of {len(titles)} episodes (observation | goal) to {args.last_frames}")


def cmd_oracle(argv: list[str]) -> None:
    from sb3_skewfit.zoo.oracle_command import main as oracle_main

    oracle_main(argv)


def cmd_plot(argv: list[str]) -> None:
    from sb3_skewfit.zoo.plotting import main as plot_main

    plot_main(argv)


def cmd_sweep(argv: list[str]) -> None:
    from sb3_skewfit.zoo.sweep import main as sweep_main

    sweep_main(argv)


COMMANDS = {
    "train": cmd_train,
    "sweep": cmd_sweep,
    "enjoy": cmd_enjoy,
    "record-video": cmd_record_video,
    "oracle": cmd_oracle,
    "plot": cmd_plot,
}


def main(argv: list[str] | None = None) -> None:
    """Run one command. Exit status: 0 done; 2 a usage error (one line on stderr, the traceback with
    ``SB3_SKEWFIT_DEBUG=1``); 1 a write that failed for lack of room (one line: the file, and the
    last complete save, which is intact); 128 + the signal after SIGTERM (143) or Ctrl-C (130),
    once the run has saved; 141 (128 + SIGPIPE) when the reader of stdout went away."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: sb3_skewfit {{{','.join(COMMANDS)}}} ... | --version\n\n{plain_text(__doc__)}")
        sys.exit(0 if argv else 2)
    if argv[0] == "--version":
        from sb3_skewfit.version import __version__

        print(f"sb3_skewfit {__version__}")
        sys.exit(0)
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"sb3_skewfit: error: unknown command {command!r}: use one of {sorted(COMMANDS)}", file=sys.stderr)
        sys.exit(2)
    try:
        COMMANDS[command](rest)
    except KeyboardInterrupt:
        import signal

        from sb3_skewfit.zoo.exp_manager import stopped_line

        run = _run if command == "train" else None
        signum = run.signal if run is not None and run.signal is not None else signal.SIGINT
        print(f"sb3_skewfit {command}: {stopped_line(run, signum)}", file=sys.stderr)
        sys.exit(128 + signum)
    except Exception as e:
        if isinstance(e, BrokenPipeError) and _stdout_closed():
            _exit_stdout_closed(command)
        if os.environ.get("SB3_SKEWFIT_DEBUG"):
            raise
        line, status = _error_line(e, _run if command == "train" else None)
        if line is None:
            raise
        print(f"sb3_skewfit {command}: error: {line}", file=sys.stderr)
        sys.exit(status)


def _stdout_closed() -> bool:
    """Whether the reader of stdout went away (``sb3_skewfit sweep ... --dry-run | head``)."""
    import select

    try:
        sys.stdout.flush()
    except BrokenPipeError:
        return True
    try:  # the data of the failed write is gone, so flush() may pass: ask the pipe itself
        poll = select.poll()
        poll.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & (select.POLLERR | select.POLLHUP) for _, events in poll.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll() (Windows), or no file descriptor
        return False


def _exit_stdout_closed(command: str) -> None:
    """Exit 128 + SIGPIPE, as a shell tool does when its reader closes the pipe: quietly, except a
    training, which says on stderr which of its saves is complete."""
    import signal

    # Point stdout at /dev/null so that the interpreter's own flush at exit does not fail again.
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    sigpipe = getattr(signal, "SIGPIPE", None)  # none on Windows: exit 1 there
    if command == "train":
        from sb3_skewfit.zoo.exp_manager import stopped_line

        where = stopped_line(_run, sigpipe) if sigpipe is not None else "stdout closed"
        print(f"sb3_skewfit train: {where}", file=sys.stderr)
    sys.exit(1 if sigpipe is None else 128 + sigpipe)


def _error_line(e: Exception, run: Any) -> tuple[str | None, int]:
    """The one line and exit status of an error a user can act on; None for a bug (a traceback)."""
    from sb3_skewfit.checkpoint_files import WriteFailed, intact_note, no_room_error

    if isinstance(e, CLIError):
        return str(e), 2
    if isinstance(e, WriteFailed):
        return str(e), 1
    no_room = no_room_error(e)
    if no_room is not None:
        where = f"; {intact_note(run.save_path)}" if run is not None and run.save_path else ""
        return f"could not write {no_room.filename or 'a file'} ({no_room.strerror or no_room}){where}", 1
    if not isinstance(e, (ValueError, OSError, TypeError, KeyError, NameError, SyntaxError, AttributeError, ImportError)):
        return None, 1
    # NameError / SyntaxError: a -params or config value that is not Python (learning_starts:abc);
    # AttributeError / ImportError: a config naming a class that does not exist.
    message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    if isinstance(e, (NameError, SyntaxError)):
        message += (
            " (in a -params or config value: a misspelt class name, or a string without quotes;"
            " values are Python expressions: numbers, 'quoted strings', dict(...))"
        )
    elif isinstance(e, (AttributeError, ImportError)):
        message += " (check the class and module names in the config and -params)"
    return f"{message} (set SB3_SKEWFIT_DEBUG=1 for the traceback)", 2


if __name__ == "__main__":
    main()
