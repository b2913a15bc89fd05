"""Hostile output paths and ``--doc`` files (issue 32): names the file system cannot hold, URLs,
documents that cannot be rewritten, a full disk. Each is one line and exit status 2 before any
work (``datasets`` and ``reproduce`` would run for minutes, so they must return at once), and
nothing is created or lost. The commands run in this process (``main([...])``)."""

from __future__ import annotations

import errno
import os
import shutil
import stat
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from cli_helpers import Done, refused

from gear_rig_sim.errors import GearRigError
from gear_rig_sim.reports import datasets, reproduction
from gear_rig_sim.reports.generated import replace_block

#: Longer than any file system's NAME_MAX (255 bytes on Linux).
LONG = "a" * 300
#: Within NAME_MAX, but not with the 15 bytes of the temporary ``.NAME.XXXXXXXX.part``.
NEAR = "a" * 246 + ".csv"
#: How long a refusal may take (the work it stands before takes minutes).
PROMPT_S = 15.0


def timed(cli: Callable[..., Done], *args: str) -> Done:
    """``cli(*args)``, checked to return within :data:`PROMPT_S`."""
    start = time.monotonic()
    done = cli(*args)
    assert time.monotonic() - start < PROMPT_S, f"took {time.monotonic() - start:.0f} s: the work ran"
    return done


def block_file(path: Path, begin: str, end: str) -> Path:
    """A Markdown file holding an (empty) generated block between ``begin`` and ``end``."""
    path.write_text(f"# Title\n\n{begin}\n{end}\n", encoding="utf-8")
    return path


@pytest.fixture
def tmpfs(tmp_path: Path) -> Iterator[Path]:
    """A 512 KiB tmpfs on a folder of ``tmp_path``; skipped where mounting is not permitted."""
    where = tmp_path / "fs"
    where.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(where)],
                          capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", str(where)], check=True, timeout=30)


def remount_read_only(where: Path) -> None:
    subprocess.run(["mount", "-o", "remount,ro", str(where)], check=True, timeout=30)


def fill(folder: Path) -> None:
    """Write a file into ``folder`` until its file system is full."""
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT, 0o644)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError as exc:
        assert exc.errno == errno.ENOSPC, exc
    finally:
        os.close(fd)


# -- names the file system cannot hold ------------------------------------------------------------


@pytest.mark.parametrize(("args", "words"), [
    (("simulate", "--duration", "10", "--quiet", "--out", "{t}/" + LONG + ".csv"), ("--out", "304 bytes")),
    (("simulate", "--duration", "10", "--quiet", "--out", "{t}/" + NEAR), ("--out", "250 bytes", "at most 240")),
    (("simulate", "--duration", "10", "--quiet", "--out", "{t}/" + LONG + "/x.mcap"), ("--out", "300 bytes")),
    (("simulate", "--duration", "10", "--quiet", "--out", "{t}/" + "/".join(["b" * 250] * 20) + "/x.csv"),
     ("--out", "the path is")),
    (("run", "--backend", "dds", "--record", "{t}/" + LONG + ".mcap"), ("--record", "305 bytes")),
    (("datasets", "--quiet", "--doc", "{t}/" + LONG + ".md"), ("--doc", "303 bytes")),
    (("datasets", "--quiet", "--figures", "{t}/" + LONG), ("--figures", "300 bytes")),
    (("reproduce", "--quick", "--quiet", "--out", "{t}/" + LONG), ("--out", "300 bytes")),
    (("reproduce", "--quick", "--quiet", "--out", "{t}/" + LONG + "/figures"), ("--out", "300 bytes")),
    (("reproduce", "--quick", "--quiet", "--out", "{t}/figures", "--doc", "{t}/" + LONG + ".md"),
     ("--doc", "303 bytes")),
], ids=["simulate-name", "simulate-part-name", "simulate-folder", "simulate-path", "run-record", "datasets-doc",
        "datasets-figures", "reproduce-out", "reproduce-out-folder", "reproduce-doc"])
def test_a_name_too_long_is_one_line_before_the_work(
    tmp_path: Path, cli: Callable[..., Done], args: tuple[str, ...], words: tuple[str, ...]
) -> None:
    done = timed(cli, *(a.replace("{t}", str(tmp_path)) for a in args))
    refused(done, 2, *words)
    assert list(tmp_path.iterdir()) == []


def test_a_url_is_not_taken_for_a_path(tmp_path: Path, cli: Callable[..., Done],
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # a path would read memory://x as the folder memory: here
    refused(timed(cli, "simulate", "--duration", "10", "--quiet", "--out", "memory://x.mcap"),
            2, "--out: memory:// URLs are not taken")
    refused(timed(cli, "run", "--backend", "dds", "--record", "s3://bucket/x.mcap"),
            2, "--record: s3:// URLs are not taken")
    refused(timed(cli, "reproduce", "--quick", "--quiet", "--figures", "5", "--out", "memory://figures"),
            2, "--out: memory:// URLs are not taken")
    assert list(tmp_path.iterdir()) == []


def test_run_record_names_the_one_format_it_takes(tmp_path: Path, cli: Callable[..., Done]) -> None:
    line = refused(timed(cli, "run", "--backend", "dds", "--record", str(tmp_path / "h")), 2, "--record",
                   "unknown format; use .mcap")
    assert ".csv" not in line and ".npz" not in line


def test_a_file_in_place_of_the_folder_is_named(tmp_path: Path, cli: Callable[..., Done]) -> None:
    (tmp_path / "notes").write_text("x")
    refused(timed(cli, "simulate", "--duration", "10", "--quiet", "--out", str(tmp_path / "notes" / "x.csv")),
            2, "notes is a file, not a folder")


# -- --doc files, checked before the work ---------------------------------------------------------

COMMANDS = {
    "datasets": (("datasets", "--quiet", "--figures", "{t}/figures"), datasets.BEGIN, datasets.END),
    "reproduce": (("reproduce", "--quick", "--quiet", "--figures", "5", "--out", "{t}/figures"),
                  reproduction.BEGIN, reproduction.END),
}


def doc_args(command: str, tmp_path: Path, doc: Path) -> list[str]:
    """The command line of ``command`` with ``--doc doc``, its figures into ``tmp_path``."""
    words, _, _ = COMMANDS[command]
    return [*(w.replace("{t}", str(tmp_path)) for w in words), "--doc", str(doc)]


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize(("kind", "words"), [
    ("folder", "is a folder, not a Markdown file"),
    ("/dev/null", "is not a regular file"),
    ("/dev/full", "is not a regular file"),
    ("no block", "holds no generated block"),
    ("other block", "holds no generated block"),
    ("not UTF-8", "is not UTF-8 text"),
])
def test_a_doc_that_cannot_be_rewritten_is_refused_before_the_work(
    tmp_path: Path, cli: Callable[..., Done], command: str, kind: str, words: str
) -> None:
    _, begin, end = COMMANDS[command]
    work = tmp_path / "work"
    work.mkdir()
    docs = tmp_path / "docs"
    docs.mkdir()
    doc = docs / "doc.md"
    if kind == "folder":
        doc.mkdir()
    elif kind.startswith("/dev/"):
        doc = Path(kind)
    elif kind == "no block":
        doc.write_text("# Nothing generated here\n", encoding="utf-8")
    elif kind == "other block":  # the other command's block
        other = next(c for c in COMMANDS if c != command)
        block_file(doc, COMMANDS[other][1], COMMANDS[other][2])
    elif kind == "not UTF-8":
        doc.write_bytes(f"{begin}\n\xe9t\xe9\n{end}\n".encode("latin-1"))
    before = sorted(p.name for p in docs.iterdir()), doc.read_bytes() if doc.is_file() else b""
    done = timed(cli, *doc_args(command, work, doc))
    refused(done, 2, "--doc", str(doc), words)
    assert list(work.iterdir()) == []  # no figure was drawn
    assert (sorted(p.name for p in docs.iterdir()), doc.read_bytes() if doc.is_file() else b"") == before


@pytest.mark.parametrize("command", COMMANDS)
def test_a_read_only_doc_is_refused_before_the_work(
    tmpfs: Path, tmp_path: Path, cli: Callable[..., Done], command: str
) -> None:
    _, begin, end = COMMANDS[command]
    doc = block_file(tmpfs / "doc.md", begin, end)
    remount_read_only(tmpfs)
    work = tmp_path / "work"
    work.mkdir()
    refused(timed(cli, *doc_args(command, work, doc)), 2, "--doc", "is read-only")
    assert list(work.iterdir()) == []


# -- a full disk ----------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_a_failed_overwrite_says_the_old_file_is_intact(
    tmpfs: Path, cli: Callable[..., Done], suffix: str
) -> None:
    out = tmpfs / f"run{suffix}"
    out.write_bytes(b"the old run")
    fill(tmpfs)
    done = cli("simulate", "--duration", "0.01", "--quiet", "--out", str(out), "--overwrite")
    line = refused(done, 2, str(out), "No space left on device", "the old file is intact")
    assert "nothing was left" not in line
    assert out.read_bytes() == b"the old run"
    assert sorted(p.name for p in tmpfs.iterdir()) == ["filler", out.name]  # no .part left



def test_a_document_rewritten_on_a_full_disk_is_left_as_it_was(tmpfs: Path) -> None:
    begin, end = reproduction.BEGIN, reproduction.END
    doc = block_file(tmpfs / "doc.md", begin, end)
    doc.chmod(0o640)
    replace_block(doc, begin, end, f"{begin}\nrow\n{end}")
    assert "row" in doc.read_text(encoding="utf-8") and stat.S_IMODE(doc.stat().st_mode) == 0o640
    before = doc.read_bytes()
    fill(tmpfs)
    with pytest.raises(GearRigError, match="No space left on device.*the old file is intact"):
        replace_block(doc, begin, end, f"{begin}\n{'x' * 100_000}\n{end}")
    assert doc.read_bytes() == before
    assert sorted(p.name for p in tmpfs.iterdir()) == ["doc.md", "filler"]  # no .part left
