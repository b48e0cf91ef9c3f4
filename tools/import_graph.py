"""The import graph of the ``sb3_skewfit`` package: its cycles, its longest modules, and the
library's imports of the application.

The application is ``sb3_skewfit.zoo`` (the command line over rl_zoo3); the rest of the package is
the library, which imports nothing from it, except the entry points kept at their old paths
(:data:`ENTRY_POINTS`: ``python -m sb3_skewfit`` and ``python -m sb3_skewfit.cli``).

Type tests on the package's replay buffer and VecEnv classes (the classes defined under
:data:`TYPED_PACKAGES`) stay in the module that defines the class: ``isinstance`` /
``issubclass`` / SB3's ``unwrap_vec_wrapper`` / ``is_vecenv_wrapped`` naming one of them anywhere
else is reported; other code asks through the Protocols and lookups those modules offer.

Every ``import`` and ``from ... import`` between the package's own modules counts, including those
inside functions (a function-level import hides a cycle from the interpreter, not from the reader).
Imports under ``if TYPE_CHECKING:`` are left out: they never run.

Usage: python tools/import_graph.py [--max-lines 500]
(exit status 1 on a cycle, a long module, a library module importing the application or a type
test on a buffer / VecEnv class outside its module)
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

PACKAGE = "sb3_skewfit"
ROOT = Path(__file__).resolve().parent.parent
APPLICATION = f"{PACKAGE}.zoo"
#: Library-side modules that only start the application's command line.
ENTRY_POINTS = (f"{PACKAGE}.__main__", f"{PACKAGE}.cli")
#: Packages whose classes only their own module tests for (replay buffers, VecEnv wrappers).
TYPED_PACKAGES = (f"{PACKAGE}.buffers", f"{PACKAGE}.vec_env")
TYPE_TESTS = ("isinstance", "issubclass", "unwrap_vec_wrapper", "is_vecenv_wrapped")


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Module name -> file, for every ``.py`` file of the package."""
    files = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        files[".".join(parts)] = path
    return files


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST, module: str, is_package: bool) -> set[str]:
    """Names of the modules that ``tree`` imports (absolute), outside ``if TYPE_CHECKING:`` blocks."""
    found: set[str] = set()
    package = module if is_package else module.rpartition(".")[0]

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            found.add(prefix)
            found.update(f"{prefix}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the package modules it imports (a submodule import also imports its packages)."""
    files = module_files(root)
    graph: dict[str, set[str]] = {}
    for module, path in files.items():
        names = _imports(ast.parse(path.read_text(), str(path)), module, path.name == "__init__.py")
        targets = set()
        for name in names:
            if name in files:
                targets.add(name)
            # ``import a.b.c`` runs a/__init__ and a/b/__init__ too; those are not edges of interest
            # for a module inside the same package (its own parents always run first).
        targets.discard(module)
        graph[module] = {t for t in targets if not module.startswith(t + ".")}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0

    def connect(node: str) -> None:
        nonlocal counter
        index[node] = low[node] = counter
        counter += 1
        stack.append(node)
        on_stack.add(node)
        for succ in sorted(graph.get(node, ())):
            if succ not in index:
                connect(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(max(1000, 10 * len(graph)))
    for node in sorted(graph):
        if node not in index:
            connect(node)
    return sorted(found)


def application_imports(graph: dict[str, set[str]]) -> dict[str, list[str]]:
    """Library module -> the application modules it imports (:data:`APPLICATION`), for those that do."""

    def in_application(name: str) -> bool:
        return name == APPLICATION or name.startswith(APPLICATION + ".")

    return {
        module: sorted(t for t in targets if in_application(t))
        for module, targets in sorted(graph.items())
        if not in_application(module) and module not in ENTRY_POINTS and any(in_application(t) for t in targets)
    }


def typed_classes(root: Path = ROOT) -> dict[str, str]:
    """Class name -> defining module, for the classes of :data:`TYPED_PACKAGES`."""
    found = {}
    for module, path in module_files(root).items():
        if any(module == p or module.startswith(p + ".") for p in TYPED_PACKAGES):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.ClassDef) and "Protocol" not in {getattr(b, "id", "") for b in node.bases}:
                    found[node.name] = module
    return found


def foreign_type_tests(root: Path = ROOT) -> list[str]:
    """``module:line: call(..., Class)`` for each type test on a class of :data:`TYPED_PACKAGES`
    outside the module that defines it."""
    classes = typed_classes(root)
    found = []
    for module, path in module_files(root).items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not (isinstance(node, ast.Call) and len(node.args) >= 2):
                continue
            func = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", None)
            if func not in TYPE_TESTS:
                continue
            target = node.args[1]
            names = target.elts if isinstance(target, ast.Tuple) else [target]
            for name in names:
                cls = name.attr if isinstance(name, ast.Attribute) else getattr(name, "id", None)
                if cls in classes and classes[cls] != module:
                    found.append(f"{module}:{node.lineno}: {func}(..., {cls})")
    return found


def long_modules(max_lines: int, root: Path = ROOT) -> dict[str, int]:
    """Modules with more than ``max_lines`` lines."""
    lengths = {m: len(p.read_text().splitlines()) for m, p in module_files(root).items()}
    return {m: n for m, n in sorted(lengths.items()) if n > max_lines}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-lines", type=int, default=500)
    args = parser.parse_args(argv)
    graph = import_graph()
    found = cycles(graph)
    long = long_modules(args.max_lines)
    upward = application_imports(graph)
    type_tests = foreign_type_tests()
    print(
        f"{len(graph)} modules, {sum(map(len, graph.values()))} imports, {len(found)} cycle(s), "
        f"{len(upward)} library module(s) importing {APPLICATION}, "
        f"{len(type_tests)} type test(s) on a buffer / VecEnv class outside its module"
    )
    for component in found:
        print("cycle: " + " <-> ".join(component))
    for module, n in long.items():
        print(f"over {args.max_lines} lines: {module} ({n})")
    for module, targets in upward.items():
        print(f"library imports the application: {module} -> {', '.join(targets)}")
    for line in type_tests:
        print(f"type test outside the class's module: {line}")
    return 1 if found or long or upward or type_tests else 0


if __name__ == "__main__":
    sys.exit(main())
