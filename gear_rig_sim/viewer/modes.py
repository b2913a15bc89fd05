"""Where the Rerun sink sends its data: the ``--rerun MODE`` forms, their parser, the viewer spawn.

Modes (``--rerun MODE``, parsed by :func:`parse_rerun_mode`):

* ``spawn``: start a Rerun viewer process (on 127.0.0.1 only) and stream to it;
* ``save:FILE.rrd``: write a recording file (open it later with ``rerun FILE.rrd``);
* ``connect`` or ``connect:URL``: stream to a running viewer or server
  (default :data:`DEFAULT_URL`).

No rerun import: the command line parses modes without it.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from gear_rig_sim.errors import GearRigError

MODES = ("spawn", "save", "connect")
VIEWER_PORT = 9876
DEFAULT_URL = f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"
#: The valid forms, as error messages name them.
FORMS = "spawn, save:FILE.rrd, connect or connect:URL (e.g. connect:rerun+http://127.0.0.1:9876/proxy)"


class RerunModeError(GearRigError, ValueError):
    """A ``--rerun`` mode could not be parsed; the message names it and the valid forms."""


@dataclass(frozen=True)
class RerunMode:
    """Where the viewer sink sends its data: ``kind`` in :data:`MODES`, ``target`` a path or URL."""

    kind: str
    target: str | None = None

    def __str__(self) -> str:
        return self.kind if self.target is None else f"{self.kind}:{self.target}"


def spawn_viewer(port: int = VIEWER_PORT) -> None:
    """Start a Rerun viewer that listens on 127.0.0.1 only, unless one already listens there.

    ``rr.spawn`` would start it listening on every interface; the viewer's own ``--bind``
    keeps the stream on this machine.
    """
    with socket.socket() as probe:
        probe.settimeout(0.2)
        if probe.connect_ex(("127.0.0.1", port)) == 0:
            return
    search = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    exe = shutil.which("rerun", path=search)
    if exe is None:
        raise RerunModeError("--rerun spawn: no 'rerun' viewer executable found (it comes with rerun-sdk)")
    subprocess.Popen(
        [exe, "--bind", "127.0.0.1", "--port", str(port)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )


def parse_rerun_mode(text: str) -> RerunMode:
    """Parse ``spawn``, ``save:FILE.rrd``, ``connect`` or ``connect:URL``.

    Raises:
        RerunModeError: an unknown mode, a missing or non-``.rrd`` file, or a URL that is not
            ``rerun://``, ``rerun+http://`` or ``rerun+https://``.
    """
    raw = text.strip()
    kind, sep, target = raw.partition(":")
    kind = kind.lower()
    if kind == "spawn" and not sep:
        return RerunMode("spawn")
    if kind == "save":
        path = target.strip()
        if not path:
            raise RerunModeError(f"--rerun {raw!r}: save needs a file name, as in save:run.rrd")
        if Path(path).suffix.lower() != ".rrd":
            raise RerunModeError(f"--rerun {raw!r}: the recording file must end in .rrd (got {path!r})")
        return RerunMode("save", path)
    if kind == "connect":
        url = target.strip()
        if not sep or not url:
            return RerunMode("connect", DEFAULT_URL)
        if not url.startswith(("rerun://", "rerun+http://", "rerun+https://")):
            raise RerunModeError(
                f"--rerun {raw!r}: the URL must start with rerun+http://, rerun+https:// or rerun:// "
                f"(e.g. {DEFAULT_URL})"
            )
        return RerunMode("connect", url)
    raise RerunModeError(f"--rerun {raw!r}: unknown mode; valid modes: {FORMS}")


def rerun_mode_type(text: str) -> RerunMode:
    """:func:`parse_rerun_mode` for ``argparse`` ``type=``: errors become ``ArgumentTypeError``."""
    import argparse

    try:
        return parse_rerun_mode(text)
    except RerunModeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


__all__ = [
    "DEFAULT_URL",
    "FORMS",
    "MODES",
    "VIEWER_PORT",
    "RerunMode",
    "RerunModeError",
    "parse_rerun_mode",
    "rerun_mode_type",
    "spawn_viewer",
]
