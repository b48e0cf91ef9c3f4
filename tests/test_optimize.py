"""rl_zoo3's hyperparameter search (``--optimize``) on the package's envs and configs, with an
Optuna study in SQLite and in a real PostgreSQL server shared by two searches (two machines)."""

import glob
import os
import shutil
import socket
import subprocess
import sys
import time

import pytest
from cli_helpers import run_cli

FAST = [
    "learning_starts:100",
    "batch_size:64",
    "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=None, every=100, batches=5)], "
    "vae_kwargs=dict(hidden_sizes=[32, 32]), entropy_samples=200)}]",
]


def optimize(cwd, storage, study, trials=1):
    return run_cli(
        [
            "train",
            "--env",
            "SkewFit/FourRooms-v0",
            "-n",
            "300",
            "--optimize",
            "--n-trials",
            str(trials),
            "--n-jobs",
            "1",
            "--sampler",
            "random",
            "--pruner",
            "none",
            "--n-evaluations",
            "1",
            "--eval-episodes",
            "2",
            "--storage",
            storage,
            "--study-name",
            study,
            "--final-eval-episodes",
            "0",
            "--no-progress",
            "-params",
            *FAST,
        ],
        cwd,
        timeout=600,
    )


def n_trials(storage, study):
    import optuna

    return len([t for t in optuna.load_study(study_name=study, storage=storage).trials if t.state.is_finished()])


def test_optimize_with_sqlite_storage_continues_the_same_study(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    for expected in (1, 2):  # a second search adds to the study the first one wrote
        result = optimize(tmp_path, storage, "four_rooms")
        assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
        assert n_trials(storage, "four_rooms") == expected
    assert glob.glob(str(tmp_path / "logs" / "sac" / "report_SkewFit-FourRooms-v0_*.csv"))


def _postgres_bin():
    found = shutil.which("initdb")
    if found:
        return os.path.dirname(os.path.realpath(found))
    versions = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    return os.path.dirname(versions[-1]) if versions else None


@pytest.fixture
def postgres(tmp_path):
    """A PostgreSQL server on 127.0.0.1 (Debian's package; .ci/run installs it), stopped after the test."""
    bin_dir = _postgres_bin()
    if bin_dir is None:
        pytest.skip("PostgreSQL is not installed (apt-get install postgresql; .ci/run does)")
    pytest.importorskip("psycopg")
    import tempfile

    root = tempfile.mkdtemp(prefix="sb3_skewfit_pg_")  # pytest's tmp folders are private to root
    data = os.path.join(root, "data")
    as_user = []
    if os.geteuid() == 0:  # the server refuses to run as root: run it as Debian's postgres user
        shutil.chown(root, "postgres")
        as_user = ["runuser", "-u", "postgres", "--"]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    subprocess.run(
        [*as_user, f"{bin_dir}/initdb", "-D", str(data), "-U", "postgres", "--auth=trust"],
        check=True,
        capture_output=True,
        timeout=120,
    )
    subprocess.run(
        [
            *as_user,
            f"{bin_dir}/pg_ctl",
            "-D",
            str(data),
            "-l",
            os.path.join(root, "server.log"),
            "-w",
            "-o",
            f"-h 127.0.0.1 -p {port} -k {root}",
            "start",
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    try:
        subprocess.run(
            [*as_user, f"{bin_dir}/createdb", "-h", "127.0.0.1", "-p", str(port), "-U", "postgres", "optuna"],
            check=True,
            capture_output=True,
            timeout=60,
        )
        yield f"postgresql://postgres@127.0.0.1:{port}/optuna"
    finally:
        subprocess.run(
            [*as_user, f"{bin_dir}/pg_ctl", "-D", str(data), "-m", "fast", "-w", "stop"], capture_output=True, timeout=120
        )
        shutil.rmtree(root, ignore_errors=True)


def test_two_searches_share_one_study_in_postgresql(tmp_path, postgres):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    # As the README says: create the study once (its tables must not be created by two at once),
    # then every machine runs the same command in its own folder against the one database, at once.
    created = subprocess.run(
        [
            os.path.join(os.path.dirname(sys.executable), "optuna"),
            "create-study",
            "--storage",
            postgres,
            "--study-name",
            "shared",
            "--direction",
            "maximize",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert created.returncode == 0, created.stderr[-2000:]
    procs = []
    start = time.time()
    from cli_helpers import CLI

    for folder in ("a", "b"):
        env = dict(os.environ, PYTHONWARNINGS="ignore")
        args = [
            "train",
            "--env",
            "SkewFit/FourRooms-v0",
            "-n",
            "300",
            "--optimize",
            "--n-trials",
            "1",
            "--n-jobs",
            "1",
            "--sampler",
            "random",
            "--pruner",
            "none",
            "--n-evaluations",
            "1",
            "--eval-episodes",
            "2",
            "--storage",
            postgres,
            "--study-name",
            "shared",
            "--final-eval-episodes",
            "0",
            "--no-progress",
            "-params",
            *FAST,
        ]
        procs.append(
            subprocess.Popen(
                CLI + args, cwd=tmp_path / folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
            )
        )
    outputs = [p.communicate(timeout=600)[0] for p in procs]
    for p, out in zip(procs, outputs, strict=False):
        assert p.returncode == 0, out[-3000:]
    assert n_trials(postgres, "shared") == 2, f"after {time.time() - start:.0f}s"


def test_optimize_without_a_postgresql_driver_is_refused_before_it_starts(tmp_path, monkeypatch):
    import importlib.util

    from sb3_skewfit.zoo.cli import CLIError, _check_optimize_dependencies

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "psycopg" else real(name, *a))
    with pytest.raises(CLIError, match=r"needs psycopg: pip install 'sb3_skewfit\[optimize\]'"):
        _check_optimize_dependencies(["--optimize", "--storage", "postgresql://u@h:5432/db"])
    _check_optimize_dependencies(["--optimize", "--storage", "sqlite:///x.db"])  # no driver needed
    _check_optimize_dependencies(["--storage", "postgresql://u@h/db"])  # no search: nothing to check
