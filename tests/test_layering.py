"""Each layer imports only the layers before it, checked on the source."""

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
    "interop",
    "export",
    "robots",
    "decentralized",
    "scenarios",
    "sweep",
    "report",
    "cli",
]
ROOT = Path(adaptrack.__file__).parent
# modules at the package root that any layer may use
SHARED = {"_errors", "_sources", "_version"}
# only these layers may import matplotlib or a CLI library: figures and HTML belong to
# the report layer, so every other layer stays importable and testable without them
PRESENTATION = {"report", "cli"}
# ... and this one module, lazily: Trajectory.plot() gives a quick look at one run from
# the object itself (as python-control's response objects plot themselves), which a user
# of the simulator expects without importing the report layer; it imports matplotlib
# inside plot() only, so importing adaptrack.sim never loads it
PLOT_MODULES = {("sim", "_plot")}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _module_level(tree: ast.AST, *, into_functions: bool = False):
    """Nodes that run when the module is imported: everything except the bodies of
    functions and lambdas and of ``if TYPE_CHECKING:`` (class bodies and other
    top-level if/try blocks do run). ``into_functions``: the bodies of functions too
    (every import that can ever run; only ``TYPE_CHECKING`` blocks are left out)."""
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
            if into_functions
            or not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
        ]


def _imports(
    path: Path, package: list[str], *, module_level_only: bool = False, runtime: bool = False
) -> list[tuple[str, int]]:
    """Imported module names with their lines; ``module_level_only`` skips imports
    inside functions (lazy imports, which run only when the function is called);
    ``runtime`` skips only the ``if TYPE_CHECKING:`` blocks (imports that never run)."""
    out = []
    tree = ast.parse(path.read_text(), filename=str(path))
    if module_level_only:
        nodes = _module_level(tree)
    elif runtime:
        nodes = _module_level(tree, into_functions=True)
    else:
        nodes = ast.walk(tree)
    for node in nodes:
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
        # matplotlib: only the presentation layers import it; sim/_plot.py lazily, inside
        # its functions; annotations under TYPE_CHECKING (never run) are allowed anywhere
        if parts[1] not in PRESENTATION:
            lazy_ok = (parts[1], parts[-1]) in PLOT_MODULES
            for mod, line in _imports(
                path, package, module_level_only=lazy_ok, runtime=not lazy_ok
            ):
                if mod.split(".")[0] == "matplotlib":
                    where = "at module level" if lazy_ok else "outside report, cli, sim/_plot"
                    problems.append(f"{rel}:{line} imports matplotlib {where}")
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


def test_matplotlib_outside_presentation_is_caught(tmp_path):
    # a lazy import inside a function of a non-presentation module is a violation now
    src = tmp_path / "m.py"
    src.write_text(
        "if TYPE_CHECKING:\n    from matplotlib.figure import Figure\n"
        "def draw():\n    from matplotlib.figure import Figure\n"
    )
    runtime = [m for m, _ in _imports(src, ["adaptrack", "scenarios"], runtime=True)]
    assert runtime == ["matplotlib.figure"]  # the lazy one; the TYPE_CHECKING one never runs
    top = [m for m, _ in _imports(src, ["adaptrack", "sim"], module_level_only=True)]
    assert top == []
