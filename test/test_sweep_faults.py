"""Sweeps against hostile input and faults: bad base files, two sweeps on one output, per-process
URLs, damaged files on resume, rows that keep their figures, signed grid names, workers that
outlive a killed sweep, and an S3-compatible object store (moto, on 127.0.0.1)."""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gear_rig_sim.cli.main import main
from gear_rig_sim.errors import ConfigError
from gear_rig_sim.recording import dataset
from gear_rig_sim.sweeps.lock import LOCK_NAME
from gear_rig_sim.sweeps.runs import DONE, INTERRUPTED
from gear_rig_sim.sweeps.storage import PARTIAL_GLOB, Location, parse_storage_options
from gear_rig_sim.sweeps.sweep import MANIFEST_CSV, MANIFEST_JSON, load_scenario, read_manifest, run_sweep

ROOT = Path(__file__).resolve().parents[1]

TINY = """
    name: tiny
    duration: 0.02
    set: {output.sample_rate: 10000.0}
    runs:
      - {name: a}
      - {name: b, set: {mesh.damping: 0.0}}
      - {name: c, set: {load.drive_torque: 30.0}}
    """


def _write(path: Path, body: str) -> Path:
    path.write_text(textwrap.dedent(body))
    return path


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, list[dict[str, Any]]]:
    """A finished three-run sweep: (scenario, output folder, manifest rows); tests copy the folder."""
    base = tmp_path_factory.mktemp("finished")
    scenario = _write(base / "tiny.yaml", TINY)
    result = run_sweep(scenario, base / "out", workers=1, progress=None)
    assert result.ok
    return scenario, base / "out", read_manifest(base / "out")


def _copy(finished: tuple[Path, Path, list[dict[str, Any]]], tmp_path: Path) -> Path:
    out = tmp_path / "out"
    shutil.copytree(finished[1], out)
    return out


# -- input checked before any run starts ---------------------------------------------------


def _deep_mapping(levels: int) -> str:
    return "".join(f"{'  ' * i}k{i}:\n" for i in range(levels)) + f"{'  ' * levels}x: 1\n"


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (b"pinion:\n  teeth: \xff\xfe\n", "is not UTF-8 text"),
        (b"gear_rig:\n  ros__parameters: null\n", "ros__parameters must be a mapping"),
        (b"ros__parameters: null\n", "ros__parameters must be a mapping"),
        (_deep_mapping(40).encode(), "nested too deeply"),
        (b"a: " + b"[" * 5000 + b"]" * 5000 + b"\n", "nested too deeply"),
        (b"pinion: {teeht: 20}\n", "pinion.teeht"),
        (None, "is a folder"),
    ],
    ids=["not-utf8", "ros-params-null", "top-ros-params-null", "deep-mapping", "deep-flow", "unknown-name", "folder"],
)
@pytest.mark.parametrize("executor", ["local", "dask"])
def test_a_bad_base_file_is_refused_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes | None, problem: str, executor: str
) -> None:
    base = tmp_path / "base.yaml"
    if content is None:
        base.mkdir()
    else:
        base.write_bytes(content)
    scenario = _write(tmp_path / "s.yaml", "name: s\nduration: 0.02\nbase: base.yaml\nruns: [{name: a}]\n")
    out = tmp_path / "out"
    code = main(["sweep", str(scenario), "--out", str(out), "--executor", executor])
    line = _one_error_line(capsys.readouterr().err)
    assert code == 2 and str(base) in line and problem in line, line
    assert not out.exists()  # refused before the output was touched


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (b"name: x\nduration: \xc3\x28\n", "not UTF-8"),
        (b"set: {a: " + b"[" * 5000 + b"]" * 5000 + b"}\n", "nested too deeply"),
        (b"duration: .inf\n", "finite"),
        (b"grid: {" + b", ".join(b"k%d: [%s]" % (i, b", ".join(b"%d" % v for v in range(10))) for i in range(6)) + b"}",
         "1000000 runs"),
        (b"runs: [{name: .hidden}]\n", "letters, digits"),
    ],
    ids=["not-utf8", "deep", "infinite", "too-many-runs", "hidden-name"],
)
def test_a_bad_scenario_file_is_one_config_error(tmp_path: Path, content: bytes, problem: str) -> None:
    path = tmp_path / "s.yaml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=problem):
        load_scenario(path)


def test_a_folder_as_scenario_or_output_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    assert "is a folder" in _one_error_line(capsys.readouterr().err)
    scenario = _write(tmp_path / "s.yaml", "name: s\nduration: 0.02\n")
    (tmp_path / "file").write_text("x")
    assert main(["sweep", str(scenario), "--out", str(tmp_path / "file")]) == 2
    assert "is a file, not a folder" in _one_error_line(capsys.readouterr().err)


# -- run names ------------------------------------------------------------------------------


def test_grid_names_keep_signs_and_stay_file_safe_and_unique(tmp_path: Path) -> None:
    path = _write(
        tmp_path / "s.yaml",
        """
        name: g
        duration: 0.02
        runs: [{name: r}]
        grid:
          load.drive_torque: [-5.0, 5.0, "+5.0"]
          model: ["a b", "a_b", "A_B", new]
        """,
    )
    runs = load_scenario(path).runs
    names = [r.name for r in runs]
    assert len(names) == 12 and len({n.casefold() for n in names}) == 12
    assert all(re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*", n) for n in names)
    torque = {r.overrides["load.drive_torque"]: r.name for r in runs if r.overrides["model"] == "new"}
    assert torque == {-5.0: "r_drive_torque--5.0_model-new", 5.0: "r_drive_torque-5.0_model-new",
                      "+5.0": "r_drive_torque-+5.0_model-new"}
    long_grid = {f"k{i}.{'x' * 30}{i}": [1.5] for i in range(10)}
    long = _write(tmp_path / "long.yaml", json.dumps({"duration": 0.02, "grid": long_grid}))
    (run,) = load_scenario(long).runs
    assert len(run.file) < 255 and run.name.startswith("long_")


# -- one sweep per output --------------------------------------------------------------------

_SWEEP_SCRIPT = textwrap.dedent(
    """
    import sys
    from gear_rig_sim.sweeps.sweep import run_sweep
    try:
        run_sweep(sys.argv[1], sys.argv[2], workers=int(sys.argv[3]), progress=None)
    except KeyboardInterrupt:
        sys.exit(130)
    """
)


def _start_sweep(scenario: Path, out: Path, workers: int) -> subprocess.Popen[bytes]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-c", _SWEEP_SCRIPT, str(scenario), str(out), str(workers)],
        cwd=ROOT, env=env, start_new_session=True, stderr=subprocess.PIPE,
    )


def _wait_for(condition: Any, proc: subprocess.Popen[bytes], what: str, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if proc.poll() is not None or time.monotonic() > end:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            pytest.fail(f"{what}: {proc.stderr.read().decode() if proc.stderr else ''}")
        time.sleep(0.02)


@pytest.mark.integration
def test_a_second_sweep_on_the_same_output_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _write(  # two runs of about a second of computing each
        tmp_path / "slow.yaml",
        "name: slow\nduration: 0.2\nset: {output.sample_rate: 5000.0, integrator.dt: 5.0e-8}\n"
        "runs: [{name: r0}, {name: r1}]\n",
    )
    out = tmp_path / "out"
    first = _start_sweep(scenario, out, workers=1)
    try:
        _wait_for(lambda: any(out.glob(PARTIAL_GLOB)), first, "the first sweep never started a run")
        holder = json.loads((out / LOCK_NAME).read_text())
        assert holder["pid"] == first.pid and holder["host"] == socket.gethostname()
        code = main(["sweep", str(scenario), "--out", str(out)])
        line = _one_error_line(capsys.readouterr().err)
        assert code == 2 and str(out) in line and f"pid {first.pid}" in line, line
        assert first.wait(timeout=120) == 0
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.wait()
    rows = read_manifest(out)
    assert [r["status"] for r in rows] == [DONE, DONE], rows  # the first sweep stayed intact
    assert not (out / LOCK_NAME).exists() and not list(out.glob(PARTIAL_GLOB))


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


@pytest.mark.integration
def test_a_stale_lock_is_taken_over_and_a_foreign_one_refused(
    tmp_path: Path, finished: tuple[Path, Path, list[dict[str, Any]]]
) -> None:
    out = _copy(finished, tmp_path)
    pid = _dead_pid()
    lock = {"pid": pid, "host": socket.gethostname(), "started": "2026-01-01T00:00:00", "token": "x" * 32}
    (out / LOCK_NAME).write_text(json.dumps(lock))
    log = io.StringIO()
    result = run_sweep(finished[0], out, progress=log)
    assert result.ok and result.skipped == 3
    assert any("took over the stale lock" in n and f"pid {pid}" in n for n in result.notes), result.notes
    assert "took over the stale lock" in log.getvalue()
    assert not (out / LOCK_NAME).exists()

    (out / LOCK_NAME).write_text(json.dumps({**lock, "pid": os.getpid(), "host": "elsewhere.example"}))
    with pytest.raises(ConfigError, match=r"host elsewhere\.example.*remove"):
        run_sweep(finished[0], out, progress=None)
    assert (out / LOCK_NAME).exists()  # never taken from another host


# -- per-process URLs ------------------------------------------------------------------------


def test_a_memory_url_is_refused_for_process_executors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import fsspec

    scenario = _write(tmp_path / "s.yaml", TINY)
    url = "memory://gear_rig_sim_faults/runs"
    assert main(["sweep", str(scenario), "--out", url]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert url in line and "local executor" in line and "other processes" in line
    with pytest.raises(ConfigError, match="memory://"):
        run_sweep(scenario, url, executor="dask", progress=None)
    from gear_rig_sim.sweeps.dask_executor import DaskExecutor

    with pytest.raises(ConfigError, match="dask executor"):
        run_sweep(scenario, url, executor=DaskExecutor(workers=1), progress=None)
    assert not fsspec.filesystem("memory").exists("/gear_rig_sim_faults")


def test_storage_options_are_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert parse_storage_options(["endpoint_url=http://127.0.0.1:9", "anon=true", "client_kwargs.region_name=x"]) == {
        "endpoint_url": "http://127.0.0.1:9", "anon": True, "client_kwargs": {"region_name": "x"},
    }
    scenario = _write(tmp_path / "s.yaml", TINY)
    assert main(["sweep", str(scenario), "--out", str(tmp_path / "o"), "--storage-option", "novalue"]) == 2
    assert "KEY=VALUE" in _one_error_line(capsys.readouterr().err)
    assert main(["sweep", str(scenario), "--out", str(tmp_path / "o"), "--storage-option", "anon=true"]) == 2
    assert "needs an fsspec URL" in _one_error_line(capsys.readouterr().err)


# -- resume ----------------------------------------------------------------------------------


@pytest.mark.integration
def test_resume_records_damaged_files_again_and_says_so(
    tmp_path: Path, finished: tuple[Path, Path, list[dict[str, Any]]]
) -> None:
    scenario, _, original = finished
    out = _copy(finished, tmp_path)
    os.truncate(out / "a.mcap", 1000)  # as `truncate -s 1000 a.mcap`
    rows = read_manifest(out)
    rows[1]["samples"] = 199  # the manifest says otherwise than the file
    (out / MANIFEST_JSON).write_text(json.dumps(rows))
    log = io.StringIO()
    result = run_sweep(scenario, out, workers=1, progress=log)
    assert result.ok and result.skipped == 1
    said = log.getvalue()
    assert "a.mcap is damaged (truncated MCAP file" in said
    assert "b.mcap is damaged (it holds 200 samples, not 199)" in said
    by_name = {row["name"]: row for row in read_manifest(out)}
    assert by_name["a"]["message"].startswith("recorded again: the file found on resume was damaged (truncated")
    assert by_name["b"]["message"].startswith("recorded again")
    assert by_name["c"] == original[2]  # sound: skipped, its row as it was
    for name in "abc":
        ds = dataset.load(out / f"{name}.mcap")
        assert ds.complete and len(ds) == by_name[name]["samples"] == 200
    assert not list(out.glob(PARTIAL_GLOB)) and not (out / LOCK_NAME).exists()


@pytest.mark.integration
def test_resumed_rows_keep_their_figures(tmp_path: Path, finished: tuple[Path, Path, list[dict[str, Any]]]) -> None:
    scenario, _, original = finished
    out = _copy(finished, tmp_path)
    rows = read_manifest(out)
    rows[1] = {**rows[1], "status": INTERRUPTED, "message": "sweep interrupted; run it again", "samples": 0,
               "wall_time": 0.0}  # b finished after the sweep last wrote its manifest
    (out / MANIFEST_JSON).write_text(json.dumps(rows[:2]))  # and c's row is lost
    result = run_sweep(scenario, out, progress=None)
    assert result.ok and result.skipped == 3
    by_name = {row["name"]: row for row in result.rows}
    assert by_name["a"] == original[0]  # samples and wall_time kept
    assert all(by_name[n]["samples"] == 200 and by_name[n]["status"] == DONE for n in "bc")
    assert "found on resume" in by_name["c"]["message"]
    again = run_sweep(scenario, out, progress=None)
    assert again.rows == result.rows == read_manifest(out)
    assert (out / MANIFEST_CSV).read_text().count(",200,") == 3


# -- workers die with their sweep --------------------------------------------------------------


def _children(pid: int) -> list[int]:
    """Pool worker processes whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rpartition(")")[2].split()
            command = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == pid and b"spawn_main" in command:
            found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        return (Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split() or ["Z"])[0] != "Z"
    except OSError:
        return False


@pytest.mark.integration
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_workers_die_when_their_sweep_process_is_killed(tmp_path: Path) -> None:
    scenario = _write(  # runs of tens of seconds: a surviving worker would still be running
        tmp_path / "long.yaml",
        "name: long\nduration: 5.0\nset: {output.sample_rate: 5000.0, integrator.dt: 5.0e-8}\n"
        "runs: [{name: r0}, {name: r1}]\n",
    )
    out = tmp_path / "out"
    proc = _start_sweep(scenario, out, workers=2)
    workers: list[int] = []
    try:
        _wait_for(lambda: len(list(out.glob(PARTIAL_GLOB))) == 2, proc, "the workers never started their runs")
        workers = _children(proc.pid)
        assert len(workers) == 2
        os.kill(proc.pid, signal.SIGKILL)  # the sweep process alone, not its process group
        proc.wait(timeout=10)
        end = time.monotonic() + 10.0
        while any(_alive(pid) for pid in workers) and time.monotonic() < end:
            time.sleep(0.05)
        assert not [pid for pid in workers if _alive(pid)], "workers outlived their sweep process"
    finally:
        for pid in [proc.pid, *workers]:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        proc.wait()
    assert not list(out.glob("*.mcap"))  # no run reached its final name


_MIDDLE = textwrap.dedent(
    """
    import os, subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(os.getpid()), sys.argv[2]])
    print(child.pid, flush=True)
    time.sleep(60)
    """
)
_WATCHED = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    sys.platform = "elsewhere"  # no prctl: the watchdog thread alone
    from gear_rig_sim.sweeps.executors import die_with_parent
    die_with_parent(int(sys.argv[1]), period=0.05)
    Path(sys.argv[2]).touch()
    time.sleep(60)
    """
)


@pytest.mark.integration
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_the_watchdog_alone_ends_a_worker_whose_parent_died(tmp_path: Path) -> None:
    armed = tmp_path / "armed"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    middle = subprocess.Popen(
        [sys.executable, "-c", _MIDDLE, _WATCHED, str(armed)], env=env, stdout=subprocess.PIPE, start_new_session=True
    )
    assert middle.stdout is not None
    child = int(middle.stdout.readline())
    try:
        _wait_for(armed.exists, middle, "the watched process never armed its watchdog", timeout=30)
        os.kill(middle.pid, signal.SIGKILL)
        middle.wait(timeout=10)
        end = time.monotonic() + 5.0
        while _alive(child) and time.monotonic() < end:
            time.sleep(0.02)
        assert not _alive(child)
    finally:
        with contextlib.suppress(OSError):
            os.killpg(middle.pid, signal.SIGKILL)
        middle.wait()


# -- an S3-compatible object store on 127.0.0.1 --------------------------------------------------


@pytest.fixture
def moto(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Iterator[Any]:
    """A moto S3 server on 127.0.0.1 with dummy credentials (a ThreadedMotoServer, started)."""
    import moto.server as server_module

    for name in list(os.environ):
        if name.startswith("AWS_") or name.lower() in ("http_proxy", "https_proxy", "all_proxy"):
            monkeypatch.delenv(name)
    monkeypatch.setenv("AWS_ACCESS_KEY_ID", "testing")
    monkeypatch.setenv("AWS_SECRET_ACCESS_KEY", "testing")
    monkeypatch.setenv("AWS_DEFAULT_REGION", "us-east-1")
    monkeypatch.setenv("AWS_EC2_METADATA_DISABLED", "true")
    monkeypatch.setenv("AWS_CONFIG_FILE", str(tmp_path / "no-aws-config"))
    monkeypatch.setenv("AWS_SHARED_CREDENTIALS_FILE", str(tmp_path / "no-aws-credentials"))
    monkeypatch.setenv("NO_PROXY", "127.0.0.1")
    logging.getLogger("werkzeug").setLevel(logging.ERROR)
    server = server_module.ThreadedMotoServer(ip_address="127.0.0.1", port=0, verbose=False)
    server.start()
    try:
        yield server
    finally:
        with contextlib.suppress(Exception):  # a test may have stopped it
            server.stop()


@pytest.fixture
def s3(moto: Any) -> dict[str, str]:
    """The storage options of the :func:`moto` server."""
    host, port = moto.get_host_and_port()
    assert host == "127.0.0.1"
    return {"endpoint_url": f"http://127.0.0.1:{port}"}


@pytest.mark.integration
def test_a_sweep_to_s3_equals_the_same_sweep_to_a_folder(
    tmp_path: Path, s3: dict[str, str], finished: tuple[Path, Path, list[dict[str, Any]]]
) -> None:
    import s3fs

    scenario, local, expected = finished
    url = "s3://gear-rig-sim-test/runs"
    fs = s3fs.S3FileSystem(**s3)
    fs.mkdir("gear-rig-sim-test")  # a sweep never creates buckets
    result = run_sweep(scenario, url, workers=1, storage_options=s3, progress=None)
    assert result.ok and result.out_dir == url

    def timeless(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [{k: v for k, v in row.items() if k != "wall_time"} for row in rows]

    assert timeless(read_manifest(Location.of(url, s3))) == timeless(expected)
    names = sorted(p.rsplit("/", 1)[-1] for p in fs.ls("gear-rig-sim-test/runs", refresh=True))
    assert names == ["a.mcap", "b.mcap", "c.mcap", "manifest.csv", "manifest.json"]  # no partials, no lock
    for name in ("a.mcap", "b.mcap", "c.mcap"):
        copy = tmp_path / name
        fs.get_file(f"gear-rig-sim-test/runs/{name}", str(copy))
        remote, here = dataset.load(copy).samples, dataset.load(local / name).samples
        assert remote.keys() == here.keys()
        for channel in here:
            np.testing.assert_array_equal(remote[channel], here[channel])
    again = run_sweep(scenario, url, storage_options=s3, progress=None)
    assert again.ok and again.skipped == 3  # every file verified by reading it back

