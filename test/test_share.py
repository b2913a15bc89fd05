"""The package finds its config/ when installed, not only in the checkout: an install laid out
as setup.py's data_files say (pip's prefix, or colcon's through AMENT_PREFIX_PATH)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import setuptools

from gear_rig_sim.share import config_file, share_folder

ROOT = Path(__file__).resolve().parents[1]


def _setup_arguments(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    captured: dict[str, Any] = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(ROOT)
    code = compile((ROOT / "setup.py").read_text(encoding="utf-8"), "setup.py", "exec")
    exec(code, {"__name__": "__main__"})
    return captured


def _install(prefix: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The package and its data_files under ``prefix`` as an install lays them out; the
    site-packages folder."""
    arguments = _setup_arguments(monkeypatch)
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    shutil.copytree(ROOT / "gear_rig_sim", site / "gear_rig_sim", ignore=shutil.ignore_patterns("__pycache__"))
    for target, files in arguments["data_files"]:
        (prefix / target).mkdir(parents=True, exist_ok=True)
        for name in files:
            shutil.copy2(ROOT / name, prefix / target)
    return site


def _share_folder_of(site: Path, cwd: Path, environment: dict[str, str]) -> str:
    code = "from gear_rig_sim.share import share_folder; print(share_folder())"
    done = subprocess.run(  # -S: no site-packages, so the copy is the package imported (not the checkout)
        [sys.executable, "-S", "-c", code], cwd=cwd, capture_output=True, text=True, timeout=60,
        env={"PYTHONPATH": str(site), **environment},
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_in_the_checkout_the_share_folder_is_the_repository() -> None:
    assert share_folder() == ROOT
    assert config_file("scenarios", "diagnosis.yaml") == ROOT / "config" / "scenarios" / "diagnosis.yaml"


@pytest.mark.integration
def test_an_installed_package_finds_its_data_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    site = _install(tmp_path / "prefix", monkeypatch)
    found = Path(_share_folder_of(site, tmp_path, {}))
    assert found == tmp_path / "prefix" / "share" / "gear_rig_sim"
    assert (found / "config" / "realistic.yaml").is_file()
    assert (found / "config" / "scenarios" / "diagnosis.yaml").is_file()


@pytest.mark.integration
def test_a_colcon_install_is_found_through_the_ament_prefix_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """colcon puts the package's lib/ and share/ under install/gear_rig_sim; here the sources sit
    elsewhere, so only AMENT_PREFIX_PATH leads to the share folder."""
    site = _install(tmp_path / "build", monkeypatch)
    shutil.move(str(tmp_path / "build" / "share"), str(tmp_path / "install_share"))
    prefix = tmp_path / "install"
    (prefix / "share").mkdir(parents=True)
    shutil.move(str(tmp_path / "install_share" / "gear_rig_sim"), str(prefix / "share" / "gear_rig_sim"))
    found = Path(_share_folder_of(site, tmp_path, {"AMENT_PREFIX_PATH": str(prefix)}))
    assert found == prefix / "share" / "gear_rig_sim"
    missing = subprocess.run(
        [sys.executable, "-S", "-c", "from gear_rig_sim.share import share_folder; share_folder()"],
        cwd=tmp_path, capture_output=True, text=True, timeout=60, env={"PYTHONPATH": str(site)},
    )
    assert missing.returncode != 0 and "config/ is not installed" in missing.stderr
