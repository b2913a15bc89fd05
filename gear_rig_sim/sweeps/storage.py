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

Storage options (credentials, ``endpoint_url`` of an S3-compatible server, …) travel with the
location to the workers (:func:`parse_storage_options` reads them from ``KEY=VALUE`` words); they
are never printed. ``memory://`` is per process (:data:`PROCESS_LOCAL_SCHEMES`): only workers
inside the sweep's own process can share it.
"""

from __future__ import annotations

import contextlib
import os
import stat
import uuid
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gear_rig_sim.errors import ConfigError, GearRigError
from gear_rig_sim.yaml12 import load_value

#: What a writer leaves while a file is incomplete (the recorder's and :meth:`Location.publish`'s).
PARTIAL_GLOB = ".*.mcap.*.part"

#: URL schemes whose files live inside one process: worker processes cannot share them.
PROCESS_LOCAL_SCHEMES = frozenset({"memory"})


class OutputError(GearRigError):
    """The output location failed while a sweep was running (what it holds so far is kept)."""


def is_url(target: str | Path) -> bool:
    """Whether ``target`` is an fsspec URL (``scheme://...``) rather than a plain path."""
    return isinstance(target, str) and "://" in target


def parse_storage_options(items: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` words to fsspec storage options: VALUE read as a YAML 1.2 scalar (``true``,
    ``3``) within :mod:`gear_rig_sim.yaml12`'s bounds; anything else (a collection, not YAML,
    beyond a bound) stays text, never said back (it may be a secret). Dotted keys nest
    (``client_kwargs.region_name=eu``).

    Raises:
        ConfigError: a word without ``=`` or with an empty key.
    """
    options: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(part.strip() for part in parts):
            raise ConfigError("--storage-option", f"{item!r} must look like KEY=VALUE (e.g. endpoint_url=http://...)")
        try:
            value: Any = load_value(text, "--storage-option")
        except ConfigError:
            value = text
        if not isinstance(value, (str, int, float, bool)) and value is not None:
            value = text
        node = options
        for part in parts[:-1]:
            child = node.setdefault(part.strip(), {})
            if not isinstance(child, dict):
                raise ConfigError("--storage-option", f"{key.strip()}: {part.strip()} is given a value already")
            node = child
        node[parts[-1].strip()] = value
    return options


def kind_of(mode: int) -> str:
    """A file mode as a word: ``file`` (regular), ``folder``, ``FIFO``, ``socket`` or ``device``."""
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISFIFO(mode):
        return "FIFO"
    return "socket" if stat.S_ISSOCK(mode) else "device"


@dataclass(frozen=True)
class Location:
    """A sweep's output folder (plain path) or fsspec URL; cheap to pickle (workers get it, with
    its storage options, which never appear in its repr)."""

    target: str
    options: Mapping[str, Any] = field(default_factory=dict, compare=False, hash=False, repr=False)

    @classmethod
    def of(cls, target: str | Path | Location, options: Mapping[str, Any] | None = None) -> Location:
        """The location for a path, a URL or a location (``options``: fsspec storage options)."""
        if isinstance(target, Location):
            return target if not options else cls(target.target, dict(options))
        return cls(str(target) if is_url(target) else str(Path(target)), dict(options or {}))

    @property
    def is_url(self) -> bool:
        """Whether the files go through fsspec."""
        return is_url(self.target)

    @property
    def scheme(self) -> str:
        """The URL's scheme in lower case (``s3``, ``memory``); empty for a plain path."""
        return self.target.split("://", 1)[0].lower() if self.is_url else ""

    @property
    def local_folder(self) -> Path | None:
        """The folder on this machine: a plain path's, or a ``file://`` URL's; None otherwise."""
        if not self.is_url:
            return Path(self.target)
        if self.scheme in ("file", "local"):
            return Path(self._fs()[1] or "/")
        return None

    @property
    def folder(self) -> Path:
        """The local folder (plain paths only)."""
        if self.is_url:
            raise ValueError(f"{self.target} is a URL, not a local folder")
        return Path(self.target)

    def _fs(self) -> tuple[Any, str]:
        """(fsspec filesystem, root path inside it); fsspec caches the filesystem instances."""
        from fsspec.core import url_to_fs

        fs, root = url_to_fs(self.target, **self.options)
        root = str(root).rstrip("/")
        fs.invalidate_cache(root)  # workers write here: never trust an old listing
        return fs, root

    def url(self, name: str) -> str:
        """The full path or URL of ``name`` inside the location."""
        return f"{self.target.rstrip('/')}/{name}" if self.is_url else str(self.folder / name)

    def prepare(self) -> None:
        """Create the folder if needed; an object store's bucket must exist already.

        Raises:
            ConfigError: the URL's bucket (container) does not exist (a sweep never creates one).
        """
        if self.is_url:
            fs, root = self._fs()
            split = getattr(fs, "split_path", None)  # object stores: s3fs, gcsfs, adlfs
            bucket = str(split(root)[0]) if split is not None else ""
            if bucket:
                try:
                    fs.info(bucket)  # not exists(): it says False for any failure (credentials, options)
                except FileNotFoundError:
                    raise ConfigError(
                        "--out", f"{self.target}: the bucket {bucket!r} does not exist (create it first; "
                        "a sweep never creates buckets)",
                    ) from None
            fs.makedirs(root, exist_ok=True)
        else:
            self.folder.mkdir(parents=True, exist_ok=True)

    def exists(self, name: str) -> bool:
        """Whether ``name`` exists in the location."""
        if self.is_url:
            fs, root = self._fs()
            return bool(fs.exists(f"{root}/{name}"))
        return (self.folder / name).exists()

    def kind(self, name: str) -> str | None:
        """What ``name`` is (see :func:`kind_of`), or None if it is not there."""
        folder = self.local_folder
        if folder is None:
            fs, root = self._fs()
            path = f"{root}/{name}"
            return "file" if fs.isfile(path) else "folder" if fs.isdir(path) else None
        try:
            return kind_of((folder / name).stat().st_mode)
        except FileNotFoundError:
            return None

    def entries(self) -> dict[str, str]:
        """Name → :meth:`kind` of everything directly in the location (one listing)."""
        folder = self.local_folder
        if folder is None:
            fs, root = self._fs()
            try:
                listed = fs.ls(root, detail=True)
            except FileNotFoundError:
                return {}
            return {
                str(e["name"]).rstrip("/").rsplit("/", 1)[-1]: "folder" if e.get("type") == "directory" else "file"
                for e in listed
            }
        found: dict[str, str] = {}
        try:
            with os.scandir(folder) as listing:
                for entry in listing:
                    with contextlib.suppress(FileNotFoundError):  # a dangling link is nothing there
                        found[entry.name] = kind_of(entry.stat().st_mode)
        except FileNotFoundError:
            pass
        return found

    def remove(self, name: str) -> None:
        """Remove ``name`` (no error if it is not there)."""
        if self.is_url:
            fs, root = self._fs()
            if fs.exists(f"{root}/{name}"):
                fs.rm(f"{root}/{name}")
        else:
            (self.folder / name).unlink(missing_ok=True)

    def fetch(self, name: str, local_file: Path) -> None:
        """Copy ``name`` (of a URL location) to the local file ``local_file``."""
        fs, root = self._fs()
        fs.get_file(f"{root}/{name}", str(local_file))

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


__all__ = [
    "PARTIAL_GLOB", "PROCESS_LOCAL_SCHEMES", "Location", "OutputError", "is_url", "kind_of", "parse_storage_options",
]
