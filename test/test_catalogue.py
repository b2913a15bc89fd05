"""A sweep as ML users load it: the catalogue, labelled windows, a split by run, and the Parquet
and HDF5 exports (``gear-rig-sim export``), read back by pyarrow, pandas, DuckDB and h5py."""

from __future__ import annotations

import json
import os
import shutil
import signal
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_helpers import Done, refused
from test_sweep_faults import moto, s3  # noqa: F401 - the S3 stand-in's fixtures

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.recording import catalogue, dataset
from gear_rig_sim.recording.catalogue import open_sweep
from gear_rig_sim.sweeps.sweep import run_sweep

SCENARIO = """
    name: catalogue
    duration: 0.03
    set: {output.sample_rate: 5000.0}
    labels: {study: catalogue}
    runs:
      - {name: healthy, labels: {fault: none}}
      - {name: cracked, labels: {fault: crack}, set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.5}}
    grid: {load.brake_torque: [5.0, 10.0]}
    """
RUNS = [f"{fault}_brake_torque-{load}" for fault in ("healthy", "cracked") for load in ("5.0", "10.0")]
CHANNELS = ["t", "accel_x", "mesh_force"]


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished sweep of four runs (healthy and cracked at two loads), 150 samples each."""
    base = tmp_path_factory.mktemp("catalogue")
    scenario = base / "scenario.yaml"
    scenario.write_text(textwrap.dedent(SCENARIO))
    result = run_sweep(scenario, base / "out", workers=1, progress=None)
    assert result.ok
    return base / "out"


@pytest.fixture(scope="module")
def recordings(sweep_dir: Path) -> dict[str, dataset.Dataset]:
    return {name: dataset.load(sweep_dir / f"{name}.mcap") for name in RUNS}


def _copy(sweep_dir: Path, tmp_path: Path) -> Path:
    out = tmp_path / "out"
    shutil.copytree(sweep_dir, out)
    return out


def test_the_catalogue_has_one_row_per_run_with_every_label(
    sweep_dir: Path, recordings: dict[str, dataset.Dataset]
) -> None:
    with open_sweep(sweep_dir) as sweep:
        table = sweep.table
    assert list(table["name"]) == RUNS and list(table["status"]) == ["ok"] * 4 and sweep.problems == {}
    for column in ("fault", "study", "load.brake_torque"):  # every label its own column
        assert list(table[column]) == [recordings[n].labels[column] for n in RUNS]
    assert list(table["fault"]) == ["none", "none", "crack", "crack"]
    # the parameters that vary, and only those
    varying = sorted(c for c in table.columns if c.startswith(catalogue.PARAMETER_PREFIX))
    assert varying == ["param.fault.severity", "param.fault.tooth", "param.fault.type", "param.load.brake_torque"]
    assert list(table["param.load.brake_torque"]) == [5.0, 10.0, 5.0, 10.0]
    assert list(table["sample_rate"]) == [5000.0] * 4 and list(table["duration"]) == [0.03] * 4
    assert list(table["samples"]) == [len(recordings[n]) for n in RUNS] == [150] * 4
    assert all(events == recordings[n].events for n, events in zip(RUNS, table["events"], strict=True))
    with open_sweep(f"file://{sweep_dir}") as url:  # read in place, as the folder
        assert url.table.drop(columns="events").equals(table.drop(columns="events"))


@pytest.mark.parametrize("block", [7, 65536])  # windows across the file's blocks, and within one
@pytest.mark.parametrize(("length", "hop", "skip"), [(32, 16, 0), (50, 7, 13), (150, 1, 0), (151, 1, 0)])
def test_windows_count_and_equal_the_recordings_samples(
    sweep_dir: Path, recordings: dict[str, dataset.Dataset], monkeypatch: pytest.MonkeyPatch,
    block: int, length: int, hop: int, skip: int,
) -> None:
    monkeypatch.setattr(catalogue, "BLOCK_SAMPLES", block)
    with open_sweep(sweep_dir) as sweep:
        windows = list(sweep.windows(["accel_x", "t"], length, hop, skip=skip))
        counted = sweep.count_windows(length, hop, skip=skip)
    expected = sum((len(ds) - skip - length) // hop + 1 for ds in recordings.values() if len(ds) - skip >= length)
    assert len(windows) == counted == expected
    for w in windows:
        ds = recordings[w.run]
        assert w.data.shape == (2, length) and w.offset >= skip
        np.testing.assert_array_equal(w.data[0], ds["accel_x"][w.offset : w.offset + length])
        np.testing.assert_array_equal(w.data[1], ds["t"][w.offset : w.offset + length])
        assert w.labels == ds.labels
        assert w.severity == (0.5 if ds.labels["fault"] == "crack" else 0.0)  # the fault_severity channel
    assert [w.offset for w in windows if w.run == RUNS[0]] == list(range(skip, 150 - length + 1, hop))


def test_the_split_keeps_every_run_on_one_side(sweep_dir: Path) -> None:
    with open_sweep(sweep_dir) as sweep:
        sides = {seed: sweep.split(0.5, seed=seed) for seed in range(8)}
        train, test = sides[0]
        assert sweep.split(0.5, seed=0) == (train, test)  # the seed decides
        assert {w.run for w in sweep.windows(["accel_x"], 32, 16, runs=train)} == set(train)
        assert {w.run for w in sweep.windows(["accel_x"], 32, 16, runs=test)} == set(test)
        with pytest.raises(ValueError, match="fraction"):
            sweep.split(1.0)
    for train, test in sides.values():
        assert not set(train) & set(test) and sorted(train + test) == sorted(RUNS) and len(test) == 2
    assert len({tuple(test) for _, test in sides.values()}) > 1  # the seed shuffles


def _export(cli: Callable[..., Done], sweep: Path, out: Path, *more: str) -> Done:
    return cli("export", str(sweep), "--out", str(out), "--quiet", *more)


def test_parquet_reads_back_equal_to_the_recordings(
    cli: Callable[..., Done], sweep_dir: Path, recordings: dict[str, dataset.Dataset], tmp_path: Path
) -> None:
    import duckdb
    import pandas as pd
    import pyarrow.parquet as pq

    out = tmp_path / "sweep.parquet"
    done = _export(cli, sweep_dir, out, "--format", "parquet", "--channels", ",".join(CHANNELS))
    assert done.returncode == 0, done.stderr
    assert "600 samples of 4 runs (3 channels)" in done.stdout
    table = pq.read_table(out)
    assert table.column_names == ["run", "sample", *CHANNELS, "fault", "load.brake_torque", "study"]
    assert pq.ParquetFile(out).metadata.row_group(0).column(2).compression == "ZSTD"
    frame = pd.read_parquet(out)
    for name, ds in recordings.items():
        rows = frame[frame["run"] == name]
        assert list(rows["sample"]) == list(range(len(ds)))
        for channel in CHANNELS:
            np.testing.assert_array_equal(rows[channel].to_numpy(), ds[channel])
        for label, value in ds.labels.items():
            assert set(rows[label]) == {value}
    counts = duckdb.sql(f"SELECT fault, count(*) FROM '{out}' GROUP BY fault ORDER BY fault").fetchall()
    assert counts == [("crack", 300), ("none", 300)]
    assert not list(tmp_path.glob(".*.part"))


def test_parquet_windows_equal_the_catalogues_windows(
    cli: Callable[..., Done], sweep_dir: Path, tmp_path: Path
) -> None:
    import pyarrow.parquet as pq

    out = tmp_path / "windows.parquet"
    done = _export(cli, sweep_dir, out, "--format", "parquet", "--channels", "accel_x", "--window", "40", "25")
    assert done.returncode == 0, done.stderr
    rows = pq.read_table(out).to_pylist()
    with open_sweep(sweep_dir) as sweep:
        windows = list(sweep.windows(["accel_x"], 40, 25))
    assert len(rows) == len(windows) == 4 * ((150 - 40) // 25 + 1)
    for row, w in zip(rows, windows, strict=True):
        assert (row["run"], row["offset"], row["window_severity"], row["fault"]) == (w.run, w.offset, w.severity,
                                                                              w.labels["fault"])
        np.testing.assert_array_equal(np.array(row["accel_x"]), w.data[0])


def test_hdf5_reads_back_equal_to_the_recordings(
    cli: Callable[..., Done], sweep_dir: Path, recordings: dict[str, dataset.Dataset], tmp_path: Path
) -> None:
    import h5py

    out = tmp_path / "sweep.h5"
    done = _export(cli, sweep_dir, out, "--format", "hdf5", "--gzip", "4")
    assert done.returncode == 0, done.stderr
    with h5py.File(out, "r") as h5:
        assert sorted(h5["runs"]) == sorted(RUNS)
        for name, ds in recordings.items():
            data = h5["runs"][name]
            channels = [str(c) for c in data.attrs["channels"]]
            assert channels == list(ds.channels) and data.shape == (len(ds), len(channels))
            for i, channel in enumerate(channels):
                np.testing.assert_array_equal(data[:, i], ds[channel])
            assert {k: data.attrs[k] for k in ds.labels} == ds.labels
            assert data.attrs["sample_rate"] == 5000.0 and data.compression == "gzip"


def test_damaged_and_foreign_files_are_reported_not_data(
    cli: Callable[..., Done], sweep_dir: Path, tmp_path: Path
) -> None:
    out = _copy(sweep_dir, tmp_path)
    healthy5, healthy10, cracked5, cracked10 = RUNS
    damaged = out / f"{healthy5}.mcap"
    damaged.write_bytes(damaged.read_bytes()[:-200])  # the summary's end lost
    shutil.copy(out / f"{cracked10}.mcap", out / f"{healthy10}.mcap")  # another run's file under its name
    (out / f"{cracked5}.mcap").unlink()
    shutil.copy(out / f"{cracked10}.mcap", out / "stray.mcap")  # a file the manifest names no run for
    with open_sweep(out) as sweep:
        assert list(sweep.runs) == [cracked10]
        statuses = dict(zip(sweep.table["name"], sweep.table["status"], strict=True))
        assert statuses == {healthy5: "damaged", healthy10: "foreign", cracked5: "missing", cracked10: "ok",
                            "stray.mcap": "foreign"}
        assert "another run's recording (fault.type is crack" in sweep.problems[healthy10]
        assert "truncated" in sweep.problems[healthy5]
        assert {w.run for w in sweep.windows(["accel_x"], 32, 16)} == {cracked10}
        with pytest.raises(KeyError, match="not data"):
            next(sweep.windows(["accel_x"], 32, 16, runs=[healthy10]))
    done = _export(cli, out, tmp_path / "left.parquet", "--format", "parquet")
    assert done.returncode == 0 and "150 samples of 1 runs" in done.stdout
    assert done.stderr.count("left out") == 4 and "Traceback" not in done.stderr


def test_the_manifest_is_read_as_a_resume_reads_it(sweep_dir: Path, tmp_path: Path) -> None:
    """A run the manifest still has pending whose file is sound (the sweep stopped before it
    wrote the row) is data with the file's sample count; a row that does not read as a run's
    makes its file unverified, never a traceback."""
    out = _copy(sweep_dir, tmp_path)
    rows = json.loads((out / "manifest.json").read_text())
    rows[0].update(status="pending", samples=0)
    rows[1].update(overrides=[1, 2])
    (out / "manifest.json").write_text(json.dumps(rows))
    with open_sweep(out) as sweep:
        assert sweep.statuses[RUNS[0]] == "ok" and sweep.runs[RUNS[0]].samples == 150
        assert sweep.statuses[RUNS[1]] == "unverified" and "manifest row" in sweep.problems[RUNS[1]]
        assert sweep.count_windows(150, 1) == 3
    (out / "manifest.json").write_text("[{")
    with pytest.raises(ConfigError, match="is not JSON"):
        open_sweep(out)


@pytest.mark.parametrize(
    ("more", "parts"),
    [
        (["--format", "parquet", "--out", "{tmp}/x.h5"], ["--out", "unknown format"]),
        (["--format", "hdf5", "--out", "{tmp}/exists.h5"], ["exists", "--overwrite"]),
        (["--format", "parquet", "--out", "{tmp}/x.parquet", "--channels", "accel_q"], ["--channels", "accel_q"]),
        (["--format", "hdf5", "--out", "{tmp}/x.h5", "--window", "4", "2"], ["--window", "parquet only"]),
        (["--format", "parquet", "--out", "{tmp}/none/x.parquet"], ["does not exist"]),
        (["--format", "parquet", "--out", "{tmp}/x.parquet", "--gzip", "3"], ["--gzip", "hdf5 only"]),
        (["--format", "hdf5", "--out", "{tmp}/x.h5", "--gzip", "10"], ["--gzip", "0 to 9"]),
    ],
    ids=["suffix", "exists", "channel", "window-hdf5", "no-folder", "gzip-parquet", "gzip-level"],
)
def test_a_bad_export_is_refused_before_anything_is_written(
    cli: Callable[..., Done], sweep_dir: Path, tmp_path: Path, more: list[str], parts: list[str]
) -> None:
    (tmp_path / "exists.h5").write_bytes(b"keep")
    args = [a.replace("{tmp}", str(tmp_path)) for a in more]
    refused(cli("export", str(sweep_dir), "--quiet", *args), 2, *parts)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exists.h5"]
    assert (tmp_path / "exists.h5").read_bytes() == b"keep"


@pytest.mark.parametrize("fmt", ["parquet", "hdf5"])
def test_a_stopped_export_leaves_nothing(
    cli: Callable[..., Done], sweep_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str
) -> None:
    """SIGTERM in the middle (after the first block written) ends it as Ctrl-C does: status 130,
    no file under the final name, no temporary file beside it."""
    blocks = dataset.Dataset.iter_blocks
    seen = []

    def stopped(self: dataset.Dataset, max_samples: int = 65536) -> Any:
        for block in blocks(self, max_samples):
            yield block
            seen.append(1)
            os.kill(os.getpid(), signal.SIGTERM)

    def opened(*args: Any) -> catalogue.Sweep:
        sweep = open_sweep(*args)  # every file verified: the writing starts
        monkeypatch.setattr(dataset.Dataset, "iter_blocks", stopped)
        return sweep

    monkeypatch.setattr(catalogue, "open_sweep", opened)
    out = tmp_path / ("x.parquet" if fmt == "parquet" else "x.h5")
    done = _export(cli, sweep_dir, out, "--format", fmt)
    assert done.returncode == 130 and "interrupted" in done.stderr and seen
    assert list(tmp_path.iterdir()) == []


def test_a_label_named_like_a_column_is_refused(cli: Callable[..., Done], tmp_path: Path) -> None:
    scenario = tmp_path / "clash.yaml"
    scenario.write_text("name: clash\nduration: 0.005\nset: {output.sample_rate: 5000.0}\nlabels: {offset: '0 mm'}\n")
    assert run_sweep(scenario, tmp_path / "out", workers=1, progress=None).ok
    out = tmp_path / "x.parquet"
    refused(_export(cli, tmp_path / "out", out, "--format", "parquet", "--window", "8", "4"), 2, "label 'offset'",
            "column")
    assert not out.exists() and not list(tmp_path.glob(".*.part"))
    assert _export(cli, tmp_path / "out", out, "--format", "parquet").returncode == 0  # per sample: no such column


def test_a_folder_without_a_manifest_is_refused(cli: Callable[..., Done], tmp_path: Path) -> None:
    refused(cli("export", str(tmp_path), "--format", "parquet", "--out", str(tmp_path / "x.parquet")), 2,
            "no manifest.json")


@pytest.mark.integration
def test_a_sweep_on_s3_gives_the_folders_catalogue(sweep_dir: Path, s3: dict[str, Any]) -> None:  # noqa: F811
    import s3fs

    fs = s3fs.S3FileSystem(**s3)
    fs.mkdir("gear-rig-sim-catalogue")
    fs.put(f"{sweep_dir}/", "gear-rig-sim-catalogue/runs/", recursive=True)
    with open_sweep("s3://gear-rig-sim-catalogue/runs", s3) as remote, open_sweep(sweep_dir) as here:
        columns = ["name", "status", "fault", "samples"]
        assert remote.table[columns].equals(here.table[columns]) and list(remote.runs) == RUNS
        for a, b in zip(remote.windows(["accel_y"], 64, 32), here.windows(["accel_y"], 64, 32), strict=True):
            assert (a.run, a.offset) == (b.run, b.offset)
            np.testing.assert_array_equal(a.data, b.data)
