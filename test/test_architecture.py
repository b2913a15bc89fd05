"""The layout's contracts: subpackages along the data flow, no import cycles, light entry points."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "gear_rig_sim"

#: The subpackages, in the order of the data flow (DESIGN.md).
SUBPACKAGES = ("model", "ros", "recording", "viewer", "sweeps", "paper", "cli")


def _modules() -> dict[str, Path]:
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        name = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        modules[name.removesuffix(".__init__")] = path
    return modules


def _imports(path: Path, known: dict[str, Path]) -> set[str]:
    """Modules of the package that ``path`` imports anywhere (deferred imports included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found.update(name for name in names if name in known)
    return found


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles_deferred_imports_included() -> None:
    modules = _modules()
    graph = {name: _imports(path, modules) - {name} for name, path in modules.items()}
    assert _cycles(graph) == []
    # a check that can fail: the graph is real (the CLI reaches the rig, the rig the model)
    assert "gear_rig_sim.ros.rig" in graph["gear_rig_sim.cli.run"]
    assert "gear_rig_sim.model.simulator" in graph["gear_rig_sim.ros.rig"]


def test_modules_live_in_the_data_flow_subpackages() -> None:
    top = sorted(p.name for p in PACKAGE.iterdir() if p.suffix == ".py" and p.name != "__init__.py")
    assert top == ["errors.py", "interrupts.py", "progress.py"]  # the shared utilities only
    for sub in SUBPACKAGES:
        assert (PACKAGE / sub / "__init__.py").is_file(), sub


def test_the_model_knows_no_middleware_file_format_or_viewer() -> None:
    modules = _modules()
    for name, path in modules.items():
        if name.startswith("gear_rig_sim.model"):
            outside = {m for m in _imports(path, modules) if not m.startswith(("gear_rig_sim.model", "gear_rig_sim.errors"))}
            assert not outside, (name, outside)


def test_help_imports_no_heavy_module() -> None:
    code = (
        "import sys\n"
        "from gear_rig_sim.cli.main import build_parser\n"
        "build_parser().format_help()\n"
        "heavy = [m for m in ('numba', 'rerun', 'cyclonedds', 'rosbags', 'rclpy', 'matplotlib', 'dask') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert done.stdout.strip() == ""
