"""What several commands share: parameter options, output checks, ``--ros-args`` splitting and
the dispatch that turns errors into one line and an exit status."""

from __future__ import annotations

import argparse
import math
import os
import re
import stat
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from gear_rig_sim.cli import PROG, interrupted_status
from gear_rig_sim.errors import ConfigError, GearRigError, SimulationError
from gear_rig_sim.interrupts import interrupted

if TYPE_CHECKING:  # the parsers are built without numpy: --help and a Ctrl-C at start stay instant
    from gear_rig_sim.model.params import Parameters

OUTPUT_SUFFIXES = (".csv", ".npz", ".mcap")
#: Bytes a file name grows by under the temporary name it is written to first: at most
#: ``.NAME.XXXXXXXX.part`` (recording.export) and ``.NAME.PID.part`` (recording.recorder).
PART_NAME_EXTRA = 15
#: Largest Markdown file a ``--doc`` option rewrites, bytes (it is read whole).
DOC_MAX_BYTES = 16 * 2**20
#: The first part of a URL as a path reads it (``memory://x`` is ``memory:/x``).
URL_SCHEME = re.compile(r"[A-Za-z][A-Za-z0-9+.-]+:")


def add_config_options(parser: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set KEY=VALUE``."""
    parser.add_argument("--config", type=Path, help="parameter file (YAML; plain or ROS 2 params file)")
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="override one parameter by its dotted name (repeatable), e.g. --set pinion.bearing_stiffness=5e6",
    )


def add_rerun_option(parser: argparse.ArgumentParser) -> None:
    """``--rerun MODE``."""
    parser.add_argument("--rerun", metavar="MODE",
        help="stream to Rerun: spawn | serve[:[ADDRESS:]PORT] (a web viewer, default 127.0.0.1:9090) | "
             "save:FILE.rrd | connect[:URL] (default: off)")


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (argparse prints the whole usage,
    several lines for the longer commands, before its error) and exit with status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def resolve_params(args: argparse.Namespace) -> Parameters:
    """Defaults, the --config file, --set overrides and the command's own options."""
    from gear_rig_sim.model.params import parse_overrides
    from gear_rig_sim.ros.params_file import load_params

    overrides = parse_overrides(args.overrides)
    if getattr(args, "model", None):
        overrides["model"] = args.model
    if getattr(args, "dt", None) is not None:
        overrides["integrator.dt"] = args.dt
    if getattr(args, "sample_rate", None) is not None:
        overrides["output.sample_rate"] = args.sample_rate
    return load_params(args.config, overrides)


def check_duration(duration: float, params: Parameters) -> int:
    """The output samples in ``--duration`` s; refused unless a positive, finite number of
    seconds (at most :data:`~gear_rig_sim.model.sections.TIME_LIMIT`) that holds a sample."""
    from gear_rig_sim.model.channels import samples_in
    from gear_rig_sim.model.sections import TIME_LIMIT

    if not (math.isfinite(duration) and duration > 0):
        raise ConfigError("--duration", f"must be a positive number of seconds (got {duration})")
    if duration > TIME_LIMIT:
        raise ConfigError("--duration", f"{duration:g} s is more than {TIME_LIMIT:g} s (115 days) of simulated time")
    samples = samples_in(duration, params.sample_period)
    if samples == 0:
        raise ConfigError(
            "--duration", f"{duration:g} s holds no output sample (the sample period is {params.sample_period:g} s)"
        )
    return samples


def check_output(
    path: Path,
    overwrite: bool,
    option: str = "--out",
    overwrite_option: str | None = "--overwrite",
    suffixes: Sequence[str] = OUTPUT_SUFFIXES,
) -> None:
    """Refuse, before any work, an output path that is a URL or too long a name, of a format
    not in ``suffixes``, in a missing or read-only folder, that is a folder, or that exists
    (unless ``overwrite``; ``overwrite_option`` names the option that allows it, ``None`` where
    none does)."""
    check_name(path, option, spare=PART_NAME_EXTRA)
    if path.suffix.lower() not in suffixes:
        formats = suffixes[0] if len(suffixes) == 1 else f"one of {', '.join(suffixes)}"
        raise ConfigError(option, f"{path}: unknown format; use {formats}")
    check_writable_folder(path, option)
    status = _status(path, option)
    if status is not None and stat.S_ISDIR(status.st_mode):
        raise ConfigError(option, f"{path} is a folder, not a file name")
    if status is not None and not overwrite:
        hint = f"pass {overwrite_option} to replace it" if overwrite_option else "choose another name"
        raise ConfigError(option, f"{path} exists (nothing was overwritten; {hint})")


def check_writable_folder(path: Path, option: str) -> None:
    """Refuse a file name whose folder is missing, a file, or not writable."""
    folder = path.parent
    status = _status(folder, option)
    if status is None:
        raise ConfigError(option, f"{path}: the folder {folder} does not exist")
    if not stat.S_ISDIR(status.st_mode):
        raise ConfigError(option, f"{path}: {folder} is a file, not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError(option, f"{path}: the folder {folder} is not writable")


def check_rerun(text: str | None) -> None:
    """Refuse a ``--rerun`` mode that cannot work before any work: ``spawn`` without a display
    that answers (and no viewer running), ``serve`` on an address or port that cannot be bound,
    ``connect`` to a viewer on this machine that is not listening, a ``save:`` file that cannot
    be written (its folder tried for real: as root, ``os.access`` says yes to anything)."""
    if not text:
        return
    from gear_rig_sim.viewer.modes import (
        HEADLESS_HINT,
        VIEWER_PORT,
        RerunModeError,
        check_serve_ports,
        check_viewer_listens,
        listening,
        no_display,
        parse_rerun_mode,
        unreachable_display,
    )

    mode = parse_rerun_mode(text)
    try:
        if mode.kind == "spawn" and not listening("127.0.0.1", VIEWER_PORT):
            reason = no_display() or unreachable_display()
            if reason is not None:
                raise ConfigError("--rerun", f"spawn: {reason}; {HEADLESS_HINT}")
        if mode.kind == "serve" and mode.target is not None:
            address, _, port = mode.target.rpartition(":")
            check_serve_ports(address, int(port))
        if mode.kind == "connect" and mode.target is not None:
            check_viewer_listens(mode.target)
    except RerunModeError as exc:
        raise ConfigError("--rerun", str(exc).removeprefix("--rerun ")) from None
    if mode.kind == "save" and mode.target is not None:
        _check_rerun_file(Path(mode.target))


def _check_rerun_file(target: Path) -> None:
    """Refuse a ``save:`` file that is a folder, whose name the file system refuses, whose
    folder cannot be created or written (tried: the missing folders made and a file created in
    it, then all removed again), or on a full disk."""
    import contextlib
    import tempfile

    from gear_rig_sim.viewer.rrd_file import disk_full

    option = f"save:{target}"
    folder = target.parent
    created: list[Path] = []
    doing = "cannot use that path"
    try:
        if target.is_dir():
            raise ConfigError("--rerun", f"{option}: {target} is a folder, not a file name")
        missing = []
        for above in (folder, *folder.parents):
            if above.exists():
                break
            missing.append(above)
        for above in reversed(missing):
            doing = f"cannot create the folder {above}"
            above.mkdir()
            created.append(above)
        doing = f"cannot write in {folder}"
        probe, name = tempfile.mkstemp(prefix=".gear-rig-sim.", suffix=".probe", dir=folder)
        os.close(probe)
        os.unlink(name)
        if disk_full(folder):
            raise ConfigError("--rerun", f"{option}: no space left on the device holding {folder}")
    except OSError as exc:
        raise ConfigError("--rerun", f"{option}: {doing} ({exc.strerror or exc})") from None
    finally:
        for above in reversed(created):
            with contextlib.suppress(OSError):
                above.rmdir()


def check_creatable(folder: Path, option: str) -> None:
    """Refuse a folder that cannot be created or written: a URL or too long a name
    (:func:`check_name`), or whose nearest existing ancestor (or the folder itself) is not a
    writable folder."""
    check_name(folder, option)
    existing = next((p for p in (folder, *folder.parents) if _status(p, option) is not None), Path("."))
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(option, f"{folder}: cannot write under {existing} (not a writable folder)")


def check_name(path: Path, option: str, spare: int = 0) -> None:
    """Refuse a path no file can have: a URL (``scheme://...``, read as a path it is a folder
    ``scheme:`` that does not exist), a name longer than the file system takes (``spare`` bytes
    fewer for the last one: the longer temporary name a file is written under first), or a
    path longer than the system takes."""
    first = path.parts[0] if path.parts else ""
    if URL_SCHEME.fullmatch(first) and not os.path.lexists(first):
        raise ConfigError(option, f"{first}// URLs are not taken; give a local path")
    folder = next((p for p in path.parents if os.path.isdir(p)), Path("."))
    name_max = _pathconf(folder, "PC_NAME_MAX", 255)
    path_max = _pathconf(folder, "PC_PATH_MAX", 4096)
    *folders, last = path.parts or ("",)
    for part in folders:
        if len(os.fsencode(part)) > name_max:
            raise ConfigError(option, f"{path}: a folder name in it is {len(os.fsencode(part))} bytes; this file "
                              f"system takes at most {name_max}")
    size = len(os.fsencode(last))
    if size > name_max - spare:
        room = f" (the file is written under a name {spare} bytes longer first)" if spare else ""
        raise ConfigError(option, f"{path}: the name is {size} bytes; at most {name_max - spare} fit here{room}")
    length = len(os.fsencode(path)) + spare
    if length >= path_max:
        raise ConfigError(option, f"{path}: the path is {length - spare} bytes; at most {path_max - 1 - spare} fit")


def check_document(path: Path, begin: str, end: str, option: str = "--doc") -> None:
    """Refuse, before any work, a Markdown file whose generated block (from a ``begin`` line to
    the ``end`` after it, :mod:`gear_rig_sim.reports.generated`) cannot be rewritten: missing,
    a folder or not a regular file, over :data:`DOC_MAX_BYTES`, not UTF-8, without the block,
    or read-only."""
    from gear_rig_sim.reports.generated import block_of

    check_name(path, option)
    status = _status(path, option)
    if status is None:
        raise ConfigError(option, f"{path}: no such file")
    if stat.S_ISDIR(status.st_mode):
        raise ConfigError(option, f"{path} is a folder, not a Markdown file")
    if not stat.S_ISREG(status.st_mode):
        raise ConfigError(option, f"{path} is not a regular file (a device, a pipe or a socket), not a Markdown file")
    if status.st_size > DOC_MAX_BYTES:
        raise ConfigError(option, f"{path} is {status.st_size / 2**20:.0f} MiB; a document is read whole, at most "
                          f"{DOC_MAX_BYTES / 2**20:.0f} MiB")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(option, f"{path} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(option, f"{path} cannot be read ({exc.strerror or exc})") from None
    if not block_of(text, begin, end):
        raise ConfigError(option, f"{path} holds no generated block (a line {begin} and a later {end}); "
                          "nothing to rewrite")
    if not os.access(path, os.W_OK):
        raise ConfigError(option, f"{path} is read-only (its generated block is rewritten in place)")


def _status(path: Path, option: str) -> os.stat_result | None:
    """``path``'s status (links followed), ``None`` where nothing is there; any other failure
    (no permission to look, a loop of links, a name too long) is refused with its reason."""
    try:
        return path.stat()
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        raise ConfigError(option, f"{path}: {exc.strerror or exc}") from None


def _pathconf(folder: Path, name: str, default: int) -> int:
    """A limit of the file system holding ``folder`` (``os.pathconf``), ``default`` where unknown."""
    try:
        value = os.pathconf(folder, name)
    except (OSError, ValueError):
        return default
    return value if value > 0 else default


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """The command line split into the program's own words and its ``--ros-args`` sections
    (each from ``--ros-args`` up to a lone ``--``, as rcl reads them)."""
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for word in argv:
        if word == "--ros-args":
            inside = True
            ros.append(word)
        elif inside and word == "--":
            inside = False
            ros.append(word)
        elif inside:
            ros.append(word)
        else:
            own.append(word)
    return own, ros


def dispatch(args: argparse.Namespace) -> int:
    """Run a parsed command; errors become one line on stderr and the exit status."""
    try:
        return int(args.handler(args))
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"{PROG}: simulation failed: {exc}", file=sys.stderr)
        return 1
    except GearRigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted_status()
    except Exception:
        if not interrupted():  # an error a Ctrl-C caused where it landed (gear_rig_sim.interrupts)
            raise
        return interrupted_status()


__all__ = [
    "DOC_MAX_BYTES",
    "OUTPUT_SUFFIXES",
    "PART_NAME_EXTRA",
    "PROG",
    "URL_SCHEME",
    "OneLineParser",
    "add_config_options",
    "add_rerun_option",
    "check_creatable",
    "check_document",
    "check_duration",
    "check_name",
    "check_output",
    "check_rerun",
    "check_writable_folder",
    "dispatch",
    "resolve_params",
    "split_ros_args",
]
