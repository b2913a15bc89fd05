"""A ``save:FILE.rrd`` recording written safely: under a hidden temporary name beside FILE,
renamed to FILE only once Rerun has finished it and it reads back whole, removed on a failure.

Rerun writes the file on a thread of its own, which stops silently on a write error (a full
disk): the sink learns of it from a flush (:meth:`RrdFile.failure`), and the file's footer,
written last, is checked before the rename (:meth:`RrdFile.commit`). No rerun import here:
the reader is imported when the footer is checked.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from gear_rig_sim.errors import GearRigError

#: Longest file name (bytes) of the usual Linux file systems.
NAME_MAX = 255


class RerunSaveError(GearRigError):
    """A ``save:`` recording could not be written; nothing was left under its name."""


def part_path(target: Path) -> Path:
    """The hidden temporary name beside ``target``: ``.NAME.PID.part`` (NAME shortened where
    the whole would be longer than :data:`NAME_MAX`)."""
    tail = f".{os.getpid()}.part"
    name = target.name
    while len(f".{name}{tail}".encode()) > NAME_MAX:
        name = name[:-1]
    return target.with_name(f".{name}{tail}")


def reason(exc: BaseException, folder: Path) -> str:
    """Why Rerun's writing failed, in words: the operating system's message where Rerun gives
    its code (``(os error 28)``), "No space left on device" where the disk is full, else
    Rerun's own message."""
    code = re.search(r"\(os error (\d+)\)", str(exc))
    if code is not None:
        return os.strerror(int(code.group(1)))
    if disk_full(folder):
        return os.strerror(errno.ENOSPC)
    return f"Rerun: {exc}"


def disk_full(folder: Path) -> bool:
    """Whether the file system holding ``folder`` has no block left for this user (root may
    use the blocks reserved for it)."""
    try:
        stats = os.statvfs(folder)
    except OSError:
        return False
    free = stats.f_bfree if os.geteuid() == 0 else stats.f_bavail
    return free == 0


@dataclass
class RrdFile:
    """The recording file of ``save:TARGET``: Rerun writes :attr:`part`; :meth:`commit` renames
    it to :attr:`target`, :meth:`discard` removes it."""

    target: Path
    part: Path = field(init=False)

    def __post_init__(self) -> None:
        self.part = part_path(self.target)

    def prepare(self) -> None:
        """Create the folder (and what is missing above it).

        Raises:
            RerunSaveError: it cannot be created.
        """
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise self.error(exc.strerror or str(exc)) from None

    def error(self, why: str) -> RerunSaveError:
        """The one-line error of a failed recording (the temporary file removed first)."""
        self.discard()
        return RerunSaveError(f"--rerun save:{self.target}: writing the recording failed ({why}); "
                              "nothing was left under that name")

    def failure(self, exc: BaseException) -> str | None:
        """Why a flush of Rerun's file writer failed, or ``None`` where it only timed out (the
        writer is slower than the run, not broken)."""
        if "timed out" in str(exc):
            return None
        return reason(exc, self.target.parent)

    def commit(self) -> None:
        """Check that Rerun finished the file (its footer, written last, reads back) and rename
        it to :attr:`target`.

        Raises:
            RerunSaveError: the file is incomplete or cannot be renamed (it is removed).
        """
        from rerun.chunk import RrdReader

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # a file without its footer is only warned about
                RrdReader(str(self.part)).recordings()
        except Exception as exc:  # noqa: BLE001 - Rerun's reader raises RuntimeError, ValueError and warnings
            why = os.strerror(errno.ENOSPC) if disk_full(self.part.parent) else f"the file is incomplete: {exc}"
            raise self.error(why) from None
        try:
            os.replace(self.part, self.target)
        except OSError as exc:
            raise self.error(f"cannot rename {self.part.name} to {self.target.name}: {exc.strerror}") from None

    def discard(self) -> None:
        """Remove the temporary file, if there is one."""
        with contextlib.suppress(OSError):
            self.part.unlink(missing_ok=True)


__all__ = ["NAME_MAX", "RerunSaveError", "RrdFile", "disk_full", "part_path", "reason"]
