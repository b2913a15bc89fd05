"""One sweep at a time per output: the lock file ``.sweep.lock``.

A sweep holds its output location from before it looks at the files (it removes other writers'
temporary files, so two sweeps on one folder would destroy each other's runs) until it ends.
The lock file holds the owner's pid, host and start time (JSON).

- A folder on this machine (a plain path or ``file://``): the lock file is written under a
  temporary name and hard-linked to ``.sweep.lock`` (atomic: it appears complete, or the link
  fails because another sweep's is there), and the owner keeps an exclusive ``flock`` on it
  while it runs, which the kernel drops when the owner dies however it dies. A lock file nobody
  holds whose owner ran on this host (its pid is gone, or is now another process) is stale: it
  is taken over, with a note. A lock file of another host is never taken over.
- An fsspec URL (object stores have no atomic create-if-absent through fsspec): the lock file
  is written if absent and read back; a stale one (its host is this one and its pid is not
  running) is taken over. One of another host, or one that cannot be read (not the JSON of a
  lock, access denied), is refused with the hint to remove it if no sweep runs there any more.
  Two sweeps started within the same instant may both pass.

A refusal is a :class:`~gear_rig_sim.errors.ConfigError` naming the output and the holder.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import socket
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.sweeps.storage import Location

#: The lock file's name inside the output location.
LOCK_NAME = ".sweep.lock"


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` runs on this host (a zombie does not)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    fields = stat.rpartition(")")[2].split()
    return not fields or fields[0] != "Z"


@dataclass(frozen=True)
class Holder:
    """Who holds (or held) a lock: what its lock file says."""

    pid: int
    host: str
    started: str
    token: str

    def describe(self) -> str:
        """``pid N on host H since T``."""
        return f"pid {self.pid} on host {self.host} since {self.started}"


def _holder(text: str | bytes | None) -> Holder | None:
    """The holder a lock file's text names (None: missing or unreadable)."""
    try:
        tree = json.loads(text) if text else None
        if isinstance(tree, dict):
            return Holder(int(tree["pid"]), str(tree["host"]), str(tree.get("started", "?")), str(tree["token"]))
    except (ValueError, KeyError, TypeError):
        pass
    return None


def _flock(fd: int) -> bool | None:
    """Try an exclusive flock: True taken, False held by another, None unsupported here."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as exc:
        if exc.errno in (errno.EAGAIN, errno.EACCES):
            return False
        return None
    return True


def _read_fd(fd: int) -> bytes:
    os.lseek(fd, 0, os.SEEK_SET)
    chunks = []
    while chunk := os.read(fd, 65536):
        chunks.append(chunk)
    return b"".join(chunks)


def _same_file(fd: int, path: Path) -> bool:
    """Whether ``path`` still names the file open as ``fd``."""
    try:
        now = path.stat()
    except FileNotFoundError:
        return False
    mine = os.fstat(fd)
    return (now.st_dev, now.st_ino) == (mine.st_dev, mine.st_ino)


@dataclass
class OutputLock:
    """The lock of one output location (a context manager: acquired on enter, released on exit).

    ``notes`` says what acquiring it did beyond the plain case (a stale lock taken over).
    """

    location: Location
    notes: list[str] = field(default_factory=list)
    _fd: int | None = field(default=None, repr=False)
    _held: bool = field(default=False, repr=False)
    _me: Holder = field(init=False, repr=False)

    def __post_init__(self) -> None:
        started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        self._me = Holder(os.getpid(), socket.gethostname(), started, uuid.uuid4().hex)

    @property
    def where(self) -> str:
        """The lock file's path or URL."""
        return self.location.url(LOCK_NAME)

    def _text(self) -> str:
        me = self._me
        return json.dumps({"pid": me.pid, "host": me.host, "started": me.started, "token": me.token}) + "\n"

    def _refuse(self, holder: Holder | None, why: str = "") -> ConfigError:
        who = holder.describe() if holder is not None else "an unknown process (its lock file is unreadable)"
        hint = why or "wait for it to finish or give this sweep another --out"
        return ConfigError(
            self.location.target, f"another sweep holds this output ({who}; lock file {self.where}); {hint}"
        )

    def _stale(self, holder: Holder | None, unheld: bool | None) -> str | None:
        """Why a lock file is stale (None: it is not, or that cannot be told)."""
        if holder is None:
            return "its lock file was unreadable and no process held it" if unheld else None
        if holder.host != self._me.host:
            return None
        if not pid_alive(holder.pid):
            return f"{holder.describe()}: that process is not running"
        if unheld:
            return f"{holder.describe()}: that process does not hold it"
        return None

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def acquire(self) -> OutputLock:
        """Take the lock (or raise a ConfigError naming its holder)."""
        folder = self.location.local_folder
        if folder is not None:
            self._fd = self._acquire_local(folder)
        else:
            self._acquire_url()
        self._held = True
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()

    # -- a folder on this machine ------------------------------------------------------------

    def _create(self, folder: Path, path: Path) -> int | None:
        """Create the lock file, complete and flocked, atomically; None if one is there."""
        tmp = folder / f"{LOCK_NAME}.{os.getpid()}.{self._me.token[:12]}.tmp"
        fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o644)
        keep = False
        try:
            _flock(fd)  # a new file: nobody else can hold it
            os.write(fd, self._text().encode())
            os.fsync(fd)
            try:
                os.link(tmp, path)
            except FileExistsError:
                return None
            except OSError:  # no hard links on this filesystem: exclusive create instead
                return self._create_in_place(path)
            keep = True
            return fd
        finally:
            if not keep:
                os.close(fd)
            tmp.unlink(missing_ok=True)

    def _create_in_place(self, path: Path) -> int | None:
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o644)
        except FileExistsError:
            return None
        _flock(fd)
        os.write(fd, self._text().encode())
        os.fsync(fd)
        return fd

    def _acquire_local(self, folder: Path) -> int:
        path = folder / LOCK_NAME
        for _ in range(10):
            fd = self._create(folder, path)
            if fd is not None:
                return fd
            try:
                fd = os.open(path, os.O_RDWR)
            except FileNotFoundError:
                continue  # released meanwhile
            taken = _flock(fd)
            holder = _holder(_read_fd(fd))
            if taken is False:
                os.close(fd)
                raise self._refuse(holder)
            if not _same_file(fd, path):
                os.close(fd)
                continue  # released (and maybe taken again) meanwhile
            stale = self._stale(holder, unheld=taken)
            if stale is None:
                os.close(fd)
                if holder is not None and holder.host != self._me.host:
                    raise self._refuse(holder, f"if no sweep runs there any more, remove {path}")
                raise self._refuse(holder)
            os.ftruncate(fd, 0)
            os.pwrite(fd, self._text().encode(), 0)
            os.fsync(fd)
            self.notes.append(f"took over the stale lock {path} ({stale})")
            return fd
        raise ConfigError(self.location.target, f"the lock {path} keeps changing hands; try again")

    # -- an fsspec URL -------------------------------------------------------------------------

    def _acquire_url(self) -> None:
        text = self.location.read_text(LOCK_NAME)
        if text is not None or self.location.exists(LOCK_NAME):
            holder = _holder(text)
            stale = self._stale(holder, unheld=None)
            if stale is None:  # another host's, or unreadable: only a person can tell it is stale
                raise self._refuse(holder, f"if no sweep runs there any more, remove {self.where}")
            self.notes.append(f"took over the stale lock {self.where} ({stale})")
        self.location.write_text(LOCK_NAME, self._text())
        now = _holder(self.location.read_text(LOCK_NAME))
        if now is None or now.token != self._me.token:
            raise self._refuse(now)

    def release(self) -> None:
        """Remove the lock file if this lock holds it (idempotent)."""
        if not self._held:
            return
        self._held = False
        fd, self._fd = self._fd, None
        folder = self.location.local_folder
        if fd is not None and folder is not None:
            try:
                path = folder / LOCK_NAME
                if _same_file(fd, path):
                    path.unlink(missing_ok=True)
            finally:
                os.close(fd)
            return
        with contextlib.suppress(Exception):  # an unreachable store leaves a stale lock, taken over later
            now = _holder(self.location.read_text(LOCK_NAME))
            if now is not None and now.token == self._me.token:
                self.location.remove(LOCK_NAME)


__all__ = ["LOCK_NAME", "Holder", "OutputLock", "pid_alive"]
