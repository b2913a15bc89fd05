"""Where the Rerun sink sends its data: the ``--rerun MODE`` forms, their parser, the viewer spawn.

Modes (``--rerun MODE``, parsed by :func:`parse_rerun_mode`):

* ``spawn``: start a Rerun viewer process (on 127.0.0.1 only) and stream to it; it needs a
  display that answers (``DISPLAY`` or ``WAYLAND_DISPLAY`` on Linux), else the run is refused
  at start;
* ``serve``, ``serve:PORT`` or ``serve:ADDRESS:PORT``: serve the web viewer over HTTP on PORT
  (default :data:`WEB_PORT`) and the recording over gRPC on PORT + 1, on ADDRESS (an IPv4
  address of this machine, default 127.0.0.1): any browser that reaches it opens the page
  (:class:`WebViewerServer`, a ``rerun --serve-web`` process that dies with the run);
* ``save:FILE.rrd``: write a recording file (open it later with ``rerun FILE.rrd``);
* ``connect`` or ``connect:URL``: stream to a running viewer or server
  (default :data:`DEFAULT_URL`); one on this machine must be listening at start.

No rerun import: the command line parses modes without it.
"""

from __future__ import annotations

import ctypes
import errno
import importlib.util
import ipaddress
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gear_rig_sim.errors import GearRigError
from gear_rig_sim.worker import Worker

MODES = ("spawn", "serve", "save", "connect")
VIEWER_PORT = 9876
DEFAULT_URL = f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"
#: The web viewer's HTTP port of ``serve`` (its gRPC server listens on the next port).
WEB_PORT = 9090
#: Seconds a viewer or server process gets to listen on its port.
START_TIMEOUT = 15.0
#: Seconds a spawned viewer must stay up once it listens: one that cannot open its window
#: (no X server or compositor answering, no GPU adapter) exits within a fraction of that.
SPAWN_SETTLE = 1.0
#: Seconds to wait for an X server or Wayland compositor to accept a connection.
DISPLAY_TIMEOUT = 1.0
#: Linux ``prctl`` option: the signal a process gets when the thread that started it ends.
PR_SET_PDEATHSIG = 1
#: The valid forms, as error messages name them.
FORMS = ("spawn, serve[:[ADDRESS:]PORT], save:FILE.rrd, connect or connect:URL "
         "(e.g. connect:rerun+http://127.0.0.1:9876/proxy)")
#: What to use instead of a viewer window, as the errors suggest.
HEADLESS_HINT = "use --rerun serve (a web viewer for any browser) or --rerun save:FILE.rrd"


class RerunModeError(GearRigError, ValueError):
    """A ``--rerun`` mode could not be parsed; the message names it and the valid forms."""


@dataclass(frozen=True)
class RerunMode:
    """Where the viewer sink sends its data: ``kind`` in :data:`MODES`, ``target`` a path or URL."""

    kind: str
    target: str | None = None

    def __str__(self) -> str:
        return self.kind if self.target is None else f"{self.kind}:{self.target}"


def listening(address: str, port: int, timeout: float = 0.2) -> bool:
    """Whether something accepts TCP connections on ``address:port``."""
    with socket.socket() as probe:
        probe.settimeout(timeout)
        return probe.connect_ex((address, port)) == 0


def no_display() -> str | None:
    """Why no viewer window can open here (Linux without ``DISPLAY`` or ``WAYLAND_DISPLAY``), or ``None``."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display to open a viewer window on (DISPLAY and WAYLAND_DISPLAY are unset)"
    return None


def _answers(family: socket.AddressFamily, address: str | tuple[str, int]) -> bool:
    """Whether a stream socket of ``family`` connects to ``address`` within :data:`DISPLAY_TIMEOUT`."""
    try:
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.settimeout(DISPLAY_TIMEOUT)
            probe.connect(address)
        return True
    except OSError:
        return False


def _x_server_answers(display: str) -> bool | None:
    """Whether the X server of ``DISPLAY`` (``[HOST]:N[.S]``) accepts a connection: its Unix
    socket (abstract or in /tmp/.X11-unix) for a local display, TCP port 6000 + N for a host;
    ``None`` for a form this does not know (left to the viewer)."""
    host, sep, rest = display.rpartition(":")
    number = rest.partition(".")[0]
    if not sep or not number.isdigit():
        return None
    if host in ("", "unix"):
        path = f"/tmp/.X11-unix/X{int(number)}"
        return _answers(socket.AF_UNIX, "\0" + path) or _answers(socket.AF_UNIX, path)
    try:
        infos = socket.getaddrinfo(host, 6000 + int(number), type=socket.SOCK_STREAM)
    except (OSError, UnicodeError):
        return False
    return any(_answers(family, (str(sockaddr[0]), int(sockaddr[1]))) for family, _, _, _, sockaddr in infos)


def unreachable_display() -> str | None:
    """Why the display that ``DISPLAY`` or ``WAYLAND_DISPLAY`` names does not answer (no X
    server or Wayland compositor accepts a connection there), or ``None`` (one answers, or
    this is not Linux, or the form is unknown and left to the viewer)."""
    if not sys.platform.startswith("linux"):
        return None
    wayland = os.environ.get("WAYLAND_DISPLAY")
    display = os.environ.get("DISPLAY")
    if wayland:
        path = wayland if wayland.startswith("/") else os.path.join(os.environ.get("XDG_RUNTIME_DIR", ""), wayland)
        if _answers(socket.AF_UNIX, path):
            return None
    x_server = _x_server_answers(display) if display else False
    if x_server is None or x_server:
        return None
    named = [f"{name}={value}" for name, value in (("DISPLAY", display), ("WAYLAND_DISPLAY", wayland)) if value]
    return f"no X server or Wayland compositor answers at {' or '.join(named)}"


def _rerun_executable(what: str) -> str:
    """The Rerun binary that rerun-sdk ships (run directly, not through its ``rerun`` Python
    wrapper, so that the process started is the viewer or server itself), else ``rerun`` on
    the PATH."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        binary = Path(spec.origin).parent / "rerun"
        if os.access(binary, os.X_OK):
            return str(binary)
    search = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    exe = shutil.which("rerun", path=search)
    if exe is None:
        raise RerunModeError(f"--rerun {what}: no 'rerun' executable found (it comes with rerun-sdk)")
    return exe


def _die_with_the_run() -> Callable[[], None] | None:
    """A ``preexec_fn`` that has the kernel SIGKILL the child when the thread that started it
    ends (Linux ``PR_SET_PDEATHSIG``), which :func:`_popen_for_life` makes the life of this
    process, however it ends (SIGKILL included); ``None`` elsewhere. ``prctl`` is looked up
    here, before the fork; the child only calls it."""
    if not sys.platform.startswith("linux"):
        return None
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    parent = os.getpid()

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        if os.getppid() != parent:  # the run died before prctl took effect
            os._exit(1)

    return preexec


_launcher: Worker | None = None
_launcher_lock = threading.Lock()


def _popen_for_life(argv: list[str], what: str) -> subprocess.Popen[bytes]:
    """Start a process that dies with this one (:func:`_die_with_the_run`), from a daemon
    thread that lives as long as the process: the kernel ties the child to the thread that
    forked it, and the caller's (a lifecycle transition on an executor thread) may end first."""
    global _launcher
    with _launcher_lock:
        if _launcher is None or not _launcher.alive:
            _launcher = Worker("rerun-launcher", 1)
        launcher = _launcher

    def start() -> subprocess.Popen[bytes] | OSError:
        try:
            return subprocess.Popen(
                argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True, preexec_fn=_die_with_the_run(),
            )
        except OSError as exc:
            return exc

    started = launcher.call(start)
    if isinstance(started, OSError):
        raise RerunModeError(f"--rerun {what}: cannot start {argv[0]} ({started.strerror or started})")
    return started


def _start(argv: list[str], address: str, ports: tuple[int, ...], what: str) -> subprocess.Popen[bytes]:
    """Start a ``rerun`` process (its own output discarded: no Rust log lines reach the console)
    and wait until it listens on every port of ``ports``.

    ``spawn``'s viewer is the user's window: it outlives the run, and must still be up
    :data:`SPAWN_SETTLE` s after it listens. ``serve``'s server dies with the run, however the
    run ends (:func:`_popen_for_life`)."""
    spawn = what == "spawn"
    if spawn:
        try:
            proc = subprocess.Popen(
                argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        except OSError as exc:
            raise RerunModeError(f"--rerun spawn: cannot start {argv[0]} ({exc.strerror or exc})") from None
    else:
        proc = _popen_for_life(argv, what)
    end = time.monotonic() + START_TIMEOUT
    settled = math.inf
    while time.monotonic() < settled:
        status = proc.poll()
        if status is not None or time.monotonic() > end:
            stop_process(proc)
            raise RerunModeError(_start_failure(what, address, ports, status))
        if settled == math.inf and all(listening(address, port) for port in ports):
            settled = time.monotonic() + (SPAWN_SETTLE if spawn else 0.0)
            continue
        time.sleep(0.05)
    return proc


def _start_failure(what: str, address: str, ports: tuple[int, ...], status: int | None) -> str:
    """What went wrong when a viewer or server process did not come up: it exited (with
    ``status``), or did not listen within :data:`START_TIMEOUT` s."""
    where = " and ".join(f"{address}:{port}" for port in ports)
    if what == "serve":
        try:
            check_serve_ports(address, ports[0])
        except RerunModeError as exc:  # taken meanwhile
            return str(exc)
        happened = (f"exited at start (status {status})" if status is not None
                    else f"did not listen on {where} within {START_TIMEOUT:g} s")
        return f"--rerun serve: the Rerun web viewer server (rerun --serve-web) {happened}"
    if status is not None:
        return (f"--rerun spawn: the Rerun viewer exited at start (status {status}): it could not open its "
                f"window here; {HEADLESS_HINT}")
    return f"--rerun spawn: the Rerun viewer did not listen on {where} within {START_TIMEOUT:g} s; {HEADLESS_HINT}"


def stop_process(proc: subprocess.Popen[bytes], timeout: float = 3.0) -> None:
    """Terminate a viewer or server process and what it started (its session's process group:
    a ``rerun`` wrapper script, where one is run, starts the binary as a child), killed if it
    does not end in ``timeout`` s, and reap it."""
    for signum in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, signum)
        except (ProcessLookupError, PermissionError):
            break
        try:
            proc.wait(timeout)
            break
        except subprocess.TimeoutExpired:
            continue
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout)


def spawn_viewer(port: int = VIEWER_PORT) -> None:
    """Start a Rerun viewer that listens on 127.0.0.1 only, unless one already listens there.

    ``rr.spawn`` would start it listening on every interface; the viewer's own ``--bind``
    keeps the stream on this machine. The viewer outlives the run (it is the user's window).

    Raises:
        RerunModeError: no display, or the viewer did not start (or exited within
            :data:`SPAWN_SETTLE` s of listening: it could not open its window).
    """
    if listening("127.0.0.1", port):
        return
    reason = no_display()
    if reason is not None:
        raise RerunModeError(f"--rerun spawn: {reason}; {HEADLESS_HINT}")
    _start([_rerun_executable("spawn"), "--bind", "127.0.0.1", "--port", str(port)], "127.0.0.1", (port,), "spawn")


def check_serve_ports(address: str, port: int) -> None:
    """Refuse ``serve`` on ``address:port`` unless it and ``port + 1`` (the gRPC server) can
    be bound there: tried with a socket of this process (a port in use, an address that is not
    this machine's, a port that needs privileges)."""
    for wanted in (port, port + 1):
        with socket.socket() as trial:
            trial.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as servers do: TIME_WAIT is no use
            try:
                trial.bind((address, wanted))
            except OSError as exc:
                raise RerunModeError(_bind_refusal(address, port, wanted, exc)) from None


def _bind_refusal(address: str, port: int, wanted: int, exc: OSError) -> str:
    if exc.errno == errno.EADDRINUSE:
        return f"--rerun serve: {address}:{wanted} is already in use; name another port, as in serve:{port + 10}"
    if exc.errno == errno.EADDRNOTAVAIL:
        return (f"--rerun serve: {address} is not an address of this machine; serve on 127.0.0.1, "
                f"0.0.0.0 (every interface) or one of its interfaces' addresses")
    if exc.errno == errno.EACCES:
        return f"--rerun serve: {address}:{wanted}: permission denied (ports below 1024 need privileges)"
    return f"--rerun serve: cannot serve on {address}:{wanted} ({exc.strerror or exc})"


def check_viewer_listens(url: str, what: str = "connect") -> None:
    """Refuse streaming to ``url`` when it names this machine and nothing listens there (Rerun
    would wait 5 s to connect, and again at the end, for nothing)."""
    endpoint = local_endpoint(url)
    if endpoint is not None and not listening(*endpoint):
        raise RerunModeError(f"--rerun {what}: no Rerun viewer or server listens on {endpoint[0]}:{endpoint[1]} "
                             f"({url}); start one first (rerun --bind 127.0.0.1), or use spawn, serve or "
                             "save:FILE.rrd")


def local_endpoint(url: str) -> tuple[str, int] | None:
    """(host, port) of a ``rerun+http://host:port/...`` URL on this machine (``localhost`` as
    127.0.0.1), else ``None``."""
    parsed = urllib.parse.urlparse(url.replace("rerun+", "", 1))
    try:
        port = parsed.port
    except ValueError:
        return None
    if port is None or parsed.hostname is None:
        return None
    host = "127.0.0.1" if parsed.hostname == "localhost" else parsed.hostname
    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        return None
    return (host, port) if loopback and ":" not in host else None


class WebViewerServer:
    """``--rerun serve``: a ``rerun --serve-web`` process serving the web viewer over HTTP on
    ``address:port`` and the recording over gRPC on ``address:port + 1`` until :meth:`stop`.
    The gRPC server buffers the recording, so a browser that opens the page later sees the run
    from its start."""

    def __init__(self, address: str = "127.0.0.1", port: int = WEB_PORT) -> None:
        self.address, self.port, self.grpc_port = address, port, port + 1
        check_serve_ports(address, port)
        argv = [_rerun_executable("serve"), "--serve-web", "--bind", address, "--port", str(self.grpc_port),
                "--web-viewer-port", str(port)]
        self._proc = _start(argv, address, (port, self.grpc_port), "serve")

    @property
    def grpc_url(self) -> str:
        """Where the sink streams to."""
        return f"rerun+http://{self.address}:{self.grpc_port}/proxy"

    @property
    def page_url(self) -> str:
        """The page a browser opens."""
        return f"http://{self.address}:{self.port}/?url={urllib.parse.quote(self.grpc_url, safe='')}"

    @property
    def running(self) -> bool:
        return self._proc.poll() is None

    def stop(self) -> None:
        """Stop serving (the page's viewer keeps what it has shown)."""
        stop_process(self._proc)


def parse_rerun_mode(text: str) -> RerunMode:
    """Parse ``spawn``, ``serve[:[ADDRESS:]PORT]``, ``save:FILE.rrd``, ``connect`` or ``connect:URL``.

    Raises:
        RerunModeError: an unknown mode, a missing or non-``.rrd`` file, or a URL that is not
            ``rerun://``, ``rerun+http://`` or ``rerun+https://``.
    """
    raw = text.strip()
    kind, sep, target = raw.partition(":")
    kind = kind.lower()
    if kind == "spawn" and not sep:
        return RerunMode("spawn")
    if kind == "serve":
        address, _, port = target.strip().rpartition(":")
        if not sep:
            return RerunMode("serve", f"127.0.0.1:{WEB_PORT}")
        if not port.isdigit() or not 1 <= int(port) <= 65534:
            raise RerunModeError(f"--rerun {raw!r}: serve takes a port (1-65534), as in serve:9090 or "
                                 "serve:0.0.0.0:9090")
        if address and not _ipv4(address):
            raise RerunModeError(f"--rerun {raw!r}: serve takes an IPv4 address of this machine "
                                 f"(got {address!r}), as in serve:127.0.0.1:9090 or serve:0.0.0.0:9090")
        return RerunMode("serve", f"{address or '127.0.0.1'}:{int(port)}")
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


def _ipv4(text: str) -> bool:
    """Whether ``text`` is an IPv4 address in dotted decimal (the form ``--bind`` takes)."""
    try:
        ipaddress.IPv4Address(text)
    except ValueError:
        return False
    return True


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
    "HEADLESS_HINT",
    "MODES",
    "VIEWER_PORT",
    "WEB_PORT",
    "RerunMode",
    "RerunModeError",
    "WebViewerServer",
    "check_serve_ports",
    "check_viewer_listens",
    "listening",
    "local_endpoint",
    "no_display",
    "parse_rerun_mode",
    "rerun_mode_type",
    "spawn_viewer",
    "stop_process",
    "unreachable_display",
]
