"""The layout's contracts: subpackages along the data flow, no import cycles, light entry points."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "gear_rig_sim"

#: The subpackages, in the order of the data flow (docs/architecture.md).
SUBPACKAGES = ("model", "messages", "ros", "recording", "viewer", "sweeps", "diagnosis", "paper", "reports", "cli")
#: The most lines a top-level module may have: beyond that it is a subsystem of its own, with a
#: place in the data flow (a subpackage), not a shared utility.
UTILITY_LINES = 300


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


def _top_level() -> dict[str, Path]:
    """The modules beside the package's ``__init__``: ``gear_rig_sim.X`` -> its file."""
    return {f"gear_rig_sim.{p.stem}": p for p in PACKAGE.glob("*.py") if p.name != "__init__.py"}


def test_modules_live_in_the_data_flow_subpackages() -> None:
    """Every module is in a subpackage of :data:`SUBPACKAGES` (at any depth below it) or is a
    top-level shared utility; every folder of modules is a package (an ``__init__``)."""
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE).parts
        assert len(parts) == 1 or parts[0] in SUBPACKAGES, f"{path}: outside the data-flow subpackages"
        for depth in range(1, len(parts)):
            folder = PACKAGE.joinpath(*parts[:depth])
            assert (folder / "__init__.py").is_file(), f"{path}: in a folder that is no package"
    for sub in SUBPACKAGES:
        assert (PACKAGE / sub).is_dir(), sub


def test_the_top_level_modules_are_small_shared_utilities() -> None:
    """A top-level module imports nothing from the subpackages (only other top-level modules,
    the standard library and third-party packages), is small, and is used by the package: what
    belongs to one stage of the data flow lives in that stage's subpackage."""
    modules = _modules()
    graph = {name: _imports(path, modules) for name, path in modules.items()}
    top = _top_level()
    assert top, "no top-level modules: the rule checks nothing"
    for name, path in top.items():
        inside = graph[name] - {"gear_rig_sim"}
        assert inside <= set(top), (name, sorted(inside - set(top)))
        lines = len(path.read_text(encoding="utf-8").splitlines())
        assert lines <= UTILITY_LINES, f"{name}: {lines} lines, a subsystem rather than a utility"
        assert any(name in imported for other, imported in graph.items() if other != name), \
            f"{name}: imported by no module of the package"


def test_every_subpackage_says_what_it_holds() -> None:
    """Each subpackage's ``__init__`` has a docstring (what the stage does; docs/architecture.md)."""
    for sub in SUBPACKAGES:
        tree = ast.parse((PACKAGE / sub / "__init__.py").read_text(encoding="utf-8"))
        doc = ast.get_docstring(tree)
        assert doc and len(doc.split()) >= 5, f"gear_rig_sim.{sub}: no docstring saying what it holds"


def test_the_model_knows_no_middleware_file_format_or_viewer() -> None:
    modules = _modules()
    for name, path in modules.items():
        if name.startswith("gear_rig_sim.model"):
            own = ("gear_rig_sim.model", "gear_rig_sim.errors")
            outside = {m for m in _imports(path, modules) if not m.startswith(own)}
            assert not outside, (name, outside)


@pytest.mark.integration  # a fresh interpreter in a process of its own
def test_help_imports_no_heavy_module() -> None:
    code = (
        "import sys\n"
        "from gear_rig_sim.cli.main import build_parser\n"
        "build_parser().format_help()\n"
        "names = ('numba', 'rerun', 'cyclonedds', 'rosbags', 'rclpy', 'matplotlib', 'dask')\n"
        "heavy = [m for m in names if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert done.stdout.strip() == ""


def test_kernel_output_rows_are_the_channel_table() -> None:
    """The numba kernel writes rows by constants; they must name the channels of the contract."""
    from gear_rig_sim.model import dynamics as dyn
    from gear_rig_sim.model.channels import CHANNELS, INDEX

    rows = {
        "t": dyn.OUT_T, "accel_x": dyn.OUT_ACC_X, "accel_y": dyn.OUT_ACC_Y, "accel_t": dyn.OUT_ACC_T,
        "accel_r": dyn.OUT_ACC_R, "pressure_angle": dyn.OUT_ALPHA, "contact_ratio": dyn.OUT_MP,
        "mesh_deformation": dyn.OUT_DELTA, "mesh_stiffness": dyn.OUT_KM, "mesh_force": dyn.OUT_FORCE,
        "contact_state": dyn.OUT_CONTACT, "drive_torque": dyn.OUT_TORQUE, "brake_torque": dyn.OUT_BRAKE,
    }
    for i, name in enumerate(("x1", "y1", "theta1", "x2", "y2", "theta2")):
        rows[name] = dyn.OUT_Q + i
        rows["d" + name] = dyn.OUT_V + i
    assert rows == {name: INDEX[name] for name in rows}
    assert set(CHANNELS[: dyn.N_OUT]) - {"tachometer"} == set(rows)  # every kernel row is named, none twice
    assert CHANNELS[dyn.N_OUT :] == ("accel_housing_x", "accel_housing_y", "fault_severity")  # not the kernel.s


@pytest.mark.integration  # the interpreter without the JIT, in a process of its own
def test_the_kernel_runs_as_plain_python_and_agrees(tmp_path: Path) -> None:
    """``NUMBA_DISABLE_JIT=1`` (coverage, debugging) runs the same kernels in the interpreter."""
    import os

    import numpy as np

    from gear_rig_sim.model.params import default_params
    from gear_rig_sim.model.simulator import Simulator

    out = tmp_path / "plain.npy"
    code = (
        "import numpy as np\n"
        "from gear_rig_sim.model.params import default_params\n"
        "from gear_rig_sim.model.simulator import Simulator\n"
        f"np.save({str(out)!r}, Simulator(default_params()).advance(40).data)\n"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=300, cwd=PACKAGE.parent)
    compiled = Simulator(default_params()).advance(40).data
    np.testing.assert_allclose(np.load(out), compiled, rtol=1e-9, atol=1e-12)


def _third_party_imports(paths: list[Path]) -> set[str]:
    """Top-level names of the modules outside the standard library and the package that ``paths`` import."""
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
            elif isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
    return {n for n in names if n not in sys.stdlib_module_names and n not in ("gear_rig_sim", "__future__")}


def _declared(section: str) -> set[str]:
    """Distribution names in ``install_requires`` (``section="install"``) or in the extras of setup.py."""
    tree = ast.parse((PACKAGE.parent / "setup.py").read_text(encoding="utf-8"))
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup")
    keywords = {k.arg: k.value for k in call.keywords}
    node = keywords["install_requires"] if section == "install" else keywords["extras_require"]
    requirements = [c.value for c in ast.walk(node) if isinstance(c, ast.Constant) and isinstance(c.value, str)]
    names = set()
    for requirement in requirements:
        name, _, extra = requirement.partition("[")
        names.add(name.split(">")[0].split("=")[0].split("<")[0].strip().lower())
        names.update(e.strip().lower() for e in extra.split("]")[0].split(",") if e.strip())  # dask[distributed]
    # the ROS 2 Jazzy wheels: ros-jazzy-X installs the distribution ros-X
    return names | {"ros-" + n.removeprefix("ros-jazzy-") for n in names if n.startswith("ros-jazzy-")}


def test_every_import_is_declared_and_test_only_packages_stay_in_tests() -> None:
    from importlib.metadata import packages_distributions

    dists = packages_distributions()
    required, extras = _declared("install"), _declared("extras")

    def distributions(module: str) -> set[str]:
        return {d.lower() for d in dists.get(module, [])} or {module}

    package = _third_party_imports(list(PACKAGE.rglob("*.py")))
    undeclared = {m for m in package if not distributions(m) & (required | extras)}
    assert not undeclared, f"imported by gear_rig_sim but not in setup.py: {sorted(undeclared)}"
    # mcap-ros2-support only in the tests (an independent decoder), so not a run-time requirement
    assert "mcap_ros2" not in package and "mcap-ros2-support" not in required
    assert "zstandard" in required  # the chunk compressor of recording/mcapfile.py
