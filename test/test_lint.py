"""The code's own checks, run with the suite: ruff (ruff.toml) and mypy (mypy.ini), both clean."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.linter


def _run(*command: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600, check=False)


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    assert ruff is not None, "ruff is a test dependency (setup.py extra 'test')"
    done = _run(ruff, "check", "gear_rig_sim", "test", "bench", "launch")
    assert done.returncode == 0, done.stdout + done.stderr


def test_mypy_is_clean_on_the_package() -> None:
    done = _run(sys.executable, "-m", "mypy", "--config-file", "mypy.ini")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Success" in done.stdout
