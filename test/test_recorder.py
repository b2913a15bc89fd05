"""The MCAP recorder: rosbag2 layout, independent readers, chunk bounds, lifecycle, signals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from gear_rig_sim import __version__
from gear_rig_sim.errors import DatasetError, RecorderError
from gear_rig_sim.messages.interface import (
    TOPICS,
    TYPESTORE,
    clock_msg,
    diagnostics_msg,
    float64_msg,
    imu_msg,
    joint_state_msg,
    resolve_topic,
    signals_msg,
)
from gear_rig_sim.model.channels import CHANNELS
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.recording import dataset
from gear_rig_sim.recording.batch import record_simulation
from gear_rig_sim.recording.recorder import NS_PER_S, ChunkPolicy, Recorder
from gear_rig_sim.recording.rosbag2 import METADATA_NAME
from gear_rig_sim.ros.params_file import load_params

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "gear_rig.yaml"


def _sample_messages() -> list[tuple[str, str, object]]:
    """One message of every type the rig records: (topic, type, message)."""
    data = np.arange(len(CHANNELS) * 4, dtype=np.float64).reshape(len(CHANNELS), 4) * 0.5
    return [
        ("/gear_rig/signals", "std_msgs/msg/Float64MultiArray", signals_msg(data)),
        ("/gear_rig/pressure_angle", "std_msgs/msg/Float64", float64_msg(0.3207)),
        ("/gear_rig/accel", "sensor_msgs/msg/Imu", imu_msg(0.25, 1.5, -2.5, 178.0)),
        ("/gear_rig/joint_states", "sensor_msgs/msg/JointState",
         joint_state_msg(0.25, (1.0, -0.6), (178.0, -118.0), (45.0, -66.0))),
        ("/clock", "rosgraph_msgs/msg/Clock", clock_msg(0.25)),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
         diagnostics_msg(0.25, 0, "ok", {"real_time_factor": 1.0})),
    ]


def _write_all(path: Path, repeats: int = 3) -> list[tuple[str, int, bytes]]:
    """Record every sample message ``repeats`` times; returns (topic, log ns, CDR bytes) written."""
    written = []
    with Recorder(path) as rec:
        handles = {topic: rec.add_channel(topic, msgtype) for topic, msgtype, _ in _sample_messages()}
        for k in range(repeats):
            for topic, msgtype, msg in _sample_messages():
                stamp = k * 10_000_000
                rec.write(handles[topic], msg, stamp)
                written.append((topic, stamp, bytes(TYPESTORE.serialize_cdr(msg, msgtype))))
    return written


def test_rosbags_anyreader_reads_every_message_back_equal(tmp_path: Path) -> None:
    path = tmp_path / "all.mcap"
    written = _write_all(path)
    read = []
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        assert reader.message_count == len(written)
        for connection, stamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            again = bytes(TYPESTORE.serialize_cdr(msg, connection.msgtype))
            assert again == bytes(raw)  # deserialized value equals what was written
            read.append((connection.topic, stamp, bytes(raw)))
    assert sorted(read) == sorted(written)


def test_mcap_ros2_decoder_reads_every_message(tmp_path: Path) -> None:
    path = tmp_path / "all.mcap"
    written = _write_all(path, repeats=2)
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        decoded = list(reader.iter_decoded_messages(log_time_order=False))
    assert len(decoded) == len(written)
    by_topic = {}
    for _schema, channel, message, value in decoded:
        by_topic[channel.topic] = value
        assert message.log_time == message.publish_time
    assert by_topic["/gear_rig/pressure_angle"].data == pytest.approx(0.3207)
    assert by_topic["/gear_rig/signals"].layout.dim[0].label == ",".join(CHANNELS)
    assert list(by_topic["/gear_rig/joint_states"].name) == ["pinion", "gear"]
    assert by_topic["/clock"].clock.sec == 0 and by_topic["/clock"].clock.nanosec == 250_000_000


def test_file_layout_is_rosbag2s(tmp_path: Path) -> None:
    path = tmp_path / "all.mcap"
    _write_all(path, repeats=1)
    with path.open("rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert header.library.startswith("gear_rig_sim/")
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == "cdr"
        assert schema.encoding == "ros2msg"
        assert schema.data.decode() == TYPESTORE.generate_msgdef(schema.name, ros_version=2)[0]
        qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert qos[0]["reliability"] == "reliable" and qos[0]["durability"] == "volatile"
        assert channel.metadata["topic_type_hash"] == TYPESTORE.hash_rihs01(schema.name)
    imu = next(s for s in summary.schemas.values() if s.name == "sensor_msgs/msg/Imu")
    assert "MSG: std_msgs/Header" in imu.data.decode()  # dependencies included
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    bag = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap" and bag["ros_distro"] == "jazzy"
    assert bag["message_count"] == summary.statistics.message_count
    assert bag["relative_file_paths"] == [path.name]


def test_chunks_are_bounded_in_simulated_time(tmp_path: Path) -> None:
    path = tmp_path / "long.mcap"
    with Recorder(path) as rec:
        ch = rec.add_channel("/gear_rig/pressure_angle", "std_msgs/msg/Float64")
        for i in range(501):  # 5 s at 100 Hz
            rec.write(ch, float64_msg(i), i * 10_000_000)
    with path.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) == 6
    assert all(c.message_end_time - c.message_start_time < NS_PER_S for c in chunks)


def test_an_idle_chunk_reaches_the_disk_after_the_wall_time_bound(tmp_path: Path) -> None:
    path = tmp_path / "slow.mcap"
    with Recorder(path, chunks=ChunkPolicy(wall_s=0.2)) as rec:
        ch = rec.add_channel("/gear_rig/pressure_angle", "std_msgs/msg/Float64")
        rec.write(ch, float64_msg(1.0), 0)
        # no more messages: the writer closes the chunk on its own, 0.2 s on (a deadline of 10 s
        # here, for a busy host's writer thread)
        end = time.monotonic() + 10.0
        records = _records(path)
        while "Message" not in records and time.monotonic() < end:
            time.sleep(0.05)
            records = _records(path)
        assert "Message" in records


def _records(path: Path) -> list[str]:
    """The record types readable so far from an MCAP file still being written."""
    records: list[str] = []
    with path.open("rb") as f:
        try:
            for record in StreamReader(f).records:
                records.append(type(record).__name__)
        except Exception:  # noqa: BLE001 - the file is still open: no footer yet
            pass
    return records


def test_recorder_lifecycle_errors(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(b"")
    with pytest.raises(RecorderError, match="exists already"):
        Recorder(path)
    with pytest.raises(RecorderError, match=".mcap suffix"):
        Recorder(tmp_path / "x.bag")
    with pytest.raises(RecorderError, match="does not exist"):
        Recorder(tmp_path / "missing" / "x.mcap")
    rec = Recorder(tmp_path / "y.mcap")
    with pytest.raises(RecorderError, match="not open"):
        rec.add_channel("/a", "std_msgs/msg/Float64")
    rec.open()
    with pytest.raises(RecorderError, match="already open"):
        rec.open()
    with pytest.raises(RecorderError, match="not a ROS 2 Jazzy message type"):
        rec.add_channel("/a", "std_msgs/msg/Nope")
    ch = rec.add_channel("/a", "std_msgs/msg/Float64")
    with pytest.raises(RecorderError, match="already registered"):
        rec.add_channel("/a", "std_msgs/msg/Float64")
    with pytest.raises(RecorderError, match="cannot serialize"):
        rec.write(ch, clock_msg(1.0), 0)
    with pytest.raises(RecorderError, match="negative log time"):
        rec.write(ch, float64_msg(1.0), -1)
    rec.close()
    rec.close()  # harmless
    with pytest.raises(RecorderError, match="closed"):
        rec.write(ch, float64_msg(1.0), 0)
    assert dataset._check_file(tmp_path / "y.mcap", allow_truncated=False)


def test_atomic_recording_appears_only_when_complete(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    rec = Recorder(path, atomic=True)
    rec.open()
    rec.add_channel("/a", "std_msgs/msg/Float64")
    assert not path.exists() and rec.write_path.exists()
    rec.close()
    assert path.exists() and not rec.write_path.exists()
    aborted = Recorder(tmp_path / "other.mcap", atomic=True)
    aborted.open()
    aborted.abort()
    assert list(tmp_path.iterdir()) == [path]


def test_an_atomic_recording_left_by_an_exception_leaves_no_file_and_a_plain_one_is_finished(
    tmp_path: Path,
) -> None:
    """The context manager: an exception aborts an atomic recording (nothing under the final
    name, no temporary left), while a plain recording is still finished and readable."""
    atomic = tmp_path / "atomic.mcap"
    with pytest.raises(RuntimeError, match="the run failed"), Recorder(atomic, atomic=True) as rec:
        channel = rec.add_channel("/a", "std_msgs/msg/Float64")
        rec.write(channel, float64_msg(1.0), 1_000)
        raise RuntimeError("the run failed")
    assert list(tmp_path.iterdir()) == []
    plain = tmp_path / "plain.mcap"
    with pytest.raises(RuntimeError, match="the run failed"), Recorder(plain) as rec:
        channel = rec.add_channel("/a", "std_msgs/msg/Float64")
        rec.write(channel, float64_msg(2.0), 2_000)
        raise RuntimeError("the run failed")
    with AnyReader([plain], default_typestore=TYPESTORE) as reader:
        messages = [reader.deserialize(raw, conn.msgtype) for conn, _, raw in reader.messages()]
    assert [m.data for m in messages] == [2.0]


def test_record_simulation_topics_times_metadata_and_samples(tmp_path: Path) -> None:
    params = load_params(CONFIG, {"load.drive_torque": 30.0})
    path = tmp_path / "sim.mcap"
    result = record_simulation(
        params, path, 0.02, labels={"case": "A"}, overrides={"load.drive_torque": 30.0}, config_path=CONFIG
    )
    assert result.samples == 1000 and not result.interrupted
    expected = Simulator(params).advance(1000).data
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        topics = {c.topic for c in reader.connections}
        assert topics == {resolve_topic(s.name) for s in TOPICS.values() if not s.incoming}
        blocks = []
        for connection, stamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            if connection.topic == "/gear_rig/signals":
                names, block = TYPESTORE.deserialize_cdr(raw, connection.msgtype), None
                dims = names.layout.dim
                block = np.asarray(names.data).reshape(dims[0].size, dims[1].size)
                assert stamp == round(block[0, -1] * 1e9)  # log time = simulation time, ns
                assert dims[1].size == 500  # one live-rig tick per message
                blocks.append(block)
            elif connection.topic == "/clock":
                assert stamp == msg.clock.sec * NS_PER_S + msg.clock.nanosec
    assert np.array_equal(np.concatenate(blocks, axis=1), expected)
    with path.open("rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}[METADATA_NAME]
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    assert meta["load.drive_torque"] == "30.0" and meta["model"] == "new"
    assert meta["label.case"] == "A" and meta["gear_rig_sim.version"] == __version__
    assert json.loads(meta["gear_rig_sim.overrides"]) == {"load.drive_torque": 30.0}
    assert attachments[CONFIG.name] == CONFIG.read_bytes()
    resolved = tmp_path / "resolved.yaml"
    resolved.write_bytes(attachments["parameters.yaml"])
    assert load_params(resolved) == params


_RECORD_SCRIPT = textwrap.dedent(
    """
    import sys
    from gear_rig_sim.ros.params_file import load_params
    from gear_rig_sim.recording.batch import record_simulation
    params = load_params(None, {"output.sample_rate": 5000.0, "rig.tick_rate": 100.0})
    result = record_simulation(params, sys.argv[1], 120.0)
    print("interrupted" if result.interrupted else "finished", result.samples, flush=True)
    """
)


def _start_recording(path: Path) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-c", _RECORD_SCRIPT, str(path)], cwd=ROOT, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def _wait_for_chunks(proc: subprocess.Popen[str], path: Path, size: int, timeout: float = 120.0) -> None:
    """Wait until the file holds ``size`` bytes (some chunks are on disk)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and path.stat().st_size >= size:
            return
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the recording did not start in time")


def test_sigkill_leaves_the_completed_chunks_readable(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    proc = _start_recording(path)
    _wait_for_chunks(proc, path, 2_000_000)  # at 5 kHz a chunk (1 s) is about 0.8 MB
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    with pytest.raises(DatasetError, match="truncated"):
        dataset.load(path)
    ds = dataset.load(path, allow_truncated=True)
    assert not ds.complete
    t = ds["t"]
    assert len(t) >= 2 * 5000  # at least two complete 1 s chunks
    assert np.allclose(np.diff(t), 2e-4)  # contiguous from the start
    assert ds.parameters["output.sample_rate"] == 5000.0


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_and_sigint_finish_an_indexed_file(tmp_path: Path, signum: int) -> None:
    path = tmp_path / "stopped.mcap"
    proc = _start_recording(path)
    _wait_for_chunks(proc, path, 1_000_000)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert out.startswith("interrupted")
    samples = int(out.split()[1])
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.chunk_indexes and summary.statistics.message_count > 0
    ds = dataset.load(path)
    assert ds.complete and len(ds) == samples
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        assert reader.message_count == summary.statistics.message_count
