"""The package as a ROS developer builds it: package.xml declares what the code imports, colcon
builds it into a workspace, the installed node runs and is seen by an rclpy node, and
``colcon test`` runs the suite's fast tier and passes."""

from __future__ import annotations

import ast
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from rig_helpers import rig_env, stop_rig, unique_domain, wait_until

from gear_rig_sim.ros.transport.base import rclpy_available

ROOT = Path(__file__).resolve().parents[1]
#: Each imported distribution's rosdep key (system packages, or rosdep's "-pip" keys for PyPI-only ones).
ROSDEP_KEYS = {
    "numpy": "python3-numpy", "numba": "python3-numba", "yaml": "python3-yaml", "zstandard": "python3-zstandard",
    "matplotlib": "python3-matplotlib", "mcap": "python3-mcap-pip", "rosbags": "python3-rosbags-pip",
    "rerun": "python3-rerun-sdk-pip", "cyclonedds": "python3-cyclonedds-pip", "dask": "python3-dask",
    "distributed": "python3-distributed-pip", "fsspec": "python3-fsspec-pip",
    "pytest": "python3-pytest", "mypy": "python3-mypy", "ruff": "python3-ruff-pip", "setuptools": "python3-setuptools",
    "mcap_ros2": "python3-mcap-ros2-support-pip", "moto": "python3-moto-pip", "s3fs": "python3-s3fs-pip",
    "playwright": "python3-playwright-pip", "colcon_core": "python3-colcon-common-extensions",
    "PIL": "python3-pil", "pandas": "python3-pandas", "pyarrow": "python3-pyarrow-pip", "h5py": "python3-h5py",
    "duckdb": "python3-duckdb-pip",
}
#: Run as tools by the tests (``python -m ...``), not imported.
TEST_TOOLS = {"mypy", "ruff", "colcon_core", "moto"}  # moto: its S3 server process
#: The project's own modules, the test modules (one test file imports another's helpers) and the
#: benchmarks' (test_c_anchor runs bench/anchor.py's C anchor).
OWN = {"gear_rig_sim", *(path.stem for folder in ("test", "bench") for path in (ROOT / folder).glob("*.py"))}
FAST_TIER = "not slow and not integration and not linter"
#: What ``colcon test`` is given: the fast tier of the tests that depend on how the package is laid
#: out (its share folder, config files, message definitions, CLI, interface tables). The whole fast
#: tier runs in the suite itself; under colcon it would compile every kernel again for the
#: workspace's paths (about 2 minutes of CI for what the suite has just shown).
COLCON_TESTS = ("test/test_share.py", "test/test_params.py", "test/test_messages.py", "test/test_cli.py",
                "test/test_interfaces.py")
#: colcon beside this interpreter (the venv's), or on PATH.
COLCON = str(Path(sys.executable).with_name("colcon")) if Path(sys.executable).with_name("colcon").exists() \
    else shutil.which("colcon") or "colcon"


def _imports(paths: list[Path]) -> set[str]:
    found: set[str] = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add(node.module.split(".")[0])
            elif isinstance(node, ast.Import):
                found.update(alias.name.split(".")[0] for alias in node.names)
    return {name for name in found if name not in sys.stdlib_module_names and name not in OWN}


def _declared(*tags: str) -> set[str]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {element.text or "" for tag in tags for element in root.iter(tag)}


def _key(module: str) -> str:
    return ROSDEP_KEYS.get(module, module)  # ROS packages: the module is the package name


def test_package_xml_declares_every_import_of_the_package_and_of_the_tests() -> None:
    runtime = _declared("exec_depend", "depend")
    tests = _declared("test_depend", "depend") | runtime | _declared("buildtool_depend", "build_depend")
    package = _imports([*(ROOT / "gear_rig_sim").rglob("*.py"), *(ROOT / "launch").glob("*.py")])
    test_code = _imports(list((ROOT / "test").glob("*.py"))) | TEST_TOOLS
    assert sorted(_key(m) for m in package if _key(m) not in runtime) == []
    assert sorted(_key(m) for m in test_code if _key(m) not in tests) == []
    used = {_key(m) for m in package | test_code}
    # message packages the rig names only through its topics' types, and the launch packages
    used |= {"std_msgs", "sensor_msgs", "geometry_msgs", "diagnostic_msgs", "rosgraph_msgs", "lifecycle_msgs"}
    assert sorted((runtime | _declared("test_depend")) - used) == []  # nothing declared that nothing uses


def _colcon_ready() -> bool:
    return (Path(COLCON).exists() and importlib.util.find_spec("ament_package") is not None and rclpy_available())


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A colcon workspace with the package's files in src/ (the working tree: tracked and new
    files, as git sees them), built."""
    ws = tmp_path_factory.mktemp("ws")
    package = ws / "src" / "gear_rig_sim"
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=ROOT, capture_output=True)
    if listed.returncode != 0:  # not a git checkout: the folder without what building leaves
        shutil.copytree(ROOT, package, ignore=shutil.ignore_patterns(
            ".venv", ".git", "__pycache__", "build", "install", "log", "*.mcap"))
    else:
        for name in filter(None, listed.stdout.decode().split("\0")):
            source, target = ROOT / name, package / name
            if source.is_file():  # a deleted, not yet committed file is listed too
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(source, target)
    done = subprocess.run([COLCON, "build", "--event-handlers", "console_direct-"], cwd=ws,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return ws


def _installed_env(ws: Path, domain: int) -> dict[str, str]:
    env = rig_env(domain)
    env["PYTHONPATH"] = str(next((ws / "install" / "gear_rig_sim" / "lib").glob("python*/site-packages")))
    env["AMENT_PREFIX_PATH"] = str(ws / "install" / "gear_rig_sim")
    return env


@pytest.mark.integration
@pytest.mark.slow
@pytest.mark.skipif(not _colcon_ready(), reason="needs colcon, ament_package and rclpy (the ros and test extras)")
def test_the_installed_node_runs_from_the_install_and_an_rclpy_node_sees_it(workspace: Path, tmp_path: Path) -> None:
    domain = unique_domain()
    env = _installed_env(workspace, domain)
    node = workspace / "install" / "gear_rig_sim" / "lib" / "gear_rig_sim" / "gear_rig_node"
    probe = "import gear_rig_sim.share as s; print(s.__file__, s.share_folder())"
    where = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60
    )
    module, share = where.stdout.split()
    assert module.startswith(str(workspace / "install"))
    assert share == str(workspace / "install" / "gear_rig_sim" / "share" / "gear_rig_sim")
    log = tmp_path / "node.log"
    with log.open("wb") as handle:
        proc = subprocess.Popen([str(node), "--duration", "60"], cwd=tmp_path, env=env, stdout=handle,
                                stderr=subprocess.STDOUT, start_new_session=True)
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    client = Node("colcon_client", context=context)
    try:
        def seen() -> bool:
            names = [f"{ns.rstrip('/')}/{name}" for name, ns in client.get_node_names_and_namespaces()]
            return "/gear_rig" in names and bool(client.get_publishers_info_by_topic("/gear_rig/signals"))

        assert wait_until(seen, 120, proc), log.read_text()
    finally:
        client.destroy_node()
        context.try_shutdown()
        assert stop_rig(proc) == 0, log.read_text()
    assert "rig stopped" in log.read_text() and "Traceback" not in log.read_text()


@pytest.mark.integration
@pytest.mark.slow
@pytest.mark.skipif(not _colcon_ready(), reason="needs colcon, ament_package and rclpy (the ros and test extras)")
def test_colcon_test_runs_the_given_tests_of_the_fast_tier_and_passes(workspace: Path) -> None:
    # this worker's domain; not the xdist worker's variables (the inner pytest is no worker)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_XDIST")}
    env["GEAR_RIG_TEST_DOMAIN"] = str(unique_domain())
    done = subprocess.run(
        [COLCON, "test", "--event-handlers", "console_direct-", "--pytest-args", *COLCON_TESTS, "-m", FAST_TIER,
         "-q", "-p", "no:cacheprovider"],
        cwd=workspace, env=env, capture_output=True, text=True, timeout=900,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    result = subprocess.run([COLCON, "test-result", "--all"], cwd=workspace, capture_output=True, text=True)
    assert result.returncode == 0 and "0 errors, 0 failures" in result.stdout, result.stdout
    # as many tests as pytest collects from this tree for the same selection: none lost on the way
    collected = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", "-m", FAST_TIER,
         *COLCON_TESTS], cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    count = re.search(r"(\d+)(?:/\d+)? tests? collected", collected.stdout)
    assert count is not None, collected.stdout[-2000:]
    summary = re.search(r"(\d+) tests, 0 errors, 0 failures", result.stdout)
    assert summary is not None and int(summary.group(1)) == int(count.group(1)) > 0, (result.stdout, count.group(0))
