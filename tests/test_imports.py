"""The package's import structure: no cycles, every module importable on its own, and a
light ``import lsoslam``."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import lsoslam

PACKAGE = Path(lsoslam.__file__).resolve().parent


def _module_names() -> dict[str, Path]:
    """Dotted name -> file of every module of the package, packages by their __init__.py."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _module_names()


def _is_extension(dotted: str) -> bool:
    """Whether ``dotted`` names a compiled module of the package (``lsoslam._core``): it
    imports no Python module of ours, so it closes no cycle."""
    parts = dotted.split(".")
    folder = PACKAGE.parent.joinpath(*parts[:-1])
    return any(p.suffix in (".so", ".pyd") for p in folder.glob(parts[-1] + ".*"))


# The names under which a package lists the submodules its module __getattr__ loads lazily.
_LAZY_NAMES = {"_LAZY_SUBMODULES", "_SUBMODULES"}


def _imports(name: str, path: Path) -> set[str]:
    """The package modules ``name`` imports anywhere in its file, functions included (an
    import deferred into a function still ties the two modules together)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "import_module"
                and node.args and isinstance(node.args[0], ast.Constant)):
            # importlib.import_module(".name", __name__): a deferred import all the same.
            target = node.args[0].value
            level = len(target) - len(target.lstrip("."))
            found.add(".".join(package.split(".")[: len(package.split(".")) - level + 1] + [target.lstrip(".")]) if level else target)
        elif (isinstance(node, ast.Assign) and path.name == "__init__.py" and isinstance(node.value, ast.Tuple)
              and any(isinstance(t, ast.Name) and t.id in _LAZY_NAMES for t in node.targets)):
            # A package's tuple of submodules its __getattr__ imports on first use.
            found |= {f"{package}.{e.value}" for e in node.value.elts if isinstance(e, ast.Constant)}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            # `from X import y` imports the module X.y when there is one, else X.
            found |= {f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES or _is_extension(f"{base}.{a.name}") else base
                      for a in node.names}
    return {m for m in found if m in MODULES and m != name}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def test_the_walk_sees_the_package_and_its_imports():
    assert {"lsoslam", "lsoslam.algorithms", "lsoslam.cli", "lsoslam.studies", "lsoslam.studies.report",
            "lsoslam.studies.experiments", "lsoslam.viz.plot"} <= set(MODULES)
    assert "lsoslam.studies.report" in GRAPH["lsoslam.studies.tradeoff"]
    assert "lsoslam.algorithms" in GRAPH["lsoslam.cli"]
    # The package's lazy attributes count: lsoslam -> lsoslam.studies, lsoslam.viz -> plot.
    assert {"lsoslam.studies", "lsoslam.smoother", "lsoslam.datasets", "lsoslam.io", "lsoslam.viz"} <= GRAPH["lsoslam"]
    assert {"lsoslam.viz.plot", "lsoslam.viz.rerun"} <= GRAPH["lsoslam.viz"]
    assert "lsoslam.studies.tradeoff" in GRAPH["lsoslam.studies"]


def test_the_import_graph_has_no_cycle():
    # Depth-first search; a back edge to a module on the current path is a cycle.
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for n in sorted(GRAPH[m]):
            if state.get(n) == 1:
                pytest.fail("import cycle: " + " -> ".join(path[path.index(n):] + [n]))
            if n not in state:
                visit(n)
        path.pop()
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)


# Defaults that ekf_slam.py shares with filters.py until both read them from the core.
KNOWN_PRIVATE = {"lsoslam.ekf_slam: from .filters import " + n
                 for n in ("_DEFAULT_MOTION_NOISE", "_DEFAULT_OBSERVATION_NOISE", "_DEFAULT_WHEELBASE")}


def test_no_module_imports_a_private_name_from_another():
    offenders = []
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("lsoslam")):
                source = node.module or ""
                offenders += [f"{name}: from {'.' * node.level}{source} import {a.name}" for a in node.names
                              if a.name.startswith("_") and not a.name.startswith("__") and a.name != "_core"]
    assert not set(offenders) - KNOWN_PRIVATE, offenders


@pytest.mark.parametrize("name", sorted(set(MODULES) - {"lsoslam.__main__"}))  # importing __main__ runs the command
def test_every_module_imports_in_a_fresh_interpreter(name):
    done = subprocess.run([sys.executable, "-c", f"import {name}"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_import_lsoslam_loads_neither_the_studies_nor_matplotlib():
    code = ("import sys, lsoslam; print(sorted(m for m in sys.modules if m.startswith('lsoslam.studies') or m == 'matplotlib'));"
            "lsoslam.studies.experiments; print('lsoslam.studies.experiments' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:2] == ["[]", "True"]


def test_every_submodule_is_reachable_from_a_plain_import():
    # What the README and docs use after `import lsoslam` alone, in a fresh interpreter;
    # matplotlib and rerun load only when a figure or a recording is made.
    code = ("import sys, lsoslam\n"
            "for name in ('smoother', 'datasets', 'io', 'studies', 'viz', 'metrics', 'bounds', 'kernels', 'algorithms'):\n"
            "    getattr(lsoslam, name)\n"
            "lsoslam.studies.experiments, lsoslam.viz.plot, lsoslam.viz.rerun, lsoslam.datasets.load_mrclam\n"
            "print('rerun' in sys.modules, 'matplotlib.pyplot' in sys.modules)\n"
            "assert 'smoother' in dir(lsoslam)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "False"]


def test_viz_rerun_imports_without_rerun_and_names_the_extra_when_used():
    # rerun-sdk hidden: the module imports, its functions raise an ImportError naming the extra.
    code = ("import sys; sys.modules['rerun'] = None\n"
            "from lsoslam.viz import plot, rerun\n"
            "try:\n"
            "    rerun.blueprint()\n"
            "except ImportError as exc:\n"
            "    print(exc)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "pip install 'lsoslam[viz]'" in done.stdout
