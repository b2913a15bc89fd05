"""Drive-torque profiles: steps and ramps in batch runs; a command ends a profile."""

from __future__ import annotations

import numpy as np
import pytest

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.model.steady_state import steady_speed
from gear_rig_sim.model.torque_profile import TorqueProfile
from gear_rig_sim.ros.params_file import load_params

STEADY = {"initial.state": "steady", "load.drive_torque": 20.0}


def test_segments_cover_the_block_with_one_torque_per_run() -> None:
    ramp = TorqueProfile("ramp", 20.0, 40.0, start=0.001, duration=0.0001)
    runs = ramp.segments(0, 100, 2e-5)
    assert sum(n for n, _ in runs) == 100
    assert runs[0] == (50, 20.0) and runs[-1] == (45, 40.0)
    assert [m for _, m in runs[1:-1]] == pytest.approx([20.0, 24.0, 28.0, 32.0, 36.0])


def test_step_reaches_the_new_steady_speed_and_matches_a_command() -> None:
    params = load_params(None, {**STEADY, "profile.type": "step", "profile.start": 0.01, "profile.torque": 30.0})
    block = Simulator(params).run(0.03, chunk_samples=123)
    commanded = Simulator(load_params(None, STEADY))
    first = commanded.run(0.01)
    commanded.set_torque(30.0)
    second = commanded.run(0.02)
    both = np.concatenate([first.data, second.data], axis=1)
    assert np.array_equal(block.data[:22], both[:22])
    assert block.column("dtheta1")[-1] == pytest.approx(steady_speed(params, 30.0), rel=0.05)


def test_ramp_follows_the_torque_and_a_command_ends_it() -> None:
    over = {**STEADY, "profile.type": "ramp", "profile.start": 0.0, "profile.duration": 0.02, "profile.torque": 40.0}
    sim = Simulator(load_params(None, over))
    sim.run(0.01)
    assert sim.torque == pytest.approx(30.0, abs=0.1)
    sim.set_torque(25.0)
    sim.run(0.02)
    assert sim.torque == 25.0


def test_profile_torque_is_limited() -> None:
    with pytest.raises(ConfigError, match="profile.torque"):
        load_params(None, {"profile.type": "step", "profile.torque": 500.0})
