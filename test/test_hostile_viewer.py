"""Hostile input and faults of the Rerun viewer options (``--rerun spawn|serve|save:|connect``):
each refused at start with one line and exit status 2, or failing with one line and nothing
left under a final name, or a child server that dies with its run.

The full-disk tests write onto a 512 KiB tmpfs mounted for the test (skipped where mounting is
not permitted)."""

from __future__ import annotations

import errno
import os
import signal
import socket
import subprocess
import sys
import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from cli_helpers import Done, refused
from rig_helpers import ROOT, rig_env, start_rig, stop_rig, unique_domain, wait_until
from test_viewer_web import server_pids, serving

from gear_rig_sim.viewer import modes
from gear_rig_sim.viewer.rrd import read_rrd

#: Deadline of each wait, wall s: generous, reached only by a process that hangs.
DEADLINE = 60.0
#: A short batch run: it would finish quickly if it were not refused.
SIMULATE = ("simulate", "--duration", "0.1", "--quiet")


def free_port() -> int:
    """A TCP port nothing listens on, on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def dead_display() -> str:
    """An X display number no X server serves here (no socket in /tmp/.X11-unix, no TCP port)."""
    for n in range(150, 400):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not modes.listening("127.0.0.1", 6000 + n):
            return f":{n}"
    raise RuntimeError("no free X display number")


def run_process(args: list[str], env: dict[str, str] | None = None) -> Done:
    """``python -m gear_rig_sim.cli ARGS`` in a process of its own, within :data:`DEADLINE`."""
    done = subprocess.run(
        [sys.executable, "-m", "gear_rig_sim.cli", *args], cwd=ROOT, env=env or rig_env(unique_domain()),
        capture_output=True, text=True, timeout=DEADLINE, check=False,
    )
    return Done(done.returncode, done.stdout, done.stderr)


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 512 KiB tmpfs: a disk that fills after about a simulated second of ``.rrd``."""
    disk = tmp_path / "disk"
    disk.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(disk)],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"mounting a tmpfs is not permitted here: {done.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True, check=False)


def fill(disk: Path) -> None:
    """Write onto ``disk`` until it is full."""
    with (disk / "filler").open("wb") as out:
        try:
            while True:
                out.write(b"\0" * 65536)
                out.flush()
        except OSError as exc:
            assert exc.errno == errno.ENOSPC


def samples_in(mcap: Path) -> int:
    """The samples of a finished recording (read and checked whole: a damaged file raises)."""
    from gear_rig_sim.recording.dataset import load

    return len(load(mcap))


# -- save: ------------------------------------------------------------------------------------


@pytest.mark.integration
def test_save_onto_a_filling_disk_fails_in_one_line_and_keeps_the_mcap_whole(
    small_disk: Path, tmp_path: Path, cli: Callable[..., Done]
) -> None:
    batch = cli("simulate", "--duration", "2", "--quiet", "--out", str(tmp_path / "batch.mcap"),
                "--rerun", f"save:{small_disk / 'batch.rrd'}")
    line = refused(batch, 2, "batch.rrd", "No space left on device", "nothing was left under that name")
    assert "went away" not in line
    assert list(small_disk.iterdir()) == []  # no damaged file under its name, no temporary file either
    # the run stops when the failure shows (at its end, or earlier on a slow host); the MCAP
    # recording is finished with what was recorded and reads back whole
    assert 0 < samples_in(tmp_path / "batch.mcap") <= 100_000

    live = run_process(["run", "--backend", "dds", "--duration", "10", "--record", str(tmp_path / "live.mcap"),
                        "--rerun", f"save:{small_disk / 'live.rrd'}"])
    assert live.returncode == 2, live.stderr
    assert "Traceback" not in live.stderr and "went away" not in live.stderr, live.stderr
    errors = [line for line in live.stderr.splitlines() if line.startswith("gear-rig-sim:")]
    assert len(errors) == 1 and "No space left on device" in errors[0], live.stderr
    assert list(small_disk.iterdir()) == []
    assert samples_in(tmp_path / "live.mcap") > 0  # finished and readable


def test_save_onto_a_full_disk_is_refused_before_the_run(small_disk: Path, cli: Callable[..., Done]) -> None:
    fill(small_disk)
    for command in ((*SIMULATE, "--out", str(small_disk.parent / "x.npz")), ("run", "--backend", "dds")):
        line = refused(cli(*command, "--rerun", f"save:{small_disk / 'x.rrd'}"), 2, "--rerun", "no space left")
        assert str(small_disk) in line
    assert [p.name for p in small_disk.iterdir()] == ["filler"]
    assert not (small_disk.parent / "x.npz").exists()


def test_save_paths_the_file_system_refuses_are_one_line(tmp_path: Path, cli: Callable[..., Done]) -> None:
    long = "a" * 300
    out = ("--out", str(tmp_path / "x.npz"))
    refused(cli(*SIMULATE, *out, "--rerun", f"save:{tmp_path / long}.rrd"), 2, "--rerun", "File name too long")
    refused(cli(*SIMULATE, *out, "--rerun", f"save:{tmp_path / long / 'x.rrd'}"), 2, "File name too long")
    # /proc takes no folder, whatever os.access says (to root: yes)
    refused(cli(*SIMULATE, *out, "--rerun", "save:/proc/gear-rig-sim-nope/x.rrd"), 2, "--rerun",
            "cannot create the folder /proc/gear-rig-sim-nope")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.integration
def test_a_recording_takes_its_name_only_when_finished(tmp_path: Path) -> None:
    name = "r" * 240 + ".rrd"  # the temporary name beside it must still fit in 255 bytes
    log = tmp_path / "rig.log"
    rig = start_rig(unique_domain(), ["--duration", "120", "--rerun", f"save:{tmp_path / name}"], log)
    try:
        assert wait_until(lambda: "running on dds" in log.read_text(errors="replace"), DEADLINE, rig), \
            log.read_text(errors="replace")
        parts = [p.name for p in tmp_path.iterdir() if p.name.startswith(".") and p.name.endswith(".part")]
        assert len(parts) == 1 and not (tmp_path / name).exists(), sorted(p.name for p in tmp_path.iterdir())
        assert stop_rig(rig) == 0, log.read_text(errors="replace")
    finally:
        if rig.poll() is None:
            stop_rig(rig, 2.0, signal.SIGKILL)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([name, "rig.log"])
    assert "series/pressure_angle" in read_rrd(tmp_path / name)


# -- serve ------------------------------------------------------------------------------------


def test_serve_addresses_that_cannot_be_served_are_one_line(cli: Callable[..., Done], tmp_path: Path) -> None:
    port = free_port()
    out = ("--out", str(tmp_path / "x.npz"))
    for address in ("256.1.1.1", "[::1]", "1.2.3"):
        refused(cli(*SIMULATE, *out, "--rerun", f"serve:{address}:{port}"), 2, "--rerun", "IPv4 address")
    # an address of another machine: said as such, with no suggestion to use serve
    line = refused(cli(*SIMULATE, *out, "--rerun", f"serve:192.0.2.1:{port}"), 2, "not an address of this machine")
    assert "use --rerun serve" not in line
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = taken.getsockname()[1]
        refused(cli(*SIMULATE, *out, "--rerun", f"serve:{busy}"), 2, f"127.0.0.1:{busy} is already in use")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.integration
def test_a_killed_run_takes_its_web_viewer_server_with_it(tmp_path: Path) -> None:
    log = tmp_path / "rig.log"
    rig, port, _ = serving(
        lambda port: start_rig(unique_domain(), ["--duration", "120", "--rerun", f"serve:{port}"], log), log)
    try:
        assert server_pids(port)
        rig.send_signal(signal.SIGKILL)  # the run alone: no handler, no cleanup of its own
        rig.wait(DEADLINE)
        assert wait_until(
            lambda: not server_pids(port) and not modes.listening("127.0.0.1", port)
            and not modes.listening("127.0.0.1", port + 1),
            10.0,
        ), f"the server outlived its run: {server_pids(port)}"
    finally:
        if rig.poll() is None:
            rig.kill()
            rig.wait(DEADLINE)
        for pid in server_pids(port):
            os.kill(pid, signal.SIGKILL)


# -- connect and spawn ------------------------------------------------------------------------


def test_connect_to_nothing_is_refused_at_start(cli: Callable[..., Done], tmp_path: Path) -> None:
    port = free_port()
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    line = refused(cli(*SIMULATE, "--out", str(tmp_path / "x.npz"), "--rerun", f"connect:{url}"), 2,
                   f"no Rerun viewer or server listens on 127.0.0.1:{port}")
    assert "went away" not in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.integration
def test_spawn_on_a_display_without_a_server_fails_at_start() -> None:
    if modes.listening("127.0.0.1", modes.VIEWER_PORT):
        pytest.skip("a Rerun viewer already listens on 127.0.0.1:9876: spawn would use it")
    display = dead_display()
    env = {k: v for k, v in rig_env(unique_domain()).items() if k != "WAYLAND_DISPLAY"}
    done = run_process(["run", "--backend", "dds", "--duration", "2", "--rerun", "spawn"], {**env, "DISPLAY": display})
    line = refused(done, 2, "--rerun", f"no X server or Wayland compositor answers at DISPLAY={display}",
                   "--rerun serve")
    assert "went away" not in line and done.stdout == ""


@pytest.mark.integration
def test_a_spawned_viewer_that_exits_after_listening_is_a_failed_start(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A viewer that listens, then cannot open its window (a display that refuses it, no GPU
    adapter) and exits: the start fails, as Rerun's own viewer does on a dead display."""
    fake = tmp_path / "rerun"
    fake.write_text(textwrap.dedent(f"""\
        #!{sys.executable}
        import socket, sys, time
        server = socket.create_server(("127.0.0.1", int(sys.argv[sys.argv.index("--port") + 1])))
        time.sleep(0.3)
        sys.exit(1)
        """))
    fake.chmod(0o755)
    monkeypatch.setattr(modes, "_rerun_executable", lambda what: str(fake))
    monkeypatch.setenv("DISPLAY", ":0")
    with pytest.raises(modes.RerunModeError, match=r"exited at start \(status 1\).*--rerun serve"):
        modes.spawn_viewer(free_port())
