"""``gear-rig-sim sweep`` against hostile input and faults, round two: another run's file on resume
(a folder and S3), schedulers that are malformed, closed or silent, another scenario in the same
output, scenario values out of bounds, a missing bucket, an object store gone mid-sweep, an
unreadable lock, a folder or FIFO where a run's file should be, a corrupt manifest, and a file
whose data end record is damaged. Every refusal is one line and exit status 2, before anything
is written; S3 is moto's server on 127.0.0.1 (the fixtures of test_sweep_faults.py)."""

from __future__ import annotations

import os
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import test_sweep_faults
from cli_helpers import Done, refused
from test_sweep_faults import _write

from gear_rig_sim.cli.main import main
from gear_rig_sim.errors import DatasetError
from gear_rig_sim.recording import dataset
from gear_rig_sim.sweeps.lock import LOCK_NAME
from gear_rig_sim.sweeps.storage import PARTIAL_GLOB
from gear_rig_sim.sweeps.sweep import MANIFEST_CSV, MANIFEST_JSON, read_manifest

ROOT = Path(__file__).resolve().parents[1]

moto, s3 = test_sweep_faults.moto, test_sweep_faults.s3  # the S3 fixtures (moto's server on 127.0.0.1), reused

#: Three runs: b differs from a by its labels alone, c by its parameters.
HOSTILE = """
    name: hostile
    duration: 0.02
    set: {output.sample_rate: 10000.0}
    runs:
      - {name: a, labels: {case: x}}
      - {name: b, labels: {case: y}}
      - {name: c, set: {load.drive_torque: 30.0}}
    """
RUN_FILES = ("a.mcap", "b.mcap", "c.mcap")


def _process(*args: str, env: dict[str, str] | None = None, timeout: float = 60.0) -> Done:
    """``python -m gear_rig_sim.cli ARGS`` as a real process; a hang fails the test at ``timeout`` s."""
    done = subprocess.run(
        [sys.executable, "-m", "gear_rig_sim.cli", *args], capture_output=True, text=True, timeout=timeout,
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
    )
    return Done(done.returncode, done.stdout, done.stderr)


def _s3_args(options: dict[str, str]) -> list[str]:
    return ["--storage-option", f"endpoint_url={options['endpoint_url']}"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A finished sweep of :data:`HOSTILE`: (scenario, output folder); tests copy the folder."""
    base = tmp_path_factory.mktemp("hostile")
    scenario = _write(base / "hostile.yaml", HOSTILE)
    assert main(["sweep", str(scenario), "--out", str(base / "out"), "--workers", "1"]) == 0
    return scenario, base / "out"


def _copy(recorded: tuple[Path, Path], tmp_path: Path) -> Path:
    out = tmp_path / "out"
    shutil.copytree(recorded[1], out)
    return out


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


# -- resume: a file is never trusted because of its name --------------------------------------


@pytest.mark.integration
@pytest.mark.parametrize("where", ["folder", "s3"])
def test_resume_records_another_runs_file_again_and_says_so(
    tmp_path: Path, recorded: tuple[Path, Path], cli: Callable[..., Done], request: pytest.FixtureRequest,
    where: str,
) -> None:
    scenario, finished = recorded
    local = _copy(recorded, tmp_path)
    for name in ("b.mcap", "c.mcap"):
        shutil.copyfile(local / "a.mcap", local / name)  # a's file under b's and c's names
    target, extra, fs = str(local), [], None
    if where == "s3":
        import s3fs

        options = request.getfixturevalue("s3")
        fs = s3fs.S3FileSystem(**options)
        fs.mkdir("resume")
        for name in (MANIFEST_JSON, MANIFEST_CSV, *RUN_FILES):
            fs.put_file(str(local / name), f"resume/runs/{name}")
        target, extra = "s3://resume/runs", _s3_args(options)
    done = cli("sweep", str(scenario), "--out", target, "--workers", "1", *extra)
    assert done.returncode == 0, done.stderr
    assert f"{target}/b.mcap is another run's recording (label 'case' is 'x' in it, 'y' for this run); " \
        "the run is recorded again" in done.stderr
    assert f"{target}/c.mcap is another run's recording (load.drive_torque is 45.0 in it, 30.0 for this run)" \
        in done.stderr
    assert f"{target}/a.mcap" not in done.stderr  # its own file: kept
    if fs is not None:
        for name in (MANIFEST_JSON, *RUN_FILES):
            fs.get_file(f"resume/runs/{name}", str(local / name))
    rows = {row["name"]: row for row in read_manifest(local)}
    assert rows["b"]["message"].startswith("recorded again: the file found on resume was another run's recording")
    assert rows["a"]["message"] == "" and all(row["status"] == "done" for row in rows.values())
    b, c = dataset.load(local / "b.mcap"), dataset.load(local / "c.mcap")
    assert b.labels == {"case": "y"} and c.parameters["load.drive_torque"] == 30.0
    assert c.parameters == dataset.load(finished / "c.mcap").parameters


# -- the scheduler: checked before anything is written -------------------------------------------


@pytest.fixture
def silent_scheduler() -> Iterator[str]:
    """A TCP server on 127.0.0.1 that accepts connections and never answers; yields its address."""
    listener = socket.create_server(("127.0.0.1", 0))
    accepted: list[socket.socket] = []

    def serve() -> None:
        while True:
            try:
                accepted.append(listener.accept()[0])
            except OSError:
                return  # closed

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    finally:
        listener.close()
        for peer in accepted:
            peer.close()


@pytest.mark.integration
def test_a_scheduler_that_never_answers_is_refused_within_its_timeout(tmp_path: Path, silent_scheduler: str) -> None:
    scenario = _write(tmp_path / "s.yaml", HOSTILE)
    out = tmp_path / "out"
    started = time.monotonic()
    done = _process("sweep", str(scenario), "--out", str(out), "--executor", "dask", "--scheduler", silent_scheduler,
                    env={"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"})
    refused(done, 2, silent_scheduler, "did not answer as a Dask scheduler within 2 s")
    assert time.monotonic() - started < 30.0
    assert not out.exists()  # nothing written


def _closed_port() -> int:
    with socket.create_server(("127.0.0.1", 0)) as probe:
        return int(probe.getsockname()[1])


@pytest.mark.integration
@pytest.mark.parametrize(
    ("address", "problem"),
    [
        ("bogus", "'bogus' is not a scheduler address (missing port number"),
        ("tcp://127.0.0.1:99999", "port 99999 is not between 1 and 65535"),
        ("nope://127.0.0.1:8786", "unknown address scheme 'nope'"),
        (None, "cannot connect to tcp://127.0.0.1:"),
    ],
    ids=["no-port", "port-out-of-range", "unknown-scheme", "closed-port"],
)
def test_a_bad_scheduler_is_refused_before_anything_is_written(
    tmp_path: Path, cli: Callable[..., Done], address: str | None, problem: str
) -> None:
    import dask

    scenario = _write(tmp_path / "s.yaml", HOSTILE)
    out = tmp_path / "out"
    address = address or f"tcp://127.0.0.1:{_closed_port()}"
    started = time.monotonic()
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        done = cli("sweep", str(scenario), "--out", str(out), "--executor", "dask", "--scheduler", address)
    refused(done, 2, "--scheduler", problem)
    assert time.monotonic() - started < 15.0
    assert not out.exists()  # no manifest, no lock, no folder


# -- one output, one scenario ------------------------------------------------------------------


@pytest.mark.integration
def test_another_scenario_into_the_same_output_is_refused(
    tmp_path: Path, recorded: tuple[Path, Path], cli: Callable[..., Done]
) -> None:
    out = _copy(recorded, tmp_path)
    before = _snapshot(out)
    other = _write(tmp_path / "other.yaml", "name: other\nduration: 0.02\nruns: [{name: a}, {name: x}]\n")
    refused(cli("sweep", str(other), "--out", str(out)), 2, str(out), "another scenario ('hostile'", "own --out")
    assert _snapshot(out) == before  # the first scenario's rows and files as they were


# -- the scenario's values ------------------------------------------------------------------------


@pytest.mark.integration
@pytest.mark.parametrize(
    ("body", "problem"),
    [
        ('duration: "0.1"\n', "duration: must be a number of seconds (got '0.1') (write it without quotes)"),
        ("duration: 1e300\n", "duration: 1e+300 s is more than 1e+07 s (115 days) of simulated time"),
        ("runs: []\n", "runs: is empty"),
    ],
    ids=["string", "too-long", "no-runs"],
)
def test_scenario_values_are_refused_before_any_work(tmp_path: Path, body: str, problem: str) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: s\nset: {output.sample_rate: 10000.0}\n" + body)
    out = tmp_path / "out"
    refused(_process("sweep", str(scenario), "--out", str(out), timeout=30.0), 2, str(scenario), problem)
    assert not out.exists()


# -- object stores ---------------------------------------------------------------------------------


@pytest.mark.integration
def test_a_missing_bucket_is_refused_not_created(tmp_path: Path, s3: dict[str, str], cli: Callable[..., Done]) -> None:
    import s3fs

    scenario = _write(tmp_path / "s.yaml", HOSTILE)
    done = cli("sweep", str(scenario), "--out", "s3://nobucket/runs", *_s3_args(s3))
    refused(done, 2, "s3://nobucket/runs", "the bucket 'nobucket' does not exist")
    assert not s3fs.S3FileSystem(**s3).exists("nobucket")


@pytest.mark.integration
def test_an_unreadable_lock_on_s3_is_refused_with_the_way_out(
    tmp_path: Path, s3: dict[str, str], cli: Callable[..., Done]
) -> None:
    import s3fs

    fs = s3fs.S3FileSystem(**s3)
    fs.mkdir("locked")
    fs.pipe_file(f"locked/runs/{LOCK_NAME}", b"\xff\xfe not a lock")
    scenario = _write(tmp_path / "s.yaml", HOSTILE)
    done = cli("sweep", str(scenario), "--out", "s3://locked/runs", *_s3_args(s3))
    refused(done, 2, "its lock file is unreadable", f"if no sweep runs there any more, remove s3://locked/runs/{LOCK_NAME}")
    assert fs.cat_file(f"locked/runs/{LOCK_NAME}") == b"\xff\xfe not a lock"  # never taken over


#: a quick, b about a second of computing (the store goes while it runs), c quick.
SLOW = """
    name: slow
    duration: 0.2
    set: {output.sample_rate: 5000.0}
    runs:
      - {name: a}
      - {name: b, set: {integrator.dt: 5.0e-8}}
      - {name: c}
    """


@pytest.mark.integration
def test_an_object_store_gone_mid_sweep_stops_it_in_one_line_and_keeps_what_was_written(
    tmp_path: Path, moto: Any, s3: dict[str, str], cli: Callable[..., Done]
) -> None:
    import s3fs
    from moto.server import ThreadedMotoServer

    fs = s3fs.S3FileSystem(**s3)
    fs.mkdir("gone")
    scenario = _write(tmp_path / "slow.yaml", SLOW)

    def stop_after_the_first_file() -> None:
        end = time.monotonic() + 120.0
        while not fs.exists("gone/runs/a.mcap") and time.monotonic() < end:
            fs.invalidate_cache()
            time.sleep(0.02)
        moto.stop()

    watcher = threading.Thread(target=stop_after_the_first_file, daemon=True)
    watcher.start()
    done = cli("sweep", str(scenario), "--out", "s3://gone/runs", "--workers", "1", *_s3_args(s3),
               "--storage-option", "config_kwargs.retries.max_attempts=1")  # botocore: no backoff, seconds
    watcher.join(timeout=10)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("gear-rig-sim: sweep stopped: cannot write manifest.json in s3://gone/runs "
                           "(EndpointConnectionError: "), last
    assert last.endswith("what it holds is kept: run the same command again to resume"), last
    again = ThreadedMotoServer(ip_address="127.0.0.1", port=0, verbose=False)  # the same store, served again
    again.start()
    try:
        fs = s3fs.S3FileSystem(endpoint_url=f"http://127.0.0.1:{again.get_host_and_port()[1]}")
        fs.get_file("gone/runs/a.mcap", str(tmp_path / "a.mcap"))
        assert dataset.load(tmp_path / "a.mcap").complete  # recorded before the store went: kept
        assert not fs.exists("gone/runs/b.mcap")
    finally:
        again.stop()


# -- what is found where a run's file or the manifest should be -------------------------------------


@pytest.mark.integration
def test_a_folder_where_a_run_file_should_be_is_one_refusal_and_nothing_changes(
    tmp_path: Path, recorded: tuple[Path, Path], cli: Callable[..., Done]
) -> None:
    out = _copy(recorded, tmp_path)
    os.truncate(out / "a.mcap", 1000)  # damaged: would be recorded again, were the sweep to go on
    (out / "b.mcap").unlink()
    (out / "b.mcap").mkdir()
    (out / "b.mcap" / "notes.txt").write_text("mine")
    before = _snapshot(out)
    done = cli("sweep", str(recorded[0]), "--out", str(out))
    refused(done, 2, f"{out / 'b.mcap'}: is a folder where run b's", "move it away")
    assert _snapshot(out) == before and (out / "b.mcap" / "notes.txt").read_text() == "mine"
    assert not (out / LOCK_NAME).exists()


@pytest.mark.integration
def test_a_fifo_where_a_run_file_should_be_is_refused_without_blocking(
    tmp_path: Path, recorded: tuple[Path, Path]
) -> None:
    out = _copy(recorded, tmp_path)
    (out / "c.mcap").unlink()
    os.mkfifo(out / "c.mcap")
    refused(_process("sweep", str(recorded[0]), "--out", str(out), timeout=60.0), 2, "c.mcap: is a FIFO")
    with pytest.raises(DatasetError, match=r"c\.mcap: not a regular file \(a FIFO\)"):
        dataset.load(out / "c.mcap")  # the reader, too, says so instead of waiting for a writer


@pytest.mark.integration
@pytest.mark.parametrize(
    ("content", "problem"),
    [(b'[{"name": "a", "status": "do', "is not JSON (Unterminated string"),
     (b"\xff\xfe", "cannot be read as UTF-8 text"),
     (b'{"name": "a"}', "is not a sweep manifest")],
    ids=["cut-short", "not-utf8", "not-a-list"],
)
def test_a_corrupt_manifest_is_refused_not_replaced(
    tmp_path: Path, recorded: tuple[Path, Path], cli: Callable[..., Done], content: bytes, problem: str
) -> None:
    out = _copy(recorded, tmp_path)
    (out / MANIFEST_JSON).write_bytes(content)
    before = _snapshot(out)
    refused(cli("sweep", str(recorded[0]), "--out", str(out)), 2, f"{out / MANIFEST_JSON}: {problem}", "move it away")
    assert _snapshot(out) == before
    assert not list(out.glob(PARTIAL_GLOB))


# -- the checked reader: a damaged data end record loses no samples -------------------------------


def test_a_damaged_data_end_record_is_a_problem_not_missing_samples(
    tmp_path: Path, recorded: tuple[Path, Path]
) -> None:
    data = bytearray((recorded[1] / "a.mcap").read_bytes())
    footer = struct.unpack_from("<BQQQI", data, len(data) - 8 - struct.calcsize("<BQQQI"))
    data_end = footer[2] - struct.calcsize("<BQI")  # the record just before the summary
    data[data_end] ^= 0xFF  # its opcode
    damaged = tmp_path / "a.mcap"
    damaged.write_bytes(bytes(data))
    ds = dataset.load(damaged, allow_truncated=True)
    assert len(ds) == 200 and ds.missing == []  # every sample is there
    assert not ds.complete and ds.problems == [f"byte {data_end}: damaged data end record (the data section's CRC "
                                               "cannot be checked)"]
    with pytest.raises(DatasetError, match="damaged data end record"):
        dataset.load(damaged)
