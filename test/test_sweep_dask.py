"""Sweeps on dask.distributed: same manifest and samples as ``local``, worker deaths, resume,
fsspec outputs, executor selection. Every cluster is on 127.0.0.1 with two one-thread workers
(or in-process), and is shut down by the test that started it."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")
fsspec = pytest.importorskip("fsspec")

import dask

from gear_rig_sim.cli.main import main
from gear_rig_sim.errors import ConfigError
from gear_rig_sim.recording import dataset
from gear_rig_sim.recording.batch import record_simulation
from gear_rig_sim.ros.params_file import load_params
from gear_rig_sim.sweeps.dask_executor import LOOPBACK, WARM_UP_PLUGIN, DaskExecutor
from gear_rig_sim.sweeps.runs import DONE, FAILED, groups_of
from gear_rig_sim.sweeps.storage import PARTIAL_GLOB
from gear_rig_sim.sweeps.sweep import MANIFEST_JSON, load_scenario, read_manifest, run_sweep

TIMING = {"wall_time"}


def _scenario(tmp_path: Path, body: str, name: str = "scenario.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


SMALL = """
    name: small
    duration: 0.03
    set: {output.sample_rate: 10000.0}
    labels: {study: dask}
    runs:
      - {name: soft, set: {pinion.bearing_stiffness: 1.0e+6}}
      - {name: typo, set: {pinion.bearing_stifness: 5.0e+6}}
      - {name: stiff, labels: {case: b}, set: {pinion.bearing_stiffness: 1.0e+7}}
    grid: {load.drive_torque: [20.0, 45.0]}
    """


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """An existing cluster (as a user would have one): two one-thread worker processes."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, silence_logs=logging.ERROR, **LOOPBACK) as local:
        yield local


def _without_timing(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in row.items() if k not in TIMING} for row in rows]


def _signals(path: Path) -> dict[str, bytes]:
    ds = dataset.load(path)
    assert ds.complete
    return {name: np.ascontiguousarray(values).tobytes() for name, values in ds.samples.items()}


@pytest.mark.integration
def test_dask_sweep_equals_local_and_resumes(tmp_path: Path, cluster: Any) -> None:
    scenario = _scenario(tmp_path, SMALL)
    local, remote = tmp_path / "local", tmp_path / "dask"
    expected = run_sweep(scenario, local, workers=2, progress=None)
    result = run_sweep(scenario, remote, executor="dask", scheduler=cluster.scheduler_address, progress=None)
    assert _without_timing(result.rows) == _without_timing(expected.rows)
    assert _without_timing(read_manifest(remote)) == _without_timing(read_manifest(local))
    assert (remote / "manifest.csv").read_text().count("\n") == 7  # header + six runs
    assert result.count(DONE) == 4 and result.count(FAILED) == 2
    assert "did you mean pinion.bearing_stiffness" in result.rows[2]["message"]
    files = sorted(p.name for p in local.glob("*.mcap"))
    assert files == sorted(p.name for p in remote.glob("*.mcap")) and len(files) == 4
    for name in files:  # same parameters → same samples, bit for bit
        assert _signals(remote / name) == _signals(local / name)
        assert dataset.load(remote / name, lazy=True).labels == dataset.load(local / name, lazy=True).labels
    assert not list(remote.glob(PARTIAL_GLOB))

    with distributed.Client(cluster) as client:  # each worker warmed up once, not per run
        warmed = client.run(lambda dask_worker: dask_worker.plugins[WARM_UP_PLUGIN].seconds)
    assert len(warmed) == 2 and all(s is not None and s > 0 for s in warmed.values())

    stamps = {p.name: p.stat().st_mtime_ns for p in remote.glob("*.mcap")}
    again = run_sweep(scenario, remote, executor="dask", scheduler=cluster.scheduler_address, progress=None)
    assert again.skipped == 4 and again.count(DONE) == 4 and again.count(FAILED) == 2
    assert {p.name: p.stat().st_mtime_ns for p in remote.glob("*.mcap")} == stamps  # not redone


def _kill_when_writing(out: Path, run: str, killed: list[int], stop: threading.Event) -> None:
    """Kill the worker process whose recorder is writing ``run`` (its pid is in the file name)."""
    while not stop.is_set():
        for part in out.glob(f".{run}.mcap.*.part"):
            pid = int(part.name.rsplit(".", 2)[-2])
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
            return
        time.sleep(0.01)


@pytest.mark.integration
def test_a_worker_killed_mid_run_is_retried_without_partial_files(tmp_path: Path) -> None:
    scenario = _scenario(  # the long run: 4e6 steps of 0.05 µs, about a second of computing
        tmp_path,
        """
        name: kill
        duration: 0.2
        set: {output.sample_rate: 5000.0}
        runs:
          - {name: long, set: {integrator.dt: 5.0e-8}}
          - {name: short1}
          - {name: short2, set: {mesh.damping: 0.0}}
        """,
    )
    out = tmp_path / "out"
    killed: list[int] = []
    stop = threading.Event()
    killer = threading.Thread(target=_kill_when_writing, args=(out, "long", killed, stop), daemon=True)
    killer.start()
    try:
        result = run_sweep(scenario, out, workers=2, executor="dask", retries=2, progress=None)
    finally:
        stop.set()
        killer.join(timeout=5)
    assert killed, "the long run finished before its worker could be killed"
    assert result.ok, result.rows
    rows = {row["name"]: row for row in read_manifest(out)}
    assert set(rows) == {"long", "short1", "short2"} and all(r["status"] == DONE for r in rows.values())
    assert "attempt 2" in rows["long"]["message"] and rows["short1"]["message"] == ""
    assert not list(out.glob(PARTIAL_GLOB))
    ds = dataset.load(out / "long.mcap")
    assert ds.complete and len(ds) == rows["long"]["samples"] == 1000
    assert ds.parameters["integrator.dt"] == 5.0e-8


_CLIENT_SCRIPT = textwrap.dedent(
    """
    import sys
    from gear_rig_sim.sweeps.sweep import run_sweep
    if __name__ == "__main__":
        run_sweep(sys.argv[1], sys.argv[2], workers=2, executor="dask", progress=None)
    """
)


@pytest.mark.integration
def test_a_second_client_resumes_after_the_first_died(tmp_path: Path, cluster: Any) -> None:
    # about 0.8 s of compute a run (a 0.2 µs step), so the rest are still going when the first is done
    body = "name: resume\nduration: 1.0\nset: {output.sample_rate: 5000.0, integrator.dt: 2.0e-7}\nruns:\n"
    body += "".join(f"  - {{name: r{i}, set: {{load.drive_torque: {20 + i}.0}}}}\n" for i in range(6))
    scenario = _scenario(tmp_path, body)
    script = tmp_path / "client.py"
    script.write_text(_CLIENT_SCRIPT)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen([sys.executable, str(script), str(scenario), str(out)], env=env, start_new_session=True)
    try:
        end = time.monotonic() + 90.0
        while not any(row["status"] == DONE for row in read_manifest(out)):
            assert proc.poll() is None and time.monotonic() < end, "the first client made no progress"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the client, its LocalCluster and its workers
        proc.wait(timeout=10)
    first = {row["name"]: row["status"] for row in read_manifest(out)}
    assert DONE in first.values() and set(first.values()) != {DONE}
    finished = {p.name: p.stat().st_mtime_ns for p in out.glob("*.mcap")}
    result = run_sweep(scenario, out, executor="dask", scheduler=cluster.scheduler_address, progress=None)
    assert result.ok and result.skipped >= len(finished) >= 1
    assert all((out / name).stat().st_mtime_ns == stamp for name, stamp in finished.items())  # not redone
    assert sorted(p.name for p in out.glob("*.mcap")) == [f"r{i}.mcap" for i in range(6)]
    assert not list(out.glob(PARTIAL_GLOB))
    assert [dataset.load(out / f"r{i}.mcap", lazy=True).parameters["load.drive_torque"] for i in range(6)] == [
        20.0 + i for i in range(6)
    ]


@pytest.mark.integration
def test_retries_are_bounded(tmp_path: Path) -> None:
    """A run whose worker dies every time ends ``failed`` after ``retries`` more attempts."""
    scenario = _scenario(tmp_path, "name: doomed\nduration: 0.01\nruns: [{name: doomed}]\n")
    executor = _DyingExecutor(workers=1, retries=1, processes=False)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        result = run_sweep(scenario, tmp_path / "out", executor=executor, progress=None)
    (row,) = result.rows
    assert row["status"] == FAILED and "worker died 2 times" in row["message"]
    assert executor.attempts == 2


class _DyingExecutor(DaskExecutor):
    """Reports every attempt as lost with its worker (as the scheduler does for a dead one)."""

    attempts = 0

    def _submit(self, group: Any, location: Any, attempt: int, lost: str = "") -> Any:
        type(self).attempts = attempt + 1
        assert self.client is not None
        key = f"doomed-{attempt}"
        future = self.client.submit(_raise_killed, key=key, pure=False)
        self._running[key] = (future, group, attempt, lost)
        return future


def _raise_killed() -> None:
    from distributed.scheduler import KilledWorker

    raise KilledWorker("doomed", SimpleNamespace(address="tcp://127.0.0.1:1"), 0)


@pytest.mark.integration
def test_fsspec_outputs_memory_and_file_urls(tmp_path: Path) -> None:
    scenario = _scenario(
        tmp_path,
        "name: url\nduration: 0.02\nset: {output.sample_rate: 10000.0}\n"
        "runs: [{name: a}, {name: b, set: {mesh.damping: 0.0}}]\n",
    )
    url = "memory://gear_rig_sim_test/sweep"
    in_process = DaskExecutor(workers=1, processes=False)  # memory:// is per process
    result = run_sweep(scenario, url, executor=in_process, progress=None)
    assert result.ok and result.out_dir == url
    fs = fsspec.filesystem("memory")
    names = sorted(p.rsplit("/", 1)[-1] for p in fs.ls("/gear_rig_sim_test/sweep", detail=False))
    assert names == ["a.mcap", "b.mcap", "manifest.csv", "manifest.json"]  # no partials
    assert [r["name"] for r in read_manifest(url)] == ["a", "b"]
    copy = tmp_path / "a.mcap"
    copy.write_bytes(fs.cat_file("/gear_rig_sim_test/sweep/a.mcap"))

    folder = tmp_path / "file-url"
    local = run_sweep(scenario, f"file://{folder}", workers=1, progress=None)
    assert local.ok and (folder / MANIFEST_JSON).exists()
    assert _signals(folder / "a.mcap") == _signals(copy)
    assert not list(folder.glob(PARTIAL_GLOB))
    again = run_sweep(scenario, url, executor=DaskExecutor(workers=1, processes=False), progress=None)
    assert again.skipped == 2
    fs.rm("/gear_rig_sim_test", recursive=True)


def test_executor_choice_is_checked(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path, "name: x\nduration: 0.01\n")
    with pytest.raises(ConfigError, match="valid: local, dask"):
        run_sweep(scenario, tmp_path / "a", executor="slurm", progress=None)
    with pytest.raises(ConfigError, match="needs --executor dask"):
        run_sweep(scenario, tmp_path / "b", scheduler="tcp://127.0.0.1:8786", progress=None)


@pytest.mark.integration
def test_cli_sweep_on_an_existing_scheduler(tmp_path: Path, cluster: Any, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _scenario(tmp_path, "name: cli\nduration: 0.01\nset: {output.sample_rate: 10000.0}\nruns: [{name: a}]\n")
    out = tmp_path / "out"
    code = main(
        ["sweep", str(scenario), "--out", str(out), "--executor", "dask", "--scheduler", cluster.scheduler_address]
    )
    assert code == 0 and (out / "a.mcap").exists()
    with pytest.raises(SystemExit) as exit_info:
        main(["sweep", str(scenario), "--out", str(out), "--executor", "nope"])
    assert exit_info.value.code == 2 and "--executor" in capsys.readouterr().err


@pytest.mark.slow  # the lane kernels' first compilation takes about 40 s
@pytest.mark.integration
def test_a_dask_sweep_of_many_runs_uploads_its_groups_as_alone(tmp_path: Path) -> None:
    """16 runs on one Dask worker (threads of this process): 4 tasks of 4 runs in lock step,
    uploaded to an fsspec URL; every file holds the samples of its run recorded on its own."""
    sizes: list[int] = []

    class Counting(DaskExecutor):
        def _submit(self, group: list[Any], location: Any, attempt: int, lost: str = "") -> Any:
            sizes.append(len(group))
            return super()._submit(group, location, attempt, lost)

    scenario = _scenario(
        tmp_path,
        "name: groups\nduration: 0.01\nset: {output.sample_rate: 10000.0}\n"
        "grid: {load.drive_torque: [20.0, 30.0, 40.0, 50.0], sensor.seed: [1, 2, 3, 4]}\n",
    )
    runs = load_scenario(scenario).runs
    assert [len(group) for group in groups_of(runs, 1)] == [4] * 4
    url = "memory://gear_rig_sim_test/groups"
    result = run_sweep(scenario, url, executor=Counting(workers=1, processes=False), progress=None)
    assert result.ok and len(result.rows) == 16
    assert sizes == [4] * 4
    fs = fsspec.filesystem("memory")
    for run in (runs[0], runs[5], runs[15]):
        copy, alone = tmp_path / f"copy-{run.file}", tmp_path / f"alone-{run.file}"
        copy.write_bytes(fs.cat_file(f"/gear_rig_sim_test/groups/{run.file}"))
        record_simulation(load_params(None, run.overrides), alone, run.duration, catch_signals=False)
        assert _signals(copy) == _signals(alone), run.name
    fs.rm("/gear_rig_sim_test", recursive=True)
