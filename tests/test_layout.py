"""The package's shape, checked from its own files: small modules, no import cycle (imports inside
functions count), and no code outside the model packages that asks which kind a model is."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "orthorect"
MAX_LINES = 600
MODEL_CLASSES = {"SensorModel", "Rpc", "TableModel", "RigorousDevice", "RpcDevice"}
MODEL_PACKAGES = ("model", "rpc")


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """Every orthorect module ``name`` imports, at module level or inside functions."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                root = base[:len(base) - (node.level - 1)]
                mod = ".".join(root + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod
                       for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in modules:  # `import orthorect.x.y` names a module or a package
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def test_no_module_is_too_long():
    long = {n: len(p.read_text(encoding="utf-8").splitlines()) for n, p in _modules().items()}
    assert {n: k for n, k in long.items() if k > MAX_LINES} == {}


def test_no_import_cycle():
    modules = _modules()
    graph = {n: _imports(n, p, modules) for n, p in modules.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(n: str, stack: list[str]) -> None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                cycles.append(stack[stack.index(m):] + [m])
            elif m not in state:
                visit(m, stack)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [])
    assert cycles == []


def test_no_fork_on_the_model_kind_outside_the_model_packages():
    forks = []
    for name, path in _modules().items():
        if name.split(".")[1:2] and name.split(".")[1] in MODEL_PACKAGES:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id == "isinstance" and len(node.args) == 2):
                names = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
                names |= {n.attr for n in ast.walk(node.args[1]) if isinstance(n, ast.Attribute)}
                if names & MODEL_CLASSES:
                    forks.append(f"{path.relative_to(PKG.parent)}:{node.lineno}")
            if isinstance(node, ast.Compare) and any(
                    isinstance(c, ast.Constant) and c.value in ("rigorous", "rpc")
                    for c in node.comparators) and any(
                    isinstance(n, ast.Attribute) and n.attr == "kind"
                    for n in ast.walk(node.left)):
                forks.append(f"{path.relative_to(PKG.parent)}:{node.lineno}")
    assert forks == []


def test_every_package_is_in_the_wheel():
    import tomllib

    conf = tomllib.loads((PKG.parent / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(conf["tool"]["setuptools"]["packages"])
    found = {n for n, p in _modules().items() if p.name == "__init__.py"}
    assert found - listed == set()


def test_the_command_line_starts_without_the_heavy_libraries():
    """``orthorect --help`` loads no numpy, GDAL, PROJ, OpenCL or Dask (0.1 s, not 0.5 s), and the
    formats it offers are the readers' own."""
    import subprocess
    import sys

    code = ("import sys, orthorect.cli; heavy = [m for m in ('numpy', 'rasterio', 'pyproj', "
            "'pyopencl', 'dask', 'erfa') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
    from orthorect.cli.import_ import FORMATS
    from orthorect.readers import READERS

    assert tuple(READERS) == FORMATS
