"""The README's drop-in example runs as written (with a shorter budget)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_drop_in_example_runs():
    text = README.read_text()
    block = re.search(r"## Drop-in buffer for an existing SB3 script\n\n```python\n(.*?)```", text, re.S).group(1)
    # Same code, a budget that fits a unit test: each shortened text must be in the README once,
    # so a README that changes fails here instead of running something else.
    code = block
    for old, new in (
        ("model.learn(20_000", "model.learn(1_200"),
        ('schedule="four_rooms"', "schedule=[dict(until=None, every=500, batches=10)]"),
        (
            "learning_starts=1000,",
            "learning_starts=300, policy_kwargs=dict(net_arch=[32, 32]), batch_size=64, buffer_size=10_000,",
        ),
    ):
        assert code.count(old) == 1, f"the README's drop-in example no longer has {old!r} once"
        code = code.replace(old, new)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    model = namespace["model"]
    assert model.num_timesteps == 1200
    assert model.replay_buffer.n_refreshes >= 2


def test_readme_test_command_is_the_ci_command():
    ci_lines = [line.strip() for line in (README.parent / ".ci" / "run").read_text().splitlines()]
    ci_lines = [line for line in ci_lines if line and not line.startswith("#")]
    match = re.search(r"```bash\n(pip install torch==[^\n]*&& (python -m pytest[^\n`]*))\n```", README.read_text())
    assert match, "the README's test command block is missing"
    # CI runs exactly the README's test command, once, and after it only builds the documentation ...
    test_command = match.group(2).strip()
    assert ci_lines.count(test_command) == 1, "CI does not run the README's test command exactly once"
    assert [line for line in ci_lines if "pytest" in line] == [test_command]
    after = ci_lines[ci_lines.index(test_command) + 1 :]
    assert after == ['python -m pip install -q ".[docs]"', "make doc"], f"CI does more after the tests than the docs: {after}"
    # ... after installing what the README installs: the same torch pin, then the test extras.
    torch_pin = re.search(r"torch==[\d.]+", match.group(1)).group(0)
    assert f"python -m pip install -q {torch_pin}" in ci_lines
    assert 'python -m pip install -q ".[test]"' in ci_lines
