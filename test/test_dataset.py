"""dataset.load: samples keyed by the CSV columns, parameters, labels, chunked reading, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gear_rig_sim import __version__
from gear_rig_sim.errors import ConfigError, DatasetError
from gear_rig_sim.messages.interface import float64_msg
from gear_rig_sim.model.channels import CHANNELS
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.recording import dataset
from gear_rig_sim.recording.batch import record_simulation
from gear_rig_sim.recording.recorder import Recorder
from gear_rig_sim.recording.rosbag2 import METADATA_NAME
from gear_rig_sim.ros.params_file import load_params

OVERRIDES = {"pinion.bearing_stiffness": 5.0e6, "gear.bearing_stiffness": 5.0e6}


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    params = load_params(None, OVERRIDES)
    path = tmp_path_factory.mktemp("ds") / "run.mcap"
    record_simulation(params, path, 0.03, labels={"case": "kb_5e6", "figure": "12"}, overrides=OVERRIDES)
    return path, params


def test_load_gives_the_samples_keyed_by_the_csv_columns(recording: tuple[Path, object]) -> None:
    path, params = recording
    ds = dataset.load(path)
    expected = Simulator(params).advance(1500).data  # type: ignore[arg-type]
    assert ds.channels == CHANNELS
    assert len(ds) == 1500
    for i, name in enumerate(CHANNELS):
        assert ds[name].dtype == np.float64
        assert np.array_equal(ds[name], expected[i])
    with pytest.raises(KeyError, match="no channel"):
        ds["nope"]


def test_load_gives_parameters_labels_model_and_version(recording: tuple[Path, object]) -> None:
    path, params = recording
    ds = dataset.load(path, lazy=True)
    assert ds.parameters == params.to_flat()  # type: ignore[attr-defined]
    assert ds.to_parameters() == params
    assert ds.labels == {"case": "kb_5e6", "figure": "12"}
    assert ds.model == "new" and ds.package_version == __version__
    assert ds.complete


def test_iter_blocks_is_bounded_and_complete(recording: tuple[Path, object]) -> None:
    path, _ = recording
    ds = dataset.load(path, lazy=True)
    blocks = list(ds.iter_blocks(max_samples=333))
    assert all(len(b["t"]) <= 333 for b in blocks)
    assert [len(b["t"]) for b in blocks[:-1]] == [333] * (len(blocks) - 1)
    assert np.array_equal(np.concatenate([b["accel_r"] for b in blocks]), ds["accel_r"])
    with pytest.raises(ValueError):
        next(ds.iter_blocks(0))


def test_not_mcap_empty_and_missing_files(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("t,x1\n0,0\n")
    with pytest.raises(DatasetError, match="not an MCAP file"):
        dataset.load(text)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(DatasetError, match="not an MCAP file"):
        dataset.load(empty)
    with pytest.raises(DatasetError, match="no such file"):
        dataset.load(tmp_path / "missing.mcap")


def test_truncated_file(recording: tuple[Path, object], tmp_path: Path) -> None:
    path, _ = recording
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="truncated"):
        dataset.load(cut)
    partial = dataset.load(cut, allow_truncated=True, lazy=True)
    assert not partial.complete
    assert partial.labels["case"] == "kb_5e6"  # the metadata precedes the chunks
    with pytest.raises(DatasetError, match="complete chunks of the truncated file hold no"):
        _ = partial.samples  # the run's only chunk was cut
    corrupt = tmp_path / "corrupt.mcap"
    corrupt.write_bytes(data[:200] + bytes(len(data) - 200 - 8) + data[-8:])
    with pytest.raises(DatasetError, match="corrupt|no '"):
        dataset.load(corrupt)


def test_files_without_the_signals_topic_or_the_metadata(tmp_path: Path) -> None:
    other = tmp_path / "other.mcap"
    with Recorder(other) as rec:
        rec.add_metadata(METADATA_NAME, {"model": "new"})
        ch = rec.add_channel("/gear_rig/pressure_angle", "std_msgs/msg/Float64")
        rec.write(ch, float64_msg(0.3), 0)
    with pytest.raises(DatasetError, match="no ~/signals topic.*pressure_angle"):
        dataset.load(other)
    foreign = tmp_path / "foreign.mcap"
    with Recorder(foreign) as rec:
        ch = rec.add_channel("/chatter", "std_msgs/msg/Float64")
        rec.write(ch, float64_msg(0.3), 0)
    with pytest.raises(DatasetError, match="not a gear_rig_sim recording"):
        dataset.load(foreign)


def test_a_choice_of_channels_is_what_signals_carries_and_a_fraction_of_the_file(tmp_path: Path) -> None:
    """``output.channels``: the recording holds only the chosen channels (t first), reads back
    through dataset.load and rosbags, and is a fraction of the size of all channels."""
    from rosbags.highlevel import AnyReader

    sizes = {}
    for name, selection in (("all", "all"), ("some", "tachometer,accel_t")):
        params = load_params(None, {"initial.state": "steady", "output.channels": selection})
        record_simulation(params, tmp_path / f"{name}.mcap", 0.2)
        sizes[name] = (tmp_path / f"{name}.mcap").stat().st_size
    whole, some = dataset.load(tmp_path / "all.mcap"), dataset.load(tmp_path / "some.mcap")
    assert some.channels == ("t", "accel_t", "tachometer") and len(some) == len(whole) == 10_000
    for channel in some.channels:
        assert np.array_equal(some[channel], whole[channel])
    assert sizes["some"] < 0.15 * sizes["all"]
    with AnyReader([tmp_path / "some.mcap"]) as reader:
        signals = [c for c in reader.connections if c.topic.endswith("/signals")]
        first = next(reader.messages(connections=signals))
        msg = reader.deserialize(first[2], first[0].msgtype)
    assert msg.layout.dim[0].label == "t,accel_t,tachometer" and msg.layout.dim[0].size == 3
    contract = load_params(None, {"output.channels": "contract"})
    assert contract.output.channels == "contract"
    with pytest.raises(ConfigError, match="output.channels.*no channel 'accel_q'"):
        load_params(None, {"output.channels": "t,accel_q"})
