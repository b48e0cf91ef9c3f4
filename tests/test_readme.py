"""The README's drop-in example runs as written (with a shorter budget)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_drop_in_example_runs():
    text = README.read_text()
    block = re.search(r"## Drop-in buffer for an existing SB3 script\n\n```python\n(.*?)```", text, re.S).group(1)
    # Same code, a budget that fits a unit test.
    code = block.replace("model.learn(20_000", "model.learn(1_200").replace(
        'schedule="four_rooms"', "schedule=[dict(until=None, every=500, batches=10)]"
    )
    code = code.replace(
        "learning_starts=1000,",
        "learning_starts=300, policy_kwargs=dict(net_arch=[32, 32]), batch_size=64, buffer_size=10_000,",
    )
    assert code != block
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    model = namespace["model"]
    assert model.num_timesteps == 1200
    assert model.replay_buffer.n_refreshes >= 2


def test_readme_test_command_is_the_ci_command():
    ci = (README.parent / ".ci" / "run").read_text()
    command = re.search(r"&& (python -m pytest[^\n`]*)", README.read_text()).group(1)
    assert command.strip() in ci.splitlines()
