"""Hostile input to the command line: one line naming the input, the right exit status, no
traceback, nothing left under the final output name, existing files untouched. The commands run
in this process (``main([...])``; test_cli.py has the exit statuses through a real process)."""

from __future__ import annotations

import errno
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import Done, refused

from gear_rig_sim.errors import ConfigError, GearRigError
from gear_rig_sim.ros.params_file import load_params, read_yaml

# -- parameter files -------------------------------------------------------------------------

FILES = [
    (b"pinion:\n  mass: \xff\xfe\n", "is not UTF-8 text"),
    (b"a:\n" + b"".join(b"  " * i + b"b:\n" for i in range(1, 400)), "nested too deeply"),
    (b"a: " + b"[" * 20000 + b"]" * 20000 + b"\n", "nested too deeply"),
    (b"gear_rig:\n  ros__parameters: null\n", "ros__parameters must be a mapping"),
    (b"pinion: {mass: [1, 2\n", "not valid YAML"),
    (b"- 1\n- 2\n", "must hold a mapping"),
    (b"load:\n  drive_torque: 1:30\n", "load.drive_torque: must be a number (got '1:30')"),
    (b"rig:\n  publish_clock: yes\n", "rig.publish_clock: must be true or false (got 'yes')"),
    (b"some_other_node:\n  ros__parameters:\n    pinion: {mass: 0.5}\n",
     "no section of this ROS 2 params file applies"),
    (b"pinion:\n  mas: 0.5\n", "pinion.mas: unknown parameter"),
]


@pytest.mark.parametrize(("content", "message"), FILES)
def test_a_bad_config_file_is_one_line(tmp_path: Path, cli: Callable[..., Done], content: bytes, message: str) -> None:
    cfg = tmp_path / "bad.yaml"
    cfg.write_bytes(content)
    out = tmp_path / "x.csv"
    refused(cli("simulate", "--duration", "0.001", "--config", str(cfg), "--out", str(out)), 2, message)
    assert not out.exists()


def test_a_config_that_is_a_folder_or_missing(tmp_path: Path, cli: Callable[..., Done]) -> None:
    refused(cli("simulate", "--duration", "0.001", "--config", str(tmp_path), "--out", str(tmp_path / "x.csv")),
            2, "is a folder")
    refused(cli("simulate", "--duration", "0.001", "--config", str(tmp_path / "nope.yaml"),
                "--out", str(tmp_path / "x.csv")), 2, "does not exist")


def test_a_params_file_applies_only_this_nodes_sections(tmp_path: Path) -> None:
    cfg = tmp_path / "p.yaml"
    cfg.write_text(
        "/**:\n  ros__parameters:\n    pinion: {mass: 0.3}\n    gear: {mass: 0.4}\n"
        "gear_rig:\n  ros__parameters:\n    pinion: {mass: 0.5}\n"
        "other:\n  ros__parameters:\n    pinion: {mass: 0.9}\n"
        "/ns/gear_rig:\n  ros__parameters:\n    gear: {mass: 0.8}\n"
    )
    p = load_params(cfg)
    assert (p.pinion.mass, p.gear.mass) == (0.5, 0.4)  # its own section over /**, not other's
    assert read_yaml(cfg, "/ns/gear_rig") == {"pinion.mass": 0.3, "gear.mass": 0.8}


def test_yaml_is_read_as_yaml_1_2(tmp_path: Path) -> None:
    cfg = tmp_path / "p.yaml"
    cfg.write_text("sensor:\n  seed: 010\n  oversampling: 0x2\nload:\n  drive_torque: 1e1\n")
    p = load_params(cfg)
    assert (p.sensor.seed, p.sensor.oversampling, p.load.drive_torque) == (10, 2, 10.0)


# -- --set and the cross-checks --------------------------------------------------------------

SETS = [
    ("load.drive_torque=1:30", "load.drive_torque: must be a number (got '1:30')"),
    ("rig.publish_clock=yes", "rig.publish_clock: must be true or false"),
    ("pinion.teeth=0x10", "pinion.teeth: must be an integer"),
    ("integrator.max_iterations=1e23", "integrator.max_iterations: must be an integer"),
    ("integrator.dt=1e-300", "integrator.dt:"),
    ("rig.tick_rate=1e-9", "rig.tick_rate: must be at least 1 Hz"),
    ("pinion.mass=1_0", "pinion.mass: must be a number"),
]


@pytest.mark.parametrize(("setting", "message"), SETS)
def test_a_bad_set_is_one_line(tmp_path: Path, cli: Callable[..., Done], setting: str, message: str) -> None:
    refused(cli("simulate", "--duration", "0.001", "--set", setting, "--out", str(tmp_path / "x.csv")), 2, message)


def test_an_integer_beyond_its_bound_is_not_an_overflow() -> None:
    with pytest.raises(ConfigError, match="integrator.max_iterations: must be at most 1000"):
        load_params(None, {"integrator.max_iterations": 1e23})  # a YAML float with an integer value


def test_tooth_numbers_must_agree_with_the_base_pitch() -> None:
    with pytest.raises(ConfigError, match=r"mesh.base_pitch: .* contradicts the wheels: 2π R1/N1"):
        load_params(None, {"pinion.teeth": 40, "gear.teeth": 60})
    load_params(None, {"pinion.teeth": 40, "gear.teeth": 60, "mesh.base_pitch": 0.00295})  # consistent again


def test_labels_are_stored_as_written(tmp_path: Path, cli: Callable[..., Done]) -> None:
    from gear_rig_sim.recording.dataset import load

    out = tmp_path / "run.mcap"
    done = cli("simulate", "--duration", "0.002", "--out", str(out), "--quiet",
               "--label", "serial=007", "--label", "ok=yes", "--label", "hex=0x10", "--label", "t=1:30")
    assert done.returncode == 0, done.stderr
    assert load(out).labels == {"serial": "007", "ok": "yes", "hex": "0x10", "t": "1:30"}


# -- outputs ---------------------------------------------------------------------------------


def test_output_problems_are_found_before_the_run(tmp_path: Path, cli: Callable[..., Done]) -> None:
    existing = tmp_path / "old.mcap"
    existing.write_bytes(b"precious")
    folder = tmp_path / "dir.csv"
    folder.mkdir()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    args = ("simulate", "--duration", "10", "--quiet")  # would take long if it ran
    refused(cli(*args, "--out", str(tmp_path / "missing" / "x.csv")), 2, "does not exist")
    refused(cli(*args, "--out", str(folder)), 2, "is a folder")
    refused(cli(*args, "--out", str(tmp_path / "x.txt")), 2, "unknown format")
    line = refused(cli(*args, "--out", str(existing)), 2, "exists")
    assert "--overwrite" not in line  # MCAP files are never overwritten: no misleading hint
    refused(cli(*args, "--out", str(existing), "--overwrite"), 2, "never overwritten")
    refused(cli(*args, "--out", str(tmp_path / "y.csv"), "--rerun", f"save:{blocker}/v.rrd"), 2, "--rerun")
    assert existing.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.csv", "file", "old.mcap"]


def test_run_record_onto_an_existing_file_names_no_missing_option(tmp_path: Path, cli: Callable[..., Done]) -> None:
    existing = tmp_path / "old.mcap"
    existing.write_bytes(b"precious")
    line = refused(cli("run", "--backend", "dds", "--record", str(existing)), 2, "--record", "exists")
    assert "--overwrite" not in line and existing.read_bytes() == b"precious"


def test_no_sample_and_non_finite_outputs_are_errors(tmp_path: Path, cli: Callable[..., Done]) -> None:
    out = tmp_path / "x.csv"
    refused(cli("simulate", "--duration", "1e-6", "--out", str(out)), 2, "--duration", "no output sample")
    refused(cli("simulate", "--duration", "0.001", "--set", "sensor.radius=1e307", "--out", str(out), "--quiet"),
            2, "sensor.radius: must be at most 1 m")
    assert not out.exists()


def test_a_non_finite_output_is_a_simulation_error() -> None:
    """The guard behind the bounds: parameters built without validation (dataclasses.replace)
    that overflow an output channel stop the simulation with the channel named."""
    from dataclasses import replace

    from gear_rig_sim.errors import SimulationError
    from gear_rig_sim.model.params import default_params
    from gear_rig_sim.model.simulator import Simulator

    params = default_params()
    unchecked = replace(params, sensor=replace(params.sensor, radius=1e307))
    with pytest.raises(SimulationError, match="the output channel accel_x is -inf at t = "):
        Simulator(unchecked).advance(50)


def test_reproduce_onto_a_file(tmp_path: Path, cli: Callable[..., Done]) -> None:
    target = tmp_path / "figures"
    target.write_text("not a folder")
    refused(cli("reproduce", "--out", str(target), "--quick", "--figures", "5"), 2, "is a file")


# -- writing (failures injected) ----------------------------------------------------------------


def test_a_failing_csv_write_leaves_nothing_under_the_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from gear_rig_sim.model.channels import CHANNELS, SampleBlock
    from gear_rig_sim.recording import export

    block = SampleBlock(np.zeros((len(CHANNELS), 10)), 1e-5)
    out = tmp_path / "x.csv"

    def full(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(export.np, "savetxt", full)
    with pytest.raises(GearRigError, match="x.csv: writing failed .No space left on device"):
        export.write_csv(out, block)
    assert list(tmp_path.iterdir()) == []


def test_written_files_follow_the_umask(tmp_path: Path) -> None:
    from gear_rig_sim.model.channels import CHANNELS, SampleBlock
    from gear_rig_sim.recording.export import write_csv, write_npz

    block = SampleBlock(np.zeros((len(CHANNELS), 3)), 1e-5)
    old = os.umask(0o027)
    try:
        write_csv(tmp_path / "a.csv", block)
        write_npz(tmp_path / "a.npz", block, {})
    finally:
        os.umask(old)
    assert {p.stat().st_mode & 0o777 for p in tmp_path.iterdir()} == {0o640}


# -- sweeps (the fault paths themselves: test_sweep_faults.py) ----------------------------------

SCENARIO = "name: s\nduration: 0.002\nbase: {base}\nruns:\n  - name: a\n    set: {{load.drive_torque: 10}}\n"


@pytest.mark.parametrize(
    ("base", "message"),
    [(b"pinion:\n  mass: \xff\n", "is not UTF-8 text"), (b"gear_rig:\n  ros__parameters: null\n", "ros__parameters"),
     (None, "is a folder")],
)
def test_a_sweep_with_a_bad_base_is_refused_before_any_run(
    tmp_path: Path, cli: Callable[..., Done], base: bytes | None, message: str
) -> None:
    if base is None:
        (tmp_path / "base.yaml").mkdir()
    else:
        (tmp_path / "base.yaml").write_bytes(base)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO.format(base="base.yaml"))
    out = tmp_path / "runs"
    refused(cli("sweep", str(scenario), "--out", str(out), "--workers", "1"), 2, message)
    assert not out.exists()


def test_a_sweep_to_process_local_memory_is_refused(tmp_path: Path, cli: Callable[..., Done]) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO.format(base="null"))
    refused(cli("sweep", str(scenario), "--out", "memory://runs", "--workers", "2"), 2, "memory://")


# -- issue 32, round two -------------------------------------------------------------------------


@pytest.mark.parametrize(("selection", "words"), [
    ("t,t,accel_t", "channel 't' named twice"),
    ("t,,accel_t", "an empty channel name"),
    ("accel_t,", "an empty channel name"),
])
def test_a_channel_selection_with_repeats_or_gaps_is_refused(
    tmp_path: Path, cli: Callable[..., Done], selection: str, words: str
) -> None:
    done = cli("simulate", "--duration", "0.001", "--set", f"output.channels={selection}",
               "--out", str(tmp_path / "x.csv"), "--quiet")
    refused(done, 2, "output.channels", words)


def test_tabular_files_hold_the_selected_channels(tmp_path: Path, cli: Callable[..., Done]) -> None:
    from gear_rig_sim.model.channels import CHANNELS, CONTRACT_CHANNELS

    for suffix in (".csv", ".npz"):
        out = tmp_path / f"x{suffix}"
        assert cli("simulate", "--duration", "0.001", "--set", "output.channels=contract", "--out", str(out),
                   "--quiet").returncode == 0
        if suffix == ".csv":
            names = out.read_text(encoding="ascii").splitlines()[0].split(",")
        else:
            with np.load(out) as archive:
                names = [name for name in archive.files if name != "metadata"]
        assert names == list(CHANNELS[:CONTRACT_CHANNELS]), suffix
    out = tmp_path / "some.csv"
    assert cli("simulate", "--duration", "0.001", "--set", "output.channels=accel_t,t", "--out", str(out),
               "--quiet").returncode == 0
    header, first = out.read_text(encoding="ascii").splitlines()[:2]
    assert header == "t,accel_t" and len(first.split(",")) == 2


def test_a_live_run_shorter_than_one_sample_is_refused_before_recording(
    tmp_path: Path, cli: Callable[..., Done]
) -> None:
    out = tmp_path / "z.mcap"
    refused(cli("run", "--backend", "dds", "--duration", "1e-9", "--record", str(out)), 2,
            "--duration", "holds no output sample")
    assert not out.exists()
    refused(cli("simulate", "--duration", "1e300", "--out", str(out)), 2, "--duration", "more than 1e+07 s")


def _usable(backend: str) -> bool:
    from gear_rig_sim.ros.transport.base import rclpy_available

    if backend == "rclpy":
        return rclpy_available()
    import importlib.util

    return importlib.util.find_spec("cyclonedds") is not None


@pytest.mark.parametrize("backend", ["rclpy", "dds"])
@pytest.mark.parametrize("ros_args", [
    ["-r", "__ns:=bad"], ["-r", "__node:=bad-name"], ["-r", "signals:=a b"], ["--log-level", "bogus"],
    ["--params-file", "EMPTY"],
], ids=["namespace", "node-name", "topic-name", "log-level", "empty-params-file"])
def test_both_sides_refuse_the_same_ros_arguments(
    tmp_path: Path, cli: Callable[..., Done], backend: str, ros_args: list[str]
) -> None:
    """Names rcl refuses, a bad log level and an empty params file: refused on both sides in
    one line naming the argument, exit status 2 (the dds side took the names, the rclpy side
    the empty file)."""
    if not _usable(backend):
        pytest.skip(f"the {backend} side is not installed")
    empty = tmp_path / "empty.yaml"
    empty.write_text("", encoding="utf-8")
    args = [str(empty) if a == "EMPTY" else a for a in ros_args]
    done = cli("run", "--backend", backend, "--duration", "0.01", "--ros-args", *args)
    refused(done, 2, args[1])
