"""The package's layout: no import cycles, no module over 500 lines, the library importing nothing
from the application (tools/import_graph.py)."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _import_graph_tool():
    spec = importlib.util.spec_from_file_location("import_graph", ROOT / "tools" / "import_graph.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["import_graph"] = module
    spec.loader.exec_module(module)
    return module


def test_the_tool_finds_a_cycle_hidden_in_a_function(tmp_path):
    tool = _import_graph_tool()
    package = tmp_path / tool.PACKAGE
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from sb3_skewfit import b\n")
    (package / "b.py").write_text("def f():\n    from sb3_skewfit.a import x\n")
    (package / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from sb3_skewfit import a\n")
    graph = tool.import_graph(tmp_path)
    assert graph["sb3_skewfit.a"] == {"sb3_skewfit.b"}
    assert graph["sb3_skewfit.c"] == set()  # imports for type checkers only never run
    assert tool.cycles(graph) == [["sb3_skewfit.a", "sb3_skewfit.b"]]
    (package / "long.py").write_text("x = 1\n" * 501)
    assert tool.long_modules(500, tmp_path) == {"sb3_skewfit.long": 501}


def test_the_package_has_no_import_cycle():
    tool = _import_graph_tool()
    graph = tool.import_graph()
    assert len(graph) > 20
    assert tool.cycles(graph) == []


def test_no_module_is_over_500_lines():
    assert _import_graph_tool().long_modules(500) == {}


def test_the_tool_finds_a_library_module_importing_the_application(tmp_path):
    tool = _import_graph_tool()
    package = tmp_path / tool.PACKAGE
    (package / "zoo").mkdir(parents=True)
    for name in ("__init__.py", "zoo/__init__.py", "zoo/cli.py"):
        (package / name).write_text("")
    (package / "zoo" / "run.py").write_text("from sb3_skewfit import skew\n")
    (package / "skew.py").write_text("def f():\n    from sb3_skewfit.zoo.cli import main\n")
    (package / "cli.py").write_text("from sb3_skewfit.zoo.cli import main\n")  # an entry point
    assert tool.application_imports(tool.import_graph(tmp_path)) == {"sb3_skewfit.skew": ["sb3_skewfit.zoo.cli"]}


def test_the_library_imports_nothing_from_the_application():
    tool = _import_graph_tool()
    graph = tool.import_graph()
    assert any(m.startswith(tool.APPLICATION + ".") for m in graph)
    assert tool.application_imports(graph) == {}


def test_the_tool_finds_type_tests_on_buffer_and_vec_env_classes_outside_their_modules(tmp_path):
    tool = _import_graph_tool()
    package = tmp_path / tool.PACKAGE
    for folder in ("buffers", "vec_env", "callbacks"):
        (package / folder).mkdir(parents=True)
        (package / folder / "__init__.py").write_text("")
    (package / "__init__.py").write_text("")
    (package / "buffers" / "mine.py").write_text(
        "class MyBuffer:\n    def same(self, other):\n        return isinstance(other, MyBuffer)\n"
    )
    (package / "vec_env" / "wrap.py").write_text("from typing import Protocol\nclass Wrap: ...\nclass Asks(Protocol): ...\n")
    (package / "callbacks" / "cb.py").write_text(
        "from stable_baselines3.common.vec_env import unwrap_vec_wrapper\n"
        "from sb3_skewfit.buffers import mine\n"
        "def f(b, env):\n"
        "    return isinstance(b, (int, mine.MyBuffer)), unwrap_vec_wrapper(env, Wrap), isinstance(b, Asks)\n"
    )
    assert tool.foreign_type_tests(tmp_path) == [
        "sb3_skewfit.callbacks.cb:4: isinstance(..., MyBuffer)",
        "sb3_skewfit.callbacks.cb:4: unwrap_vec_wrapper(..., Wrap)",
    ]


def test_no_type_test_on_a_buffer_or_vec_env_class_outside_its_module():
    tool = _import_graph_tool()
    assert {"SkewFitReplayBuffer", "LatentSkewFitReplayBuffer", "LatentGoalVecEnv"} <= set(tool.typed_classes())
    assert tool.foreign_type_tests() == []
