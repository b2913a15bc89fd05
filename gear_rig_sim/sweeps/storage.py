"""Where a sweep's files go: a local (or shared) folder, or an fsspec URL.

A :class:`Location` names the output of a sweep. A plain path is a folder on this machine or on
a filesystem every worker mounts; ``scheme://...`` is an fsspec URL (``file://``, ``s3://``,
``gs://``, ``memory://`` …; the scheme's fsspec package must be installed where it is used).

The recorder writes an MCAP file through an ordinary OS file: it creates it exclusively, writes
the summary after the data and flushes a chunk at least every second so that a crash loses at
most a second. Object stores offer neither, so for a URL the run records into a local temporary
folder on the worker and :meth:`Location.publish` uploads the finished file under a temporary
name (``.<file>.<token>.part``) and then moves it to its final name. For a folder the recorder
writes ``.<file>.<pid>.part`` in place and renames it (:mod:`gear_rig_sim.recording.recorder`). Either
way a final name only ever holds a complete file, and :meth:`Location.remove_partials` clears
what a killed writer left. fsspec is imported only for URLs.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: What a writer leaves while a file is incomplete (the recorder's and :meth:`Location.publish`'s).
PARTIAL_GLOB = ".*.mcap.*.part"


def is_url(target: str | Path) -> bool:
    """Whether ``target`` is an fsspec URL (``scheme://...``) rather than a plain path."""
    return isinstance(target, str) and "://" in target


@dataclass(frozen=True)
class Location:
    """A sweep's output folder (plain path) or fsspec URL; cheap to pickle (workers get it)."""

    target: str

    @classmethod
    def of(cls, target: str | Path | Location) -> Location:
        """The location for a path, a URL or a location."""
        if isinstance(target, Location):
            return target
        return cls(str(target) if is_url(target) else str(Path(target)))

    @property
    def is_url(self) -> bool:
        """Whether the files go through fsspec."""
        return is_url(self.target)

    @property
    def folder(self) -> Path:
        """The local folder (plain paths only)."""
        if self.is_url:
            raise ValueError(f"{self.target} is a URL, not a local folder")
        return Path(self.target)

    def _fs(self) -> tuple[Any, str]:
        """(fsspec filesystem, root path inside it); fsspec caches the filesystem instances."""
        from fsspec.core import url_to_fs

        fs, root = url_to_fs(self.target)
        return fs, str(root).rstrip("/")

    def url(self, name: str) -> str:
        """The full path or URL of ``name`` inside the location."""
        return f"{self.target.rstrip('/')}/{name}" if self.is_url else str(self.folder / name)

    def prepare(self) -> None:
        """Create the folder if needed."""
        if self.is_url:
            fs, root = self._fs()
            fs.makedirs(root, exist_ok=True)
        else:
            self.folder.mkdir(parents=True, exist_ok=True)

    def exists(self, name: str) -> bool:
        """Whether ``name`` exists in the location."""
        if self.is_url:
            fs, root = self._fs()
            return bool(fs.exists(f"{root}/{name}"))
        return (self.folder / name).exists()

    def remove(self, name: str) -> None:
        """Remove ``name`` (no error if it is not there)."""
        if self.is_url:
            fs, root = self._fs()
            if fs.exists(f"{root}/{name}"):
                fs.rm(f"{root}/{name}")
        else:
            (self.folder / name).unlink(missing_ok=True)

    def read_text(self, name: str) -> str | None:
        """The text of ``name``, or None if it is missing or unreadable."""
        try:
            if self.is_url:
                fs, root = self._fs()
                return bytes(fs.cat_file(f"{root}/{name}")).decode("utf-8")
            return (self.folder / name).read_text(encoding="utf-8")
        except (OSError, ValueError):
            return None

    def write_text(self, name: str, text: str) -> None:
        """Write ``name`` under a temporary name, then rename it (readers never see half)."""
        if self.is_url:
            fs, root = self._fs()
            tmp = f"{root}/.{name}.{uuid.uuid4().hex[:12]}.tmp"
            fs.pipe_file(tmp, text.encode("utf-8"))
            fs.mv(tmp, f"{root}/{name}")
            return
        path = self.folder / name
        scratch = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        scratch.write_text(text, encoding="utf-8")
        os.replace(scratch, path)

    def remove_partials(self) -> int:
        """Remove the temporary files of unfinished runs; returns how many there were."""
        if self.is_url:
            fs, root = self._fs()
            stale = fs.glob(f"{root}/{PARTIAL_GLOB}")
            for path in stale:
                fs.rm(path)
            return len(stale)
        count = 0
        for path in self.folder.glob(PARTIAL_GLOB):
            path.unlink(missing_ok=True)
            count += 1
        return count

    def publish(self, local_file: Path, name: str) -> None:
        """Upload a finished local file as ``name``: to a temporary name first, then moved."""
        fs, root = self._fs()
        tmp = f"{root}/.{name}.{uuid.uuid4().hex[:12]}.part"
        try:
            fs.put_file(str(local_file), tmp)
            fs.mv(tmp, f"{root}/{name}")
        except BaseException:
            if fs.exists(tmp):
                fs.rm(tmp)
            raise


__all__ = ["PARTIAL_GLOB", "Location", "is_url"]
