"""Each layer imports only the layers before it (ARCHITECTURE.md), checked on the source."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import adaptrack

LAYERS = [
    "model",
    "geometry",
    "synthesis",
    "codegen",
    "sim",
    "analysis",
    "robots",
    "decentralized",
    "scenarios",
    "report",
    "cli",
]
ROOT = Path(adaptrack.__file__).parent
# modules at the package root that any layer may use
SHARED = {"_errors", "_sources", "_version"}
# only these layers may import matplotlib or a CLI library (STYLE.md habit 2)
PRESENTATION = {"report", "cli"}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _module_level(tree: ast.AST):
    """Nodes that run when the module is imported: everything except the bodies of
    functions and lambdas and of ``if TYPE_CHECKING:`` (class bodies and other
    top-level if/try blocks do run)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            children = [node.test, *node.orelse]
        else:
            children = list(ast.iter_child_nodes(node))
        stack += [
            child
            for child in children
            if not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
        ]


def _imports(
    path: Path, package: list[str], *, module_level_only: bool = False
) -> list[tuple[str, int]]:
    """Imported module names with their lines; ``module_level_only`` skips imports
    inside functions (lazy imports, which run only when the function is called)."""
    out = []
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in _module_level(tree) if module_level_only else ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            out.append((mod, node.lineno))
    return out


def test_layers_import_only_earlier_layers():
    problems = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        parts = list(rel.parts)
        if len(parts) < 3 or parts[1] not in LAYERS:
            continue
        layer = LAYERS.index(parts[1])
        package = parts[:-1]
        # matplotlib: a lazy import inside a function is allowed anywhere (it loads only
        # when a plot is asked for); at module level only in the presentation layers
        if parts[1] not in PRESENTATION:
            for mod, line in _imports(path, package, module_level_only=True):
                if mod.split(".")[0] == "matplotlib":
                    problems.append(f"{rel}:{line} imports matplotlib at module level")
        # layers: every import counts, lazy ones too
        for mod, line in _imports(path, package):
            bits = mod.split(".")
            if bits[0] != "adaptrack" or len(bits) < 2:
                if bits[0] == "adaptrack" and parts[1] != "cli":
                    problems.append(f"{rel}:{line} imports the top-level package")
                continue
            target = bits[1]
            if target in SHARED or target == "__init__":
                continue
            if target not in LAYERS:
                problems.append(f"{rel}:{line} imports unknown module adaptrack.{target}")
            elif LAYERS.index(target) > layer:
                problems.append(f"{rel}:{line}: layer {parts[1]} imports later layer {target}")
    assert not problems, "\n".join(problems)


def test_the_check_catches_a_violation(tmp_path):
    # the walker resolves relative imports: `from ..report import x` inside geometry
    src = tmp_path / "m.py"
    src.write_text("from ..report import x\nimport matplotlib\n")
    mods = [m for m, _ in _imports(src, ["adaptrack", "geometry"])]
    assert mods == ["adaptrack.report", "matplotlib"]


def test_module_level_walk_skips_function_bodies(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "import numpy\n"
        "try:\n    import matplotlib\nexcept ImportError:\n    pass\n"
        "class A:\n    import json\n"
        "    def f(self):\n        import matplotlib.pyplot\n"
        "def g():\n    from matplotlib.figure import Figure\n"
        "h = lambda: __import__('x')\n"
        "if TYPE_CHECKING:\n    from matplotlib.axes import Axes\nelse:\n    import os\n"
    )
    top = [m for m, _ in _imports(src, ["adaptrack", "sim"], module_level_only=True)]
    assert sorted(top) == ["json", "matplotlib", "numpy", "os"]
    every = [m for m, _ in _imports(src, ["adaptrack", "sim"])]
    lazy = ["matplotlib.axes", "matplotlib.figure", "matplotlib.pyplot"]
    assert sorted(every) == sorted([*top, *lazy])


def test_importing_adaptrack_does_not_load_matplotlib():
    src = str(ROOT.parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run(
        [sys.executable, "-c", "import adaptrack, sys; print('matplotlib' in sys.modules)"],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    )
    assert out.stdout.strip() == "False"
