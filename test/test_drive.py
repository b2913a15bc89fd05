"""Drive and load: the brake on the gear, the PI speed controller, mode switches, speed profiles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.channels import SampleBlock
from gear_rig_sim.model.drive import DEFAULT_BANDWIDTH, drive_train, pole_cancelling_gains, steady_drive_torque
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.ros.params_file import load_params

STEADY = {"initial.state": "steady"}
RATIO = 0.0188 / 0.0282  # R1 / R2, Table 1


def settled(overrides: dict[str, object], settle: float = 0.05, window: float = 0.1) -> tuple[Parameters, SampleBlock]:
    params = load_params(None, {**STEADY, **overrides})
    sim = Simulator(params)
    sim.run(settle, keep=False)
    return params, sim.run(window)


def mesh_mean(block: SampleBlock, name: str, cycles: int = 1) -> np.ndarray:
    """``name`` averaged over ``cycles`` mesh periods (moving mean): the shaft speed without the
    mesh-frequency ripple and the ringing of the mesh mode."""
    period = 2 * math.pi / (20 * abs(block.column("dtheta1")).mean())
    width = max(1, round(cycles * period / block.sample_period))
    return np.convolve(block.column(name), np.ones(width) / width, mode="valid")


@pytest.mark.parametrize("brake", [0.0, 10.0, 30.0])
def test_speed_mode_holds_the_set_point_and_pays_the_losses(brake: float) -> None:
    params, block = settled({"drive.mode": "speed", "drive.speed": 250.0, "load.brake_torque": brake})
    omega1 = block.column("dtheta1").mean()
    assert omega1 == pytest.approx(250.0, rel=1e-3)
    omega2 = abs(block.column("dtheta2").mean())
    expected = 0.1 * omega1 + RATIO * (0.1 * omega2 + brake)  # c_t1 ω1 + (R1/R2)(c_t2 ω2 + T_b)
    assert block.column("drive_torque").mean() == pytest.approx(expected, rel=5e-3)
    assert steady_drive_torque(params, omega1) == pytest.approx(expected, rel=1e-3)
    assert block.column("brake_torque").mean() == pytest.approx(brake, abs=1e-9)


def test_brake_lowers_the_torque_mode_speed_in_closed_form_and_the_power_balances() -> None:
    brake = 20.0
    params, block = settled({"load.brake_torque": brake})
    closed = (45.0 - RATIO * brake) / (0.1 + 0.1 * RATIO**2)  # (M - (R1/R2) T_b) / (c_t1 + c_t2 (R1/R2)²)
    assert block.column("dtheta1").mean() == pytest.approx(closed, rel=1e-3)
    col = block.column
    w1, w2 = col("dtheta1"), col("dtheta2")
    ddelta = (col("mesh_force") - col("mesh_stiffness") * col("mesh_deformation")) / params.mesh.damping
    drive = np.mean(col("drive_torque") * w1)
    losses = np.mean(
        params.pinion.torsional_damping * w1**2 + params.gear.torsional_damping * w2**2  # torsional damping
        - col("brake_torque") * w2  # the brake
        + params.mesh.damping * ddelta**2  # the mesh
        + params.pinion.radial_damping * (col("dx1") ** 2 + col("dy1") ** 2)  # the bearings
        + params.gear.radial_damping * (col("dx2") ** 2 + col("dy2") ** 2)
    )
    assert drive == pytest.approx(losses, rel=0.01)
    assert np.mean(-col("brake_torque") * w2) == pytest.approx(brake * closed * RATIO, rel=2e-3)


def test_a_brake_holds_the_rig_but_never_drives_it() -> None:
    sim = Simulator(load_params(None, {"load.drive_torque": 5.0, "load.brake_torque": 20.0}))
    block = sim.run(0.05)
    assert np.all(np.abs(block.column("dtheta2")) < 1.0)  # T_b R1/R2 > M: held (within the fade speed)
    sim.set_torque(0.0)
    assert np.abs(sim.run(0.05).column("dtheta2")).max() < 1.0  # and not turned backwards


def test_set_point_step_is_the_documented_first_order_response() -> None:
    params = load_params(None, {**STEADY, "drive.mode": "speed", "drive.speed": 250.0})
    inertia, damping = drive_train(params)
    assert (params.drive.speed_kp, params.drive.speed_ki) == pytest.approx(pole_cancelling_gains(params), rel=1e-3)
    assert inertia == pytest.approx(4.5056e-5, rel=1e-4) and damping == pytest.approx(0.14444, rel=1e-4)
    sim = Simulator(params)
    sim.run(0.02, keep=False)
    sim.set_speed(300.0)
    block = sim.run(0.06)
    speed = mesh_mean(block, "dtheta1", cycles=4)
    t = block.t[: speed.size] + 0.5 * (block.t.size - speed.size) * block.sample_period
    expected = 300.0 - 50.0 * np.exp(-DEFAULT_BANDWIDTH * (t - block.t[0]))
    late = t - block.t[0] > 0.002
    assert np.max(np.abs(speed[late] - expected[late])) < 0.02 * 50.0  # within 2 % of the step
    assert speed.max() < 300.0 + 0.01 * 50.0  # no overshoot beyond 1 % of the step


def test_saturated_controller_does_not_wind_up() -> None:
    params = load_params(None, {**STEADY, "drive.mode": "speed", "drive.speed": 250.0, "load.max_torque": 60.0})
    sim = Simulator(params)
    sim.set_speed(1000.0)  # needs 144 N m: the drive saturates at 60 N m
    block = sim.run(0.05)
    assert block.column("drive_torque").max() == pytest.approx(60.0)
    assert mesh_mean(block, "dtheta1")[-1] == pytest.approx(60.0 / 0.14444, rel=0.01)
    sim.set_speed(300.0)
    back = sim.run(0.06)
    assert mesh_mean(back, "dtheta1").min() > 300.0 - 0.02 * (415.4 - 300.0)  # no integral kick below


def test_mode_switches_are_bumpless_and_commands_are_checked() -> None:
    sim = Simulator(load_params(None, STEADY))
    sim.run(0.01, keep=False)
    assert sim.mode == "torque"
    sim.set_speed(sim.velocities()[2])  # take over at the present speed
    assert sim.mode == "speed"
    block = sim.run(0.01)
    assert block.column("drive_torque")[1:].mean() == pytest.approx(45.0, rel=0.01)  # no jump
    sim.set_torque(30.0)
    assert sim.mode == "torque" and sim.torque == 30.0
    for bad in (math.nan, math.inf, 2e4):
        with pytest.raises(ConfigError, match="drive.speed"):
            sim.set_speed(bad)
    for bad in (math.nan, -1.0, 2e4):
        with pytest.raises(ConfigError, match="load.brake_torque"):
            sim.set_brake(bad)
    with pytest.raises(ConfigError, match="drive.mode"):
        load_params(None, {"drive.mode": "current"})
    with pytest.raises(ConfigError, match="load.brake_torque"):
        load_params(None, {"load.brake_torque": -5.0})


def test_run_up_follows_the_speed_ramp() -> None:
    params = load_params(None, {
        **STEADY, "drive.mode": "speed", "drive.speed": 100.0, "profile.type": "ramp", "profile.start": 0.01,
        "profile.duration": 0.1, "profile.speed": 400.0,
    })
    block = Simulator(params).run(0.15)
    speed = mesh_mean(block, "dtheta1", cycles=2)
    t = block.t[: speed.size] + 0.5 * (block.t.size - speed.size) * block.sample_period
    ramp = np.clip(100.0 + 3000.0 * (t - 0.01), 100.0, 400.0)
    lag = 3000.0 / DEFAULT_BANDWIDTH  # a first-order loop follows a ramp of slope a a / ω_c behind
    during = (t > 0.04) & (t < 0.11)
    assert np.mean(ramp[during] - speed[during]) == pytest.approx(lag, rel=0.1)
    assert speed[-1] == pytest.approx(400.0, rel=2e-3)
