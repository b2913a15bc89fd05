"""Tests of the Rerun viewer sink: mode parsing, the scene's helpers and an .rrd round trip
(the min/max decimation: test_viewer_decimation.py)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from gear_rig_sim.errors import GearRigError
from gear_rig_sim.model.channels import INDEX
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.simulator import SampleBlock, Simulator
from gear_rig_sim.viewer import modes, scene
from gear_rig_sim.viewer.rrd import read_rrd
from gear_rig_sim.viewer.sink import DEFAULT_DISPLAY_RATE, DEFAULT_FRAME_RATE, RerunSink


# ---------------------------------------------------------------------------------- modes
@pytest.mark.parametrize(
    ("text", "kind", "target"),
    [
        ("spawn", "spawn", None),
        ("save:out/run.rrd", "save", "out/run.rrd"),
        ("SAVE:run.RRD", "save", "run.RRD"),
        ("connect", "connect", modes.DEFAULT_URL),
        ("connect:rerun+http://127.0.0.1:9877/proxy", "connect", "rerun+http://127.0.0.1:9877/proxy"),
        ("serve", "serve", "127.0.0.1:9090"),
        ("serve:8080", "serve", "127.0.0.1:8080"),
        ("serve:0.0.0.0:8080", "serve", "0.0.0.0:8080"),
    ],
)
def test_parse_rerun_mode(text: str, kind: str, target: str | None) -> None:
    mode = modes.parse_rerun_mode(text)
    assert (mode.kind, mode.target) == (kind, target)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("view", r"unknown mode; valid modes: spawn, serve\[:\[ADDRESS:\]PORT\], save:FILE.rrd"),
        ("serve:web", "serve takes a port"),
        ("serve:65535", "serve takes a port"),
        ("spawn:now", "unknown mode"),
        ("save", "save needs a file name"),
        ("save:run.csv", r"must end in \.rrd"),
        ("connect:http://localhost:9876", "must start with rerun\\+http://"),
    ],
)
def test_parse_rerun_mode_errors(text: str, message: str) -> None:
    with pytest.raises(modes.RerunModeError, match=message):
        modes.parse_rerun_mode(text)
    with pytest.raises(argparse.ArgumentTypeError, match=message):
        modes.rerun_mode_type(text)


# ---------------------------------------------------------------------------------- scene
def test_nice_and_default_displacement_scale() -> None:
    assert [scene.nice_scale(x) for x in (0.3, 1.0, 4.2, 10.0, 37.0, 180.0)] == [1, 1, 2, 10, 20, 100]
    params = default_params()
    # Steady mesh force ~ 736 N on 1e6 N/m bearings: ~0.74 mm drawn at about 0.15 d = 7.5 mm.
    assert scene.default_displacement_scale(params) == 10
    stiff = params.with_overrides({"pinion.bearing_stiffness": 1e7, "gear.bearing_stiffness": 1e7})
    assert scene.default_displacement_scale(stiff) == 100


# ---------------------------------------------------------------------------------- round trip
DURATION = 0.1  # s


@pytest.fixture(scope="module")
def run() -> tuple[SampleBlock, list[SampleBlock]]:
    params = default_params()
    sim = Simulator(params)
    sizes = [777, 1, 24, 2000, 1198, 1000]  # odd sizes: buckets span blocks
    assert sum(sizes) == round(DURATION * params.output.sample_rate)
    blocks = [sim.advance(n) for n in sizes]
    return SampleBlock.concatenate(blocks), blocks


def _save(tmp_path: Path, blocks: list[SampleBlock], background: bool) -> tuple[Path, RerunSink]:
    path = tmp_path / "run.rrd"
    sink = RerunSink(default_params(), f"save:{path}", background=background, recording_id="test")
    for block in blocks:
        sink.write(block)
    sink.close()
    sink.close()  # harmless to repeat
    return path, sink


@pytest.mark.parametrize("background", [True, False])
def test_rrd_round_trip_holds_the_simulator_output(tmp_path: Path, run, background: bool) -> None:  # type: ignore[no-untyped-def]
    whole, blocks = run
    params = default_params()
    path, sink = _save(tmp_path, blocks, background)
    assert sink.samples_in == len(whole)
    data = read_rrd(path)
    t_ns = np.rint(whole.t * 1e9).astype(np.int64)
    sample_of = {int(ns): i for i, ns in enumerate(t_ns)}

    # Every series: each logged point is a simulator sample at its own time; each 50-sample
    # bucket (2000 points/s as min/max pairs, at 50 kHz) gives its smallest and largest sample.
    bucket = round(2 * params.output.sample_rate / DEFAULT_DISPLAY_RATE)
    assert sink.bucket == bucket == 50
    total = 0
    for spec in scene.SERIES:
        columns = data[spec.entity]
        times = np.asarray(columns[scene.TIMELINE])
        values = np.array([v[0] for v in columns["Scalars:scalars"]])
        index = np.array([sample_of[int(ns)] for ns in times])
        expected = whole.data[INDEX[spec.channel], index] * spec.scale
        assert np.array_equal(values, expected), spec.entity
        source = whole.data[INDEX[spec.channel]]
        for start in range(0, len(whole), bucket):
            inside = (index >= start) & (index < start + bucket)
            part = source[start : start + bucket] * spec.scale
            assert values[inside].max() == part.max() and values[inside].min() == part.min()
        total += len(values)
    assert total == sink.points_out

    # The 2D view: one frame per 1/60 s, the wheels placed at the simulated centres and angles.
    frames = data[scene.PINION]
    index = np.array([sample_of[int(ns)] for ns in frames[scene.TIMELINE]])
    frame_of = np.floor(whole.t * DEFAULT_FRAME_RATE + 1e-9)
    assert len(index) == sink.frames_out == len(np.unique(frame_of)) >= 6
    assert np.array_equal(index, np.flatnonzero(np.diff(frame_of, prepend=-1.0) > 0))
    for path_, names in ((scene.PINION, ("x1", "y1", "theta1")), (scene.GEAR, ("x2", "y2", "theta2"))):
        columns = data[path_]
        translation = np.array([v[0] for v in columns["Transform3D:translation"]])
        quaternion = np.array([v[0] for v in columns["Transform3D:quaternion"]])
        x, y, theta = (whole.data[INDEX[n], index] for n in names)
        offset = params.mesh.center_distance if path_ == scene.GEAR else 0.0
        assert np.allclose(translation[:, 0], offset + x, rtol=0, atol=1e-8)
        assert np.allclose(translation[:, 1], y, rtol=0, atol=1e-8)
        angle = 2.0 * np.arctan2(quaternion[:, 2], quaternion[:, 3])
        assert np.allclose(np.angle(np.exp(1j * (angle - theta))), 0.0, atol=1e-5)
    # Contact state: mesh stiffness k_u means two pairs (red path of contact), k_l one (yellow).
    two_pairs = whole.data[INDEX["mesh_stiffness"], index] == params.mesh.stiffness_two_pair
    assert 0 < two_pairs.sum() < len(index)
    status = data[scene.STATUS]
    labels = [v[0] for v in status["Points2D:labels"]]
    assert [label.startswith("two pairs") for label in labels] == list(two_pairs)
    alphas = whole.data[INDEX["pressure_angle"], index]
    ratios = whole.data[INDEX["contact_ratio"], index]
    for label, alpha, ratio in zip(labels, alphas, ratios):
        assert f"m_p = {ratio:.3f} · α = {math.degrees(alpha):.2f}° · centre displacement ×10" in label
    red = scene.rgba_u32(scene.TWO_PAIR_COLOR)
    colors = [v[0] for v in data[f"{scene.SCENE}/path_of_contact"]["LineStrips2D:colors"]]
    assert [c == red for c in colors] == list(two_pairs)
    for entity in ("line_of_action", "line_of_centres", "pressure_angle", "pitch_point", "displacement"):
        assert len(data[f"{scene.SCENE}/{entity}"][scene.TIMELINE]) == len(index)


def test_rrd_holds_the_static_scene_and_the_blueprint(tmp_path: Path, run) -> None:  # type: ignore[no-untyped-def]
    _, blocks = run
    path, _ = _save(tmp_path, blocks[:2], background=False)
    reader = RrdReader(str(path))
    assert reader.blueprints(), "the default blueprint is saved with the recording"
    static = {c.entity_path.lstrip("/") for c in reader.stream() if c.is_static}
    for wheel in (scene.PINION, scene.GEAR):
        assert {f"{wheel}/outline", f"{wheel}/circles", f"{wheel}/hub"} <= static
    assert {spec.entity for spec in scene.SERIES} <= static  # names, colours and units
    assert scene.SCENE in static


def test_sink_refuses_writes_after_close_and_bad_arguments(tmp_path: Path) -> None:
    params = default_params()
    with RerunSink(params, f"save:{tmp_path / 'a.rrd'}") as sink:
        sink.write(np.zeros((len(INDEX), 0)))
    with pytest.raises(GearRigError, match="closed"):
        sink.write(np.zeros((len(INDEX), 3)))
    with pytest.raises(ValueError, match="display_rate must be positive"):
        RerunSink(params, "spawn", display_rate=0.0)
    with pytest.raises(modes.RerunModeError):
        RerunSink(params, "save:a.txt")


def test_saved_blueprint_names_the_views_with_units(tmp_path: Path, run) -> None:  # type: ignore[no-untyped-def]
    _, blocks = run
    path, sink = _save(tmp_path, blocks[:1], background=False)
    reader = RrdReader(str(path))
    names = set()
    for chunk in reader.stream(store=reader.blueprints()[0]):
        table = chunk.to_record_batch()
        if "ViewBlueprint:display_name" in table.schema.names:
            names.update(v[0] for v in table.column("ViewBlueprint:display_name").to_pylist() if v)
    assert names == {
        f"Gear pair (m) · centre displacement ×{sink.displacement_scale:g}",
        "Mesh zone: line of action, path of contact (m)",
        "Accelerometer at the sensor radius (m/s²)",
        "Pressure angle α (deg)",
        "Contact ratio m_p (–)",
        "Mesh deformation δ (m)",
        "Mesh stiffness k_m (N/m)",
        "Shaft speeds (rad/s)",
        # the Diagnosis tab
        "Spectrum of accel_t, whole revolutions (m/s², Hz)",
        "At f_m, 2 f_m, 3 f_m and ± f_s (m/s², Hz)",
        "Markers",
        "Order spectrum of the TSA (m/s², shaft orders)",
        "Spectrogram of accel_t (0 … 10000 Hz up, time →)",
        "Synchronous average, one revolution (m/s², deg)",
        "Residual: TSA without shaft and mesh orders (m/s², deg)",
        "RMS of accel_t (m/s²)",
        "FM4, NA4 (–)",
        "Sideband energy ratio (–)",
        "Fault events",
    }


def test_full_display_rate_logs_every_sample(tmp_path: Path, run) -> None:  # type: ignore[no-untyped-def]
    whole, blocks = run
    path = tmp_path / "all.rrd"
    with RerunSink(default_params(), f"save:{path}", display_rate=50000.0, background=False) as sink:
        for block in blocks[:3]:
            sink.write(block)
    assert sink.bucket == 1
    n = sum(len(b) for b in blocks[:3])
    data = read_rrd(path)
    values = [v[0] for v in data["series/accel/t"]["Scalars:scalars"]]
    assert values == list(whole.data[INDEX["accel_t"], :n])


def test_contact_states_from_stiffness_and_flank_contact() -> None:
    params = default_params()
    samples = np.zeros((len(INDEX), 5))
    k_l, k_u = params.mesh.stiffness_one_pair, params.mesh.stiffness_two_pair
    samples[INDEX["mesh_stiffness"]] = [k_u, k_l, k_u, k_l, k_u]
    samples[INDEX["contact_state"]] = [1, 1, 0, -1, 1]
    states = scene.contact_states(params, samples)
    assert list(states) == [scene.TWO_PAIRS, scene.ONE_PAIR, scene.SEPARATED, scene.BACK_FLANK, scene.TWO_PAIRS]


def test_faulty_tooth_is_outlined_on_its_wheel(tmp_path: Path) -> None:
    params = default_params().with_overrides({"fault.type": "crack", "fault.tooth": 3, "fault.severity": 0.3})
    path = tmp_path / "fault.rrd"
    RerunSink(params, f"save:{path}", background=False).close()
    chunks = [c for c in RrdReader(str(path)).stream() if c.entity_path.lstrip("/") == f"{scene.PINION}/fault"]
    assert len(chunks) == 1 and chunks[0].is_static
    table = chunks[0].to_record_batch()
    assert table.column("LineStrips2D:labels").to_pylist() == [["crack: pinion tooth 3, severity 30%"]]


def test_sender_errors_reach_the_caller_and_flush_waits(tmp_path: Path, run) -> None:  # type: ignore[no-untyped-def]
    _, blocks = run
    sink = RerunSink(default_params(), f"save:{tmp_path / 'e.rrd'}", max_batch=0.01)
    sink.write(blocks[0])
    sink.flush()  # returns once the sender thread has handed the batch to Rerun
    assert sink.points_out > 0

    def broken(*args: object) -> None:
        raise RuntimeError("disk full")

    sink._send_batch = broken  # type: ignore[method-assign]
    sink.write(blocks[3])
    with pytest.raises(GearRigError, match="failed to send: disk full") as failed:
        sink.flush()
    assert isinstance(failed.value.__cause__, RuntimeError)
    with pytest.raises(GearRigError, match="failed to send: disk full"):
        sink.write(blocks[4])  # the sender stays failed: nothing more goes out
    with pytest.raises(GearRigError, match="failed to send"):
        sink.close()  # the last partial bucket fails the same way, and the file is finished
    sink.close()
    assert sink._worker is not None and not sink._worker.alive


@pytest.mark.parametrize("background", [True, False])
def test_batches_are_sent_by_the_worker_or_inline(tmp_path: Path, run, background: bool) -> None:  # type: ignore[no-untyped-def]
    import threading

    _, blocks = run
    sink = RerunSink(default_params(), f"save:{tmp_path / 't.rrd'}", max_batch=0.01, background=background)
    sent_by: list[str] = []
    send = sink._send_batch

    def spy(*args: object) -> None:
        sent_by.append(threading.current_thread().name)
        send(*args)  # type: ignore[arg-type]

    sink._send_batch = spy  # type: ignore[method-assign]
    for block in blocks:
        sink.write(block)
    sink.close()
    assert len(sent_by) >= 2 and set(sent_by) == {"rerun-sink" if background else threading.current_thread().name}
    assert sink.points_out > 0 and sink.frames_out > 0
    if background:
        assert sink._worker is not None and not sink._worker.alive  # the thread ended with close
    else:
        assert sink._worker is None


def test_simulate_command_saves_a_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from gear_rig_sim.cli import main as cli

    rrd = tmp_path / "run.rrd"
    args = ["simulate", "--duration", "0.05", "--out", str(tmp_path / "run.npz"), "--rerun", f"save:{rrd}"]
    assert cli.main(args) == 0
    data = read_rrd(rrd)
    assert {spec.entity for spec in scene.SERIES} <= set(data)
    assert len(data[scene.PINION][scene.TIMELINE]) == 3  # frames at 0, 1/60 and 2/60 s
    args = ["simulate", "--duration", "0.05", "--out", str(tmp_path / "b.npz"), "--rerun", "save:run.csv"]
    assert cli.main(args) == 2
    assert "must end in .rrd" in capsys.readouterr().err


def test_spawn_reuses_a_viewer_already_listening_on_loopback(monkeypatch: pytest.MonkeyPatch) -> None:
    """``spawn`` starts no second viewer when 127.0.0.1:port answers, binds any it starts to
    127.0.0.1, and refuses to start one without a display."""
    import socket

    started: list[list[str]] = []
    monkeypatch.setattr(modes, "_start", lambda argv, *rest: started.append(list(argv)))
    monkeypatch.setenv("DISPLAY", ":99")
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        modes.spawn_viewer(server.getsockname()[1])
        assert started == []
    with socket.socket() as free:
        free.bind(("127.0.0.1", 0))
        port = free.getsockname()[1]
    modes.spawn_viewer(port)
    assert started and started[0][1:] == ["--bind", "127.0.0.1", "--port", str(port)]
    monkeypatch.delenv("DISPLAY")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(modes.RerunModeError, match="no display.*--rerun serve"):
        modes.spawn_viewer(port)
