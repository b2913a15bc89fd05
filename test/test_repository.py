"""The repository is self-contained: no large files, no citation of a file it does not hold,
no issue labels in the package."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Paths as the docs, the README and the package cite them: a top folder of the repository and a file.
CITED = re.compile(
    r"(?<![\w./-])((?:docs|config|test|bench|scripts|launch|resource|gear_rig_sim)/[\w./-]*\w\.(?:md|py|yaml|sh|png|json|txt))"
)
#: ... and the package's own files as the docs name them, from a subpackage (``ros/rig.py``).
SUBPACKAGE_CITED = re.compile(
    r"(?<![\w./-])((?:model|messages|ros|recording|viewer|sweeps|diagnosis|paper|reports|cli)/[\w./-]*\w\.py)\b"
)


def _tracked() -> list[Path]:
    done = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    return [ROOT / name for name in done.stdout.decode().split("\0") if name and (ROOT / name).exists()]


@pytest.fixture(scope="module")
def tracked() -> list[Path]:
    try:
        return _tracked()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are not known")


def test_no_tracked_file_is_over_a_megabyte(tracked: list[Path]) -> None:
    large = [str(p.relative_to(ROOT)) for p in tracked if p.stat().st_size > 1_000_000]
    assert large == []


def test_every_cited_file_is_in_the_repository(tracked: list[Path]) -> None:
    texts = [p for p in tracked if p.suffix in (".md", ".py", ".yaml", ".sh", ".cfg", ".toml")]
    missing = set()
    for path in texts:
        text = path.read_text(encoding="utf-8")
        for cited in CITED.findall(text):
            if not (ROOT / cited).exists() and not (path.parent / cited).exists():
                missing.add(f"{path.relative_to(ROOT)}: {cited}")
        for cited in SUBPACKAGE_CITED.findall(text):
            if not (ROOT / "gear_rig_sim" / cited).exists() and not (path.parent / cited).exists():
                missing.add(f"{path.relative_to(ROOT)}: {cited}")
    assert sorted(missing) == []
    assert not any("DESIGN.md" in p.read_text(encoding="utf-8") for p in texts if p.name != "test_repository.py")


def test_the_package_carries_no_issue_labels() -> None:
    labelled = [
        f"{p.relative_to(ROOT)}:{n}" for p in (ROOT / "gear_rig_sim").rglob("*.py")
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if re.search(r"\b[Ii]ssue \d", line)
    ]
    assert labelled == []
