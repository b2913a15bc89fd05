"""The ``gear-rig-sim simulate`` command through a real process: outputs and every input error."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_rig_sim.model.channels import CHANNELS
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.simulator import Simulator


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gear_rig_sim.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_help_is_instant_and_lists_commands() -> None:
    done = cli("--help")
    assert done.returncode == 0 and "simulate" in done.stdout


@pytest.mark.parametrize("model", ["new", "previous", "torsional"])
def test_simulate_csv_equals_the_simulator(tmp_path: Path, model: str) -> None:
    out = tmp_path / "run.csv"
    done = cli("simulate", "--model", model, "--duration", "0.004", "--set", "pinion.bearing_stiffness=5e6",
               "--out", str(out))
    assert done.returncode == 0, done.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == ",".join(CHANNELS)
    data = np.loadtxt(out, delimiter=",", skiprows=1).T
    expected = Simulator(default_params().with_overrides({"pinion.bearing_stiffness": 5e6}), model).run(0.004)
    assert data.shape == expected.data.shape == (len(CHANNELS), 200)
    np.testing.assert_array_equal(data, expected.data)


def test_simulate_npz_with_dt_and_rate(tmp_path: Path) -> None:
    out = tmp_path / "run.npz"
    done = cli("simulate", "--duration", "0.002", "--dt", "5e-7", "--sample-rate", "1e5", "--out", str(out))
    assert done.returncode == 0, done.stderr
    with np.load(out) as npz:
        assert set(CHANNELS) <= set(npz.files)
        assert npz["t"].shape == (200,) and npz["t"][1] == pytest.approx(1e-5)
        assert '"integrator.dt": 5e-07' in str(npz["metadata"])


BAD = [
    (["--set", "pinion.mass=-1"], "pinion.mass: must be positive"),
    (["--set", "gear.bearing_stiffnes=1e6"], "gear.bearing_stiffnes: unknown parameter"),
    (["--set", "mesh.center_distance=0.04"],
     "mesh.center_distance: 0.04 m is not larger than the sum of the base radii"),
    (["--set", "pinion.addendum_radius=0.01"], "pinion.addendum_radius: 0.01 m must exceed the base radius"),
    (["--dt", "0"], "integrator.dt: must be positive"),
    (["--dt=-1e-6"], "integrator.dt: must be positive"),
    (["--set", "load.drive_torque=nan"], "load.drive_torque: must be finite"),
    (["--set", "pinion.teeth=twenty"], "pinion.teeth: must be an integer"),
    (["--sample-rate", "33333"], "output.sample_rate: the sample period must be a whole number"),
    (["--set", "integrator.beta=0.7"], "integrator.beta: must lie in"),
    (["--set", "novalue"], "novalue: an override must look like KEY=VALUE"),
]


@pytest.mark.parametrize(("extra", "message"), BAD)
def test_bad_input_exits_2_with_one_line(tmp_path: Path, extra: list[str], message: str) -> None:
    out = tmp_path / "x.csv"
    done = cli("simulate", "--duration", "0.001", "--out", str(out), *extra)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert not out.exists()


def test_bad_config_file_and_outputs(tmp_path: Path) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text("pinion:\n  mass: -0.1\n")
    done = cli("simulate", "--duration", "0.001", "--config", str(cfg), "--out", str(tmp_path / "a.csv"))
    assert done.returncode == 2 and "pinion.mass: must be positive" in done.stderr
    done = cli("simulate", "--duration", "0.001", "--out", str(tmp_path / "a.txt"))
    assert done.returncode == 2 and "unknown format" in done.stderr
    done = cli("simulate", "--duration", "-1", "--out", str(tmp_path / "a.csv"))
    assert done.returncode == 2 and "--duration" in done.stderr
    done = cli("simulate", "--duration", "0.001", "--out", str(tmp_path / "missing" / "a.csv"))
    assert done.returncode == 2 and "does not exist" in done.stderr
    kept = tmp_path / "kept.csv"
    kept.write_text("earlier results\n")
    done = cli("simulate", "--duration", "0.001", "--out", str(kept))
    assert done.returncode == 2 and "exists" in done.stderr
    assert kept.read_text() == "earlier results\n"


def test_diverging_run_exits_1(tmp_path: Path) -> None:
    done = cli("simulate", "--duration", "0.05", "--set", "pinion.bearing_stiffness=1e3",  # eq. 5's sign pulls
               "--set", "gear.bearing_stiffness=1e3", "--set", "mesh.sign_convention=paper",  # d' down to R1+R2
               "--out", str(tmp_path / "a.csv"))
    assert done.returncode == 1 and "base radii" in done.stderr
    assert not (tmp_path / "a.csv").exists()


def test_simulate_mcap_reads_back(tmp_path: Path) -> None:
    from gear_rig_sim.recording import dataset

    out = tmp_path / "run.mcap"
    done = cli("simulate", "--duration", "0.01", "--model", "previous", "--label", "case=demo", "--out", str(out))
    assert done.returncode == 0, done.stderr
    data = dataset.load(out)
    expected = Simulator(default_params(), "previous").run(0.01)
    np.testing.assert_array_equal(np.vstack([data.samples[name] for name in CHANNELS]), expected.data)
    assert data.labels["case"] == "demo" and data.model == "previous"
    done = cli("simulate", "--duration", "0.01", "--out", str(out))
    assert done.returncode == 2 and "exists" in done.stderr


def test_rig_options_are_one_set() -> None:
    """``gear-rig-sim run`` and ``gear_rig_node`` share their options and the backend names."""
    from gear_rig_sim.cli.main import build_parser
    from gear_rig_sim.cli.run import BACKENDS
    from gear_rig_sim.cli.run import build_node_parser as node_parser
    from gear_rig_sim.ros.transport.base import BACKEND_CHOICES

    assert tuple(BACKENDS) == tuple(BACKEND_CHOICES)
    run = build_parser().parse_args(["run", "--duration", "2", "--set", "a=1"])
    node = node_parser().parse_args(["--duration", "2", "--set", "a=1"])
    assert (run.backend, node.backend) == ("auto", "rclpy")
    assert vars(run).keys() - {"command"} == vars(node).keys()


def test_run_validates_before_starting(tmp_path: Path) -> None:
    done = cli("run", "--backend", "dds", "--duration", "0", "--out-of-place")
    assert done.returncode == 2
    done = cli("run", "--backend", "dds", "--duration", "-1")
    assert done.returncode == 2 and "--duration" in done.stderr
    done = cli("run", "--backend", "dds", "--set", "pinion.mass=0", "--duration", "1")
    assert done.returncode == 2 and "pinion.mass: must be positive" in done.stderr
